// The SQLite store of tensegrityd (DESIGN.md §10): jobs, per-generation history, checkpoints, best
// policies, evaluations, event logs, evaluation results and experiments, in one database file.
//
// Durability: WAL journal, synchronous=FULL, foreign keys on. Every write method is one transaction; a
// method that returns success has committed, and its effect survives kill -9 and power loss. A method
// that fails has rolled back: the database holds everything or nothing of it.
//
// Thread safety: a Store is safe to call from any number of threads at once. Writes go through one
// writer connection, serialised by a mutex; reads take a connection of their own from a small pool, so
// that a read never waits for a running write (WAL readers see the last committed state).
#pragma once

#include <cstdint>
#include <functional>
#include <map>
#include <memory>
#include <mutex>
#include <optional>
#include <span>
#include <string>
#include <string_view>
#include <vector>

#include "store/error.h"
#include "store/records.h"

namespace store {

namespace internal {
class Connection;
class ReaderPool;
}  // namespace internal

// A simulated disk failure for fault-injection tests: the write fails as if SQLite had returned
// SQLITE_IOERR (kIoError) or SQLITE_FULL (kDiskFull).
enum class InjectedFault { kNone, kIoError, kDiskFull };

// Called before every write step on the writer connection: each sqlite3_step of a statement that writes
// (sqlite3_stmt_readonly false, migrations included) and each COMMIT, with that statement's SQL. Return
// kNone to let it run; anything else makes it fail without running, and the operation rolls back and
// returns "io_error". Runs on the writing thread with the write mutex held.
using FaultHook = std::function<InjectedFault(std::string_view sql)>;

// Called before every write, sync and truncate that the writer connection makes to the database's files,
// with the operation and the file ("write /path/t.db-wal", "sync /path/t.db-wal", "truncate ..."). Return
// kNone to let it run; anything else fails that file call as a failing disk would (SQLITE_IOERR_WRITE,
// _FSYNC, _TRUNCATE, or SQLITE_FULL), deep inside SQLite, which then reports the error (a failed
// checkpoint after a commit does not fail the commit: the WAL still holds it). Runs with the write mutex
// held, or in Store::Close (the final checkpoint).
using FileFaultHook = std::function<InjectedFault(std::string_view operation)>;

// Called inside every write transaction just before its COMMIT, with the name of the operation
// ("CommitGeneration", "TransitionJob", ...), on the writing thread with the write mutex held. Tests use
// it to hold a transaction open while reads run on other threads.
using BeforeCommitHook = std::function<void(std::string_view operation)>;

// How to open a store. The defaults are the daemon's.
struct StoreOptions {
  // How long a statement waits for another process's lock before it fails with "busy".
  int busy_timeout_ms = 5000;
  // Checkpoints kept per job besides the latest (so at most checkpoint_retention + 1 are kept). >= 0.
  // Resume, extend and GET /population read only the latest, so the daemon keeps that one alone: a
  // job's checkpoints take the bytes of one optimiser state (docs/store.md, "Retention"). Open prunes
  // the older ones that a file from an earlier version (which kept 4) still holds.
  int checkpoint_retention = 0;
  // Read connections kept open for reuse (more are opened when more threads read at once). >= 0.
  int max_idle_readers = 4;
  // Caps the database file at this many pages (PRAGMA max_page_count; page size 4096 B), past which
  // writes fail with "io_error" (database full). 0 keeps SQLite's limit.
  int64_t max_page_count = 0;
  // Test hooks (see the types); empty in the daemon.
  FaultHook fault_hook = nullptr;
  FileFaultHook file_fault_hook = nullptr;
  BeforeCommitHook before_commit_hook = nullptr;
};

// What a list of jobs or experiments is narrowed to by their labels (docs/http.md, "Lists"): the name
// equal to `name` (when present), every tag of `tags`, and every attribute of `attrs` (key, value as
// the query gave it: it matches a string attribute equal to it, a number attribute whose value it
// parses to, and a bool attribute by "true" or "false"). Empty: no narrowing.
struct LabelFilter {
  std::optional<std::string> name;
  std::vector<std::string> tags;
  std::vector<std::pair<std::string, std::string>> attrs;
};

// Which jobs Store::ListJobs returns: those in any of `states` (all when empty), of `kind` (any when
// absent) and passing `labels` (the spec's name, tags and user_attrs), newest first, at most `limit`
// (1..kMaxListLimit) after the position `page_token` (from the previous page; empty for the first page).
struct JobQuery {
  std::vector<JobState> states;
  std::optional<JobKind> kind;
  LabelFilter labels;
  int64_t limit = 50;
  std::string page_token;
};

// The order of Store::ListPolicies.
enum class PolicySort {
  kFitnessDesc,  // best fitness first, policies without a fitness last; ties newest first
  kCreatedDesc,  // newest first
};

// Which policies Store::ListPolicies returns: those of `job_id` (all when absent), in `sort` order, at
// most `limit` (1..kMaxListLimit) after `page_token`.
struct PolicyQuery {
  std::optional<int64_t> job_id;
  PolicySort sort = PolicySort::kFitnessDesc;
  int64_t limit = 50;
  std::string page_token;
};

// The largest page a list returns.
inline constexpr int64_t kMaxListLimit = 1000;

// The bound of the -wal file between writes [bytes]: a commit that leaves it larger is followed by a
// truncating checkpoint, and PRAGMA journal_size_limit trims it to this after every other checkpoint.
// A single transaction larger than this (a big checkpoint) still passes through the WAL whole.
inline constexpr int64_t kWalLimitBytes = int64_t{8} << 20;

// A state change of Store::TransitionJob: the job moves to `to` only if it is in one of `allowed_from`.
// `error`, when present, becomes the job's error (an empty string clears it). `message` goes into the
// event row.
// `best_test`, when present, is stored in the job's best policy in the same transaction (a completion
// with its held-out test: durable together), and its episodes are added to progress.test_evaluations.
struct JobTransition {
  std::vector<JobState> allowed_from;
  JobState to = JobState::kQueued;
  std::optional<std::string> error;
  std::string message;
  std::optional<PolicyTestUpdate> best_test;

