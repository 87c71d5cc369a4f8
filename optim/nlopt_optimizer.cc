// `nlopt` (DESIGN.md §8-§9): any of the listed NLopt derivative-free algorithms, maximising over the box.
//
// NLopt has no ask/tell: nlopt::opt::optimize runs on a worker thread owned by the optimiser, seeded with
// nlopt_srand in that thread (NLopt's generator is thread-local), and its objective callback hands each
// point to Ask() and blocks until Tell() brings the score. Ask() returns a batch of one; a "generation"
// is a block of `samples` consecutive evaluations (for history and checkpoints).
//
// Save() is the configuration and the progress counters only (constant size): the evaluations (the genome
// Ask() handed out, x clipped to [0, 1], which NLopt's bounded algorithms already respect, and its score)
// are kept by the caller (the driver reports them per generation, the daemon stores them in its
// evaluations table) and given back to Load(), which replays them (DESIGN.md §9): a fresh NLopt run with
// the same seeds whose callback serves the recorded scores, checking that each proposed point, clipped,
// equals the recorded genome bit for bit; a mismatch (or a run that ends before the records do) makes
// Load() return a "replay_mismatch" Error naming the evaluation. Then the run continues with new points.
// States saved before this hold the evaluations themselves ("state.records", [{"x", "score"}]); Load()
// replays those when it is given none. NaN and infinite scores are passed to NLopt as the lowest /
// largest finite double.
//
// Runs and termination: run r (r = 0, 1, ...) starts at a uniform random point drawn from
// DerivedSeed(kNloptStartDomain, seed, r) (so that the deterministic local algorithms differ between job
// seeds; GN_DIRECT_L ignores it) after nlopt_srand(DerivedSeed(kNloptSrandDomain, seed, r)). When NLopt
// ends a run by itself (a stopping tolerance such as xtol_rel, or round-off), the optimiser starts the
// next run. Runs are a pure function of the seed and the scores, so replay reproduces them. GN_DIRECT_L is
// deterministic and ignores the start point, so when its run ends the optimiser is exhausted (a restart
// would repeat it point for point), and so is one whose run ends without asking any point. An NLopt error
// (invalid arguments, out of memory, failure) is reported by failure() ("optimizer_failed").
//
// Destroying the optimiser stops NLopt mid-run (the blocked callback throws nlopt::forced_stop, which
// NLopt's C++ wrapper turns into force_stop) and joins the worker thread.
#include <algorithm>
#include <condition_variable>
#include <limits>
#include <mutex>
#include <nlopt.hpp>
#include <stdexcept>
#include <thread>
#include <utility>

#include "base/demand.h"
#include "optim/algorithms.h"
#include "optim/json_util.h"
#include "optim/registry.h"

