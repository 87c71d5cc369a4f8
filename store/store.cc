#include "store/store.h"

#include <fcntl.h>
#include <sys/file.h>
#include <sys/stat.h>
#include <sys/statvfs.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <charconv>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <optional>
#include <utility>

#include "base/demand.h"
#include "store/db.h"
#include "store/migration.h"
#include "store/store_internal.h"

namespace store {
namespace {

// Sets the connection-level pragmas of the writer and checks that WAL is on.
Status ConfigureWriter(internal::Connection& writer, const std::string& path, const StoreOptions& options) {
  // A database SQLite could open only read-only (a write-protected file) cannot take a job's state.
  if (sqlite3_db_readonly(writer.handle(), "main") == 1) {
    return Error{ErrorCode::kIoError, "", "database \"" + path + "\" is read-only"};
  }

  // Incremental auto-vacuum, so that a delete can give its pages back (DeleteJob). It takes effect
  // here on a new file (before its first table); an older file is converted after the migrations.
  if (Status set = writer.ExecDirect("PRAGMA auto_vacuum = INCREMENTAL"); !set) return set.error();

  // WAL, so that readers never wait for the writer; it persists in the file once set.
  BASE_TRY(journal_mode, writer.QueryDirect("PRAGMA journal_mode = WAL"));
  if (*journal_mode != "wal") {
    return Error{ErrorCode::kIoError, "path",
                 "database \"" + path + "\" cannot use WAL (journal_mode is \"" + *journal_mode +
                     "\"); it must be a file in a writable folder on a local file system"};
  }

  // synchronous=FULL: every acknowledged commit must survive kill -9 and power loss (DESIGN.md §10, §15);
  // NORMAL in WAL mode could lose the last commits on power loss. Foreign keys enforce the cascades.
  // journal_size_limit trims the WAL file back to kWalLimitBytes after checkpoints (Store::BoundWal
  // truncates it when a commit leaves it larger).
  const std::string journal_size_limit = "PRAGMA journal_size_limit = " + std::to_string(kWalLimitBytes);
  for (std::string_view pragma :
       {std::string_view("PRAGMA synchronous = FULL"), std::string_view("PRAGMA foreign_keys = ON"),
        std::string_view(journal_size_limit)}) {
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
  BASE_DEMAND(!migrations.empty());
  for (size_t i = 0; i < migrations.size(); ++i) BASE_DEMAND(migrations[i].version == int64_t(i) + 1);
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

// Brings a file from before incremental auto-vacuum to it (a one-time VACUUM, which rewrites the whole
// file: about as long as copying it, with as much free space needed), and prunes the checkpoints past
// `retention` + 1 per job that an earlier version kept, giving their pages back. Housekeeping: a failure
// (too little free space for the VACUUM) leaves the file as it was, to be compacted at a later open,
// and does not fail the open. Bypasses the fault hook (it is not one of the store's operations).
void Compact(internal::Connection& writer, int retention) {
  Result<std::string> auto_vacuum = writer.QueryDirect("PRAGMA auto_vacuum");
  if (auto_vacuum && *auto_vacuum != "2" && writer.ExecDirect("VACUUM")) {
    (void)writer.QueryDirect("PRAGMA wal_checkpoint(TRUNCATE)");
  }

  // The older checkpoints, by rank within their job, in one transaction with the vacuum of their pages.
  // (A pragma value cannot be a bound parameter, nor can one of sqlite3_exec; this one is an integer of
  // our own options.)
  if (!writer.ExecDirect("BEGIN IMMEDIATE")) return;
  const std::string prune =
      "DELETE FROM checkpoints WHERE (job_id, generation) IN (SELECT job_id, generation FROM (SELECT "
      "job_id, generation, ROW_NUMBER() OVER (PARTITION BY job_id ORDER BY generation DESC) AS rank "
      "FROM checkpoints) WHERE rank > " +
      std::to_string(int64_t{retention} + 1) + ")";
  if (!writer.ExecDirect(prune) || !writer.ExecDirect("PRAGMA incremental_vacuum") ||
      !writer.ExecDirect("COMMIT")) {
    writer.RollbackIfActive();
  }
}

}  // namespace

Store::Store(std::string path, StoreOptions options, std::unique_ptr<internal::Connection> writer,
             std::unique_ptr<internal::ReaderPool> readers)
    : path_(std::move(path)),
      options_(std::move(options)),
      writer_(std::move(writer)),
      readers_(std::move(readers)) {}

void Store::BoundWal() {
  // Cheap: one stat of the -wal file after each commit; most commits leave it well below the bound.
  struct stat info {};
  if (stat((path_ + "-wal").c_str(), &info) != 0 || info.st_size <= kWalLimitBytes) return;
  TruncateWal();
}

void Store::TruncateWal() {
  // Without waiting for readers (busy timeout 0): one on an older snapshot makes the checkpoint stop
  // short, and a later write tries again. Its errors are not the write's: the commit stands.
  if (!writer_) return;
  sqlite3* db = writer_->handle();
  sqlite3_busy_timeout(db, 0);
  sqlite3_wal_checkpoint_v2(db, nullptr, SQLITE_CHECKPOINT_TRUNCATE, nullptr, nullptr);
  sqlite3_busy_timeout(db, options_.busy_timeout_ms);
}

Result<StoreSize> Store::Size() const {
  return Read<StoreSize>([](internal::Connection& connection) { return internal::LoadSize(connection); });
}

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

namespace {

// Whether `inner` is `outer` or lies below it, component by component (both canonical).
bool IsWithin(const std::filesystem::path& inner, const std::filesystem::path& outer) {
  auto [o, i] = std::mismatch(outer.begin(), outer.end(), inner.begin(), inner.end());
  return o == outer.end();
}

// Whether `name` is that of a temporary file of Backup: this version's ".partial-backup-XXXXXX", or the
// "NAME.db.partial-XXXXXX" beside the target that versions before issue 18 used, XXXXXX being mkstemp's
// six ASCII letters or digits.
bool IsPartialBackupName(std::string_view name) {
  const auto six_alnum = [](std::string_view tail) {
    return tail.size() == 6 && std::ranges::all_of(tail, [](char c) {
             return (c >= '0' && c <= '9') || (c >= 'a' && c <= 'z') || (c >= 'A' && c <= 'Z');
           });
  };
  if (name.starts_with(kPartialBackupPrefix)) return six_alnum(name.substr(kPartialBackupPrefix.size()));
  constexpr std::string_view kOldInfix = ".db.partial-";
  const size_t infix = name.rfind(kOldInfix);
  return infix != std::string_view::npos && infix > 0 && six_alnum(name.substr(infix + kOldInfix.size()));
}

// The temporary file a sidecar SQLite made belongs to ("-journal", "-wal" or "-shm" after its name), or
// none when `name` is no such sidecar.
std::optional<std::string> PartialBackupOfSidecar(std::string_view name) {
  for (std::string_view suffix : {"-journal", "-wal", "-shm"}) {
    if (name.ends_with(suffix) && IsPartialBackupName(name.substr(0, name.size() - suffix.size()))) {
      return std::string(name.substr(0, name.size() - suffix.size()));
    }
  }
  return std::nullopt;
}

}  // namespace

Result<std::vector<std::string>> RemoveStaleBackupFiles(const std::string& folder) {
  namespace fs = std::filesystem;
  std::error_code ec;
  fs::directory_iterator entries(folder, ec);
  if (ec)
    return Error{ErrorCode::kIoError, "", "cannot list the backup folder " + folder + ": " + ec.message()};

  // The regular files with a backup's temporary name (never a symbolic link or a folder), in order.
  std::vector<std::string> files, sidecars;
  // (increment(ec), not ++, which throws on an error).
  for (; entries != fs::directory_iterator() && !ec; entries.increment(ec)) {
    std::error_code gone;  // an entry removed meanwhile is skipped, not an error of the listing
    if (entries->symlink_status(gone).type() != fs::file_type::regular) continue;
    const std::string name = entries->path().filename().string();
    if (IsPartialBackupName(name)) files.push_back(name);
    if (PartialBackupOfSidecar(name)) sidecars.push_back(name);
  }
  if (ec)
    return Error{ErrorCode::kIoError, "", "cannot list the backup folder " + folder + ": " + ec.message()};
  std::ranges::sort(files);
  std::ranges::sort(sidecars);

  // A temporary file goes unless a live backup holds its lock; a sidecar goes with its file, or when
  // its file is gone.
  std::vector<std::string> removed, live;
  for (const std::string& name : files) {
    const std::string path = (fs::path(folder) / name).string();
    const int fd = open(path.c_str(), O_RDONLY | O_NOFOLLOW | O_CLOEXEC);
    if (fd < 0) continue;
    if (flock(fd, LOCK_EX | LOCK_NB) != 0) {
      live.push_back(name);
    } else if (unlink(path.c_str()) == 0) {
      removed.push_back(name);
    }
    close(fd);
  }
  for (const std::string& name : sidecars) {
    if (std::ranges::find(live, *PartialBackupOfSidecar(name)) != live.end()) continue;
    if (unlink((fs::path(folder) / name).c_str()) == 0) removed.push_back(name);
  }
  return removed;
}

Result<BackupInfo> Store::Backup(const std::string& path, const BackupPolicy& policy) const {
  namespace fs = std::filesystem;
  // Preamble: an absolute, normal path of a new .db file in an existing folder.
  const fs::path target(path);
  if (path.empty() || !target.is_absolute()) {
    return InvalidField("path", "the backup path must be absolute, not \"" + path + "\"");
  }
  if (target.lexically_normal() != target || !target.has_filename()) {
    return InvalidField("path", "the backup path must be a normal file path (no \".\" or \"..\" parts)");
  }
  if (target.extension() != ".db") return InvalidField("path", "the backup file name must end in \".db\"");

  // The folder, symbolic links resolved, must be the backup folder or below it, on its file system.
  std::error_code ec;
  const fs::path root = fs::canonical(policy.folder, ec);
  if (ec) {
    return Error{ErrorCode::kIoError, "",
                 "the backup folder " + policy.folder + " cannot be resolved: " + ec.message()};
  }
  const fs::path folder = fs::canonical(target.parent_path(), ec);
  if (ec || !fs::is_directory(folder, ec)) {
    return InvalidField("path", "the folder " + target.parent_path().string() + " does not exist");
  }
  if (!IsWithin(folder, root)) {
    return InvalidField("path", "backups are written only in the backup folder " + root.string() +
                                    " (--backup-dir) or below it; " + target.parent_path().string() +
                                    " is not (symbolic links resolved)");
  }
  struct stat root_info {
  }, folder_info{};
  if (stat(root.c_str(), &root_info) != 0 || stat(folder.c_str(), &folder_info) != 0) {
    return Error{ErrorCode::kIoError, "path",
                 "cannot read the folder " + folder.string() + ": " + std::strerror(errno)};
  }
  if (root_info.st_dev != folder_info.st_dev) {
    return InvalidField("path", "the folder " + target.parent_path().string() +
                                    " is on another file system than the backup folder " + root.string());
  }
  const fs::path destination = folder / target.filename();
  if (fs::symlink_status(destination, ec).type() != fs::file_type::not_found) {
    return InvalidField("path", "the file " + path + " exists; a backup never overwrites a file");
  }

  // A reader for the copy (one read transaction: a consistent snapshot), and the size it will take.
  BASE_TRY(leased, readers_->Acquire());
  std::unique_ptr<internal::Connection> source = std::move(leased).value();
  auto release = [&] {
    if (source) readers_->Release(std::move(source));
  };
  Result<StoreSize> size = internal::LoadSize(*source);
  if (!size) {
    release();
    return size.error();
  }
  const int64_t needed = size->used_bytes + size->free_bytes + policy.reserve_bytes;
  struct statvfs space {};
  if (statvfs(folder.c_str(), &space) != 0) {
    release();
    return Error{ErrorCode::kIoError, "path",
                 "cannot read the free space of " + folder.string() + ": " + std::strerror(errno)};
  }
  const auto available = static_cast<int64_t>(std::min<uint64_t>(
      static_cast<uint64_t>(space.f_bavail) * space.f_frsize, static_cast<uint64_t>(INT64_MAX)));
  if (available < needed) {
    release();
    return Error{ErrorCode::kInsufficientSpace, "path",
                 "the file system of " + target.parent_path().string() + " has " + std::to_string(available) +
                     " bytes free; the backup needs " + std::to_string(needed) + " (the database's " +
                     std::to_string(size->used_bytes + size->free_bytes) + " and a reserve of " +
                     std::to_string(policy.reserve_bytes) + ")"};
  }

  // The temporary file in the backup folder, created new (O_EXCL, never through a symbolic link) and
  // locked while it is written, so that RemoveStaleBackupFiles leaves it alone.
  std::string temporary = (root / (std::string(kPartialBackupPrefix) + "XXXXXX")).string();
  const int fd = mkostemp(temporary.data(), O_CLOEXEC | O_NOFOLLOW);
  if (fd < 0) {
    release();
    return Error{ErrorCode::kIoError, "path",
                 "cannot create a file in " + root.string() + ": " + std::strerror(errno)};
  }
  flock(fd, LOCK_EX);
  // The descriptor closes last: closing a file's descriptor drops every POSIX lock the process holds on
  // it, SQLite's included.
  auto fail = [&](Error error) -> Result<BackupInfo> {
    release();
    unlink(temporary.c_str());
    close(fd);
    return error;
  };

  // The copy.
  Status copied = internal::BackupDatabase(*source, temporary, options_.busy_timeout_ms);
  release();
  if (!copied) return fail(copied.error());

  // Into place: link() refuses an existing target atomically, so a file made meanwhile is never replaced.
  if (link(temporary.c_str(), destination.c_str()) != 0) {
    const int link_errno = errno;
    if (link_errno == EEXIST) {
      return fail(InvalidField("path", "the file " + path + " exists; a backup never overwrites a file"));
    }
    return fail(
        Error{ErrorCode::kIoError, "path", "cannot create " + path + ": " + std::strerror(link_errno)});
  }
  unlink(temporary.c_str());
  close(fd);
  const auto bytes = fs::file_size(destination, ec);
  if (ec) return Error{ErrorCode::kIoError, "path", "cannot read the size of " + path + ": " + ec.message()};
  return BackupInfo{path, static_cast<int64_t>(bytes)};
}

Result<std::unique_ptr<Store>> Store::Open(const std::string& path, StoreOptions options) {
  // Preamble: the path must name a file (readers open it too), the options must be in range.
  if (path.empty() || path == ":memory:" || path.starts_with("file:")) {
    return InvalidField("path", "the store needs a database file path, not \"" + path + "\"");
  }
  if (options.busy_timeout_ms < 0) return InvalidField("busy_timeout_ms", "must be >= 0");
  if (options.checkpoint_retention < 0) return InvalidField("checkpoint_retention", "must be >= 0");
  if (options.max_idle_readers < 0) return InvalidField("max_idle_readers", "must be >= 0");
  if (options.max_page_count < 0) return InvalidField("max_page_count", "must be >= 0");

  // The writer connection: pragmas, then the migrations.
  BASE_TRY(writer, internal::Connection::Open(path, /*writer=*/true, options.busy_timeout_ms,
                                              options.fault_hook, options.file_fault_hook));
  if (Status configured = ConfigureWriter(**writer, path, options); !configured) return configured.error();
  if (Status migrated = Migrate(**writer, path); !migrated) return migrated.error();
  Compact(**writer, options.checkpoint_retention);

  // Readers open lazily, one per concurrent reading thread.
  auto readers =
      std::make_unique<internal::ReaderPool>(path, options.busy_timeout_ms, options.max_idle_readers);
  return std::unique_ptr<Store>(
      new Store(path, std::move(options), std::move(writer).value(), std::move(readers)));
}

int64_t Store::LatestSchemaVersion() { return internal::EmbeddedMigrations().back().version; }

Result<int64_t> Store::SchemaVersion() const {
  return Read<int64_t>([](internal::Connection& connection) -> Result<int64_t> {
    BASE_TRY(query, connection.Prepare("PRAGMA user_version"));
    BASE_TRY(row, query->Step());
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
    BASE_TRY(query, connection.Prepare("PRAGMA integrity_check"));
    std::string findings;
    for (;;) {
      BASE_TRY(row, query->Step());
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
  BASE_TRY(spec, ParseJsonColumn(row.Text(3), "job spec"));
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
  job.progress.test_evaluations = row.Int(14);
  return job;
}

Result<JobRecord> LoadJob(Connection& connection, int64_t id) {
  BASE_TRY(query, connection.Prepare("SELECT " + std::string(kJobColumns) + " FROM jobs WHERE id = ?"));
  if (Status bound = query->BindAll(id); !bound) return bound.error();
  BASE_TRY(row, query->Step());
  if (!*row) return NotFound("id", "no job " + FormatId(id));
  return JobFromRow(*query);
}

Result<JobState> LoadJobState(Connection& connection, int64_t id) {
  BASE_TRY(query, connection.Prepare("SELECT state FROM jobs WHERE id = ?"));
  if (Status bound = query->BindAll(id); !bound) return bound.error();
  BASE_TRY(row, query->Step());
  if (!*row) return NotFound("id", "no job " + FormatId(id));
  Result<JobState> state = ParseJobState(query->Text(0));
  if (!state) return Error{ErrorCode::kCorrupt, "", "job " + FormatId(id) + " has an unknown state"};
  return state;
}

Status RequireJob(Connection& connection, int64_t id) {
  BASE_TRY(state, LoadJobState(connection, id));
  return Done{};
}

Result<int64_t> InsertJob(Connection& connection, const NewJob& job) {
  if (!job.spec.is_object()) return InvalidField("spec", "a job spec is a JSON object");
  BASE_TRY(spec, DumpJson(job.spec, "spec"));
  const std::string now(kNowSql);
  BASE_TRY(inserted,
           connection.Run(
               "INSERT INTO jobs (kind, name, spec, state, created_at, updated_at) VALUES (?, ?, ?, ?, " +
                   now + ", " + now + ")",
               ToString(job.kind), job.name, *spec, ToString(job.state)));
  const int64_t id = connection.LastInsertRowId();
  BASE_TRY(event, InsertEvent(connection, id, "state", "created as " + std::string(ToString(job.state))));
  return id;
}

Status InsertEvent(Connection& connection, int64_t id, std::string_view kind, std::string_view message) {
  return connection.Run(
      "INSERT INTO events (job_id, at, kind, message) VALUES (?, " + std::string(kNowSql) + ", ?, ?)", id,
      kind, message);
}

Result<StoreSize> LoadSize(Connection& connection) {
  int64_t values[3] = {0, 0, 0};
  const char* pragmas[3] = {"PRAGMA page_count", "PRAGMA freelist_count", "PRAGMA page_size"};
  for (int i = 0; i < 3; ++i) {
    BASE_TRY(query, connection.Prepare(pragmas[i]));
    BASE_TRY(row, query->Step());
    if (*row) values[i] = query->Int(0);
  }
  return StoreSize{(values[0] - values[1]) * values[2], values[1] * values[2]};
}

Status ReclaimFreePages(Connection& connection) { return connection.Run("PRAGMA incremental_vacuum"); }

Status Admit(Connection& connection, const Admission& admission, int64_t new_jobs) {
  if (admission.max_unfinished_jobs > 0) {
    BASE_TRY(query,
             connection.Prepare(
                 "SELECT COUNT(*) FROM jobs WHERE state IN ('queued', 'running', 'paused', 'interrupted')"));
    BASE_TRY(row, query->Step());
    const int64_t unfinished = *row ? query->Int(0) : 0;
    if (unfinished + new_jobs > admission.max_unfinished_jobs) {
      return Error{ErrorCode::kLimitReached, "",
                   std::to_string(unfinished) +
                       " jobs are unfinished (queued, running, paused or "
                       "interrupted); " +
                       std::to_string(new_jobs) + " more would pass the limit of " +
                       std::to_string(admission.max_unfinished_jobs)};
    }
  }
  if (admission.max_store_bytes > 0) {
    BASE_TRY(size, LoadSize(connection));
    if (size->used_bytes > admission.max_store_bytes) {
      return Error{ErrorCode::kInsufficientSpace, "",
                   "the database holds " + std::to_string(size->used_bytes) + " bytes, past its limit of " +
                       std::to_string(admission.max_store_bytes)};
    }
  }
  return Done{};
}

Status CheckLimit(int64_t limit, std::string_view field) {
  if (limit < 1 || limit > kMaxListLimit) {
    return InvalidField(std::string(field),
                        "limit " + std::to_string(limit) + " is not in 1.." + std::to_string(kMaxListLimit));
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

std::string LabelFilterSql(const LabelFilter& filter, std::string_view name, std::string_view labels) {
  const std::string column(labels);
  std::string sql;
  if (filter.name) sql += " AND " + std::string(name) + " = ?";
  for (size_t i = 0; i < filter.tags.size(); ++i) {
    sql += " AND EXISTS (SELECT 1 FROM json_each(" + column + ", '$.tags') WHERE value = ?)";
  }
  // An attribute's value as the query spells it: a string equal to it, "true" or "false" for a bool, a
  // number equal to the number it parses to (NULL when it does not parse, matching no number).
  for (size_t i = 0; i < filter.attrs.size(); ++i) {
    sql += " AND EXISTS (SELECT 1 FROM json_each(" + column +
           ", '$.user_attrs') WHERE key = ? AND CASE type WHEN 'text' THEN value = ? WHEN 'true' THEN ? = "
           "'true' WHEN 'false' THEN ? = 'false' ELSE value = ? END)";
  }
  return sql;
}

Status BindLabelFilter(Statement& statement, int& index, const LabelFilter& filter) {
  Status bound = Done{};
  if (filter.name) bound = statement.Bind(++index, *filter.name);
  for (const std::string& tag : filter.tags) {
    if (bound) bound = statement.Bind(++index, tag);
  }
  for (const auto& [key, value] : filter.attrs) {
    std::optional<double> number;
    double parsed = 0.0;
    const char* end = value.data() + value.size();
    if (auto [at, error] = std::from_chars(value.data(), end, parsed); error == std::errc{} && at == end) {
      number = parsed;
    }
    for (auto step : {0, 1, 2, 3}) {
      if (!bound) break;
      bound = step == 0 ? statement.Bind(++index, key) : statement.Bind(++index, value);
    }
    if (bound) bound = statement.Bind(++index, number);
  }
  return bound;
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
