// The ask/tell optimiser interface of DESIGN.md §8-§9: every algorithm maximises a score over genomes in
// the box [0,1]^d, hands out one batch per generation, takes the scores back, and saves its complete
// state (RNG included) as JSON from which Load() rebuilds an optimiser that continues bit for bit.
//
// Typical use (see also RunGeneration in optim/driver.h):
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

#include "base/history.h"
#include "optim/config.h"
#include "optim/error.h"

namespace optim {

// A normalised genome: every gene in [0, 1]. Its meaning (a policy) belongs to the caller.
using Genome = std::vector<double>;

// One evaluated candidate (base/history.h): what an optimiser that replays (nlopt) is given back on Load.
using base::EvaluationRecord;

// What an optimiser knows of its objective besides the box, given by the caller (the daemon derives it
// from the job's condition and the genome layout) and saved with the state.
struct Problem {
  // Whether two evaluations of one genome can differ (actuation noise or start jitter). Then centralized
  // re-evaluates its survivors (averaging their scores) and the reported best is ranked by its
  // re-evaluated mean (see Optimizer::pending_reevaluation); otherwise repeats would be bit-identical.
  bool noisy = false;
  // Genes that wrap around (a phase): 0 and 1 are the same point, so mutation and sampling take them
  // mod 1 instead of clipping them to [0, 1]. Sorted, distinct, each in [0, dimension).
  std::vector<int> periodic_genes;
  // The job's `objective` block: episodes per candidate and how they are seeded (optim/config.h).
  ObjectiveSpec objective;
};

// {"noisy", "periodic_genes", "objective"}.
void to_json(nlohmann::json& j, const Problem& problem);
// The inverse of to_json: missing keys keep the defaults; a malformed block is an invalid_state Error on
// "problem" or the offending key ("problem.periodic_genes", "problem.objective.repeats").
Result<Problem> ProblemFromJson(const nlohmann::json& j);

// The best genome and its score. Before any Tell, `genome` is empty, `score` is -infinity and
// `generation` is -1. Ties keep the earliest.
struct Best {
  Genome genome;
  // The score it is ranked by: the score told (one episode, or the mean of `repeats`), or for the
  // reported best of a noisy problem the mean of its re-evaluations.
  double score = -HUGE_VAL;
  // The generation in which it was evaluated, and its index among the candidates of that generation (so
  // that its first episode was seeded CandidateEpisodeSeed(objective, job seed, generation, index, 0)).
  int64_t generation = -1;
  int64_t index = -1;
  // The score told during the run (equal to `score` when it was not re-evaluated).
  double training_score = -HUGE_VAL;
  // The re-evaluation behind `score`: its number of episodes (0 when not re-evaluated) and their sample
  // standard deviation.
  int64_t reevaluation_seeds = 0;
  double reevaluation_sd = 0.0;
};

// A genome to re-evaluate before it may be reported (noisy problems): `reeval` episodes seeded
// ReevaluationSeed(job seed, stream, i), i = 0..reeval-1.
struct ReevaluationRequest {
  Genome genome;
  uint64_t stream = 0;
};

// The version of the Save() format; Load() rejects others.
inline constexpr int kStateSchemaVersion = 1;

// An optimiser with ask/tell steps and a value-like, fully serialisable state. Scores are maximised; a
// NaN score ranks as -infinity. Thread safety: none (one caller thread; the nlopt algorithm uses a worker
// thread of its own internally).
// One page of a population view: the members at positions after+1 .. after+limit when the members of
// every population are counted from 1 in order, first population first.
struct MemberPage {
  int64_t after = 0;
  int64_t limit = INT64_MAX;
};

class Optimizer {
 public:
  virtual ~Optimizer();
  Optimizer(const Optimizer&) = delete;
  Optimizer& operator=(const Optimizer&) = delete;

