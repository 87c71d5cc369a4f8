// Thin RAII wrappers over SQLite connections and statements (internal to store/; the only header that
// includes sqlite3.h). Every failure comes back as a base::Error; nothing throws.
#pragma once

#include <sqlite3.h>

#include <cstdint>
#include <memory>
#include <mutex>
#include <nlohmann/json.hpp>
#include <optional>
#include <span>
#include <string>
#include <string_view>
#include <vector>

#include "store/error.h"
#include "store/fault_vfs.h"
#include "store/store.h"

namespace store::internal {

// The SQL expression of the current time as the store writes it (UTC ISO 8601 with milliseconds).
inline constexpr std::string_view kNowSql = "strftime('%Y-%m-%dT%H:%M:%fZ', 'now')";

// The store Error of SQLite result code `rc` on `db` (may be null), with `context` (what was being
// done) in the message. Codes: busy, io_error, corrupt, invalid_field (constraints), internal.
Error SqliteError(int rc, sqlite3* db, std::string_view context);

// A value bound to a statement parameter: NULL, an integer, a double (NaN binds as NULL), text or a blob.
struct Blob {
  std::span<const unsigned char> bytes;
};

class Connection;

// One prepared statement, finalised on destruction. Parameters are numbered from 1, columns from 0.
class Statement {
 public:
  Statement(Connection* connection, sqlite3_stmt* statement);
  ~Statement();
  Statement(Statement&& other) noexcept;
  Statement& operator=(Statement&&) = delete;
  Statement(const Statement&) = delete;
  Statement& operator=(const Statement&) = delete;

  // Binds parameter `index`. Errors only for an index out of range (a bug in our SQL) or no memory.
  Status Bind(int index, std::nullptr_t);
  Status Bind(int index, int64_t value);
  Status Bind(int index, int value) { return Bind(index, static_cast<int64_t>(value)); }
  Status Bind(int index, double value);
  Status Bind(int index, std::string_view value);
  Status Bind(int index, const std::string& value) { return Bind(index, std::string_view(value)); }
  Status Bind(int index, const char* value) { return Bind(index, std::string_view(value)); }
  Status Bind(int index, Blob value);
  template <class T>
  Status Bind(int index, const std::optional<T>& value) {
    return value ? Bind(index, *value) : Bind(index, nullptr);
  }

  // Binds parameters 1, 2, ... to `values` in order.
  template <class... Values>
  Status BindAll(const Values&... values) {
    int index = 0;
    Status status = Done{};
    ((status.ok() ? (status = Bind(++index, values), 0) : 0), ...);
    return status;
  }

  // Runs one step: true when a row is ready, false when the statement is done. A write step first asks
  // the connection's fault hook, which may fail it without running it ("io_error").
  Result<bool> Step();

  // Steps to the end, ignoring rows.
  Status Run();

  // Resets the statement for another run and clears its bindings.
  void Reset();

  // Column accessors of the current row. Double columns read NULL as NaN; the optional forms read NULL
  // as absent.
  bool IsNull(int column) const;
  int64_t Int(int column) const;
  double Double(int column) const;
  std::string Text(int column) const;
  std::vector<unsigned char> BlobBytes(int column) const;
  std::optional<int64_t> OptionalInt(int column) const;
  std::optional<double> OptionalDouble(int column) const;
  std::optional<std::string> OptionalText(int column) const;

 private:
  Connection* connection_;
  sqlite3_stmt* statement_;
  bool is_commit_;
};

// One SQLite connection, used by one thread at a time (the store's mutex or pool sees to that).
class Connection {
 public:
  // Opens `path`: the writer (read-write, created if missing; fault hooks attached, the file hook
  // through a shim VFS) or a reader (read-only, no hooks). Sets the busy timeout and extended result
  // codes; the caller sets the pragmas.
  static Result<std::unique_ptr<Connection>> Open(const std::string& path, bool writer, int busy_timeout_ms,
                                                  FaultHook fault_hook,
                                                  FileFaultHook file_fault_hook = nullptr);
  ~Connection();
  Connection(const Connection&) = delete;
  Connection& operator=(const Connection&) = delete;

  // Prepares one statement (the first of `sql`).
  Result<Statement> Prepare(std::string_view sql);

  // Prepares, binds and runs one statement to its end.
  template <class... Values>
  Status Run(std::string_view sql, const Values&... values) {
    BASE_TRY(statement, Prepare(sql));
    if (Status bound = statement->BindAll(values...); !bound) return bound.error();
    return statement->Run();
  }

  // Runs every statement of `sql` in turn (each write step through the fault hook).
  Status ExecScript(std::string_view sql);

  // Runs `sql` (one statement) bypassing the fault hook: pragmas, BEGIN, ROLLBACK.
  Status ExecDirect(std::string_view sql);

  // The first column of the first row of `sql` as text ("" when there is no row), bypassing the fault
  // hook: reading pragmas.
  Result<std::string> QueryDirect(std::string_view sql);

  // Commits the open transaction (a write step: the fault hook may fail it).
  Status Commit();

  // Rolls back the open transaction, if there is one; never fails (SQLite leaves no transaction open
  // when ROLLBACK fails).
  void RollbackIfActive();

  // The rowid of the last INSERT and the rows changed by the last statement.
  int64_t LastInsertRowId() const;
  int64_t Changes() const;

  sqlite3* handle() const { return db_; }
  const FaultHook& fault_hook() const { return fault_hook_; }

 private:
  Connection(sqlite3* db, FaultHook fault_hook, std::unique_ptr<FaultVfs> vfs);

  sqlite3* db_;
  FaultHook fault_hook_;
  std::unique_ptr<FaultVfs> vfs_;  // outlives db_ (members are destroyed after the destructor's body)
};

// Read connections for reuse, safe to use from many threads: Acquire takes an idle one or opens a new
// one; Release keeps at most max_idle of them.
class ReaderPool {
 public:
  ReaderPool(std::string path, int busy_timeout_ms, int max_idle);
  // An idle connection or a new one; "io_error" once the pool is closed.
  Result<std::unique_ptr<Connection>> Acquire();
  // Takes a connection back (closing it when the pool is full or closed).
  void Release(std::unique_ptr<Connection> connection);
  // Closes every idle connection and refuses new ones; connections still leased close on Release.
  void Close();

 private:
  const std::string path_;
  const int busy_timeout_ms_;
  const size_t max_idle_;
  std::mutex mutex_;
  std::vector<std::unique_ptr<Connection>> idle_;  // guarded by mutex_
  bool closed_ = false;                            // guarded by mutex_
};

// The error of any store call after Store::Close: "io_error", saying that the store is closed.
Error ClosedError();

// Copies the database of `source` (its committed state at the start of the copy: one read transaction)
// into a new database file at `destination` with SQLite's online backup API, in rollback-journal mode
// so that the file stands alone. The destination must be an empty or missing file.
Status BackupDatabase(Connection& source, const std::string& destination, int busy_timeout_ms);

// JSON text of a value for a JSON column; "invalid_field" (naming `field`) when it cannot be
// serialised (invalid UTF-8 in a string).
Result<std::string> DumpJson(const nlohmann::json& value, std::string_view field);

// A JSON column's value (base::ParseJson); "corrupt" when the stored text does not parse or nests deeper
// than base::kMaxJsonDepth levels.
Result<nlohmann::json> ParseJsonColumn(std::string_view text, std::string_view what);

}  // namespace store::internal