  // The transition of `event` (its rule's `from` and `to`, JobEventRules()) with `message`.
  static JobTransition Of(JobEvent event, std::string message) {
    const JobEventRule& rule = RuleOf(event);
    JobTransition t;
    t.allowed_from = rule.from;
    t.to = rule.to;
    t.message = std::move(message);
    return t;
  }
};

// A change of a job's spec (POST /v1/jobs/{id}/extend): the job takes `spec` (its complete new spec,
// a JSON object) and, when `to` is present, moves to that state. `message` goes into the event row.
struct SpecUpdate {
  nlohmann::json spec;
  std::optional<JobState> to;
  std::string message;
};

// Computes a job's SpecUpdate from the job as stored, read inside the write transaction that then
// writes the update, so that no other write comes between the read and the write (N concurrent
// extends add N). Returning an Error writes nothing, and Store::UpdateJobSpec returns that Error as
// it is. Runs on the writing thread with the store's write lock held: it must be quick and must not
// call the Store.
using SpecChange = std::function<Result<SpecUpdate>(const JobRecord& job)>;

// The limits a request that creates jobs must stay within, checked inside the transaction that creates
// them (so that concurrent requests cannot pass a limit together). Jobs already stored are never
// touched by them: running jobs go on committing past the size limit.
struct Admission {
  // Most unfinished jobs (queued, running, paused or interrupted, of any kind) once the new ones are
  // stored; past it the creation fails with "limit_reached". 0: no limit.
  int64_t max_unfinished_jobs = 0;
  // Most bytes of database pages in use (page_count - freelist_count, times page_size) before the
  // creation; past it the creation fails with "insufficient_space". 0: no limit.
  int64_t max_store_bytes = 0;
};

// The space of the database, for admission and diagnostics: pages in use and free, in bytes.
struct StoreSize {
  int64_t used_bytes = 0;  // (page_count - freelist_count) x page_size
  int64_t free_bytes = 0;  // freelist_count x page_size
};

// The SQLite settings of the writer connection, for diagnostics and tests: journal_mode ("wal"),
// foreign_keys (true), synchronous (2 = FULL), busy_timeout_ms.
struct ConnectionSettings {
  std::string journal_mode;
  bool foreign_keys = false;
  int64_t synchronous = 0;
  int64_t busy_timeout_ms = 0;
};

// A backup written by Store::Backup: its absolute path and its size in bytes.
struct BackupInfo {
  std::string path;
  int64_t size_bytes = 0;
};

// Where Store::Backup may write: under `folder` (an existing folder; its real path counts), leaving at
// least `reserve_bytes` free on the target's file system once the copy is made.
struct BackupPolicy {
  std::string folder;
  int64_t reserve_bytes = 0;
};

// The prefix of the temporary files of backups ("<folder>/.partial-backup-XXXXXX"), for
// RemoveStaleBackupFiles.
inline constexpr std::string_view kPartialBackupPrefix = ".partial-backup-";

// Removes what a backup killed mid-copy left in backup folder `folder`: regular files named
// kPartialBackupPrefix + 6 letters or digits (mkstemp's), and their "-journal", "-wal" and "-shm"
// sidecars, unless a live backup still holds the file (each backup holds a flock on its temporary file
// while it copies). Nothing else is touched: no other name, no symbolic link, no subfolder. Returns the
// names removed. "io_error" when the folder cannot be listed.
Result<std::vector<std::string>> RemoveStaleBackupFiles(const std::string& folder);

// The store. Create it with Open; every method returns a Result and never throws.
class Store {
 public:
  // Opens (creating if needed) the database at `path`, sets WAL, synchronous=FULL, foreign keys and the
  // busy timeout, and applies the embedded migrations that are newer than the file's schema version, all
  // in one transaction. Errors: "io_error" (cannot open or create, read-only file, disk failure),
  // "unsupported_schema" (the file's schema version is newer than this binary's), "corrupt" (not a
  // database), "busy", "invalid_field" (bad options, or a path where WAL is impossible such as
  // ":memory:").
  static Result<std::unique_ptr<Store>> Open(const std::string& path, StoreOptions options = {});