namespace optim::internal {
namespace {

// The NLopt algorithm behind each name of kNloptAlgorithmNames (same order), and whether it ignores its
// start point (deterministic: a restart would repeat its run point for point).
struct NloptVariant {
  nlopt::algorithm id;
  bool ignores_start;
};
constexpr NloptVariant kNloptVariants[] = {{nlopt::GN_CRS2_LM, false},    {nlopt::GN_ISRES, false},
                                           {nlopt::GN_ESCH, false},       {nlopt::LN_SBPLX, false},
                                           {nlopt::LN_NELDERMEAD, false}, {nlopt::LN_BOBYQA, false},
                                           {nlopt::LN_COBYLA, false},     {nlopt::GN_DIRECT_L, true}};
static_assert(std::size(kNloptVariants) == kNloptAlgorithmNames.size());

// The configuration of `nlopt`: one row for every NLopt algorithm, `nlopt_algorithm` picks it.
struct NloptConfig {
  size_t variant = 0;         // index into kNloptAlgorithmNames and kNloptVariants (GN_CRS2_LM)
  int samples = 50;           // consecutive evaluations forming one generation of history
  double xtol_rel = 1e-6;     // NLopt's relative x tolerance; 0 disables it
  double initial_step = 0.0;  // NLopt's initial step for the local algorithms; 0 keeps NLopt's default
  int population = 0;         // the population of GN_CRS2_LM, GN_ISRES and GN_ESCH; 0 for NLopt's default
};

const base::Fields<NloptConfig>& NloptFields() {
  static const auto* fields = [] {
    std::vector<std::pair<std::string, size_t>> variants;
    for (size_t i = 0; i < kNloptAlgorithmNames.size(); ++i)
      variants.emplace_back(kNloptAlgorithmNames[i], i);
    auto* f = new base::Fields<NloptConfig>("An NLopt derivative-free algorithm over the box.");
    f->Enum("nlopt_algorithm", &NloptConfig::variant, std::move(variants),
            "the NLopt algorithm (global GN_*, local LN_*)")
        .Integer(
            "samples", &NloptConfig::samples, 1, kMaxSamples, "",
            "consecutive evaluations (one point at a time) forming one generation of history and checkpoints")
        .Number("xtol_rel", &NloptConfig::xtol_rel, 0.0, 1.0, "",
                "NLopt's relative x tolerance; 0 disables it; a run that stops on it is restarted")
        .Number("initial_step", &NloptConfig::initial_step, 0.0, 1.0, "",
                "NLopt's initial step (every gene) for the local algorithms; 0 keeps NLopt's default")
        .Integer("population", &NloptConfig::population, 0, kMaxPopulation, "",
                 "the population of GN_CRS2_LM, GN_ISRES and GN_ESCH; 0 for NLopt's default");
    return f;
  }();
  return *fields;
}

// The value NLopt sees for a score: finite, NaN ranking worst.
double ForNlopt(double score) {
  if (std::isnan(score)) return std::numeric_limits<double>::lowest();
  return std::clamp(score, std::numeric_limits<double>::lowest(), std::numeric_limits<double>::max());
}

// One evaluation: the genome handed out (NLopt's point clipped to the box) and the score it got.
struct Record {
  Genome genome;
  double score = 0.0;
  int64_t generation = 0;  // its generation, 1-based; 0 when unknown (a state that held its records)
};

class NloptOptimizer final : public Optimizer {
 public:
  // A fresh run (no records) or the replay of `records`; starts the worker thread.
  NloptOptimizer(const AlgorithmConfig& config, int dimension, uint64_t seed, const Problem& problem,
                 std::vector<Record> records)
      : Optimizer(config, dimension, seed, problem),
        params_(config.Params<NloptConfig>()),
        records_(std::move(records)),
        replay_count_(records_.size()) {
    // Progress as the recorded run had it.
    // Generation boundaries as recorded: a record of a later generation closes the current one (a
    // generation cut short by the budget before an extension). Whether the last one was closed so is
    // the saved state's to say (LoadNlopt).
    for (const Record& record : records_) {
      if (record.generation > generation_ + 1) CloseGeneration();
      RecordScores(std::span<const Genome>(&record.genome, 1), std::span<const double>(&record.score, 1));
      AdvanceIfFull();
    }

    worker_ = std::thread([this] { WorkerMain(); });
  }

  ~NloptOptimizer() override {
    {
      std::lock_guard lock(mu_);
      shutdown_ = true;
    }
    cv_.notify_all();
    worker_.join();
  }

  std::vector<Genome> Ask() override {
    std::unique_lock lock(mu_);
    WaitSettled(lock);
    if (!pending_) return {};
    return {ClipToBox(*pending_)};
  }

  void Tell(std::span<const double> scores) override {
    Genome genome;
    {
      std::unique_lock lock(mu_);
      WaitSettled(lock);
      if (!pending_) {
        BASE_DEMAND(scores.empty());
        return;
      }
      BASE_DEMAND(scores.size() == 1);
      genome = ClipToBox(*pending_);
      records_.push_back({genome, scores[0]});
      pending_.reset();
      score_ = scores[0];
    }
    cv_.notify_all();
    RecordScores(std::span<const Genome>(&genome, 1), scores);
    AdvanceIfFull();
  }

  // A generation cut short (by the budget, or NLopt's own stop) is over: the next point starts the next
  // generation, so that an extended job numbers its generations on.
  void CloseGeneration() override {
    if (candidates_ == generation_start_) return;
    ++generation_;
    generation_start_ = candidates_;
  }

