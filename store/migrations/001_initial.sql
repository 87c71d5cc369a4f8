-- 001: the initial schema of tensegrityd (DESIGN.md §10, §12).
-- Timestamps are UTC ISO 8601 text with milliseconds; JSON columns are JSON text; fitness columns are in
-- metres. Children of a job are deleted with it (ON DELETE CASCADE).

-- Migrations applied to this file, beside PRAGMA user_version (which holds the newest number).
CREATE TABLE schema_migrations (
  version INTEGER PRIMARY KEY,
  name TEXT NOT NULL,
  applied_at TEXT NOT NULL
);

-- One row per job, with its progress (the last committed generation) and heartbeat.
CREATE TABLE jobs (
  id INTEGER PRIMARY KEY AUTOINCREMENT,
  kind TEXT NOT NULL CHECK (kind IN ('optimize', 'evaluate')),
  name TEXT NOT NULL,
  spec TEXT NOT NULL CHECK (json_valid(spec)),
  state TEXT NOT NULL
    CHECK (state IN ('queued', 'running', 'paused', 'interrupted', 'completed', 'failed', 'cancelled')),
  generation INTEGER NOT NULL DEFAULT 0 CHECK (generation >= 0),
  evaluations INTEGER NOT NULL DEFAULT 0 CHECK (evaluations >= 0),
  best_fitness_m REAL,
  eta_s REAL,
  heartbeat_at TEXT,
  error TEXT,
  created_at TEXT NOT NULL,
  updated_at TEXT NOT NULL
);
CREATE INDEX jobs_by_state ON jobs (state, id);

-- Per-generation history (one row per committed generation, numbered from 1).
CREATE TABLE generations (
  job_id INTEGER NOT NULL REFERENCES jobs (id) ON DELETE CASCADE,
  generation INTEGER NOT NULL CHECK (generation >= 1),
  evaluations INTEGER NOT NULL CHECK (evaluations >= 0),
  best_m REAL,
  best_so_far_m REAL,
  mean_m REAL,
  median_m REAL,
  worst_m REAL,
  wall_s REAL,
  PRIMARY KEY (job_id, generation)
) WITHOUT ROWID;

-- Optimiser state after a generation (MessagePack of the optimiser's save(), format 'msgpack'); only the
-- newest few per job are kept.
CREATE TABLE checkpoints (
  job_id INTEGER NOT NULL REFERENCES jobs (id) ON DELETE CASCADE,
  generation INTEGER NOT NULL CHECK (generation >= 1),
  schema_version INTEGER NOT NULL,
  format TEXT NOT NULL CHECK (format IN ('msgpack')),
  state BLOB NOT NULL,
  created_at TEXT NOT NULL,
  PRIMARY KEY (job_id, generation)
);

-- Best policies (one per job, updated in place) and imported policies (job_id NULL).
CREATE TABLE policies (
  id INTEGER PRIMARY KEY AUTOINCREMENT,
  job_id INTEGER REFERENCES jobs (id) ON DELETE CASCADE,
  generation INTEGER,
  fitness_m REAL,
  policy TEXT NOT NULL CHECK (json_valid(policy)),
  condition TEXT NOT NULL CHECK (json_valid(condition)),
  robot TEXT NOT NULL CHECK (json_valid(robot)),
  episode TEXT NOT NULL CHECK (json_valid(episode)),
  created_at TEXT NOT NULL,
  updated_at TEXT NOT NULL
);
CREATE UNIQUE INDEX policies_best_per_job ON policies (job_id) WHERE job_id IS NOT NULL;
CREATE INDEX policies_by_fitness ON policies (fitness_m DESC, id DESC);

-- Every evaluation of a generation: genome as raw little-endian IEEE-754 doubles, seed as the two's
-- complement of the unsigned 64-bit seed (NLopt replay, DESIGN.md §9).
CREATE TABLE evaluations (
  job_id INTEGER NOT NULL REFERENCES jobs (id) ON DELETE CASCADE,
  generation INTEGER NOT NULL CHECK (generation >= 1),
  idx INTEGER NOT NULL CHECK (idx >= 0),
  genome BLOB NOT NULL,
  score REAL,
  seed INTEGER NOT NULL,
  PRIMARY KEY (job_id, generation, idx)
);

-- The event log of each job.
CREATE TABLE events (
  id INTEGER PRIMARY KEY,
  job_id INTEGER NOT NULL REFERENCES jobs (id) ON DELETE CASCADE,
  at TEXT NOT NULL,
  kind TEXT NOT NULL,
  message TEXT NOT NULL
);
CREATE INDEX events_by_job ON events (job_id, id);

-- Results of evaluation jobs: one evaluation object (DESIGN.md §12) per seed.
CREATE TABLE evaluation_results (
  job_id INTEGER NOT NULL REFERENCES jobs (id) ON DELETE CASCADE,
  idx INTEGER NOT NULL CHECK (idx >= 0),
  seed INTEGER NOT NULL,
  evaluation TEXT NOT NULL CHECK (json_valid(evaluation)),
  PRIMARY KEY (job_id, idx)
);

-- Experiments: a base spec, the varied fields and the number of runs per arm.
CREATE TABLE experiments (
  id INTEGER PRIMARY KEY AUTOINCREMENT,
  name TEXT NOT NULL,
  base TEXT NOT NULL CHECK (json_valid(base)),
  vary TEXT NOT NULL CHECK (json_valid(vary)),
  runs INTEGER NOT NULL CHECK (runs >= 1),
  created_at TEXT NOT NULL,
  updated_at TEXT NOT NULL
);

-- The jobs of an experiment, one per (arm, run).
CREATE TABLE experiment_jobs (
  experiment_id INTEGER NOT NULL REFERENCES experiments (id) ON DELETE CASCADE,
  arm_index INTEGER NOT NULL CHECK (arm_index >= 0),
  arm TEXT NOT NULL CHECK (json_valid(arm)),
  run INTEGER NOT NULL CHECK (run >= 0),
  job_id INTEGER NOT NULL UNIQUE REFERENCES jobs (id) ON DELETE CASCADE,
  PRIMARY KEY (experiment_id, arm_index, run)
);