  ~Store();
  Store(const Store&) = delete;
  Store& operator=(const Store&) = delete;

  // The schema version this binary writes (the number of its newest migration).
  static int64_t LatestSchemaVersion();

  // The schema version of the open database (PRAGMA user_version).
  Result<int64_t> SchemaVersion() const;

  // The writer connection's settings (waits for a running write to finish).
  Result<ConnectionSettings> Settings();

  // PRAGMA integrity_check: "ok" for a sound database, else SQLite's findings, one per line.
  Result<std::string> IntegrityCheck() const;

  // Makes the database file complete on its own and lets go of it: waits for a running write, copies
  // the WAL into the database file and truncates it (PRAGMA wal_checkpoint(TRUNCATE)), and closes the
  // writer and every idle reader (a reader still in use closes when its read ends). Afterwards every
  // method fails with "io_error" ("the store is closed"), so a job thread that outlives the daemon's
  // stop writes nothing. Idempotent; the destructor calls it. Returns the checkpoint's error ("busy"
  // when a reader kept the WAL in use past the busy timeout), after closing all the same.
  Status Close();

  // Writes a consistent copy of the database (the state of one commit, taken while writes go on) to a
  // new file at `path` with SQLite's online backup API; the copy uses a rollback journal, so that it is
  // one self-contained file. The file appears whole or not at all: it is written in policy.folder under
  // a temporary name (kPartialBackupPrefix + 6 characters, created O_EXCL | O_NOFOLLOW, mode 0600, held
  // with a flock while it is written) and linked into place. `path` must be absolute and normal (no "."
  // or ".." components), end in ".db", lie in an existing folder whose real path (symbolic links
  // resolved) is policy.folder's real path or below it, on the same file system, and name nothing that
  // exists (not even a symbolic link): anything else is "invalid_field" with field "path". When the
  // target's file system has less free space than the database's size plus policy.reserve_bytes, it is
  // "insufficient_space" with field "path", and nothing is written. Disk failures are "io_error".
  Result<BackupInfo> Backup(const std::string& path, const BackupPolicy& policy) const;

  // The space of the database (see StoreSize).
  Result<StoreSize> Size() const;

  // --- jobs ------------------------------------------------------------------------------------------

  // Creates a job (and its "created" event) and returns it, if `admission` allows one more job.
  // "invalid_field" when spec is not an object; "limit_reached", "insufficient_space" (Admission).
  Result<JobRecord> CreateJob(const NewJob& job, const Admission& admission = {});

  // The job `id`; "not_found" when there is none.
  Result<JobRecord> GetJob(int64_t id) const;

  // A page of jobs (see JobQuery); "invalid_field" for a limit out of range, "invalid_id" (field
  // "page_token") for a token this store did not hand out.
  Result<Page<JobRecord>> ListJobs(const JobQuery& query) const;

