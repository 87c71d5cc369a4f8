// libFuzzer harness of optim::Load (an optimiser rebuilt from a saved state: a job's checkpoint).
// Properties: no exception and no sanitizer finding for any state; a loaded optimiser saves a state
// that loads again to the same state, and asks a batch of genomes of its dimension with every gene in
// [0, 1] (or nothing, when exhausted or failed).
#include "base/demand.h"
#include "optim/json_util.h"
#include "optim/optimizer.h"
#include "tests/fuzz/fuzz_json.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  std::optional<nlohmann::json> input = fuzz::ParseInput(data, size);
  if (!input) return 0;
  base::Result<std::unique_ptr<optim::Optimizer>> loaded = optim::Load(*input);
  if (!loaded) {
    (void)nlohmann::json{{"field", loaded.error().field}, {"message", loaded.error().message}}.dump();
    return 0;
  }
  optim::Optimizer& optimizer = **loaded;
  const nlohmann::json saved = optimizer.Save();
  // An optimiser that replays its evaluations (nlopt) keeps them out of Save(): it is given back those
  // it was loaded with (the corpus holds them in "state.records", as checkpoints written before the
  // evaluations table did), as the daemon gives back its table's rows.
  std::vector<optim::EvaluationRecord> evaluations;
  if (optimizer.replays_evaluations() && (*input)["state"].contains("records")) {
    for (const auto& record : (*input)["state"]["records"]) {
      optim::EvaluationRecord evaluation;
      evaluation.genome = optim::internal::ClipToBox(record.at("x").get<std::vector<double>>());
      evaluation.score = optim::internal::ScoreFromJson(record.at("score"), "score").value();
      evaluations.push_back(std::move(evaluation));
    }
  }
  base::Result<std::unique_ptr<optim::Optimizer>> again = optim::Load(saved, evaluations);
  BASE_DEMAND(again.ok());
  BASE_DEMAND((*again)->Save() == saved);
  for (const optim::Genome& genome : optimizer.Ask()) {
    BASE_DEMAND(genome.size() == static_cast<size_t>(optimizer.dimension()));
    for (double gene : genome) BASE_DEMAND(gene >= 0.0 && gene <= 1.0);
  }
  return 0;
}
