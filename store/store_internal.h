// Pieces shared by the store's source files (internal to store/): the transaction templates of Store and
// row helpers for jobs.
#pragma once

#include <exception>
#include <mutex>
#include <optional>
#include <span>
#include <string>
#include <string_view>
#include <utility>

#include "store/db.h"
#include "store/store.h"

namespace store {

template <class T, class Body>
Result<T> Store::Write(std::string_view operation, Body&& body) {
  std::lock_guard lock(write_mutex_);
  if (!writer_) return internal::ClosedError();
  internal::Connection& connection = *writer_;

  // Take the write lock at once (IMMEDIATE), so that no statement inside can fail to upgrade it.
  if (Status begin = connection.ExecDirect("BEGIN IMMEDIATE"); !begin) return begin.error();

  // The body; any failure (or exception from a JSON library call) rolls everything back.
  std::optional<Result<T>> result;
  try {
    result.emplace(body(connection));
  } catch (const std::exception& e) {
    result.emplace(Error{ErrorCode::kInternal, "", std::string(operation) + ": " + e.what()});
  } catch (...) {
    result.emplace(Error{ErrorCode::kInternal, "", std::string(operation) + ": unknown exception"});
  }
  if (!result->ok()) {
    connection.RollbackIfActive();
    return std::move(*result);
  }

  // Commit; a failed COMMIT leaves the transaction to be rolled back.
  if (options_.before_commit_hook) options_.before_commit_hook(operation);
  if (Status commit = connection.Commit(); !commit) {
    connection.RollbackIfActive();
    return commit.error();
  }
  BoundWal();
  return std::move(*result);
}

template <class T, class Body>
Result<T> Store::Read(Body&& body) const {
  BASE_TRY(leased, readers_->Acquire());
  std::unique_ptr<internal::Connection> connection = std::move(leased).value();

  // One read transaction, so that the body's statements see one snapshot.
  std::optional<Result<T>> result;
  if (Status begin = connection->ExecDirect("BEGIN"); !begin) {
    result.emplace(begin.error());
  } else {
    try {
      result.emplace(body(*connection));
    } catch (const std::exception& e) {
      result.emplace(Error{ErrorCode::kInternal, "", std::string("reading: ") + e.what()});
    } catch (...) {
      result.emplace(Error{ErrorCode::kInternal, "", "reading: unknown exception"});
    }
  }
  readers_->Release(std::move(connection));
  return std::move(*result);
}

namespace internal {

// The columns of a job row, in the order JobFromRow reads them.
inline constexpr std::string_view kJobColumns =
    "id, kind, name, spec, state, generation, evaluations, best_fitness_m, eta_s, heartbeat_at, error, "
    "created_at, updated_at, reevaluations, test_evaluations";

// The job of the current row of a statement that selected kJobColumns.
Result<JobRecord> JobFromRow(const Statement& row);

// Job `id` as stored now; "not_found".
Result<JobRecord> LoadJob(Connection& connection, int64_t id);

// Job `id`'s state; "not_found".
Result<JobState> LoadJobState(Connection& connection, int64_t id);

// "not_found" unless job `id` exists.
Status RequireJob(Connection& connection, int64_t id);

// Inserts a job and its "created" event; returns its id.
Result<int64_t> InsertJob(Connection& connection, const NewJob& job);

// Appends an event to job `id`'s log.
Status InsertEvent(Connection& connection, int64_t id, std::string_view kind, std::string_view message);

// A policy's JSON columns, serialised before a transaction starts.
struct PolicyText {
  std::string policy, condition, robot, episode;
};

// The JSON columns of `policy`; "invalid_field" (naming `field`.policy etc.) when the body is not an
// object or a value cannot be serialised.
Result<PolicyText> SerialisePolicy(const NewPolicy& policy, const std::string& field);

// Inserts or updates job `id`'s best policy (one row per job, so its id stays the same); its generation
// is policy.generation, else `generation`.
Status UpsertBestPolicy(Connection& connection, int64_t id, const NewPolicy& policy, const PolicyText& text,
                        int64_t generation);

// Stores update.test as the "test" of the policy whose `column` ("id" or "job_id") is `key`, if its body
// is update.tested (a "test" of its own aside), replacing a test it has only when `replace`; returns the
// policy's id. "conflict" when there is no such policy, its body differs, or (!replace) it has a test.
Result<int64_t> StorePolicyTest(Connection& connection, std::string_view column, int64_t key,
                                const PolicyTestUpdate& update, bool replace);

// The database's pages in use and free, in bytes (PRAGMA page_count, freelist_count, page_size).
Result<StoreSize> LoadSize(Connection& connection);

// Gives every free page back to the file system (PRAGMA incremental_vacuum, inside the caller's write
// transaction; the file shrinks when the WAL is checkpointed).
Status ReclaimFreePages(Connection& connection);

// "limit_reached" when `new_jobs` more unfinished jobs would pass admission.max_unfinished_jobs,
// "insufficient_space" when the database already uses more than admission.max_store_bytes; read inside
// the caller's write transaction.
Status Admit(Connection& connection, const Admission& admission, int64_t new_jobs);

// "invalid_field" (naming `field`) unless 1 <= limit <= kMaxListLimit.
Status CheckLimit(int64_t limit, std::string_view field);

// The ids of a page token that holds one id ("invalid_id", field "page_token", for anything else).
Result<int64_t> ParseIdPageToken(std::string_view token);

// "?, ?, ?" for n parameters (n >= 1).
std::string Placeholders(size_t n);

// The conditions of `filter`, each " AND ...", on rows whose name is the column `name` and whose labels
// are the JSON text column `labels` ($.tags, $.user_attrs: a job's spec, an experiment's labels).
std::string LabelFilterSql(const LabelFilter& filter, std::string_view name, std::string_view labels);

// Binds the parameters of LabelFilterSql(filter, ...) from index `index` + 1 on, advancing `index`.
Status BindLabelFilter(Statement& statement, int& index, const LabelFilter& filter);

// "queued, paused": states for messages.
std::string JoinStates(std::span<const JobState> states);

// Whether `state` is one of `states`.
bool Contains(std::span<const JobState> states, JobState state);

}  // namespace internal
}  // namespace store