  // Restores the re-evaluation progress of a saved state (replay recomputes everything else).
  Status RestoreReevaluations(const nlohmann::json& saved) { return LoadReevaluationProgress(saved); }

  // The evaluations are replayed from the caller's records, not saved (see the file comment).
  nlohmann::json Save() const override { return SaveEnvelope(nlohmann::json::object()); }

  bool replays_evaluations() const override { return true; }

  nlohmann::json population(MemberPage page) const override {
    std::unique_lock lock(mu_);
    WaitSettled(lock);
    // The most recent block of up to `samples` evaluations.
    const size_t count = std::min(records_.size(), static_cast<size_t>(params_.samples));
    const size_t first = records_.size() - count;
    PopulationPager pager(page);
    pager.Add("recent evaluations", count,
              [&](size_t i) { return MemberView(records_[first + i].genome, records_[first + i].score, 1); });
    nlohmann::json view = std::move(pager).Finish({{"algorithm", "nlopt"},
                                                   {"nlopt_algorithm", kNloptAlgorithmNames[params_.variant]},
                                                   {"generation", generation_},
                                                   {"restarts", restarts_}});
    if (pending_) view["pending"] = ClipToBox(*pending_);
    return view;
  }

  int64_t batch_offset() const override { return candidates_ - generation_start_; }

  bool exhausted() const override {
    std::unique_lock lock(mu_);
    WaitSettled(lock);
    return exhausted_;
  }

  std::optional<Error> failure() const override {
    std::unique_lock lock(mu_);
    WaitSettled(lock);
    return failure_;
  }

  // After construction from records: waits until the replay is over and reports how it went.
  std::optional<Error> ReplayResult() const {
    std::unique_lock lock(mu_);
    WaitSettled(lock);
    if (failure_) return failure_;
    if (served_ < replay_count_) {
      return Error{ErrorCode::kReplayMismatch, "evaluations[" + std::to_string(served_) + "]",
                   "NLopt ended before proposing the recorded point " + std::to_string(served_)};
    }
    return std::nullopt;
  }

 private:
  // A generation is `samples` consecutive evaluations: the one that fills it starts the next.
  void AdvanceIfFull() {
    if (candidates_ - generation_start_ >= params_.samples) CloseGeneration();
  }

  // Waits until the worker has a new point waiting for a score, or has stopped.
  void WaitSettled(std::unique_lock<std::mutex>& lock) const {
    cv_.wait(lock, [&] { return pending_.has_value() || finished_; });
  }

  static double Callback(unsigned n, const double* x, double* /*grad*/, void* data) {
    return static_cast<NloptOptimizer*>(data)->Objective(n, x);
  }

  // The objective NLopt calls on the worker thread: serves a recorded score while replaying, else hands
  // the point over and waits for Tell(). Throws nlopt::forced_stop to end the run: the one place optim
  // throws, since NLopt's C++ API ends its loop from a callback only by that exception (WorkerMain
  // catches it on the same thread; it never leaves this file).
  double Objective(unsigned n, const double* x) {
    std::unique_lock lock(mu_);
    // Once stopping, every call ends at once: some algorithms (e.g. CRS2 while building its population)
    // keep calling the objective for a while after force_stop, and the first failure must be the one kept.
    if (shutdown_ || failure_) throw nlopt::forced_stop();
    const size_t index = served_++;
    if (index < replay_count_) {
      const Record& record = records_[index];
      if (!BitEqual(ClipToBox(std::span<const double>(x, n)), record.genome)) {
        failure_ =
            Error{ErrorCode::kReplayMismatch, "evaluations[" + std::to_string(index) + "].genome",
                  "NLopt proposed a different point than the recorded evaluation " + std::to_string(index)};
        throw nlopt::forced_stop();
      }
      return ForNlopt(record.score);
    }
    pending_ = std::vector<double>(x, x + n);
    cv_.notify_all();
    cv_.wait(lock, [&] { return score_.has_value() || shutdown_; });
    if (!score_) throw nlopt::forced_stop();
    const double score = *score_;
    score_.reset();
    return ForNlopt(score);
  }

