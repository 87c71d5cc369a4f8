#include "store/store.h"

#include <unistd.h>

#include <cerrno>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <utility>

#include "store/db.h"
#include "store/migration.h"
#include "store/store_internal.h"

namespace store {
namespace {

// Largest id ParseId accepts: 18 digits keep every id below 2^63 (about 9.2e18).
constexpr size_t kMaxIdDigits = 18;

// Sets the connection-level pragmas of the writer and checks that WAL is on.
Status ConfigureWriter(internal::Connection& writer, const std::string& path, const StoreOptions& options) {
  // A database SQLite could open only read-only (a write-protected file) cannot take a job's state.
  if (sqlite3_db_readonly(writer.handle(), "main") == 1) {
    return Error{ErrorCode::kIoError, "", "database \"" + path + "\" is read-only"};
  }

  // WAL, so that readers never wait for the writer; it persists in the file once set.
  Result<std::string> journal_mode = writer.QueryDirect("PRAGMA journal_mode = WAL");
  if (!journal_mode) return journal_mode.error();
  if (*journal_mode != "wal") {
    return Error{ErrorCode::kIoError, "path",
                 "database \"" + path + "\" cannot use WAL (journal_mode is \"" + *journal_mode +
                     "\"); it must be a file in a writable folder on a local file system"};
  }

  // synchronous=FULL: every acknowledged commit must survive kill -9 and power loss (DESIGN.md §10, §15);
  // NORMAL in WAL mode could lose the last commits on power loss. Foreign keys enforce the cascades.
  // journal_size_limit trims the WAL file back to 64 MiB after checkpoints.
  for (std::string_view pragma :
       {"PRAGMA synchronous = FULL", "PRAGMA foreign_keys = ON", "PRAGMA journal_size_limit = 67108864"}) {
    if (Status set = writer.ExecDirect(pragma); !set) return set.error();
  }
  if (options.max_page_count > 0) {
    // A pragma value cannot be a bound parameter; this one is an integer from our own options.
    const std::string pragma = "PRAGMA max_page_count = " + std::to_string(options.max_page_count);
    if (Status set = writer.ExecDirect(pragma); !set) return set.error();
  }
  return Done{};
}

// Applies the embedded migrations newer than the file's schema version, in one transaction.
Status Migrate(internal::Connection& writer, const std::string& path) {
  std::span<const internal::Migration> migrations = internal::EmbeddedMigrations();
  STORE_DEMAND(!migrations.empty());
  for (size_t i = 0; i < migrations.size(); ++i) STORE_DEMAND(migrations[i].version == int64_t(i) + 1);
  const int64_t latest = migrations.back().version;

  // The version is read inside the write transaction, so that two processes opening a fresh file at
  // once apply the migrations only once.
  if (Status begin = writer.ExecDirect("BEGIN IMMEDIATE"); !begin) return begin.error();
  auto fail = [&](Error error) -> Status {
    writer.RollbackIfActive();
    return error;
  };
  Result<std::string> version = writer.QueryDirect("PRAGMA user_version");
  if (!version) return fail(version.error());
  const int64_t current = std::strtoll(version->c_str(), nullptr, 10);
  if (current > latest) {
    return fail(Error{ErrorCode::kUnsupportedSchema, "",
                      "database \"" + path + "\" has schema version " + std::to_string(current) +
                          ", newer than this binary's " + std::to_string(latest) +
                          "; use a newer tensegrityd"});
  }
  if (current < 0) {
    return fail(Error{ErrorCode::kCorrupt, "", "database \"" + path + "\" has a negative schema version"});
  }

  // Each newer migration, recorded in schema_migrations; then the version in the file header.
  for (const internal::Migration& migration : migrations) {
    if (migration.version <= current) continue;
    if (Status applied = writer.ExecScript(migration.sql); !applied) {
      Error error = applied.error();
      error.message = "migration " + std::to_string(migration.version) + "_" + std::string(migration.name) +
                      ": " + error.message;
      return fail(std::move(error));
    }
    Status recorded = writer.Run("INSERT INTO schema_migrations (version, name, applied_at) VALUES (?, ?, " +
                                     std::string(internal::kNowSql) + ")",
                                 migration.version, migration.name);
    if (!recorded) return fail(recorded.error());
  }
  if (current < latest) {
    // A pragma value cannot be a bound parameter; this one is our own constant.
    Status set = writer.Run("PRAGMA user_version = " + std::to_string(latest));
    if (!set) return fail(set.error());
  }
  if (Status commit = writer.Commit(); !commit) return fail(commit.error());
  return Done{};
}

}  // namespace

Result<int64_t> ParseId(std::string_view text) {
  if (text.empty() || text.size() > kMaxIdDigits) {
    return InvalidId("id", "an id is 1 to 18 decimal digits");
  }
  int64_t value = 0;
  for (char c : text) {
    if (c < '0' || c > '9') return InvalidId("id", "an id is 1 to 18 decimal digits");
    value = value * 10 + (c - '0');
  }
  if (text[0] == '0') return InvalidId("id", "an id has no leading zero and is at least 1");
  return value;
}

Store::Store(StoreOptions options, std::unique_ptr<internal::Connection> writer,
             std::unique_ptr<internal::ReaderPool> readers)
    : options_(std::move(options)), writer_(std::move(writer)), readers_(std::move(readers)) {}

Store::~Store() { Close(); }

Status Store::Close() {
  std::lock_guard lock(write_mutex_);
  if (!writer_) return Done{};

  // Readers first, so that no idle one pins the WAL; then the WAL into the database file.
  readers_->Close();
  Status checkpointed = Done{};
  Result<std::string> busy = writer_->QueryDirect("PRAGMA wal_checkpoint(TRUNCATE)");
  if (!busy) {
    checkpointed = busy.error();
  } else if (*busy != "0") {
    checkpointed = Error{ErrorCode::kBusy, "", "the WAL checkpoint at close was blocked by a reader"};
  }

  // Closing the last connection also removes the (now empty) -wal and -shm files.
  writer_.reset();
  return checkpointed;
}

Result<BackupInfo> Store::Backup(const std::string& path) const {
  namespace fs = std::filesystem;
  // Preamble: an absolute, normal path of a new .db file in an existing folder.
  const fs::path target(path);
  if (path.empty() || !target.is_absolute()) {
    return InvalidArgument("path", "the backup path must be absolute, not \"" + path + "\"");
  }
  if (target.lexically_normal() != target || !target.has_filename()) {
    return InvalidArgument("path", "the backup path must be a normal file path (no \".\" or \"..\" parts)");
  }
  if (target.extension() != ".db") return InvalidArgument("path", "the backup file name must end in \".db\"");
  std::error_code ec;
  if (!fs::is_directory(target.parent_path(), ec)) {
    return InvalidArgument("path", "the folder " + target.parent_path().string() + " does not exist");
  }
  if (fs::symlink_status(target, ec).type() != fs::file_type::not_found) {
    return InvalidArgument("path", "the file " + path + " exists; a backup never overwrites a file");
  }

  // A temporary file beside the target, so that the final link stays within one file system.
  std::string temporary = path + ".partial-XXXXXX";
  const int fd = mkstemp(temporary.data());
  if (fd < 0)
    return Error{ErrorCode::kIoError, "path",
                 "cannot create a file beside " + path + ": " + std::strerror(errno)};
  close(fd);
  auto fail = [&](Error error) -> Result<BackupInfo> {
    unlink(temporary.c_str());
    return error;
  };

  // The copy, from a pooled reader (one read transaction: a consistent snapshot).
  Result<std::unique_ptr<internal::Connection>> leased = readers_->Acquire();
  if (!leased) return fail(leased.error());
  std::unique_ptr<internal::Connection> source = std::move(leased).value();
  Status copied = internal::BackupDatabase(*source, temporary, options_.busy_timeout_ms);
  readers_->Release(std::move(source));
  if (!copied) return fail(copied.error());

  // Into place: link() refuses an existing target atomically, so a file made meanwhile is never replaced.
  if (link(temporary.c_str(), path.c_str()) != 0) {
    const int link_errno = errno;
    if (link_errno == EEXIST) {
      return fail(InvalidArgument("path", "the file " + path + " exists; a backup never overwrites a file"));
    }
    return fail(
        Error{ErrorCode::kIoError, "path", "cannot create " + path + ": " + std::strerror(link_errno)});
  }
  unlink(temporary.c_str());
  const auto size = fs::file_size(target, ec);
  if (ec) return Error{ErrorCode::kIoError, "path", "cannot read the size of " + path + ": " + ec.message()};
  return BackupInfo{path, static_cast<int64_t>(size)};
}

Result<std::unique_ptr<Store>> Store::Open(const std::string& path, StoreOptions options) {
  // Preamble: the path must name a file (readers open it too), the options must be in range.
  if (path.empty() || path == ":memory:" || path.starts_with("file:")) {
    return InvalidArgument("path", "the store needs a database file path, not \"" + path + "\"");
  }
  if (options.busy_timeout_ms < 0) return InvalidArgument("busy_timeout_ms", "must be >= 0");
  if (options.checkpoint_retention < 0) return InvalidArgument("checkpoint_retention", "must be >= 0");
  if (options.max_idle_readers < 0) return InvalidArgument("max_idle_readers", "must be >= 0");
  if (options.max_page_count < 0) return InvalidArgument("max_page_count", "must be >= 0");

  // The writer connection: pragmas, then the migrations.
  Result<std::unique_ptr<internal::Connection>> writer = internal::Connection::Open(
      path, /*writer=*/true, options.busy_timeout_ms, options.fault_hook, options.file_fault_hook);
  if (!writer) return writer.error();
  if (Status configured = ConfigureWriter(**writer, path, options); !configured) return configured.error();
  if (Status migrated = Migrate(**writer, path); !migrated) return migrated.error();

  // Readers open lazily, one per concurrent reading thread.
  auto readers =
      std::make_unique<internal::ReaderPool>(path, options.busy_timeout_ms, options.max_idle_readers);
  return std::unique_ptr<Store>(new Store(std::move(options), std::move(writer).value(), std::move(readers)));
}

int64_t Store::LatestSchemaVersion() { return internal::EmbeddedMigrations().back().version; }

Result<int64_t> Store::SchemaVersion() const {
  return Read<int64_t>([](internal::Connection& connection) -> Result<int64_t> {
    Result<internal::Statement> query = connection.Prepare("PRAGMA user_version");
    if (!query) return query.error();
    Result<bool> row = query->Step();
    if (!row) return row.error();
    return *row ? query->Int(0) : 0;
  });
}

Result<ConnectionSettings> Store::Settings() {
  std::lock_guard lock(write_mutex_);
  if (!writer_) return internal::ClosedError();
  auto pragma = [&](std::string_view name) { return writer_->QueryDirect("PRAGMA " + std::string(name)); };
  ConnectionSettings settings;
  Result<std::string> journal_mode = pragma("journal_mode");
  Result<std::string> foreign_keys = pragma("foreign_keys");
  Result<std::string> synchronous = pragma("synchronous");
  Result<std::string> busy_timeout = pragma("busy_timeout");
  for (const Result<std::string>* value : {&journal_mode, &foreign_keys, &synchronous, &busy_timeout}) {
    if (!value->ok()) return value->error();
  }
  settings.journal_mode = *journal_mode;
  settings.foreign_keys = *foreign_keys == "1";
  settings.synchronous = std::strtoll(synchronous->c_str(), nullptr, 10);
  settings.busy_timeout_ms = std::strtoll(busy_timeout->c_str(), nullptr, 10);
  return settings;
}

Result<std::string> Store::IntegrityCheck() const {
  return Read<std::string>([](internal::Connection& connection) -> Result<std::string> {
    Result<internal::Statement> query = connection.Prepare("PRAGMA integrity_check");
    if (!query) return query.error();
    std::string findings;
    for (;;) {
      Result<bool> row = query->Step();
      if (!row) return row.error();
      if (!*row) break;
      if (!findings.empty()) findings += "\n";
      findings += query->Text(0);
    }
    return findings;
  });
}

namespace internal {

Result<JobRecord> JobFromRow(const Statement& row) {
  JobRecord job;
  job.id = row.Int(0);
  Result<JobKind> kind = ParseJobKind(row.Text(1));
  if (!kind) return Error{ErrorCode::kCorrupt, "", "job " + FormatId(job.id) + " has an unknown kind"};
  job.kind = *kind;
  job.name = row.Text(2);
  Result<nlohmann::json> spec = ParseJsonColumn(row.Text(3), "job spec");
  if (!spec) return spec.error();
  job.spec = std::move(spec).value();
  Result<JobState> state = ParseJobState(row.Text(4));
  if (!state) return Error{ErrorCode::kCorrupt, "", "job " + FormatId(job.id) + " has an unknown state"};
  job.state = *state;
  job.progress.generation = row.Int(5);
  job.progress.evaluations = row.Int(6);
  job.progress.best_fitness_m = row.OptionalDouble(7);
  job.progress.eta_s = row.OptionalDouble(8);
  job.heartbeat_at = row.OptionalText(9);
  job.error = row.OptionalText(10);
  job.created_at = row.Text(11);
  job.updated_at = row.Text(12);
  job.progress.reevaluations = row.Int(13);
  return job;
}

Result<JobRecord> LoadJob(Connection& connection, int64_t id) {
  Result<Statement> query =
      connection.Prepare("SELECT " + std::string(kJobColumns) + " FROM jobs WHERE id = ?");
  if (!query) return query.error();
  if (Status bound = query->BindAll(id); !bound) return bound.error();
  Result<bool> row = query->Step();
  if (!row) return row.error();
  if (!*row) return NotFound("id", "no job " + FormatId(id));
  return JobFromRow(*query);
}

Result<JobState> LoadJobState(Connection& connection, int64_t id) {
  Result<Statement> query = connection.Prepare("SELECT state FROM jobs WHERE id = ?");
  if (!query) return query.error();
  if (Status bound = query->BindAll(id); !bound) return bound.error();
  Result<bool> row = query->Step();
  if (!row) return row.error();
  if (!*row) return NotFound("id", "no job " + FormatId(id));
  Result<JobState> state = ParseJobState(query->Text(0));
  if (!state) return Error{ErrorCode::kCorrupt, "", "job " + FormatId(id) + " has an unknown state"};
  return state;
}

Status RequireJob(Connection& connection, int64_t id) {
  Result<JobState> state = LoadJobState(connection, id);
  if (!state) return state.error();
  return Done{};
}

Result<int64_t> InsertJob(Connection& connection, const NewJob& job) {
  if (!job.spec.is_object()) return InvalidArgument("spec", "a job spec is a JSON object");
  Result<std::string> spec = DumpJson(job.spec, "spec");
  if (!spec) return spec.error();
  const std::string now(kNowSql);
  Status inserted = connection.Run(
      "INSERT INTO jobs (kind, name, spec, state, created_at, updated_at) VALUES (?, ?, ?, ?, " + now + ", " +
          now + ")",
      ToString(job.kind), job.name, *spec, ToString(job.state));
  if (!inserted) return inserted.error();
  const int64_t id = connection.LastInsertRowId();
  Status event = InsertEvent(connection, id, "state", "created as " + std::string(ToString(job.state)));
  if (!event) return event.error();
  return id;
}

Status InsertEvent(Connection& connection, int64_t id, std::string_view kind, std::string_view message) {
  return connection.Run(
      "INSERT INTO events (job_id, at, kind, message) VALUES (?, " + std::string(kNowSql) + ", ?, ?)", id,
      kind, message);
}

Status CheckLimit(int64_t limit, std::string_view field) {
  if (limit < 1 || limit > kMaxListLimit) {
    return InvalidArgument(std::string(field), "limit " + std::to_string(limit) + " is not in 1.." +
                                                   std::to_string(kMaxListLimit));
  }
  return Done{};
}

Result<int64_t> ParseIdPageToken(std::string_view token) {
  Result<int64_t> id = ParseId(token);
  if (!id) return InvalidId("page_token", "not a page token of this list");
  return id;
}

std::string Placeholders(size_t n) {
  std::string text = "?";
  for (size_t i = 1; i < n; ++i) text += ", ?";
  return text;
}

std::string JoinStates(std::span<const JobState> states) {
  std::string text;
  for (JobState state : states) {
    if (!text.empty()) text += ", ";
    text += ToString(state);
  }
  return text;
}

bool Contains(std::span<const JobState> states, JobState state) {
  for (JobState candidate : states) {
    if (candidate == state) return true;
  }
  return false;
}

}  // namespace internal
}  // namespace store
