#include "optim/optimizer.h"

#include <algorithm>
#include <exception>
#include <string>

#include "optim/algorithms.h"
#include "optim/json_util.h"

namespace optim {

Optimizer::Optimizer(AlgorithmConfig config, int dimension, uint64_t seed)
    : config_(std::move(config)), dimension_(dimension), seed_(seed) {}

Optimizer::~Optimizer() = default;

bool Optimizer::Done(const Budget& budget) const {
  if (budget.generations && generation() >= *budget.generations) return true;
  if (budget.evaluations && evaluations() >= *budget.evaluations) return true;
  return exhausted() || failure().has_value();
}

void Optimizer::RecordScores(std::span<const Genome> genomes, std::span<const double> scores) {
  OPTIM_DEMAND(genomes.size() == scores.size());
  for (size_t i = 0; i < scores.size(); ++i) {
    const double score = internal::SanitizeScore(scores[i]);
    if (score > best_.score) {
      best_.score = score;
      best_.genome = genomes[i];
      best_.generation = generation_;
    }
  }
  evaluations_ += static_cast<int64_t>(scores.size());
}

nlohmann::json Optimizer::SaveEnvelope(nlohmann::json state) const {
  return nlohmann::json{{"schema_version", kStateSchemaVersion},
                        {"algorithm", ToJson(config_)},
                        {"dimension", dimension_},
                        {"seed", seed_},
                        {"generation", generation_},
                        {"evaluations", evaluations_},
                        {"best",
                         {{"genome", best_.genome},
                          {"score", internal::ScoreToJson(best_.score)},
                          {"generation", best_.generation}}},
                        {"state", std::move(state)}};
}

void Optimizer::LoadProgress(const nlohmann::json& saved) {
  generation_ = saved.at("generation").get<int64_t>();
  evaluations_ = saved.at("evaluations").get<int64_t>();
  if (generation_ < 0 || evaluations_ < 0) throw std::invalid_argument("negative generation or evaluations");
  const auto& best = saved.at("best");
  best_.score = internal::ScoreFromJson(best.at("score"));
  best_.generation = best.at("generation").get<int64_t>();
  const auto& genome = best.at("genome");
  best_.genome = genome.empty() ? Genome{} : internal::GenesFromJson(genome, static_cast<size_t>(dimension_));
}

namespace {

// Checks the dimension against the configuration and the limits.
std::optional<Error> CheckDimension(const AlgorithmConfig& config, int dimension) {
  if (dimension < 1 || dimension > kMaxDimension) {
    return InvalidField("dimension", "must be in [1, " + std::to_string(kMaxDimension) + "], got " +
                                         std::to_string(dimension));
  }
  if (auto required = RequiredDimension(config); required && *required != dimension) {
    const std::string field = config.name == "ccea" ? "algorithm.agents" : "algorithm.grid";
    return InvalidField(field, "the genome has " + std::to_string(dimension) + " genes but " + config.name +
                                   " needs " + std::to_string(*required));
  }
  const int64_t d = dimension;
  if (config.name == "centralized" && config.population * d > kMaxGenesInFlight) {
    return InvalidField("algorithm.population",
                        "population x dimension exceeds " + std::to_string(kMaxGenesInFlight) + " genes");
  }
  if ((config.name == "random" || config.name == "ccea") && config.samples * d > kMaxGenesInFlight) {
    return InvalidField("algorithm.samples",
                        "samples x dimension exceeds " + std::to_string(kMaxGenesInFlight) + " genes");
  }
  if (config.name == "ccea" && static_cast<int64_t>(config.population) * d > kMaxGenesInFlight) {
    return InvalidField("algorithm.population",
                        "population x dimension exceeds " + std::to_string(kMaxGenesInFlight) + " genes");
  }
  if ((config.name == "cmaes" || config.name == "nlopt") && dimension > kMaxMatrixDimension) {
    return InvalidField("dimension",
                        config.name + " supports at most " + std::to_string(kMaxMatrixDimension) + " genes");
  }
  if (config.name == "cmaes") {
    if (config.population * d > kMaxGenesInFlight) {
      return InvalidField("algorithm.population",
                          "population x dimension exceeds " + std::to_string(kMaxGenesInFlight) + " genes");
    }
  }
  return std::nullopt;
}

}  // namespace

Result<std::unique_ptr<Optimizer>> MakeOptimizer(const AlgorithmConfig& config, int dimension,
                                                 uint64_t seed) {
  if (auto error = CheckDimension(config, dimension)) return *error;
  const std::string& name = config.name;
  if (name == "random") return internal::MakeRandomSearch(config, dimension, seed);
  if (name == "centralized") return internal::MakeCentralized(config, dimension, seed);
  if (name == "ccea") return internal::MakeCcea(config, dimension, seed);
  if (name == "handcoded") return internal::MakeHandcoded(config, dimension, seed);
  if (name == "nlopt") return internal::MakeNlopt(config, dimension, seed);
  if (name == "cmaes") return internal::MakeCmaes(config, dimension, seed);
  return InvalidField("algorithm.name", "unknown algorithm '" + name + "'");
}

Result<std::unique_ptr<Optimizer>> Load(const nlohmann::json& saved) {
  try {
    // The envelope: version, configuration, dimension, seed.
    if (!saved.is_object()) return InvalidState("", "a saved state must be a JSON object");
    if (!saved.contains("schema_version") || saved["schema_version"] != kStateSchemaVersion) {
      return InvalidState("schema_version", "unsupported schema_version (expected " +
                                                std::to_string(kStateSchemaVersion) + ")");
    }
    if (!saved.contains("algorithm")) return InvalidState("algorithm", "missing");
    auto config = AlgorithmFromJson(saved["algorithm"], "algorithm");
    if (!config.ok()) return config.error();
    const int dimension = saved.at("dimension").get<int>();
    const uint64_t seed = saved.at("seed").get<uint64_t>();
    if (auto error = CheckDimension(*config, dimension)) return *error;
    if (!saved.contains("state") || !saved["state"].is_object()) return InvalidState("state", "missing");

    // The algorithm's own state.
    const std::string& name = config->name;
    if (name == "random") return internal::LoadRandomSearch(*config, dimension, seed, saved);
    if (name == "centralized") return internal::LoadCentralized(*config, dimension, seed, saved);
    if (name == "ccea") return internal::LoadCcea(*config, dimension, seed, saved);
    if (name == "handcoded") return internal::LoadHandcoded(*config, dimension, seed, saved);
    if (name == "nlopt") return internal::LoadNlopt(*config, dimension, seed, saved);
    if (name == "cmaes") return internal::LoadCmaes(*config, dimension, seed, saved);
    return InvalidField("algorithm.name", "unknown algorithm '" + name + "'");
  } catch (const std::exception& e) {
    return InvalidState("state", std::string("malformed saved state: ") + e.what());
  }
}

namespace internal {

void MutateGenes(std::span<double> genes, double scale, double rate, Rng& rng) {
  for (double& gene : genes) {
    if (rate >= 1.0 || rng.Uniform() < rate) gene = std::clamp(gene + rng.Uniform(-scale, scale), 0.0, 1.0);
  }
}

std::vector<int> RankDescending(std::span<const double> scores) {
  std::vector<int> order(scores.size());
  for (size_t i = 0; i < order.size(); ++i) order[i] = static_cast<int>(i);
  std::stable_sort(order.begin(), order.end(),
                   [&](int a, int b) { return SanitizeScore(scores[a]) > SanitizeScore(scores[b]); });
  return order;
}

Genome UniformGenome(int dimension, Rng& rng) {
  Genome genome(static_cast<size_t>(dimension));
  for (double& gene : genome) gene = rng.Uniform();
  return genome;
}

nlohmann::json MemberView(std::span<const double> genome, double fitness, int64_t history_length) {
  return nlohmann::json{{"genome", std::vector<double>(genome.begin(), genome.end())},
                        {"fitness_m", ScoreForDisplay(fitness)},
                        {"history_length", history_length}};
}

}  // namespace internal
}  // namespace optim