  // One NLopt run after another (see the file comment) until shutdown, failure or exhaustion.
  void WorkerMain() {
    for (int64_t restart = 0;; ++restart) {
      size_t served_before = 0;
      {
        std::lock_guard lock(mu_);
        if (shutdown_ || failure_) break;
        served_before = served_;
      }
      try {
        nlopt::srand(DerivedSeed(kNloptSrandDomain, seed_, static_cast<uint64_t>(restart)));
        nlopt::opt opt(kNloptVariants[params_.variant].id, static_cast<unsigned>(dimension_));
        opt.set_lower_bounds(0.0);
        opt.set_upper_bounds(1.0);
        opt.set_max_objective(&NloptOptimizer::Callback, this);
        if (params_.xtol_rel > 0.0) opt.set_xtol_rel(params_.xtol_rel);
        if (params_.initial_step > 0.0) opt.set_initial_step(params_.initial_step);
        if (params_.population > 0) opt.set_population(static_cast<unsigned>(params_.population));
        Rng start_rng(DerivedSeed(kNloptStartDomain, seed_, static_cast<uint64_t>(restart)));
        std::vector<double> x = UniformGenome(dimension_, start_rng);
        double best_score = 0.0;
        opt.optimize(x, best_score);
      } catch (const nlopt::roundoff_limited&) {
        // A normal end of the run.
      } catch (const nlopt::forced_stop&) {
        std::lock_guard lock(mu_);
        if (!shutdown_ && !failure_)
          failure_ = Error{ErrorCode::kOptimizerFailed, "", "NLopt stopped unexpectedly"};
      } catch (const std::exception& e) {
        std::lock_guard lock(mu_);
        if (!shutdown_ && !failure_)
          failure_ = Error{ErrorCode::kOptimizerFailed, "", std::string("NLopt: ") + e.what()};
      }
      std::lock_guard lock(mu_);
      if (shutdown_ || failure_) break;
      // A run that asked nothing, or a deterministic one that ignores its start point, cannot be restarted
      // usefully: it would repeat itself.
      if (served_ == served_before || kNloptVariants[params_.variant].ignores_start) {
        exhausted_ = true;
        break;
      }
      ++restarts_;
    }
    {
      std::lock_guard lock(mu_);
      finished_ = true;
    }
    cv_.notify_all();
  }

