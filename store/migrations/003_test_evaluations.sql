-- 003: held-out test episodes counted apart from the budget's evaluations (docs/jobs.md, "Test fitness").
-- `test_evaluations` is the job's cumulative count of episodes spent testing its reported best on seeds
-- that training never used; jobs from before this migration read 0.
ALTER TABLE jobs ADD COLUMN test_evaluations INTEGER NOT NULL DEFAULT 0 CHECK (test_evaluations >= 0);