  // The number of jobs in each state (every state present, 0 when none), in one query.
  Result<std::map<JobState, int64_t>> CountJobsByState() const;

  // Whether `new_jobs` more unfinished jobs would be admitted now (the check CreateJob makes inside its
  // transaction, here on a snapshot: for work that is not stored, such as a trajectory). Errors:
  // "limit_reached", "insufficient_space".
  Status CheckAdmission(const Admission& admission, int64_t new_jobs) const;

  // Every job in one of `states`, oldest first (start-up recovery).
  Result<std::vector<JobRecord>> ListJobsInStates(std::span<const JobState> states) const;

  // Compare-and-set of a job's state: moves job `id` to transition.to if it is in one of
  // transition.allowed_from, and records a "state" event, in one transaction. Moving to running also
  // sets the heartbeat. With transition.best_test, the job's best policy takes it as its "test" in the
  // same transaction. Returns the updated job. "not_found"; "conflict" when the job is in another
  // state (the message names it), or (best_test) has no best policy or one other than best_test.tested.
  Result<JobRecord> TransitionJob(int64_t id, const JobTransition& transition);

  // Reads job `id`, computes its update with `change` from what it read, and writes the new spec (and
  // state, see SpecUpdate) with an "extend" event, all in one transaction. Returns the updated job.
  // "not_found"; whatever `change` returns; "invalid_field" (the new spec is not an object).
  Result<JobRecord> UpdateJobSpec(int64_t id, const SpecChange& change);

  // Sets running job `id`'s heartbeat to now (the runner's sign of life between commits). "not_found";
  // "conflict" when it is not running.
  Status Heartbeat(int64_t id);

  // Deletes job `id` and everything of it (history, checkpoints, best policy, evaluations, events,
  // results, experiment links), and gives the freed pages back to the file system (incremental vacuum,
  // in the same transaction; the file shrinks at the WAL checkpoint that follows). "not_found";
  // "conflict" while it is running.
  Status DeleteJob(int64_t id);

  // Job `id`'s events with ids above `after_event_id`, oldest first, at most `limit` (1..kMaxListLimit).
  Result<std::vector<EventRecord>> ListEvents(int64_t id, int64_t after_event_id = 0,
                                              int64_t limit = kMaxListLimit) const;

  // --- generations -----------------------------------------------------------------------------------

  // Commits generation commit.stats.generation of job `id` in ONE transaction: its statistics row, the
  // checkpoint (pruning all but the newest checkpoint_retention + 1), the best-policy upsert, the
  // evaluation rows, the job's progress and heartbeat. Either all of it is stored or, on any error,
  // none of it.
  //
  // Generations are consecutive from 1: a new generation must be the job's last committed generation +
  // 1 ("conflict" for a gap). Replaying a generation already committed (a runner recomputing after a
  // crash) is an error-free no-op when its statistics equal the stored ones bit for bit (wall_s aside),
  // reported as outcome.replayed; if they differ it is a "conflict" (the run is not deterministic).
  // Errors: "not_found"; "conflict" (job not in commit.allowed_states, gap, mismatching replay);
  // "invalid_field" (generation < 1, negative counts, duplicate or negative evaluation idx,
  // non-object JSON); "io_error" and the other storage errors.
  Result<CommitOutcome> CommitGeneration(int64_t id, const GenerationCommit& commit);

  // Job `id`'s history rows with generation > after, in order, at most `limit` (>= 1). "not_found".
  Result<std::vector<GenerationStats>> ListGenerations(int64_t id, int64_t after = 0,
                                                       int64_t limit = INT64_MAX) const;

  // Job `id`'s newest checkpoint, absent when it has none. "not_found"; "corrupt" when it cannot be
  // decoded.
  Result<std::optional<CheckpointRecord>> LatestCheckpoint(int64_t id) const;

  // The generations of job `id`'s stored checkpoints, ascending. "not_found".
  Result<std::vector<int64_t>> ListCheckpointGenerations(int64_t id) const;

  // Job `id`'s evaluation rows of generations after_generation < g <= through_generation, ordered by
  // (generation, idx): the recorded prefix an NLopt job replays (through its checkpoint's generation).
  // "not_found".
  Result<std::vector<EvaluationRecord>> ListEvaluations(int64_t id, int64_t after_generation = 0,
                                                        int64_t through_generation = INT64_MAX) const;

