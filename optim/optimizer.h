// The ask/tell optimiser interface of DESIGN.md §8-§9: every algorithm maximises a score over genomes in
// the box [0,1]^d, hands out one batch per generation, takes the scores back, and saves its complete
// state (RNG included) as JSON from which Load() rebuilds an optimiser that continues bit for bit.
//
// Typical use (see also RunGenerations in optim/driver.h):
//   auto optimizer = MakeOptimizer(config, 96, seed);          // or Load(saved_state)
//   while (!optimizer->Done(budget)) {
//     std::vector<Genome> batch = optimizer->Ask();
//     optimizer->Tell(scores_of(batch));                       // same order as batch
//     store(optimizer->Save());                                // a checkpoint
//   }
#pragma once

#include <cmath>
#include <cstdint>
#include <memory>
#include <nlohmann/json.hpp>
#include <optional>
#include <span>
#include <vector>

#include "optim/config.h"
#include "optim/error.h"

namespace optim {

// A normalised genome: every gene in [0, 1]. Its meaning (a policy) belongs to the caller.
using Genome = std::vector<double>;

// The best genome ever told and its score. Before any Tell, `genome` is empty, `score` is -infinity and
// `generation` is -1. Ties keep the earliest.
struct Best {
  Genome genome;
  double score = -HUGE_VAL;
  // The generation in which it was evaluated.
  int64_t generation = -1;
};

// The version of the Save() format; Load() rejects others.
inline constexpr int kStateSchemaVersion = 1;

// An optimiser with ask/tell steps and a value-like, fully serialisable state. Scores are maximised; a
// NaN score ranks as -infinity. Thread safety: none (one caller thread; the nlopt algorithm uses a worker
// thread of its own internally).
class Optimizer {
 public:
  virtual ~Optimizer();
  Optimizer(const Optimizer&) = delete;
  Optimizer& operator=(const Optimizer&) = delete;

  // The batch of genomes to evaluate in the current generation. Calling Ask again before Tell returns
  // the same batch (Ask does not change the state). Empty only when exhausted() or failure().
  virtual std::vector<Genome> Ask() = 0;
  // Takes the scores of the current batch, in Ask()'s order, and advances. Precondition:
  // scores.size() == Ask().size().
  virtual void Tell(std::span<const double> scores) = 0;
  // The complete state: {"schema_version", "algorithm" (ToJson of the config), "dimension", "seed",
  // "generation", "evaluations", "best": {"genome", "score", "generation"}, "state": {...}}. Scores that
  // are not finite are stored as the strings "inf", "-inf", "nan". Valid at any point, also between Ask
  // and Tell and (nlopt) inside a generation. Its size is bounded by the configuration, except for nlopt,
  // whose state is every evaluation so far (dimension + 1 numbers each).
  virtual nlohmann::json Save() const = 0;
  // A view of the current population(s) for people (GET /v1/jobs/{id}/population):
  // {"algorithm", "generation", "populations": [{"name", "members": [{"genome", "fitness_m",
  // "history_length"}]}], ...algorithm-specific extras}. fitness_m is null until a member has a score.
  virtual nlohmann::json population() const = 0;

  // The position within the current generation of Ask()'s first genome, for the evaluation seeds (0 for
  // every algorithm that asks a whole generation at once; NLopt asks one point at a time).
  virtual int64_t batch_offset() const { return 0; }
  // Whether the algorithm has nothing more to ask (handcoded: the grid is done).
  virtual bool exhausted() const { return false; }
  // Why the optimiser cannot go on (nlopt: a replayed point mismatched, or NLopt failed), if it cannot.
  virtual std::optional<Error> failure() const { return std::nullopt; }

  // Whether a run should stop: the budget is spent (generation() >= generations or evaluations() >=
  // evaluations), or exhausted(), or failure().
  bool Done(const Budget& budget) const;

  // The best genome and score ever told.
  const Best& best() const { return best_; }
  // Generations completed (for nlopt: evaluations / samples).
  int64_t generation() const { return generation_; }
  // Scores told so far (one per candidate, whatever `repeats` is).
  int64_t evaluations() const { return evaluations_; }
  // The configuration, dimension and seed the optimiser was made with.
  const AlgorithmConfig& config() const { return config_; }
  int dimension() const { return dimension_; }
  uint64_t seed() const { return seed_; }

 protected:
  Optimizer(AlgorithmConfig config, int dimension, uint64_t seed);

  // Counts `scores` as evaluations of `genomes` and updates best() (strictly better replaces).
  void RecordScores(std::span<const Genome> genomes, std::span<const double> scores);
  // The envelope of Save() around an algorithm's own `state`.
  nlohmann::json SaveEnvelope(nlohmann::json state) const;
  // Restores generation, evaluations and best from a Save() envelope. Throws std::exception on a
  // malformed envelope.
  void LoadProgress(const nlohmann::json& saved);

  AlgorithmConfig config_;
  int dimension_;
  uint64_t seed_;
  int64_t generation_ = 0;
  int64_t evaluations_ = 0;
  Best best_;
};

// Makes a fresh optimiser for genomes of `dimension` genes, seeded with `seed` (the job seed). Errors:
// a dimension outside [1, kMaxDimension] (field "dimension"), one that does not match
// RequiredDimension(config) (field "algorithm.agents" or "algorithm.grid"), or a state that would exceed
// kMaxGenesInFlight ("algorithm.population" / "algorithm.samples"), or for cmaes and nlopt a dimension
// above kMaxMatrixDimension ("dimension").
Result<std::unique_ptr<Optimizer>> MakeOptimizer(const AlgorithmConfig& config, int dimension, uint64_t seed);

// Rebuilds an optimiser from Save()'s JSON (also after a dump/parse round trip); it continues exactly as
// the saved one would have. Errors: "invalid_state" for a malformed or inconsistent state (field
// "schema_version", "state", "generation", "evaluations", "best", "state.records[i].x", ...; the message
// says what is wrong), "invalid_field" for a bad "algorithm" block or dimension, and for nlopt
// "replay_mismatch" when a recorded point differs from the one NLopt proposes on replay (field
// "state.records[i].x", i the first mismatching record).
Result<std::unique_ptr<Optimizer>> Load(const nlohmann::json& saved);

}  // namespace optim
