// Store: jobs, their state changes, events and the results of evaluation jobs.
#include <utility>

#include "store/db.h"
#include "store/store.h"
#include "store/store_internal.h"

namespace store {

using internal::Connection;
using internal::Statement;

Result<JobRecord> Store::CreateJob(const NewJob& job, const Admission& admission) {
  if (!job.spec.is_object()) return InvalidField("spec", "a job spec is a JSON object");
  return Write<JobRecord>("CreateJob", [&](Connection& connection) -> Result<JobRecord> {
    if (Status admitted = internal::Admit(connection, admission, 1); !admitted) return admitted.error();
    BASE_TRY(id, internal::InsertJob(connection, job));
    return internal::LoadJob(connection, *id);
  });
}

Result<JobRecord> Store::GetJob(int64_t id) const {
  return Read<JobRecord>([&](Connection& connection) { return internal::LoadJob(connection, id); });
}

Result<Page<JobRecord>> Store::ListJobs(const JobQuery& query) const {
  // Preamble: limit and token.
  if (Status limit = internal::CheckLimit(query.limit, "limit"); !limit) return limit.error();
  std::optional<int64_t> before_id;
  if (!query.page_token.empty()) {
    BASE_TRY(id, internal::ParseIdPageToken(query.page_token));
    before_id = *id;
  }

  // Newest first, keyset-paginated by id: the page after a token holds the ids below it, so pages never
  // overlap or skip a job, even while jobs are created (they get higher ids) or deleted.
  std::string sql = "SELECT " + std::string(internal::kJobColumns) + " FROM jobs WHERE 1";
  if (before_id) sql += " AND id < ?";
  if (!query.states.empty()) sql += " AND state IN (" + internal::Placeholders(query.states.size()) + ")";
  if (query.kind) sql += " AND kind = ?";
  sql += internal::LabelFilterSql(query.labels, "name", "spec");
  sql += " ORDER BY id DESC LIMIT ?";

  return Read<Page<JobRecord>>([&](Connection& connection) -> Result<Page<JobRecord>> {
    BASE_TRY(statement, connection.Prepare(sql));
    int index = 0;
    Status bound = Done{};
    if (before_id) bound = statement->Bind(++index, *before_id);
    for (JobState state : query.states) {
      if (bound) bound = statement->Bind(++index, ToString(state));
    }
    if (bound && query.kind) bound = statement->Bind(++index, ToString(*query.kind));
    if (bound) bound = internal::BindLabelFilter(*statement, index, query.labels);
    // One row past the page tells whether another page follows.
    if (bound) bound = statement->Bind(++index, query.limit + 1);
    if (!bound) return bound.error();

    Page<JobRecord> page;
    for (;;) {
      BASE_TRY(row, statement->Step());
      if (!*row) break;
      if (static_cast<int64_t>(page.items.size()) == query.limit) {
        page.next_page_token = FormatId(page.items.back().id);
        break;
      }
      BASE_TRY(job, internal::JobFromRow(*statement));
      page.items.push_back(std::move(job).value());
    }
    return page;
  });
}

Status Store::CheckAdmission(const Admission& admission, int64_t new_jobs) const {
  return Read<Done>([&](Connection& connection) { return internal::Admit(connection, admission, new_jobs); });
}

Result<std::map<JobState, int64_t>> Store::CountJobsByState() const {
  using Counts = std::map<JobState, int64_t>;
  return Read<Counts>([&](Connection& connection) -> Result<Counts> {
    BASE_TRY(statement, connection.Prepare("SELECT state, COUNT(*) FROM jobs GROUP BY state"));
    Counts counts;
    for (JobState state : {JobState::kQueued, JobState::kRunning, JobState::kPaused, JobState::kInterrupted,
                           JobState::kCompleted, JobState::kFailed, JobState::kCancelled}) {
      counts[state] = 0;
    }
    for (;;) {
      BASE_TRY(row, statement->Step());
      if (!*row) break;
      Result<JobState> state = ParseJobState(statement->Text(0));
      if (!state) return Error{ErrorCode::kCorrupt, "", "a job has the unknown state " + statement->Text(0)};
      counts[*state] = statement->Int(1);
    }
    return counts;
  });
}

Result<std::vector<JobRecord>> Store::ListJobsInStates(std::span<const JobState> states) const {
  if (states.empty()) return std::vector<JobRecord>{};
  const std::string sql = "SELECT " + std::string(internal::kJobColumns) + " FROM jobs WHERE state IN (" +
                          internal::Placeholders(states.size()) + ") ORDER BY id";
  return Read<std::vector<JobRecord>>([&](Connection& connection) -> Result<std::vector<JobRecord>> {
    BASE_TRY(statement, connection.Prepare(sql));
    for (size_t i = 0; i < states.size(); ++i) {
      if (Status bound = statement->Bind(static_cast<int>(i) + 1, ToString(states[i])); !bound) {
        return bound.error();
      }
    }
    std::vector<JobRecord> jobs;
    for (;;) {
      BASE_TRY(row, statement->Step());
      if (!*row) break;
      BASE_TRY(job, internal::JobFromRow(*statement));
      jobs.push_back(std::move(job).value());
    }
    return jobs;
  });
}

Result<JobRecord> Store::TransitionJob(int64_t id, const JobTransition& transition) {
  if (transition.allowed_from.empty()) {
    return InvalidField("allowed_from", "a transition needs at least one state to start from");
  }
  return Write<JobRecord>("TransitionJob", [&](Connection& connection) -> Result<JobRecord> {
    // Compare: the job must be in one of the allowed states.
    BASE_TRY(from, internal::LoadJobState(connection, id));
    if (!internal::Contains(transition.allowed_from, *from)) {
      return Conflict("state", "job " + FormatId(id) + " is " + std::string(ToString(*from)) + ", not " +
                                   internal::JoinStates(transition.allowed_from));
    }

    // Set: state, timestamps, heartbeat when it starts running, error when given ("" clears it).
    const std::string now(internal::kNowSql);
    const bool running = transition.to == JobState::kRunning;
    BASE_TRY(updated,
             connection.Run("UPDATE jobs SET state = ?1, updated_at = " + now +
                                ", heartbeat_at = CASE WHEN ?2 THEN " + now +
                                " ELSE heartbeat_at END, error = CASE WHEN ?3 THEN NULLIF(?4, '') ELSE error "
                                "END WHERE id = ?5",
                            ToString(transition.to), int64_t{running}, int64_t{transition.error.has_value()},
                            transition.error.value_or(""), id));

    // The best policy's held-out test, with its episodes counted, in the same transaction.
    if (transition.best_test) {
      BASE_TRY(stored,
               internal::StorePolicyTest(connection, "job_id", id, *transition.best_test, /*replace=*/true));
      BASE_TRY(counted, connection.Run("UPDATE jobs SET test_evaluations = test_evaluations + ? WHERE id = ?",
                                       transition.best_test->episodes, id));
    }

    // The event, in the same transaction.
    std::string message = std::string(ToString(*from)) + " -> " + std::string(ToString(transition.to));
    if (!transition.message.empty()) message += ": " + transition.message;
    if (Status event = internal::InsertEvent(connection, id, "state", message); !event) return event.error();
    return internal::LoadJob(connection, id);
  });
}

Result<JobRecord> Store::UpdateJobSpec(int64_t id, const SpecChange& change) {
  return Write<JobRecord>("UpdateJobSpec", [&](Connection& connection) -> Result<JobRecord> {
    // Read: the job as it is now, under the write lock, so that nothing changes it before the write.
    BASE_TRY(job, internal::LoadJob(connection, id));

    // Modify.
    BASE_TRY(update, change(*job));
    if (!update->spec.is_object()) return InvalidField("spec", "a job spec is a JSON object");
    BASE_TRY(spec, internal::DumpJson(update->spec, "spec"));

    // Write the spec (and the state), with the event.
    const JobState from = job->state;
    const JobState to = update->to.value_or(from);
    BASE_TRY(updated, connection.Run("UPDATE jobs SET spec = ?, state = ?, updated_at = " +
                                         std::string(internal::kNowSql) + " WHERE id = ?",
                                     *spec, ToString(to), id));
    std::string message = "spec updated";
    if (to != from) message += "; " + std::string(ToString(from)) + " -> " + std::string(ToString(to));
    if (!update->message.empty()) message += ": " + update->message;
    if (Status event = internal::InsertEvent(connection, id, "extend", message); !event) return event.error();
    return internal::LoadJob(connection, id);
  });
}

Status Store::Heartbeat(int64_t id) {
  return Write<Done>("Heartbeat", [&](Connection& connection) -> Status {
    BASE_TRY(updated, connection.Run("UPDATE jobs SET heartbeat_at = " + std::string(internal::kNowSql) +
                                         " WHERE id = ?1 AND state = ?2",
                                     id, ToString(JobState::kRunning)));
    if (connection.Changes() > 0) return Done{};
    BASE_TRY(state, internal::LoadJobState(connection, id));
    return Conflict("state",
                    "job " + FormatId(id) + " is " + std::string(ToString(*state)) + ", not running");
  });
}

Status Store::DeleteJob(int64_t id) {
  Status deleted = Write<Done>("DeleteJob", [&](Connection& connection) -> Status {
    BASE_TRY(state, internal::LoadJobState(connection, id));
    if (*state == JobState::kRunning) {
      return Conflict("state", "job " + FormatId(id) + " is running; cancel or pause it first");
    }
    // The children go with it (ON DELETE CASCADE); then their pages go back to the file system.
    if (Status removed = connection.Run("DELETE FROM jobs WHERE id = ?", id); !removed) return removed;
    return internal::ReclaimFreePages(connection);
  });

  // The file shrinks now, not at some later checkpoint.
  if (deleted) {
    std::lock_guard lock(write_mutex_);
    TruncateWal();
  }
  return deleted;
}

Result<std::vector<EventRecord>> Store::ListEvents(int64_t id, int64_t after_event_id, int64_t limit) const {
  if (Status checked = internal::CheckLimit(limit, "limit"); !checked) return checked.error();
  return Read<std::vector<EventRecord>>([&](Connection& connection) -> Result<std::vector<EventRecord>> {
    if (Status exists = internal::RequireJob(connection, id); !exists) return exists.error();
    BASE_TRY(query, connection.Prepare("SELECT id, job_id, at, kind, message FROM events WHERE job_id = ? "
                                       "AND id > ? ORDER BY id LIMIT ?"));
    if (Status bound = query->BindAll(id, after_event_id, limit); !bound) return bound.error();
    std::vector<EventRecord> events;
    for (;;) {
      BASE_TRY(row, query->Step());
      if (!*row) break;
      events.push_back(
          EventRecord{query->Int(0), query->Int(1), query->Text(2), query->Text(3), query->Text(4)});
    }
    return events;
  });
}

Status Store::AddEvaluationResults(int64_t id, std::span<const EvaluationResult> results) {
  // Preamble: every result is valid and serialisable before anything is written.
  std::vector<std::string> evaluations;
  evaluations.reserve(results.size());
  for (size_t i = 0; i < results.size(); ++i) {
    const std::string field = "results[" + std::to_string(i) + "]";
    if (results[i].idx < 0) return InvalidField(field + ".idx", "must be >= 0");
    if (!results[i].evaluation.is_object()) return InvalidField(field + ".evaluation", "must be an object");
    BASE_TRY(text, internal::DumpJson(results[i].evaluation, field + ".evaluation"));
    evaluations.push_back(std::move(text).value());
  }

  return Write<Done>("AddEvaluationResults", [&](Connection& connection) -> Status {
    if (Status exists = internal::RequireJob(connection, id); !exists) return exists;
    BASE_TRY(insert, connection.Prepare(
                         "INSERT INTO evaluation_results (job_id, idx, seed, evaluation) VALUES (?, ?, ?, ?) "
                         "ON CONFLICT (job_id, idx) DO UPDATE SET seed = excluded.seed, evaluation = "
                         "excluded.evaluation"));
    for (size_t i = 0; i < results.size(); ++i) {
      // Seeds are unsigned 64-bit; the column holds their two's-complement bit pattern.
      Status bound =
          insert->BindAll(id, results[i].idx, static_cast<int64_t>(results[i].seed), evaluations[i]);
      if (!bound) return bound;
      if (Status run = insert->Run(); !run) return run;
      insert->Reset();
    }
    return Done{};
  });
}

Result<std::vector<EvaluationResult>> Store::ListEvaluationResults(int64_t id) const {
  return Read<std::vector<EvaluationResult>>(
      [&](Connection& connection) -> Result<std::vector<EvaluationResult>> {
        if (Status exists = internal::RequireJob(connection, id); !exists) return exists.error();
        BASE_TRY(query,
                 connection.Prepare(
                     "SELECT idx, seed, evaluation FROM evaluation_results WHERE job_id = ? ORDER BY idx"));
        if (Status bound = query->BindAll(id); !bound) return bound.error();
        std::vector<EvaluationResult> results;
        for (;;) {
          BASE_TRY(row, query->Step());
          if (!*row) break;
          BASE_TRY(evaluation, internal::ParseJsonColumn(query->Text(2), "evaluation result"));
          results.push_back(EvaluationResult{query->Int(0), static_cast<uint64_t>(query->Int(1)),
                                             std::move(evaluation).value()});
        }
        return results;
      });
}

}  // namespace store