  // The batch of genomes to evaluate in the current generation. Calling Ask again before Tell returns
  // the same batch (Ask does not change the state). Empty only when exhausted() or failure().
  virtual std::vector<Genome> Ask() = 0;
  // Takes the scores of the current batch, in Ask()'s order, and advances. The scores may cover only a
  // prefix of the batch (the last, truncated generation of an evaluations budget, see CandidatesLeft):
  // the candidates past it count as never evaluated (centralized and ccea: their members keep their
  // previous fitness; cmaes: the distribution is not updated; wave_grid: the grid goes on from the first
  // point not told). Precondition: 1 <= scores.size() <= Ask().size().
  virtual void Tell(std::span<const double> scores) = 0;
  // The complete state: {"schema_version", "algorithm" (ToJson of the config), "dimension", "seed",
  // "problem", "generation", "evaluations", "candidates", "reevaluations", "best": {"genome", "score",
  // "generation"}, "reported_best" (the same plus "training_score", "reevaluation_seeds",
  // "reevaluation_sd"), "pending_reevaluation" (null or {"genome", "stream"}), "state": {...}}. Scores that
  // are not finite are stored as the strings "inf", "-inf", "nan". Valid at any point, also between Ask
  // and Tell and (nlopt) inside a generation. Its size is bounded by the configuration: an optimiser that
  // replays its evaluations (replays_evaluations(), nlopt) does not hold them in it; its caller keeps them
  // (the driver reports them per generation, the store's evaluations table holds them) and gives them
  // back to Load.
  virtual nlohmann::json Save() const = 0;
  // A view of the current population(s) for people (GET /v1/jobs/{id}/population):
  // {"algorithm", "generation", "members_total", "populations": [{"name", "members": [{"genome",
  // "fitness_m", "history_length"}]}], ...algorithm-specific extras}. fitness_m is null until a member has
  // a score. Only the members on `page` are made (each population is listed, with the part of its
  // members the page covers), so that a view of a large population costs what its page costs.
  virtual nlohmann::json population(MemberPage page = {}) const = 0;

  // The position within the current generation of Ask()'s first genome, for the evaluation seeds (0 for
  // every algorithm that asks a whole generation at once; NLopt asks one point at a time).
  virtual int64_t batch_offset() const { return 0; }
  // Whether Load needs the evaluations told so far (nlopt: it rebuilds its state by replaying them, DESIGN.md
  // §9); GenerationOutcome::evaluations carries them generation by generation.
  virtual bool replays_evaluations() const { return false; }
  // Ends the current generation early: RunGeneration calls it when the budget (or exhaustion) cut the
  // generation short. An algorithm that advances in Tell (every one that asks a whole generation at once)
  // has nothing to do; nlopt starts its next generation with the next point, so that a job extended
  // after the cut numbers its generations on.
  virtual void CloseGeneration() {}
  // Whether the algorithm has nothing more to ask (wave_grid: the grid is done; handcoded: its one point
  // was told).
  virtual bool exhausted() const { return false; }
  // Why the optimiser cannot go on (nlopt: a replayed point mismatched, or NLopt failed), if it cannot.
  virtual std::optional<Error> failure() const { return std::nullopt; }

  // Whether a run should stop: the budget is spent (generation() >= generations, or not one more
  // candidate fits: CandidatesLeft(budget) == 0), or exhausted(), or failure().
  bool Done(const Budget& budget) const;
  // How many candidates of the next batch the budget allows: with an evaluations budget E,
  // (E - evaluations()) / repeats (rounded down), else unlimited (INT64_MAX). The driver evaluates only
  // that prefix of the batch and tells it, so that evaluations() never exceeds E.
  int64_t CandidatesLeft(const Budget& budget) const;

  // The best genome and score ever told (by its told score: under noise, its luckiest draw).
  const Best& best() const { return best_; }
  // The best to report. For a noisy problem with reeval > 0: every candidate that beat best() when told
  // was re-evaluated (pending_reevaluation), and this is the one with the highest re-evaluated mean
  // (ties keep the earliest); otherwise it is best().
  const Best& reported_best() const { return problem_.noisy && config_.reeval > 0 ? reported_ : best_; }
  // The candidate that beat best() in the last Tell and awaits its re-evaluation (noisy problems with
  // reeval > 0 only). Its stream is a hash of (generation, index of the candidate in its
  // generation). The driver evaluates it and calls TellReevaluation before the next Ask.
  const std::optional<ReevaluationRequest>& pending_reevaluation() const { return pending_; }
  // Takes the mean and sample standard deviation of the `reeval` re-evaluations of
  // pending_reevaluation() (optim::Reevaluate), counts them as reevaluations() and ranks the mean against
  // reported_best(). NaN ranks as -infinity. Precondition: pending_reevaluation().
  void TellReevaluation(double mean_m, double sd_m);
  // Generations completed (for nlopt: candidates / samples).
  int64_t generation() const { return generation_; }
  // Simulated episodes told so far: every candidate counts `repeats` times. Re-evaluations are not
  // included (see reevaluations()) and do not count against a budget.
  int64_t evaluations() const { return evaluations_; }
  // Candidates told so far (evaluations() / repeats).
  int64_t candidates() const { return candidates_; }
  // Episodes spent re-evaluating candidates for the reported best (pending_reevaluation).
  int64_t reevaluations() const { return reevaluations_; }
  // What the optimiser knows of its objective.
  const Problem& problem() const { return problem_; }
  // Episodes per candidate (the objective's repeats).
  int repeats() const { return problem_.objective.repeats; }
  // The configuration, dimension and seed the optimiser was made with.
  const AlgorithmConfig& config() const { return config_; }
  int dimension() const { return dimension_; }
  uint64_t seed() const { return seed_; }

