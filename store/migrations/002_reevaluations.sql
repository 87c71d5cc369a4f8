-- 002: re-evaluation episodes counted apart from the budget's evaluations (docs/algorithms.md).
-- `reevaluations` is the job's cumulative count of episodes spent re-evaluating candidates for the
-- reported best under noise; rows and jobs from before this migration read 0.
ALTER TABLE generations ADD COLUMN reevaluations INTEGER NOT NULL DEFAULT 0 CHECK (reevaluations >= 0);
ALTER TABLE jobs ADD COLUMN reevaluations INTEGER NOT NULL DEFAULT 0 CHECK (reevaluations >= 0);
