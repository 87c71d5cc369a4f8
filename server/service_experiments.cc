// Service: experiments (docs/experiments.md). An experiment's jobs are ordinary jobs: created here in
// one transaction, then queued, run, paused and resumed by the runner like any other.
#include <spdlog/spdlog.h>

#include <algorithm>

#include "jobs/experiment.h"
#include "jobs/test_fitness.h"
#include "server/runner.h"
#include "server/service.h"
#include "server/service_internal.h"
#include "store/store.h"

namespace server {

namespace {

// How long DELETE waits for the thread of a job that was just paused or cancelled to end.
constexpr int kRunEndWait_ms = 1000;

// An experiment with its jobs read back: the arms (by index), the runs with their history.
struct LoadedExperiment {
  store::ExperimentRecord record;
  std::vector<jobs::ExperimentArm> arms;
  std::vector<jobs::ExperimentRun> runs;
  std::vector<store::JobRecord> jobs;  // parallel to runs
};

Expected<LoadedExperiment> Load(store::Store& store, const std::string& id_text, bool with_history) {
  BASE_TRY(id, ParsePathId(id_text, "experiment"));
  auto record = store.GetExperiment(*id);
  if (!record) return ProblemOf(record.error(), "experiment");
  LoadedExperiment loaded;
  loaded.record = std::move(record).value();
  for (const store::ExperimentJob& link : loaded.record.jobs) {
    const auto index = static_cast<size_t>(link.arm_index);
    if (loaded.arms.size() <= index) loaded.arms.resize(index + 1);
    loaded.arms[index].name = link.arm.value("name", "");
    loaded.arms[index].set = link.arm.value("set", nlohmann::json::object());
    auto job = store.GetJob(link.job_id);
    if (!job) return ProblemOf(job.error(), "experiment");
    jobs::ExperimentRun run;
    run.arm_index = link.arm_index;
    run.arm = loaded.arms[index].name;
    run.run = link.run;
    run.job_id = store::FormatId(link.job_id);
    run.state = store::ToString(job->state);
    run.seed = job->spec.value("seed", uint64_t{0});
    run.algorithm = {{"algorithm", job->spec.value("algorithm", nlohmann::json())},
                     {"objective", job->spec.value("objective", nlohmann::json())}};
    run.best_fitness_m = job->progress.best_fitness_m;
    if (run.state == "completed") {
      auto best = store.BestPolicy(link.job_id);
      if (!best) return ProblemOf(best.error(), "experiment");
      if (best->has_value()) {
        run.test_mean_m = jobs::TestMean((*best)->policy);
        run.test_froude_number = jobs::TestFigure((*best)->policy, "froude_number_mean");
      }
    }
    run.generation = job->progress.generation;
    run.evaluations = job->progress.evaluations;
    if (with_history) {
      auto rows = store.ListGenerations(link.job_id, 0);
      if (!rows) return ProblemOf(rows.error(), "experiment");
      run.history = std::move(rows).value();
    }
    loaded.runs.push_back(std::move(run));
    loaded.jobs.push_back(std::move(job).value());
  }
  return loaded;
}

// The experiment's state from its jobs': running while one runs, else queued while one waits (queued
// or interrupted), else paused while one is paused, else completed when all completed, else failed
// when one failed, else cancelled.
std::string ExperimentState(const std::vector<store::JobRecord>& jobs) {
  using S = store::JobState;
  const auto any = [&](std::initializer_list<S> states) {
    return std::ranges::any_of(jobs, [&](const store::JobRecord& job) {
      return std::ranges::find(states, job.state) != states.end();
    });
  };
  if (any({S::kRunning})) return "running";
  if (any({S::kQueued, S::kInterrupted})) return "queued";
  if (any({S::kPaused})) return "paused";
  if (!any({S::kFailed, S::kCancelled})) return "completed";
  if (any({S::kFailed})) return "failed";
  return "cancelled";
}

// An experiment's labels as its resource shows them: [] and {} when it has none.
nlohmann::json Tags(const store::ExperimentRecord& record) {
  return record.labels.value("tags", nlohmann::json::array());
}
nlohmann::json UserAttrs(const store::ExperimentRecord& record) {
  return record.labels.value("user_attrs", nlohmann::json::object());
}

// The resource of GET /v1/experiments/{id}, with the summary when `summary`.
nlohmann::json Resource(const LoadedExperiment& e, bool summary) {
  nlohmann::json arms = nlohmann::json::array();
  for (const jobs::ExperimentArm& arm : e.arms) arms.push_back({{"name", arm.name}, {"set", arm.set}});
  nlohmann::json jobs = nlohmann::json::array();
  nlohmann::json by_state = nlohmann::json::object();
  double fraction = 0.0;
  int64_t evaluations = 0;
  for (size_t i = 0; i < e.runs.size(); ++i) {
    const jobs::ExperimentRun& run = e.runs[i];
    const store::JobRecord& job = e.jobs[i];
    jobs.push_back(jobs::ExperimentRunFields().Write(run));
    by_state[run.state] = by_state.value(run.state, 0) + 1;
    fraction += store::ProgressFraction(job);
    evaluations += job.progress.evaluations;
  }
  const auto total = static_cast<int64_t>(e.runs.size());
  nlohmann::json resource = {{"id", store::FormatId(e.record.id)},
                             {"name", e.record.name},
                             {"tags", Tags(e.record)},
                             {"user_attrs", UserAttrs(e.record)},
                             {"base", e.record.base},
                             {"vary", e.record.vary.is_object() ? e.record.vary : nlohmann::json(nullptr)},
                             {"arms", std::move(arms)},
                             {"runs", e.record.runs},
                             {"state", ExperimentState(e.jobs)},
                             {"progress",
                              {{"jobs", total},
                               {"completed", by_state.value("completed", 0)},
                               {"by_state", std::move(by_state)},
                               {"fraction", total > 0 ? fraction / static_cast<double>(total) : 1.0},
                               {"evaluations", evaluations}}},
                             {"jobs", std::move(jobs)},
                             {"created_at", e.record.created_at},
                             {"updated_at", e.record.updated_at}};
  if (summary) resource["summary"] = jobs::ExperimentSummary(e.arms, e.runs);
  return resource;
}

}  // namespace

Expected<nlohmann::json> Service::CreateExperiment(const nlohmann::json& body) {
  auto plan = jobs::ParseExperimentRequest(body);
  if (!plan) return ProblemOf(plan.error());

  store::NewExperiment experiment;
  experiment.name = plan->name;
  experiment.labels = {{"tags", plan->labels.tags}, {"user_attrs", plan->labels.user_attrs}};
  experiment.base = plan->base;
  // The varied fields as given: the "vary" object, or the list of named arms.
  experiment.vary = plan->vary.is_null() ? plan->arms_given : plan->vary;
  experiment.runs = plan->runs;
  for (const jobs::ExperimentArm& arm : plan->arms) {
    store::NewExperimentArm stored;
    stored.arm = {{"name", arm.name}, {"set", arm.set}};
    for (const nlohmann::json& spec : arm.specs) {
      store::NewJob job;
      job.kind = store::JobKind::kOptimize;
      job.name = spec.value("name", "");
      job.spec = spec;
      stored.jobs.push_back(std::move(job));
    }
    experiment.arms.push_back(std::move(stored));
  }
  // The admission limits hold for all its jobs at once, checked in the creating transaction (STYLE §5).
  auto created = store_.CreateExperiment(experiment, JobAdmission());
  if (!created) return ProblemOf(created.error(), "experiment");
  spdlog::info("experiment {}: created ({} arms x {} runs)", created->id, plan->arms.size(), plan->runs);
  // One wake-up: the scheduler takes every queued job.
  if (!created->jobs.empty()) runner_.Notify(created->jobs.front().job_id);
  return GetExperiment(store::FormatId(created->id));
}

Expected<nlohmann::json> Service::ListExperiments(const ListQuery& query) {
  auto page = store_.ListExperiments(query.limit, query.page_token.value_or(""),
                                     {query.name, query.tags, query.attrs});
  if (!page) return ProblemOf(page.error(), "experiment");
  nlohmann::json experiments = nlohmann::json::array();
  for (const store::ExperimentRecord& record : page->items) {
    nlohmann::json arms = nlohmann::json::array();
    for (const store::ExperimentJob& job : record.jobs) {
      if (job.run == 0) arms.push_back(job.arm.value("name", ""));
    }
    experiments.push_back({{"id", store::FormatId(record.id)},
                           {"name", record.name},
                           {"tags", Tags(record)},
                           {"user_attrs", UserAttrs(record)},
                           {"arms", std::move(arms)},
                           {"runs", record.runs},
                           {"jobs", record.jobs.size()},
                           {"created_at", record.created_at},
                           {"updated_at", record.updated_at}});
  }
  return nlohmann::json{
      {"experiments", std::move(experiments)},
      {"next_page_token",
       page->next_page_token.empty() ? nlohmann::json(nullptr) : nlohmann::json(page->next_page_token)}};
}

Expected<nlohmann::json> Service::GetExperiment(const std::string& id) {
  BASE_TRY(loaded, Load(store_, id, true));
  return Resource(*loaded, true);
}

Expected<std::string> Service::ExperimentCsv(const std::string& id, const std::string& table) {
  if (std::ranges::find(jobs::kExperimentCsvTables, table) == jobs::kExperimentCsvTables.end()) {
    return InvalidField("table", "must be curves, runs, comparisons or test_comparisons");
  }
  BASE_TRY(loaded, Load(store_, id, table == "curves"));
  if (table == "runs") return jobs::ExperimentRunsCsv(loaded->arms, loaded->runs);
  if (table == "comparisons")
    return jobs::ExperimentComparisonsCsv(jobs::ExperimentSummary(loaded->arms, loaded->runs));
  if (table == "test_comparisons") {
    return jobs::ExperimentComparisonsCsv(jobs::ExperimentSummary(loaded->arms, loaded->runs).at("test"));
  }
  return jobs::ExperimentCurvesCsv(loaded->arms, loaded->runs);
}

Expected<nlohmann::json> Service::DeleteExperiment(const std::string& id_text) {
  BASE_TRY(loaded, Load(store_, id_text, false));
  for (const store::JobRecord& job : loaded->jobs) {
    if (job.state == store::JobState::kRunning) {
      return Conflict("Job " + store::FormatId(job.id) +
                      " of the experiment is running; pause or cancel the experiment first.");
    }
  }
  // A job paused or cancelled a moment ago may still have its thread ending.
  for (const store::JobRecord& job : loaded->jobs) {
    if (!runner_.WaitUntilInactive(job.id, kRunEndWait_ms)) {
      return Conflict("Job " + store::FormatId(job.id) +
                      " of the experiment has not ended its run yet; try again.");
    }
  }
  auto deleted = store_.DeleteExperiment(loaded->record.id);
  if (!deleted) return ProblemOf(deleted.error(), "experiment");
  spdlog::info("experiment {}: deleted with its {} jobs", loaded->record.id, loaded->jobs.size());
  for (const store::JobRecord& job : loaded->jobs) runner_.Notify(job.id);
  return nlohmann::json{{"id", store::FormatId(loaded->record.id)}, {"deleted", true}};
}

Expected<nlohmann::json> Service::ExperimentAction(const std::string& id, const std::string& verb) {
  BASE_TRY(loaded, Load(store_, id, false));
  const store::JobEvent event = verb == "pause"    ? store::JobEvent::kPause
                                : verb == "resume" ? store::JobEvent::kResume
                                                   : store::JobEvent::kCancel;
  // Only the jobs the verb applies to; a job that changed state meanwhile is left as it is (409).
  for (const store::JobRecord& job : loaded->jobs) {
    if (!store::Allows(event, job.state)) continue;
    const std::string job_id = store::FormatId(job.id);
    auto changed = event == store::JobEvent::kPause    ? Pause(job_id)
                   : event == store::JobEvent::kResume ? Resume(job_id)
                                                       : Cancel(job_id);
    if (!changed && changed.error().status != 409) return changed.error();
  }
  return GetExperiment(id);
}

}  // namespace server
