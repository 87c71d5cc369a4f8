// Internal: the constructors and loaders of the algorithms behind MakeOptimizer and Load, and helpers
// they share. Arguments are validated by the callers (optimizer.cc).
#pragma once

#include <cstdint>
#include <memory>
#include <nlohmann/json.hpp>
#include <span>

#include "optim/config.h"
#include "optim/error.h"
#include "optim/optimizer.h"
#include "optim/rng.h"

namespace optim::internal {

// Domain constants of DerivedSeed, one per use (arbitrary distinct values).
inline constexpr uint64_t kRandomDomain = 1;
inline constexpr uint64_t kCentralizedDomain = 2;
inline constexpr uint64_t kCceaDomain = 3;
inline constexpr uint64_t kCmaesDomain = 4;
inline constexpr uint64_t kNloptSrandDomain = 5;
inline constexpr uint64_t kNloptStartDomain = 6;

std::unique_ptr<Optimizer> MakeRandomSearch(const AlgorithmConfig& config, int dimension, uint64_t seed,
                                            const Problem& problem);
std::unique_ptr<Optimizer> MakeCentralized(const AlgorithmConfig& config, int dimension, uint64_t seed,
                                           const Problem& problem);
std::unique_ptr<Optimizer> MakeCcea(const AlgorithmConfig& config, int dimension, uint64_t seed,
                                    const Problem& problem);
std::unique_ptr<Optimizer> MakeHandcoded(const AlgorithmConfig& config, int dimension, uint64_t seed,
                                         const Problem& problem);
std::unique_ptr<Optimizer> MakeNlopt(const AlgorithmConfig& config, int dimension, uint64_t seed,
                                     const Problem& problem);
std::unique_ptr<Optimizer> MakeCmaes(const AlgorithmConfig& config, int dimension, uint64_t seed,
                                     const Problem& problem);

// Each loader rebuilds its algorithm from a Save() JSON whose envelope (config, dimension, seed) was
// already checked. They throw std::exception on a malformed state (Load turns that into an Error) and
// return an Error for problems they name themselves.
Result<std::unique_ptr<Optimizer>> LoadRandomSearch(const AlgorithmConfig& config, int dimension,
                                                    uint64_t seed, const Problem& problem,
                                                    const nlohmann::json& saved);
Result<std::unique_ptr<Optimizer>> LoadCentralized(const AlgorithmConfig& config, int dimension,
                                                   uint64_t seed, const Problem& problem,
                                                   const nlohmann::json& saved);
Result<std::unique_ptr<Optimizer>> LoadCcea(const AlgorithmConfig& config, int dimension, uint64_t seed,
                                            const Problem& problem, const nlohmann::json& saved);
Result<std::unique_ptr<Optimizer>> LoadHandcoded(const AlgorithmConfig& config, int dimension, uint64_t seed,
                                                 const Problem& problem, const nlohmann::json& saved);
// nlopt replays `evaluations` (those told before the save, see optim::Load).
Result<std::unique_ptr<Optimizer>> LoadNlopt(const AlgorithmConfig& config, int dimension, uint64_t seed,
                                             const Problem& problem, const nlohmann::json& saved,
                                             std::span<const EvaluationRecord> evaluations);
Result<std::unique_ptr<Optimizer>> LoadCmaes(const AlgorithmConfig& config, int dimension, uint64_t seed,
                                             const Problem& problem, const nlohmann::json& saved);

// Mutates genes in place as DESIGN.md §8 defines for centralized and ccea: each gene, with probability
// `rate` (no draw when rate >= 1), gets uniform noise in [-scale, scale) and is clipped to [0, 1], or
// for a periodic gene (periodic[i] != 0, the phase) wrapped mod 1 into [0, 1). Precondition:
// periodic.size() == genes.size().
void MutateGenes(std::span<double> genes, std::span<const char> periodic, double scale, double rate,
                 Rng& rng);

// Indices 0..scores.size()-1 sorted by score, best (largest) first; NaN ranks as -infinity and ties keep
// index order (a stable sort).
std::vector<int> RankDescending(std::span<const double> scores);

// A uniform random genome of `dimension` genes in [0, 1).
Genome UniformGenome(int dimension, Rng& rng);

// A population view member: {"genome", "fitness_m", "history_length"}.
nlohmann::json MemberView(std::span<const double> genome, double fitness, int64_t history_length);

}  // namespace optim::internal