 protected:
  Optimizer(AlgorithmConfig config, int dimension, uint64_t seed, Problem problem);

  // Counts `scores` as evaluations of the first scores.size() `genomes` (repeats each), updates best()
  // (strictly better replaces) and, for a noisy problem, asks for the re-evaluation of a new best.
  void RecordScores(std::span<const Genome> genomes, std::span<const double> scores);
  // Genes of `genome` into the box: periodic genes mod 1, the others clipped to [0, 1].
  Genome IntoBox(std::span<const double> genome) const;
  // Whether gene i is periodic (one entry per gene).
  const std::vector<char>& periodic_mask() const { return periodic_mask_; }
  // The envelope of Save() around an algorithm's own `state`.
  nlohmann::json SaveEnvelope(nlohmann::json state) const;
  // Restores generation, evaluations, candidates, best and the re-evaluation progress from a Save()
  // envelope (states saved before candidates and reevaluations existed get candidates = evaluations and
  // no re-evaluations). A malformed envelope is an invalid_state Error naming its key.
  Status LoadProgress(const nlohmann::json& saved);
  // An invalid_state Error on "candidates" unless generation() <= candidates() <= generation() x
  // per_generation (every generation told 1 to per_generation candidates).
  Status CheckCandidateCount(int64_t per_generation) const;
  // Restores only the re-evaluation progress (reported best, pending request, count); nlopt replays the
  // rest. A malformed value is an invalid_state Error naming its key.
  Status LoadReevaluationProgress(const nlohmann::json& saved);

  AlgorithmConfig config_;
  int dimension_;
  uint64_t seed_;
  int64_t generation_ = 0;
  int64_t evaluations_ = 0;
  int64_t candidates_ = 0;
  int64_t reevaluations_ = 0;
  Best best_;

 private:
  Problem problem_;
  std::vector<char> periodic_mask_;
  Best reported_;
  std::optional<ReevaluationRequest> pending_;
};

// Makes a fresh optimiser for genomes of `dimension` genes, seeded with `seed` (the job seed), for
// `problem` (default: deterministic, no periodic genes). Errors: a periodic gene outside
// [0, dimension) or out of order (field "problem.periodic_genes"),
// a dimension outside [1, kMaxDimension] (field "dimension"), one that does not match
// the algorithm's required_dimension (field "algorithm.agents", "algorithm.grid" or, for handcoded,
// "algorithm.name"), or a state that would
// exceed kMaxGenesInFlight ("algorithm.population" / "algorithm.samples"), or for cmaes and nlopt a dimension
// above kMaxMatrixDimension ("dimension").
Result<std::unique_ptr<Optimizer>> MakeOptimizer(const AlgorithmConfig& config, int dimension, uint64_t seed,
                                                 const Problem& problem = {});

// Rebuilds an optimiser from Save()'s JSON (also after a dump/parse round trip); it continues exactly as
// the saved one would have. A state saved by an earlier version whose algorithm was named as then (a
// `handcoded` grid search) loads under today's name (UpgradeStoredAlgorithm). `evaluations` are, for an
// optimiser that replays_evaluations() (nlopt), every candidate told before the save, in order (ignored by
// the others); a state saved before evaluations left the checkpoint holds them itself as "state.records"
// [{"x", "score"}], used when `evaluations` is empty. Errors: "invalid_state" for a malformed or inconsistent
// state (field "schema_version", "state", "generation", "evaluations" (also: fewer or more evaluations than
// the state counts), "best", "evaluations[i].genome", ...; the message says what is wrong), "invalid_field"
// for a bad "algorithm" block or dimension, and for nlopt "replay_mismatch" when a recorded point differs
// from the one NLopt proposes on replay (field "evaluations[i].genome", i the first mismatching evaluation).
// invalid_state names the most precise value it can ("state.members[3][5]", "state.rng", "best.genome");
// only a missing key or a value of the wrong type, which nlohmann::json reports by an exception caught
// here, is named "state" with nlohmann's message. Never throws.
Result<std::unique_ptr<Optimizer>> Load(const nlohmann::json& saved,
                                        std::span<const EvaluationRecord> evaluations = {});

}  // namespace optim
