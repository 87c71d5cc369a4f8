-- 004: an experiment's labels, {"tags": [...], "user_attrs": {...}} (docs/experiments.md), which
-- GET /v1/experiments filters on; experiments from before this migration have none. A job's labels are
-- fields of its spec.
ALTER TABLE experiments ADD COLUMN labels TEXT NOT NULL DEFAULT '{}' CHECK (json_valid(labels));
