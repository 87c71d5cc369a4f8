#include "store/db.h"

#include <cmath>
#include <cstring>
#include <limits>
#include <utility>

#include "base/json.h"

namespace store::internal {

Error SqliteError(int rc, sqlite3* db, std::string_view context) {
  // The message: what we were doing, SQLite's own text and its (extended) result code.
  std::string message(context);
  message += ": ";
  message += db != nullptr ? sqlite3_errmsg(db) : sqlite3_errstr(rc);
  message += " (SQLite result code " + std::to_string(rc) + ")";

  // The stable code, from the primary result code.
  switch (rc & 0xff) {
    case SQLITE_BUSY:
    case SQLITE_LOCKED:
      return Error{ErrorCode::kBusy, "", std::move(message)};
    case SQLITE_IOERR:
    case SQLITE_FULL:
    case SQLITE_READONLY:
    case SQLITE_CANTOPEN:
    case SQLITE_PERM:
    case SQLITE_NOLFS:
      return Error{ErrorCode::kIoError, "", std::move(message)};
    case SQLITE_CORRUPT:
    case SQLITE_NOTADB:
      return Error{ErrorCode::kCorrupt, "", std::move(message)};
    case SQLITE_CONSTRAINT:
    case SQLITE_TOOBIG:
      return Error{ErrorCode::kInvalidField, "", std::move(message)};
    default:
      return Error{ErrorCode::kInternal, "", std::move(message)};
  }
}

// --- Statement ---------------------------------------------------------------------------------------

Statement::Statement(Connection* connection, sqlite3_stmt* statement)
    : connection_(connection), statement_(statement) {
  // COMMIT counts as a write step for fault injection although sqlite3_stmt_readonly calls it read-only.
  const char* sql = sqlite3_sql(statement_);
  is_commit_ = sql != nullptr && std::strcmp(sql, "COMMIT") == 0;
}

Statement::~Statement() {
  if (statement_ != nullptr) sqlite3_finalize(statement_);
}

Statement::Statement(Statement&& other) noexcept
    : connection_(other.connection_), statement_(other.statement_), is_commit_(other.is_commit_) {
  other.statement_ = nullptr;
}

namespace {

Status BindResult(int rc, sqlite3_stmt* statement) {
  if (rc == SQLITE_OK) return Done{};
  return SqliteError(rc, sqlite3_db_handle(statement), "binding a parameter");
}

}  // namespace

Status Statement::Bind(int index, std::nullptr_t) {
  return BindResult(sqlite3_bind_null(statement_, index), statement_);
}

Status Statement::Bind(int index, int64_t value) {
  return BindResult(sqlite3_bind_int64(statement_, index, value), statement_);
}

Status Statement::Bind(int index, double value) {
  // SQLite would store NaN as NULL anyway; make that explicit.
  if (std::isnan(value)) return Bind(index, nullptr);
  return BindResult(sqlite3_bind_double(statement_, index, value), statement_);
}

Status Statement::Bind(int index, std::string_view value) {
  return BindResult(
      sqlite3_bind_text64(statement_, index, value.data(), value.size(), SQLITE_TRANSIENT, SQLITE_UTF8),
      statement_);
}

Status Statement::Bind(int index, Blob value) {
  // An empty blob is bound as a zero-length blob, not as NULL (which a null data pointer would bind).
  if (value.bytes.empty()) return BindResult(sqlite3_bind_zeroblob(statement_, index, 0), statement_);
  return BindResult(
      sqlite3_bind_blob64(statement_, index, value.bytes.data(), value.bytes.size(), SQLITE_TRANSIENT),
      statement_);
}

Result<bool> Statement::Step() {
  // A write step asks the fault hook first; an injected fault fails the step without running it.
  const FaultHook& hook = connection_->fault_hook();
  if (hook && (is_commit_ || sqlite3_stmt_readonly(statement_) == 0)) {
    const char* sql = sqlite3_sql(statement_);
    switch (hook(sql != nullptr ? sql : "")) {
      case InjectedFault::kNone:
        break;
      case InjectedFault::kIoError:
        return Error{ErrorCode::kIoError, "", "disk I/O error (injected SQLITE_IOERR)"};
      case InjectedFault::kDiskFull:
        return Error{ErrorCode::kIoError, "", "database or disk is full (injected SQLITE_FULL)"};
    }
  }

  // The step itself.
  const int rc = sqlite3_step(statement_);
  if (rc == SQLITE_ROW) return true;
  if (rc == SQLITE_DONE) return false;
  const char* sql = sqlite3_sql(statement_);
  Error error = SqliteError(rc, sqlite3_db_handle(statement_),
                            std::string("running \"") + (sql != nullptr ? sql : "") + "\"");
  sqlite3_reset(statement_);
  return error;
}

Status Statement::Run() {
  for (;;) {
    BASE_TRY(row, Step());
    if (!*row) return Done{};
  }
}

void Statement::Reset() {
  sqlite3_reset(statement_);
  sqlite3_clear_bindings(statement_);
}

bool Statement::IsNull(int column) const { return sqlite3_column_type(statement_, column) == SQLITE_NULL; }

int64_t Statement::Int(int column) const { return sqlite3_column_int64(statement_, column); }

double Statement::Double(int column) const {
  if (IsNull(column)) return std::numeric_limits<double>::quiet_NaN();
  return sqlite3_column_double(statement_, column);
}

std::string Statement::Text(int column) const {
  const unsigned char* text = sqlite3_column_text(statement_, column);
  const int bytes = sqlite3_column_bytes(statement_, column);
  if (text == nullptr) return {};
  return std::string(reinterpret_cast<const char*>(text), static_cast<size_t>(bytes));
}

std::vector<unsigned char> Statement::BlobBytes(int column) const {
  const auto* data = static_cast<const unsigned char*>(sqlite3_column_blob(statement_, column));
  const int bytes = sqlite3_column_bytes(statement_, column);
  if (data == nullptr) return {};
  return std::vector<unsigned char>(data, data + bytes);
}

std::optional<int64_t> Statement::OptionalInt(int column) const {
  if (IsNull(column)) return std::nullopt;
  return Int(column);
}

std::optional<double> Statement::OptionalDouble(int column) const {
  if (IsNull(column)) return std::nullopt;
  return Double(column);
}

std::optional<std::string> Statement::OptionalText(int column) const {
  if (IsNull(column)) return std::nullopt;
  return Text(column);
}

// --- Connection --------------------------------------------------------------------------------------

Connection::Connection(sqlite3* db, FaultHook fault_hook, std::unique_ptr<FaultVfs> vfs)
    : db_(db), fault_hook_(std::move(fault_hook)), vfs_(std::move(vfs)) {}

Connection::~Connection() { sqlite3_close_v2(db_); }

Result<std::unique_ptr<Connection>> Connection::Open(const std::string& path, bool writer,
                                                     int busy_timeout_ms, FaultHook fault_hook,
                                                     FileFaultHook file_fault_hook) {
  // The file-level fault hook needs its own VFS (tests only); everyone else uses the default one.
  std::unique_ptr<FaultVfs> vfs;
  if (writer && file_fault_hook) {
    BASE_TRY(registered, FaultVfs::Register(std::move(file_fault_hook)));
    vfs = std::move(registered).value();
  }

  // Each connection is used by one thread at a time, so SQLite's own per-connection mutex is not needed.
  const int flags =
      (writer ? SQLITE_OPEN_READWRITE | SQLITE_OPEN_CREATE : SQLITE_OPEN_READONLY) | SQLITE_OPEN_NOMUTEX;
  sqlite3* db = nullptr;
  const int rc = sqlite3_open_v2(path.c_str(), &db, flags, vfs ? vfs->name() : nullptr);
  if (rc != SQLITE_OK) {
    Error error = SqliteError(rc, db, "opening database \"" + path + "\"");
    sqlite3_close_v2(db);
    return error;
  }
  auto connection = std::unique_ptr<Connection>(
      new Connection(db, writer ? std::move(fault_hook) : nullptr, std::move(vfs)));
  sqlite3_extended_result_codes(db, 1);
  sqlite3_busy_timeout(db, busy_timeout_ms);
  return connection;
}

Result<Statement> Connection::Prepare(std::string_view sql) {
  sqlite3_stmt* statement = nullptr;
  const int rc = sqlite3_prepare_v2(db_, sql.data(), static_cast<int>(sql.size()), &statement, nullptr);
  if (rc != SQLITE_OK) {
    return SqliteError(rc, db_, "preparing \"" + std::string(sql) + "\"");
  }
  if (statement == nullptr) {
    return Error{ErrorCode::kInternal, "", "preparing \"" + std::string(sql) + "\": no statement"};
  }
  return Statement(this, statement);
}

Status Connection::ExecScript(std::string_view sql) {
  // Prepare and run one statement at a time; the tail of each prepare is the rest of the script.
  const char* next = sql.data();
  const char* end = sql.data() + sql.size();
  while (next < end) {
    sqlite3_stmt* raw = nullptr;
    const char* tail = nullptr;
    const int rc = sqlite3_prepare_v2(db_, next, static_cast<int>(end - next), &raw, &tail);
    if (rc != SQLITE_OK) return SqliteError(rc, db_, "preparing a migration statement");
    if (raw == nullptr) break;  // only whitespace and comments remain
    Statement statement(this, raw);
    if (Status run = statement.Run(); !run) return run.error();
    next = tail;
  }
  return Done{};
}

Status Connection::ExecDirect(std::string_view sql) {
  std::string text(sql);
  char* message = nullptr;
  const int rc = sqlite3_exec(db_, text.c_str(), nullptr, nullptr, &message);
  if (rc == SQLITE_OK) return Done{};
  Error error = SqliteError(rc, db_, "running \"" + text + "\"");
  sqlite3_free(message);
  return error;
}

Result<std::string> Connection::QueryDirect(std::string_view sql) {
  sqlite3_stmt* statement = nullptr;
  int rc = sqlite3_prepare_v2(db_, sql.data(), static_cast<int>(sql.size()), &statement, nullptr);
  if (rc != SQLITE_OK || statement == nullptr) {
    sqlite3_finalize(statement);
    return SqliteError(rc, db_, "preparing \"" + std::string(sql) + "\"");
  }
  rc = sqlite3_step(statement);
  std::string value;
  if (rc == SQLITE_ROW) {
    const unsigned char* text = sqlite3_column_text(statement, 0);
    if (text != nullptr) value = reinterpret_cast<const char*>(text);
    rc = SQLITE_OK;
  } else if (rc == SQLITE_DONE) {
    rc = SQLITE_OK;
  }
  Result<std::string> result =
      rc == SQLITE_OK ? Result<std::string>(std::move(value))
                      : Result<std::string>(SqliteError(rc, db_, "running \"" + std::string(sql) + "\""));
  sqlite3_finalize(statement);
  return result;
}

Status Connection::Commit() {
  BASE_TRY(commit, Prepare("COMMIT"));
  return commit->Run();
}

void Connection::RollbackIfActive() {
  if (sqlite3_get_autocommit(db_) == 0) sqlite3_exec(db_, "ROLLBACK", nullptr, nullptr, nullptr);
}

int64_t Connection::LastInsertRowId() const { return sqlite3_last_insert_rowid(db_); }

int64_t Connection::Changes() const { return sqlite3_changes64(db_); }

// --- ReaderPool --------------------------------------------------------------------------------------

ReaderPool::ReaderPool(std::string path, int busy_timeout_ms, int max_idle)
    : path_(std::move(path)), busy_timeout_ms_(busy_timeout_ms), max_idle_(static_cast<size_t>(max_idle)) {}

Result<std::unique_ptr<Connection>> ReaderPool::Acquire() {
  // Reuse an idle connection when there is one.
  {
    std::lock_guard lock(mutex_);
    if (closed_) return ClosedError();
    if (!idle_.empty()) {
      std::unique_ptr<Connection> connection = std::move(idle_.back());
      idle_.pop_back();
      return connection;
    }
  }

  // Else open another one (outside the lock: opening touches the file).
  return Connection::Open(path_, /*writer=*/false, busy_timeout_ms_, nullptr);
}

void ReaderPool::Release(std::unique_ptr<Connection> connection) {
  // A connection is never returned inside a transaction.
  connection->RollbackIfActive();
  std::lock_guard lock(mutex_);
  if (!closed_ && idle_.size() < max_idle_) idle_.push_back(std::move(connection));
}

void ReaderPool::Close() {
  std::vector<std::unique_ptr<Connection>> closing;
  {
    std::lock_guard lock(mutex_);
    closed_ = true;
    closing.swap(idle_);
  }
  // The connections close here, outside the lock.
}

Error ClosedError() { return Error{ErrorCode::kIoError, "", "the store is closed (the daemon is stopping)"}; }

// --- Backup ------------------------------------------------------------------------------------------

Status BackupDatabase(Connection& source, const std::string& destination, int busy_timeout_ms) {
  sqlite3* target = nullptr;
  int rc = sqlite3_open_v2(destination.c_str(), &target, SQLITE_OPEN_READWRITE | SQLITE_OPEN_CREATE, nullptr);
  auto fail = [&](int code, sqlite3* db, const std::string& context) -> Status {
    Error error = SqliteError(code, db, context);
    sqlite3_close_v2(target);
    return error;
  };
  if (rc != SQLITE_OK) return fail(rc, target, "opening the backup file \"" + destination + "\"");
  sqlite3_extended_result_codes(target, 1);
  sqlite3_busy_timeout(target, busy_timeout_ms);

  // All pages in one step: the source holds one read transaction throughout, so the copy is the state
  // of one commit even while the writer commits more (WAL readers keep their snapshot).
  sqlite3_backup* backup = sqlite3_backup_init(target, "main", source.handle(), "main");
  if (backup == nullptr) {
    return fail(sqlite3_errcode(target), target, "starting the backup to \"" + destination + "\"");
  }
  rc = sqlite3_backup_step(backup, -1);
  const int finished = sqlite3_backup_finish(backup);
  if (rc != SQLITE_DONE) return fail(rc, target, "copying the database to \"" + destination + "\"");
  if (finished != SQLITE_OK) return fail(finished, target, "finishing the backup to \"" + destination + "\"");

  // The copy carries the WAL flag of its source; switch it to a rollback journal so that it is one file.
  char* message = nullptr;
  rc = sqlite3_exec(target, "PRAGMA journal_mode = DELETE", nullptr, nullptr, &message);
  sqlite3_free(message);
  if (rc != SQLITE_OK) return fail(rc, target, "setting the journal mode of \"" + destination + "\"");
  rc = sqlite3_close_v2(target);
  if (rc != SQLITE_OK) return SqliteError(rc, nullptr, "closing the backup file \"" + destination + "\"");
  return Done{};
}

// --- JSON columns ------------------------------------------------------------------------------------

Result<std::string> DumpJson(const nlohmann::json& value, std::string_view field) {
  try {
    return value.dump();
  } catch (const nlohmann::json::exception& e) {
    return InvalidField(std::string(field), std::string("cannot be stored as JSON: ") + e.what());
  }
}

Result<nlohmann::json> ParseJsonColumn(std::string_view text, std::string_view what) {
  // The bounded parser: a column nested past base::kMaxJsonDepth (never written by this store) is corrupt.
  auto value = base::ParseJson(text);
  if (!value)
    return Error{ErrorCode::kCorrupt, "", "stored " + std::string(what) + " " + value.error().message};
  return std::move(value).value();
}

}  // namespace store::internal
