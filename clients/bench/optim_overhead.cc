#include "bench/optim_overhead.h"

#include <chrono>
#include <string>
#include <utility>
#include <vector>

#include "base/demand.h"
#include "optim/config.h"
#include "optim/error.h"
#include "optim/optimizer.h"

namespace tensegrity::bench {
namespace {

using nlohmann::json;
using Clock = std::chrono::steady_clock;

double Seconds(Clock::duration d) { return std::chrono::duration<double>(d).count(); }

// A trivial objective: the negative squared distance from the box centre.
double Trivial(const optim::Genome& genome) {
  double sum = 0.0;
  for (double gene : genome) sum += (gene - 0.5) * (gene - 0.5);
  return -sum;
}

// Times one algorithm; see the header for the fields.
json MeasureOne(const std::string& label, const json& algorithm, int dimension, double seconds_per_evaluation,
                int generations) {
  auto config = optim::AlgorithmFromJson(algorithm);
  BASE_DEMAND(config.ok());
  auto made = optim::MakeOptimizer(config.value(), dimension, 1);
  BASE_DEMAND(made.ok());
  auto& optimizer = *made.value();

  double ask_s = 0.0, tell_s = 0.0, last_save_s = 0.0, total_save_s = 0.0;
  int64_t evaluations = 0;
  int timed = 0;
  const bool nlopt = config.value().name == "nlopt";
  for (int g = 0; g < generations && !optimizer.exhausted(); ++g, ++timed) {
    // One generation: one batch, or `samples` single-point batches for nlopt.
    const int64_t generation = optimizer.generation();
    while (optimizer.generation() == generation && !optimizer.exhausted()) {
      auto start = Clock::now();
      const std::vector<optim::Genome> batch = optimizer.Ask();
      ask_s += Seconds(Clock::now() - start);
      std::vector<double> scores;
      scores.reserve(batch.size());
      for (const auto& genome : batch) scores.push_back(Trivial(genome));
      evaluations += static_cast<int64_t>(batch.size());
      start = Clock::now();
      optimizer.Tell(scores);
      tell_s += Seconds(Clock::now() - start);
    }
    // The checkpoint as the store writes it.
    const auto start = Clock::now();
    const std::string checkpoint = optimizer.Save().dump();
    last_save_s = Seconds(Clock::now() - start);
    total_save_s += last_save_s;
  }
  BASE_DEMAND(timed >= 1);
  const double per_generation = static_cast<double>(evaluations) / timed;
  const double save_s = nlopt ? last_save_s : total_save_s / timed;
  const double overhead_s = (ask_s + tell_s) / timed + save_s;
  const double evaluation_s = per_generation * seconds_per_evaluation;
  const double ratio = overhead_s / evaluation_s;
  return {{"label", label},
          {"algorithm", optim::ToJson(config.value())},
          {"dimension", dimension},
          {"evaluations_per_generation", per_generation},
          {"ask_s", ask_s / timed},
          {"tell_s", tell_s / timed},
          {"save_s", save_s},
          {"overhead_s", overhead_s},
          {"evaluation_s", evaluation_s},
          {"ratio", ratio},
          {"negligible", ratio < 0.01}};
}

}  // namespace

json MeasureOptimizerOverhead(double seconds_per_evaluation, int generations) {
  BASE_DEMAND(seconds_per_evaluation > 0.0 && generations >= 1);
  std::vector<std::pair<std::string, json>> cases = {
      {"random s=50", {{"name", "random"}}},
      {"centralized n=10 k=5", {{"name", "centralized"}, {"population", 10}, {"survivors", 5}}},
      {"centralized n=10 k=5 crossover", {{"name", "centralized"}, {"crossover", true}}},
      {"ccea n=10 k=5 s=50 average",
       {{"name", "ccea"}, {"population", 10}, {"survivors", 5}, {"samples", 50}}},
      {"ccea n=10 k=5 s=50 leniency", {{"name", "ccea"}, {"fitness", "leniency"}}},
      {"ccea n=10 k=5 s=50 historical", {{"name", "ccea"}, {"fitness", "historical"}}},
      {"ccea n=10 k=5 s=1000 average", {{"name", "ccea"}, {"samples", 1000}}},
      {"ccea n=10 k=5 s=1000 historical", {{"name", "ccea"}, {"samples", 1000}, {"fitness", "historical"}}},
      {"wave_grid 16x8", {{"name", "wave_grid"}}},
      {"cmaes", {{"name", "cmaes"}}},
  };
  for (const auto name : optim::kNloptAlgorithmNames) {
    cases.push_back({"nlopt " + std::string(name) + " s=50", {{"name", "nlopt"}, {"nlopt_algorithm", name}}});
  }
  json rows = json::array();
  for (const auto& [label, algorithm] : cases) {
    const int dimension = algorithm["name"] == "wave_grid" ? 2 : 96;
    rows.push_back(MeasureOne(label, algorithm, dimension, seconds_per_evaluation, generations));
  }
  return {
      {"seconds_per_evaluation", seconds_per_evaluation}, {"generations", generations}, {"algorithms", rows}};
}

}  // namespace tensegrity::bench