  // --- policies --------------------------------------------------------------------------------------

  // Job `id`'s best policy, absent when it has none yet. "not_found" when there is no such job.
  Result<std::optional<PolicyRecord>> BestPolicy(int64_t id) const;

  // The policy `policy_id`. "not_found".
  Result<PolicyRecord> GetPolicy(int64_t policy_id) const;

  // A page of policies (see PolicyQuery). "invalid_field" (limit), "invalid_id" (page_token).
  Result<Page<PolicyRecord>> ListPolicies(const PolicyQuery& query) const;

  // Stores `update.test` as the "test" of policy `policy_id` (in its body) and returns the policy, in one
  // transaction, if the policy has no test yet and its body is update.tested (a held-out test computed
  // on request: POST /v1/policies/{id}/test). Job progress is not touched. "not_found"; "conflict" when
  // the policy has a test already or its body changed.
  Result<PolicyRecord> SetPolicyTest(int64_t policy_id, const PolicyTestUpdate& update);

  // Stores an imported policy (no job) and returns it. "invalid_field" when policy.policy is not an
  // object.
  Result<PolicyRecord> ImportPolicy(const NewPolicy& policy);

  // --- evaluation jobs -------------------------------------------------------------------------------

  // Stores results of evaluation job `id` in one transaction; a result with an idx already stored
  // replaces it (evaluations are deterministic, so a recomputed result is the same). "not_found",
  // "invalid_field" (negative idx, non-object evaluation).
  Status AddEvaluationResults(int64_t id, std::span<const EvaluationResult> results);

  // The results of evaluation job `id`, ordered by idx. "not_found".
  Result<std::vector<EvaluationResult>> ListEvaluationResults(int64_t id) const;

  // --- experiments -----------------------------------------------------------------------------------

  // Creates an experiment with all its jobs (each with a "created" event) in one transaction and returns
  // it, if `admission` allows all its jobs. "invalid_field" when runs < 1, an arm has other than
  // `runs` jobs, or JSON is malformed; "limit_reached", "insufficient_space" (Admission).
  Result<ExperimentRecord> CreateExperiment(const NewExperiment& experiment, const Admission& admission = {});

  // The experiment `experiment_id` with its jobs. "not_found".
  Result<ExperimentRecord> GetExperiment(int64_t experiment_id) const;

  // A page of experiments, newest first, at most `limit` (1..kMaxListLimit) after `page_token`.
  Result<Page<ExperimentRecord>> ListExperiments(int64_t limit = 50, std::string_view page_token = {},
                                                 const LabelFilter& labels = {}) const;

  // Deletes an experiment and all its jobs, and gives the freed pages back as DeleteJob does.
  // "not_found"; "conflict" while one of its jobs is running.
  Status DeleteExperiment(int64_t experiment_id);

 private:
  Store(std::string path, StoreOptions options, std::unique_ptr<internal::Connection> writer,
        std::unique_ptr<internal::ReaderPool> readers);

  // Runs `body` on the writer connection inside BEGIN IMMEDIATE ... COMMIT with the write mutex held,
  // rolling back when body or COMMIT fails. `operation` names it for the before-commit hook. After a
  // commit, bounds the WAL (BoundWal).
  template <class T, class Body>
  Result<T> Write(std::string_view operation, Body&& body);

  // Keeps the -wal file at most kWalLimitBytes between writes: when a commit left it larger, copies it
  // into the database and truncates it (wal_checkpoint(TRUNCATE)) without waiting for readers; a
  // reader on an older snapshot defers that to a later write. Never fails the write that called it.
  // Called with the write mutex held.
  void BoundWal();

  // Copies the WAL into the database file and truncates both (the file shrinks by the pages a delete
  // gave back), without waiting for readers, as BoundWal does. Called with the write mutex held.
  void TruncateWal();

  const std::string path_;

  // Runs `body` on a pooled read connection inside one read transaction (one consistent snapshot).
  template <class T, class Body>
  Result<T> Read(Body&& body) const;

  const StoreOptions options_;
  std::mutex write_mutex_;
  std::unique_ptr<internal::Connection> writer_;   // used only with write_mutex_ held; null once closed
  std::unique_ptr<internal::ReaderPool> readers_;  // thread-safe on its own
};

}  // namespace store
