// libFuzzer harness of the experiment decoder (jobs::ParseExperimentRequest, the body of
// POST /v1/experiments). Properties: no exception and no sanitizer finding for any input; a refused
// request's problem+json body serialises as the daemon sends it; an accepted request stays inside the
// limits (arms, runs, jobs), every expanded spec is a job spec in normal form (it decodes again to
// itself), and the summary of the plan before any run has completed is well-formed.
#include "base/demand.h"
#include "jobs/experiment.h"
#include "jobs/spec.h"
#include "server/problem.h"
#include "tests/fuzz/fuzz_json.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  std::optional<nlohmann::json> input = fuzz::ParseInput(data, size);
  if (!input) return 0;
  base::Result<jobs::ExperimentPlan> plan = jobs::ParseExperimentRequest(*input);
  if (!plan) {
    (void)server::ProblemJson(server::ProblemOf(plan.error()), "/v1/experiments").dump();
    return 0;
  }
  BASE_DEMAND(!plan->arms.empty() && plan->arms.size() <= jobs::kMaxExperimentArms);
  BASE_DEMAND(plan->runs >= 1 && plan->runs <= jobs::kMaxExperimentRuns);
  BASE_DEMAND(static_cast<int64_t>(plan->arms.size()) * plan->runs <= jobs::kMaxExperimentJobs);
  std::vector<jobs::ExperimentRun> runs;
  for (size_t a = 0; a < plan->arms.size(); ++a) {
    const jobs::ExperimentArm& arm = plan->arms[a];
    BASE_DEMAND(static_cast<int64_t>(arm.specs.size()) == plan->runs);
    for (size_t r = 0; r < arm.specs.size(); ++r) {
      base::Result<jobs::JobSpec> again = jobs::ParseJobSpec(arm.specs[r]);
      BASE_DEMAND(again.ok());
      BASE_DEMAND(jobs::ToJson(*again) == arm.specs[r]);
      runs.push_back(
          {.arm_index = static_cast<int64_t>(a), .run = static_cast<int64_t>(r), .state = "queued"});
    }
  }
  const nlohmann::json summary = jobs::ExperimentSummary(plan->arms, runs);
  BASE_DEMAND(summary.at("arms").size() == plan->arms.size());
  (void)summary.dump();
  (void)jobs::ExperimentRunsCsv(plan->arms, runs);
  return 0;
}
