#include "optim/optimizer.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <string>

#include "base/demand.h"
#include "optim/algorithms.h"
#include "optim/json_util.h"
#include "optim/registry.h"
#include "optim/rng.h"

namespace optim {

void to_json(nlohmann::json& j, const Problem& problem) {
  j = nlohmann::json{{"noisy", problem.noisy},
                     {"periodic_genes", problem.periodic_genes},
                     {"objective", ObjectiveFields().Write(problem.objective)}};
}

Result<Problem> ProblemFromJson(const nlohmann::json& j) {
  Problem problem;
  if (!j.is_object()) return InvalidState("problem", "problem must be an object");
  if (j.contains("noisy")) {
    if (!j["noisy"].is_boolean()) return InvalidState("problem.noisy", "must be a boolean");
    problem.noisy = j["noisy"].get<bool>();
  }
  if (j.contains("periodic_genes")) {
    const nlohmann::json& genes = j["periodic_genes"];
    if (!genes.is_array()) return InvalidState("problem.periodic_genes", "must be an array");
    for (size_t i = 0; i < genes.size(); ++i) {
      // Typed before it is read: a float or a huge integer converted to an int is undefined behaviour.
      if (!genes[i].is_number_integer() || genes[i].get<int64_t>() < 0 ||
          genes[i].get<int64_t>() > kMaxGenesInFlight) {
        return InvalidState("problem.periodic_genes[" + std::to_string(i) + "]", "must be a gene index");
      }
      problem.periodic_genes.push_back(static_cast<int>(genes[i].get<int64_t>()));
    }
  }
  if (j.contains("objective")) {
    base::FieldErrors errors;
    problem.objective = ObjectiveFields().Read(j["objective"], "problem.objective", errors);
    if (!errors.empty()) return InvalidState(errors.front().field, errors.front().message);
  }
  return problem;
}

namespace {

// The re-evaluation stream of candidate `index` of generation `generation` (a domain of its own).
constexpr uint64_t kReevaluationStreamDomain = 7;

nlohmann::json BestToJson(const Best& best) {
  return nlohmann::json{{"genome", best.genome},
                        {"score", internal::ScoreToJson(best.score)},
                        {"generation", best.generation},
                        {"index", best.index},
                        {"training_score", internal::ScoreToJson(best.training_score)},
                        {"reevaluation_seeds", best.reevaluation_seeds},
                        {"reevaluation_sd", best.reevaluation_sd}};
}

// The best saved at `field` ("best", "reported_best"); an invalid_state Error naming the bad key.
Result<Best> BestFromJson(const nlohmann::json& j, int dimension, const std::string& field) {
  Best best;
  BASE_TRY(score, internal::ScoreFromJson(j.at("score"), field + ".score"));
  best.score = *score;
  best.generation = j.at("generation").get<int64_t>();
  best.index = j.value("index", int64_t{-1});
  const auto& genome = j.at("genome");
  if (!genome.empty()) {
    BASE_TRY(genes, internal::GenesFromJson(genome, static_cast<size_t>(dimension), field + ".genome"));
    best.genome = std::move(genes).value();
  }
  best.training_score = best.score;
  if (j.contains("training_score")) {
    BASE_TRY(training, internal::ScoreFromJson(j["training_score"], field + ".training_score"));
    best.training_score = *training;
  }
  best.reevaluation_seeds = j.value("reevaluation_seeds", int64_t{0});
  best.reevaluation_sd = j.value("reevaluation_sd", 0.0);
  return best;
}

}  // namespace

Optimizer::Optimizer(AlgorithmConfig config, int dimension, uint64_t seed, Problem problem)
    : config_(std::move(config)), dimension_(dimension), seed_(seed), problem_(std::move(problem)) {
  periodic_mask_.assign(static_cast<size_t>(dimension_), 0);
  for (int gene : problem_.periodic_genes) {
    BASE_DEMAND(gene >= 0 && gene < dimension_);
    periodic_mask_[static_cast<size_t>(gene)] = 1;
  }
}

Optimizer::~Optimizer() = default;

bool Optimizer::Done(const Budget& budget) const {
  if (BudgetSpent(budget, generation(), evaluations_, repeats())) return true;
  return exhausted() || failure().has_value();
}

int64_t Optimizer::CandidatesLeft(const Budget& budget) const {
  return optim::CandidatesLeft(budget, evaluations_, repeats());
}

void Optimizer::RecordScores(std::span<const Genome> genomes, std::span<const double> scores) {
  BASE_DEMAND(scores.size() <= genomes.size());
  const bool reevaluate = problem_.noisy && config_.reeval > 0;
  for (size_t i = 0; i < scores.size(); ++i) {
    const double score = internal::SanitizeScore(scores[i]);
    if (score > best_.score) {
      const int64_t index = batch_offset() + static_cast<int64_t>(i);
      best_ = Best{genomes[i], score, generation_, index, score, 0, 0.0};
      // A new luckiest draw: re-evaluate it before it may be reported (the last one of this Tell).
      if (reevaluate) {
        pending_ = ReevaluationRequest{
            genomes[i], DerivedSeed(kReevaluationStreamDomain, static_cast<uint64_t>(generation_),
                                    static_cast<uint64_t>(index))};
      }
    }
  }
  candidates_ += static_cast<int64_t>(scores.size());
  evaluations_ += static_cast<int64_t>(scores.size()) * repeats();
}

void Optimizer::TellReevaluation(double mean_m, double sd_m) {
  BASE_DEMAND(pending_.has_value());
  const double mean = internal::SanitizeScore(mean_m);
  const double sd = std::isfinite(sd_m) ? sd_m : 0.0;
  reevaluations_ += config_.reeval;
  // The candidate is best_ as told (a later Tell cannot come before this call).
  if (mean > reported_.score) {
    reported_ = Best{pending_->genome, mean, best_.generation, best_.index, best_.score, config_.reeval, sd};
  }
  pending_.reset();
}

Genome Optimizer::IntoBox(std::span<const double> genome) const {
  Genome out(genome.begin(), genome.end());
  for (size_t i = 0; i < out.size(); ++i) {
    out[i] = periodic_mask_[i] ? internal::WrapUnit(out[i]) : std::clamp(out[i], 0.0, 1.0);
  }
  return out;
}

nlohmann::json Optimizer::SaveEnvelope(nlohmann::json state) const {
  return nlohmann::json{{"schema_version", kStateSchemaVersion},
                        {"algorithm", ToJson(config_)},
                        {"dimension", dimension_},
                        {"seed", seed_},
                        {"problem", problem_},
                        {"generation", generation_},
                        {"evaluations", evaluations_},
                        {"candidates", candidates_},
                        {"reevaluations", reevaluations_},
                        {"best",
                         {{"genome", best_.genome},
                          {"score", internal::ScoreToJson(best_.score)},
                          {"generation", best_.generation}}},
                        {"reported_best", BestToJson(reported_)},
                        {"pending_reevaluation",
                         pending_ ? nlohmann::json{{"genome", pending_->genome}, {"stream", pending_->stream}}
                                  : nlohmann::json(nullptr)},
                        {"state", std::move(state)}};
}

Status Optimizer::LoadProgress(const nlohmann::json& saved) {
  generation_ = saved.at("generation").get<int64_t>();
  evaluations_ = saved.at("evaluations").get<int64_t>();
  // States saved before episodes were counted hold candidates in "evaluations".
  if (!saved.contains("candidates")) {
    candidates_ = evaluations_;
    evaluations_ = candidates_ * repeats();
  } else {
    candidates_ = saved["candidates"].get<int64_t>();
  }
  if (generation_ < 0) return InvalidState("generation", "negative generation, evaluations or candidates");
  if (evaluations_ < 0) return InvalidState("evaluations", "negative generation, evaluations or candidates");
  if (candidates_ < 0) return InvalidState("candidates", "negative generation, evaluations or candidates");
  if (evaluations_ != candidates_ * repeats()) {
    return InvalidState("evaluations", "evaluations must be candidates x repeats");
  }
  BASE_TRY(best, BestFromJson(saved.at("best"), dimension_, "best"));
  best_ = std::move(best).value();
  return LoadReevaluationProgress(saved);
}

Status Optimizer::CheckCandidateCount(int64_t per_generation) const {
  if (candidates_ < generation_ || candidates_ > generation_ * per_generation) {
    return InvalidState("candidates", "candidates must be between generation and generation x " +
                                          std::to_string(per_generation));
  }
  return base::Done{};
}

Status Optimizer::LoadReevaluationProgress(const nlohmann::json& saved) {
  reevaluations_ = saved.value("reevaluations", int64_t{0});
  if (reevaluations_ < 0) return InvalidState("reevaluations", "negative reevaluations");
  reported_ = Best{};
  if (saved.contains("reported_best")) {
    BASE_TRY(reported, BestFromJson(saved["reported_best"], dimension_, "reported_best"));
    reported_ = std::move(reported).value();
  }
  pending_.reset();
  if (saved.contains("pending_reevaluation") && !saved["pending_reevaluation"].is_null()) {
    const auto& pending = saved["pending_reevaluation"];
    BASE_TRY(genome, internal::GenesFromJson(pending.at("genome"), static_cast<size_t>(dimension_),
                                             "pending_reevaluation.genome"));
    pending_ = ReevaluationRequest{std::move(genome).value(), pending.at("stream").get<uint64_t>()};
  }
  return base::Done{};
}

namespace {

// Checks the dimension against the limits, the configuration's required dimension and the algorithm's
// own limits.
std::optional<Error> CheckDimension(const Algorithm& algorithm, const AlgorithmConfig& config,
                                    int dimension) {
  if (dimension < 1 || dimension > kMaxDimension) {
    return InvalidField("dimension", "must be in [1, " + std::to_string(kMaxDimension) + "], got " +
                                         std::to_string(dimension));
  }
  if (auto required = algorithm.required_dimension(config); required && required->genes != dimension) {
    return InvalidField(required->field, "the genome has " + std::to_string(dimension) + " genes but " +
                                             config.name + " needs " + std::to_string(required->genes));
  }
  return algorithm.CheckDimension(config, dimension);
}

}  // namespace

// Checks the periodic genes against the dimension.
std::optional<Error> CheckProblem(const Problem& problem, int dimension) {
  if (problem.objective.repeats < 1 || problem.objective.repeats > kMaxRepeats) {
    return InvalidField("objective.repeats", "must be in [1, " + std::to_string(kMaxRepeats) + "]");
  }
  for (size_t i = 0; i < problem.periodic_genes.size(); ++i) {
    const int gene = problem.periodic_genes[i];
    if (gene < 0 || gene >= dimension || (i > 0 && gene <= problem.periodic_genes[i - 1])) {
      return InvalidField("problem.periodic_genes", "must be distinct, increasing gene indices in [0, " +
                                                        std::to_string(dimension) + ")");
    }
  }
  return std::nullopt;
}

Result<std::unique_ptr<Optimizer>> MakeOptimizer(const AlgorithmConfig& config, int dimension, uint64_t seed,
                                                 const Problem& problem) {
  const Algorithm* algorithm = FindAlgorithm(config.name);
  if (algorithm == nullptr || !config.params.has_value()) {
    return InvalidField("algorithm.name", "is not a configuration made by AlgorithmFromJson");
  }
  if (auto error = CheckDimension(*algorithm, config, dimension)) return *error;
  if (auto error = CheckProblem(problem, dimension)) return *error;
  return algorithm->Make(config, dimension, seed, problem);
}

Result<std::unique_ptr<Optimizer>> Load(const nlohmann::json& saved,
                                        std::span<const EvaluationRecord> evaluations) {
  // The one boundary for nlohmann::json's own exceptions: `.at()` of a missing key and `.get<>()` of a
  // value of the wrong type, anywhere in the envelope or an algorithm's state, become an invalid_state
  // Error here. Every check of optim's own returns its Error, with the offending key, instead.
  try {
    // The envelope: version, configuration, dimension, seed.
    if (!saved.is_object()) return InvalidState("", "a saved state must be a JSON object");
    if (!saved.contains("schema_version") || saved["schema_version"] != kStateSchemaVersion) {
      return InvalidState("schema_version", "unsupported schema_version (expected " +
                                                std::to_string(kStateSchemaVersion) + ")");
    }
    if (!saved.contains("algorithm")) return InvalidState("algorithm", "missing");
    // A state saved by an earlier version names its algorithm as that version did, and may hold the
    // objective's repeats in its algorithm block.
    nlohmann::json algorithm_json = saved["algorithm"];
    nlohmann::json problem_json = saved.contains("problem") ? saved["problem"] : nlohmann::json::object();
    UpgradeStoredAlgorithm(algorithm_json, problem_json);
    auto config = AlgorithmFromJson(algorithm_json, "algorithm");
    if (!config.ok()) return config.error();
    // Typed before they are read: a float converted to an integer is undefined behaviour.
    const nlohmann::json& dimension_json = saved.at("dimension");
    if (!dimension_json.is_number_integer() || dimension_json.get<int64_t>() < 1 ||
        dimension_json.get<int64_t>() > kMaxGenesInFlight) {
      return InvalidState("dimension", "must be a positive integer");
    }
    const nlohmann::json& seed_json = saved.at("seed");
    if (!seed_json.is_number_unsigned() &&
        !(seed_json.is_number_integer() && seed_json.get<int64_t>() >= 0)) {
      return InvalidState("seed", "must be a non-negative integer");
    }
    const int dimension = static_cast<int>(dimension_json.get<int64_t>());
    const uint64_t seed = seed_json.get<uint64_t>();
    const Algorithm& algorithm = AlgorithmOf(*config);
    if (auto error = CheckDimension(algorithm, *config, dimension)) return *error;
    BASE_TRY(problem, ProblemFromJson(problem_json));
    if (auto error = CheckProblem(*problem, dimension)) return *error;
    if (!saved.contains("state") || !saved["state"].is_object()) return InvalidState("state", "missing");

    // The algorithm's own state.
    return algorithm.Load(*config, dimension, seed, *problem, saved, evaluations);
  } catch (const nlohmann::json::exception& e) {
    return InvalidState("state", std::string("malformed saved state: ") + e.what());
  }
}

namespace internal {

void MutateGenes(std::span<double> genes, std::span<const char> periodic, double scale, double rate,
                 Rng& rng) {
  BASE_DEMAND(periodic.size() == genes.size());
  for (size_t i = 0; i < genes.size(); ++i) {
    if (rate >= 1.0 || rng.Uniform() < rate) {
      const double moved = genes[i] + rng.Uniform(-scale, scale);
      genes[i] = periodic[i] ? WrapUnit(moved) : std::clamp(moved, 0.0, 1.0);
    }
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

void PopulationPager::Add(std::string name, size_t size,
                          const std::function<nlohmann::json(size_t)>& member) {
  nlohmann::json members = nlohmann::json::array();
  // This population's members at positions seen_+1 .. seen_+size; the page covers after+1 .. after+limit.
  const int64_t first = std::max<int64_t>(page_.after - seen_, 0);
  const int64_t room = page_.limit - std::max<int64_t>(seen_ + first - page_.after, 0);  // page places left
  const int64_t count = std::max<int64_t>(std::min(static_cast<int64_t>(size) - first, room), 0);
  for (int64_t i = first; i < first + count; ++i) members.push_back(member(static_cast<size_t>(i)));
  seen_ += static_cast<int64_t>(size);
  populations_.push_back({{"name", std::move(name)}, {"members", std::move(members)}});
}

nlohmann::json PopulationPager::Finish(nlohmann::json view) && {
  view["populations"] = std::move(populations_);
  view["members_total"] = seen_;
  return view;
}

}  // namespace internal
}  // namespace optim
