// Store: experiments (a base spec varied over arms, several runs each) and their jobs.
#include <limits>
#include <utility>

#include "store/db.h"
#include "store/store.h"
#include "store/store_internal.h"

namespace store {

using internal::Connection;
using internal::Statement;

namespace {

constexpr std::string_view kExperimentColumns = "id, name, base, vary, runs, created_at, updated_at, labels";

// Experiment `experiment_id` with its jobs; "not_found".
Result<ExperimentRecord> LoadExperiment(Connection& connection, int64_t experiment_id) {
  BASE_TRY(query, connection.Prepare("SELECT " + std::string(kExperimentColumns) +
                                     " FROM experiments WHERE id = ?"));
  if (Status bound = query->BindAll(experiment_id); !bound) return bound.error();
  BASE_TRY(row, query->Step());
  if (!*row) return NotFound("id", "no experiment " + FormatId(experiment_id));

  ExperimentRecord experiment;
  experiment.id = query->Int(0);
  experiment.name = query->Text(1);
  BASE_TRY(base, internal::ParseJsonColumn(query->Text(2), "experiment base"));
  experiment.base = std::move(base).value();
  BASE_TRY(vary, internal::ParseJsonColumn(query->Text(3), "experiment vary"));
  experiment.vary = std::move(vary).value();
  experiment.runs = query->Int(4);
  experiment.created_at = query->Text(5);
  experiment.updated_at = query->Text(6);
  BASE_TRY(labels, internal::ParseJsonColumn(query->Text(7), "experiment labels"));
  experiment.labels = std::move(labels).value();

  // Its jobs, by arm and run.
  BASE_TRY(jobs, connection.Prepare("SELECT arm_index, arm, run, job_id FROM experiment_jobs WHERE "
                                    "experiment_id = ? ORDER BY arm_index, "
                                    "run"));
  if (Status bound = jobs->BindAll(experiment_id); !bound) return bound.error();
  for (;;) {
    BASE_TRY(job_row, jobs->Step());
    if (!*job_row) break;
    BASE_TRY(arm, internal::ParseJsonColumn(jobs->Text(1), "experiment arm"));
    experiment.jobs.push_back(
        ExperimentJob{jobs->Int(0), std::move(arm).value(), jobs->Int(2), jobs->Int(3)});
  }
  return experiment;
}

}  // namespace

Result<ExperimentRecord> Store::CreateExperiment(const NewExperiment& experiment,
                                                 const Admission& admission) {
  // Preamble: shape and JSON of everything before the transaction starts.
  if (experiment.runs < 1) return InvalidField("runs", "must be >= 1");
  if (!experiment.base.is_object()) return InvalidField("base", "a job spec is a JSON object");
  BASE_TRY(base, internal::DumpJson(experiment.base, "base"));
  BASE_TRY(vary, internal::DumpJson(experiment.vary, "vary"));
  if (!experiment.labels.is_object()) return InvalidField("labels", "must be a JSON object");
  BASE_TRY(labels, internal::DumpJson(experiment.labels, "labels"));
  std::vector<std::string> arms;
  for (size_t a = 0; a < experiment.arms.size(); ++a) {
    const std::string field = "arms[" + std::to_string(a) + "]";
    const NewExperimentArm& arm = experiment.arms[a];
    if (static_cast<int64_t>(arm.jobs.size()) != experiment.runs) {
      return InvalidField(field + ".jobs", "an arm has one job per run (" + std::to_string(experiment.runs) +
                                               "), not " + std::to_string(arm.jobs.size()));
    }
    for (size_t r = 0; r < arm.jobs.size(); ++r) {
      if (!arm.jobs[r].spec.is_object()) {
        return InvalidField(field + ".jobs[" + std::to_string(r) + "].spec", "a job spec is a JSON object");
      }
    }
    BASE_TRY(text, internal::DumpJson(arm.arm, field + ".arm"));
    arms.push_back(std::move(text).value());
  }

  int64_t jobs = 0;
  for (const NewExperimentArm& arm : experiment.arms) jobs += static_cast<int64_t>(arm.jobs.size());

  return Write<ExperimentRecord>("CreateExperiment", [&](Connection& connection) -> Result<ExperimentRecord> {
    // Admission of all its jobs at once.
    if (Status admitted = internal::Admit(connection, admission, jobs); !admitted) return admitted.error();

    // The experiment row.
    const std::string now(internal::kNowSql);
    BASE_TRY(inserted, connection.Run("INSERT INTO experiments (name, base, vary, runs, labels, created_at, "
                                      "updated_at) VALUES (?, ?, ?, "
                                      "?, ?, " +
                                          now + ", " + now + ")",
                                      experiment.name, *base, *vary, experiment.runs, *labels));
    const int64_t experiment_id = connection.LastInsertRowId();

    // Its jobs, each linked to its arm and run.
    for (size_t a = 0; a < experiment.arms.size(); ++a) {
      for (size_t r = 0; r < experiment.arms[a].jobs.size(); ++r) {
        BASE_TRY(job_id, internal::InsertJob(connection, experiment.arms[a].jobs[r]));
        BASE_TRY(linked, connection.Run("INSERT INTO experiment_jobs (experiment_id, arm_index, arm, run, "
                                        "job_id) VALUES (?, ?, ?, ?, ?)",
                                        experiment_id, static_cast<int64_t>(a), arms[a],
                                        static_cast<int64_t>(r), *job_id));
      }
    }
    return LoadExperiment(connection, experiment_id);
  });
}

Result<ExperimentRecord> Store::GetExperiment(int64_t experiment_id) const {
  return Read<ExperimentRecord>(
      [&](Connection& connection) { return LoadExperiment(connection, experiment_id); });
}

Result<Page<ExperimentRecord>> Store::ListExperiments(int64_t limit, std::string_view page_token,
                                                      const LabelFilter& labels) const {
  if (Status checked = internal::CheckLimit(limit, "limit"); !checked) return checked.error();
  std::optional<int64_t> before_id;
  if (!page_token.empty()) {
    BASE_TRY(id, internal::ParseIdPageToken(page_token));
    before_id = *id;
  }

  return Read<Page<ExperimentRecord>>([&](Connection& connection) -> Result<Page<ExperimentRecord>> {
    // Newest first, keyset-paginated by id; one id past the page tells whether another follows.
    // The label filter is in the WHERE clause, before the LIMIT: a filtered page is as full as it can be.
    BASE_TRY(query, connection.Prepare("SELECT id FROM experiments WHERE id < ?" +
                                       internal::LabelFilterSql(labels, "name", "labels") +
                                       " ORDER BY id DESC LIMIT ?"));
    int index = 1;
    Status bound = query->Bind(index, before_id.value_or(std::numeric_limits<int64_t>::max()));
    if (bound) bound = internal::BindLabelFilter(*query, index, labels);
    if (bound) bound = query->Bind(++index, limit + 1);
    if (!bound) return bound.error();
    std::vector<int64_t> ids;
    for (;;) {
      BASE_TRY(row, query->Step());
      if (!*row) break;
      ids.push_back(query->Int(0));
    }
    Page<ExperimentRecord> page;
    for (int64_t id : ids) {
      if (static_cast<int64_t>(page.items.size()) == limit) {
        page.next_page_token = FormatId(page.items.back().id);
        break;
      }
      BASE_TRY(experiment, LoadExperiment(connection, id));
      page.items.push_back(std::move(experiment).value());
    }
    return page;
  });
}

Status Store::DeleteExperiment(int64_t experiment_id) {
  Status deleted = Write<Done>("DeleteExperiment", [&](Connection& connection) -> Status {
    BASE_TRY(experiment, LoadExperiment(connection, experiment_id));

    // None of its jobs may be running.
    BASE_TRY(running, connection.Prepare("SELECT j.id FROM experiment_jobs e JOIN jobs j ON j.id = e.job_id "
                                         "WHERE e.experiment_id = ? AND j.state = 'running' LIMIT 1"));
    if (Status bound = running->BindAll(experiment_id); !bound) return bound;
    BASE_TRY(row, running->Step());
    if (*row) {
      return Conflict("state", "job " + FormatId(running->Int(0)) + " of experiment " +
                                   FormatId(experiment_id) + " is running; cancel or pause it first");
    }

    // Its jobs (with their children and links), then the experiment itself.
    Status jobs = connection.Run(
        "DELETE FROM jobs WHERE id IN (SELECT job_id FROM experiment_jobs WHERE experiment_id = ?)",
        experiment_id);
    if (!jobs) return jobs;
    Status removed = connection.Run("DELETE FROM experiments WHERE id = ?", experiment_id);
    if (!removed) return removed;
    return internal::ReclaimFreePages(connection);
  });

  // The file shrinks now, not at some later checkpoint.
  if (deleted) {
    std::lock_guard lock(write_mutex_);
    TruncateWal();
  }
  return deleted;
}

}  // namespace store