  const NloptConfig params_;
  int64_t generation_start_ = 0;  // candidates() when the current generation began
  // Shared with the worker thread; everything below is guarded by mu_.
  mutable std::mutex mu_;
  mutable std::condition_variable cv_;
  std::vector<Record> records_;                 // every evaluation, replayed or told, in order
  size_t replay_count_ = 0;                     // records to serve from the saved state
  size_t served_ = 0;                           // callbacks so far
  std::optional<std::vector<double>> pending_;  // a proposed point waiting for its score
  std::optional<double> score_;                 // the score Tell() handed over, not yet taken by the worker
  bool shutdown_ = false;                       // the destructor asks the worker to stop
  bool finished_ = false;                       // the worker loop has ended
  bool exhausted_ = false;
  std::optional<Error> failure_;
  int64_t restarts_ = 0;
  std::thread worker_;  // last: started once everything above exists
};

}  // namespace

std::unique_ptr<Optimizer> MakeNlopt(const AlgorithmConfig& config, int dimension, uint64_t seed,
                                     const Problem& problem) {
  return std::make_unique<NloptOptimizer>(config, dimension, seed, problem, std::vector<Record>{});
}

Result<std::unique_ptr<Optimizer>> LoadNlopt(const AlgorithmConfig& config, int dimension, uint64_t seed,
                                             const Problem& problem, const nlohmann::json& saved,
                                             std::span<const EvaluationRecord> evaluations) {
  // The evaluations to replay: the caller's, or those of a state that holds them itself.
  std::vector<Record> records;
  const auto& state = saved.at("state");
  if (evaluations.empty() && state.contains("records")) {
    const auto& list = state.at("records");
    if (!list.is_array()) return InvalidState("state.records", "must be an array");
    records.reserve(list.size());
    for (size_t i = 0; i < list.size(); ++i) {
      const std::string field = "state.records[" + std::to_string(i) + "].x";
      const auto& x = list[i].at("x");
      if (!x.is_array() || x.size() != static_cast<size_t>(dimension)) {
        return InvalidState(field, "must have " + std::to_string(dimension) + " numbers");
      }
      Record record;
      for (const auto& value : x) {
        if (!value.is_number()) return InvalidState(field, "must hold numbers");
        record.genome.push_back(value.get<double>());
      }
      record.genome = ClipToBox(record.genome);
      BASE_TRY(score, ScoreFromJson(list[i].at("score"), "state.records[" + std::to_string(i) + "].score"));
      record.score = *score;
      records.push_back(std::move(record));
    }
  }
  records.reserve(evaluations.size());
  for (size_t i = 0; i < evaluations.size(); ++i) {
    if (evaluations[i].genome.size() != static_cast<size_t>(dimension)) {
      return InvalidState("evaluations[" + std::to_string(i) + "].genome",
                          "must have " + std::to_string(dimension) + " genes");
    }
    const int64_t generation = evaluations[i].generation;
    // 0 is "unknown" (the boundaries then fall every `samples` evaluations, as before cut generations
    // were closed); known generations never go down.
    if (generation < 0 || (i > 0 && generation < evaluations[i - 1].generation)) {
      return InvalidState("evaluations[" + std::to_string(i) + "].generation",
                          "must be at least 0 and not below the previous evaluation's");
    }
    records.push_back({evaluations[i].genome, evaluations[i].score, generation});
  }

  // Replay them and check the envelope against the replayed progress; a last generation that the budget
  // cut short was closed when it was saved.
  const size_t replay_count = records.size();
  const int64_t last_generation = records.empty() ? 0 : records.back().generation;
  auto optimizer = std::make_unique<NloptOptimizer>(config, dimension, seed, problem, std::move(records));
  if (auto error = optimizer->ReplayResult()) return *error;
  if (last_generation > optimizer->generation() && saved.at("generation") == last_generation) {
    optimizer->CloseGeneration();
  }
  const nlohmann::json replayed = optimizer->Save();
  for (const char* key : {"generation", "evaluations", "best"}) {
    if (replayed.at(key) != saved.at(key)) {
      return InvalidState(key,
                          "does not match the " + std::to_string(replay_count) + " evaluations replayed");
    }
  }
  if (Status restored = optimizer->RestoreReevaluations(saved); !restored) return restored.error();
  return std::unique_ptr<Optimizer>(std::move(optimizer));
}

const Algorithm& NloptAlgorithm() {
  static const auto* row = new AlgorithmRow<NloptConfig>({
      .name = "nlopt",
      .summary = "Any of the listed NLopt derivative-free algorithms, maximising over the box, one point at "
                 "a time.",
      .traits = {.per_point = true},
      .fields = &NloptFields(),
      .population_extras = nlohmann::json::object(
          {{"nlopt_algorithm", {{"type", "string"}, {"description", "the NLopt algorithm"}}},
           {"restarts",
            {{"type", "integer"}, {"minimum", 0}, {"description", "the restarts of the NLopt run so far"}}},
           {"pending",
            {{"type", "array"},
             {"items", {{"type", "number"}}},
             {"description", "the point NLopt has asked and awaits, in the box (absent when none)"}}}}),
      // The step limit's bound as documented in docs/jobs.md (a generation is `samples` evaluations).
      .largest_batch = [](const NloptConfig& c, int) -> int64_t { return std::max(c.samples, c.population); },
      .check_dimension = [](const NloptConfig&,
                            int dimension) { return CheckMatrixDimension("nlopt", dimension); },
      .make = [](const AlgorithmConfig& config, const NloptConfig&, int dimension, uint64_t seed,
                 const Problem& problem) { return MakeNlopt(config, dimension, seed, problem); },
      .load =
          [](const AlgorithmConfig& config, const NloptConfig&, int dimension, uint64_t seed,
             const Problem& problem, const nlohmann::json& saved,
             std::span<const EvaluationRecord> evaluations) {
            return LoadNlopt(config, dimension, seed, problem, saved, evaluations);
          },
  });
  return *row;
}

}  // namespace optim::internal
