// libFuzzer harness of the evaluation-request decoder (jobs::ParseEvaluationRequest, the body of
// POST /v1/policies/{id}/evaluate with its count, seeds and sweep block), against a fixed stored policy.
// Properties: no exception and no sanitizer finding for any input; a refused request's problem+json body
// serialises as the daemon sends it; an accepted one has 1..kMaxEvaluationSeeds seeds and at most
// kMaxEvaluationEpisodes episodes, its stored form serialises, and its plain form (the condition,
// episode and seeds it resolved to, without the sweep) decodes again to the same condition, episode and
// seeds. The stored decoder (jobs::EvaluationSpecFromStored, at every resume of an evaluation job) never
// throws on any input, and decodes an accepted spec's stored form to the same stored form.
#include <vector>

#include "base/demand.h"
#include "jobs/spec.h"
#include "server/problem.h"
#include "sim/policy.h"
#include "tests/fuzz/fuzz_json.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  std::optional<nlohmann::json> input = fuzz::ParseInput(data, size);
  if (!input) return 0;
  (void)jobs::EvaluationSpecFromStored(*input);
  // A stored policy as the store gives it: a mid-range genome on the default robot.
  static const nlohmann::json policy = {{"genome", std::vector<double>(96, 0.5)}};
  base::Result<jobs::EvaluationSpec> spec = jobs::ParseEvaluationRequest("p1", policy, *input);
  if (!spec) {
    (void)server::ProblemJson(server::ProblemOf(spec.error()), "/v1/policies/p1/evaluate").dump();
    return 0;
  }
  BASE_DEMAND(!spec->seeds.empty() && spec->seeds.size() <= static_cast<size_t>(jobs::kMaxEvaluationSeeds));
  BASE_DEMAND(spec->EpisodeCount() >= 1 &&
              spec->EpisodeCount() <= static_cast<size_t>(jobs::kMaxEvaluationEpisodes));
  const nlohmann::json stored = jobs::ToJson(*spec);
  base::Result<jobs::EvaluationSpec> resumed = jobs::EvaluationSpecFromStored(stored);
  BASE_DEMAND(resumed.ok());
  BASE_DEMAND(jobs::ToJson(*resumed) == stored);
  (void)jobs::EvaluationLevelsJson(*spec).dump();
  const nlohmann::json plain = {{"condition", sim::ToJson(spec->condition)},
                                {"episode", sim::ToJson(spec->episode)},
                                {"seeds", spec->seeds}};
  base::Result<jobs::EvaluationSpec> again = jobs::ParseEvaluationRequest("p1", policy, plain);
  BASE_DEMAND(again.ok());
  BASE_DEMAND(sim::ToJson(again->condition) == plain.at("condition"));
  BASE_DEMAND(sim::ToJson(again->episode) == plain.at("episode"));
  BASE_DEMAND(again->seeds == spec->seeds);
  return 0;
}
