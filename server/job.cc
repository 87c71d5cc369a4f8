#include "server/job.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <condition_variable>
#include <deque>
#include <exception>
#include <mutex>
#include <stdexcept>
#include <thread>

#include "optim/config.h"
#include "optim/driver.h"
#include "optim/evaluator.h"
#include "optim/optimizer.h"
#include "optim/registry.h"
#include "optim/rng.h"
#include "sim/policy.h"

namespace server {

namespace {

using Clock = std::chrono::steady_clock;

sim::Error ToSimError(const optim::Error& error) {
  return sim::Error{error.code, error.field, error.message};
}

double SecondsSince(Clock::time_point start) {
  return std::chrono::duration<double>(Clock::now() - start).count();
}

// Whether the algorithm searches the hand-coded controller's reduced genome (optim::AlgorithmTraits).
bool ReducedGenome(const optim::AlgorithmConfig& config) {
  return optim::AlgorithmOf(config).traits().reduced_genome;
}

// The genome size the simulator gives an algorithm: the reduced 2-gene genome for handcoded, else one
// gene per cable parameter.
int GenomeSize(const optim::AlgorithmConfig& config) {
  return ReducedGenome(config) ? sim::kHandcodedGenomeSize : sim::kGenomeSize;
}

sim::Policy ToPolicy(const optim::AlgorithmConfig& config, std::span<const double> genome,
                     const sim::RobotSpec& robot) {
  return ReducedGenome(config) ? sim::HandcodedGenomeToPolicy(genome, robot)
                               : sim::GenomeToPolicy(genome, robot);
}

// What the optimiser knows of the simulated objective: noisy when two evaluations of one policy can differ
// (actuation noise or start jitter), and the phase gene of every cable (gene 4i+3) wraps around. The
// hand-coded reduced genome has no phase gene (and is walked as a grid).
optim::Problem SimProblem(const optim::AlgorithmConfig& config, const sim::Condition& condition) {
  optim::Problem problem;
  problem.noisy = condition.noise > 0 || condition.start_jitter_m > 0;
  if (!ReducedGenome(config)) {
    for (int cable = 0; cable < sim::kNumCables; ++cable)
      problem.periodic_genes.push_back(cable * sim::kGenesPerCable + 3);
  }
  return problem;
}

}  // namespace

sim::Result<nlohmann::json> NormaliseAlgorithm(const nlohmann::json& algorithm) {
  auto config = optim::AlgorithmFromJson(algorithm, "algorithm");
  if (!config) return ToSimError(config.error());
  const auto required = optim::AlgorithmOf(*config).required_dimension(*config);
  if (required && required->genes != GenomeSize(*config)) {
    if (ReducedGenome(*config)) {
      return sim::InvalidField(required->field, "the hand-coded controller has 2 axes (omega, direction)");
    }
    return sim::InvalidField(required->field, "must make a genome of " + std::to_string(sim::kGenomeSize) +
                                                  " genes (24 cables x 4), not " +
                                                  std::to_string(required->genes));
  }
  return optim::ToJson(*config);
}

sim::Result<nlohmann::json> NormaliseBudget(const nlohmann::json& budget) {
  auto parsed = optim::BudgetFromJson(budget, "budget");
  if (!parsed) return ToSimError(parsed.error());
  return optim::ToJson(*parsed);
}

// ---- the evaluation pool --------------------------------------------------------------------------

// optim's pool, plus a parallel-for for work that is not a batch of scores (evaluation jobs).
class EvaluationPoolImpl {
 public:
  explicit EvaluationPoolImpl(int threads) : pool(threads) {}

  // Runs fn(0..count-1) on the pool and returns when all are done. An exception of fn never leaves
  // a pool thread: the first one (lowest index) is rethrown here, on the caller's thread, once every
  // call has ended.
  void ParallelFor(size_t count, const std::function<void(size_t)>& fn) {
    std::mutex mutex;
    std::condition_variable done;
    size_t remaining = count;
    std::vector<std::exception_ptr> errors(count);
    for (size_t i = 0; i < count; ++i) {
      pool.Submit([&, i] {
        try {
          fn(i);
        } catch (...) {
          errors[i] = std::current_exception();
        }
        std::lock_guard lock(mutex);
        if (--remaining == 0) done.notify_all();
      });
    }
    std::unique_lock lock(mutex);
    done.wait(lock, [&] { return remaining == 0; });
    for (const auto& error : errors) {
      if (error) std::rethrow_exception(error);
    }
  }

  optim::ThreadPool pool;
};

EvaluationPool::EvaluationPool(int threads) : impl_(std::make_unique<EvaluationPoolImpl>(threads)) {}
EvaluationPool::~EvaluationPool() = default;
int EvaluationPool::size() const { return impl_->pool.size(); }
void EvaluationPool::ParallelFor(size_t count, const std::function<void(size_t)>& fn) {
  impl_->ParallelFor(count, fn);
}

std::unique_ptr<EvaluationPool> MakeEvaluationPool(int threads) {
  return std::make_unique<EvaluationPool>(threads);
}

// ---- one run --------------------------------------------------------------------------------------

class JobRunImpl {
 public:
  JobSpec spec;
  optim::AlgorithmConfig config;
  optim::Budget budget;
  std::unique_ptr<optim::Optimizer> optimizer;
  EvaluationPool* pool = nullptr;
  sim::SettledCache* cache = nullptr;
  std::stop_token stop;
  ObserveEvaluationFn observe;
  double reported_best_score = -HUGE_VAL;  // the best score whose policy was last reported
  double wall_per_generation_s = 0;        // running mean, for eta
  int64_t generations_timed = 0;

  // The objective of DESIGN.md §6: the distance of the genome's policy in one seeded episode.
  optim::Objective Objective() const {
    return [this](std::span<const double> genome, uint64_t seed) {
      const auto start = Clock::now();
      const sim::Policy policy = ToPolicy(config, genome, spec.robot);
      const sim::Evaluation evaluation =
          sim::Evaluate(spec.robot, spec.condition, spec.episode, policy, seed, cache, stop);
      // A stopped episode has no score: the batch fails and the generation is abandoned.
      if (evaluation.stopped) throw std::runtime_error("stopped");
      if (observe) observe(SecondsSince(start));
      return evaluation.distance_m;
    };
  }

  // The policy JSON of DESIGN.md §12 (without id, job_id, created_at) for a genome.
  nlohmann::json Policy(const optim::Genome& genome, double fitness_m, int64_t generation) const {
    const sim::Policy policy = ToPolicy(config, genome, spec.robot);
    nlohmann::json body = sim::ToJson(policy, spec.robot);
    // The optimiser's exact genome, not the one re-derived from the cables (an ulp off, and distance is
    // chaotic): PolicyFromJson prefers it, so the stored policy re-evaluates bit for bit. A reduced
    // (handcoded) genome is kept instead: its policy may lie outside the 96-gene box, so the cables alone
    // describe it exactly.
    if (ReducedGenome(config)) {
      body.erase("genome");
      body["reduced_genome"] = genome;
    } else {
      body["genome"] = genome;
    }
    body["fitness_m"] = fitness_m;
    body["generation"] = generation;
    body["condition"] = sim::ToJson(spec.condition);
    body["robot"] = sim::ToJson(spec.robot);
    body["episode"] = sim::ToJson(spec.episode);
    return body;
  }

  std::optional<double> Eta() const {
    if (generations_timed == 0) return std::nullopt;
    double remaining = -1;
    if (budget.generations) remaining = static_cast<double>(*budget.generations - optimizer->generation());
    if (budget.evaluations && optimizer->generation() > 0) {
      const double per_generation =
          static_cast<double>(optimizer->evaluations()) / static_cast<double>(optimizer->generation());
      const double by_evaluations =
          static_cast<double>(*budget.evaluations - optimizer->evaluations()) / std::max(per_generation, 1.0);
      remaining = remaining < 0 ? by_evaluations : std::min(remaining, by_evaluations);
    }
    if (remaining < 0) return std::nullopt;
    return std::max(0.0, remaining) * wall_per_generation_s;
  }
};

Expected<std::unique_ptr<JobRun>> JobRun::Create(const JobSpec& spec, EvaluationPool& pool,
                                                 sim::SettledCache* cache,
                                                 const std::optional<nlohmann::json>& checkpoint,
                                                 std::stop_token stop, ObserveEvaluationFn observe) {
  auto impl = std::make_unique<JobRunImpl>();
  impl->spec = spec;
  auto config = optim::AlgorithmFromJson(spec.algorithm);
  auto budget = optim::BudgetFromJson(spec.budget);
  if (!config || !budget) return InvalidField("algorithm", "the stored algorithm or budget is invalid");
  impl->config = *config;
  impl->budget = *budget;
  impl->pool = &pool;
  impl->cache = cache;
  impl->stop = std::move(stop);
  impl->observe = std::move(observe);
  if (checkpoint) {
    auto loaded = optim::Load(*checkpoint);
    if (!loaded) {
      ApiError error = Internal();
      error.detail = "the checkpoint cannot be loaded: " + loaded.error().message;
      return error;
    }
    impl->optimizer = std::move(loaded).value();
    impl->reported_best_score = impl->optimizer->reported_best().score;
  } else {
    auto made = optim::MakeOptimizer(impl->config, GenomeSize(impl->config), spec.seed,
                                     SimProblem(impl->config, spec.condition));
    if (!made) return InvalidField(made.error().field, made.error().message);
    impl->optimizer = std::move(made).value();
  }
  return std::unique_ptr<JobRun>(new JobRun(std::move(impl)));
}

JobRun::JobRun(std::unique_ptr<JobRunImpl> impl) : impl_(std::move(impl)) {}
JobRun::~JobRun() = default;

bool JobRun::Done() const { return impl_->optimizer->Done(impl_->budget); }
int64_t JobRun::generation() const { return impl_->optimizer->generation(); }
int64_t JobRun::evaluations() const { return impl_->optimizer->evaluations(); }

void JobRun::UpdateBudget(const nlohmann::json& budget) {
  auto parsed = optim::BudgetFromJson(budget);
  if (parsed) impl_->budget = *parsed;
}

Expected<GenerationResult> JobRun::Step() {
  JobRunImpl& run = *impl_;
  optim::Optimizer& optimizer = *run.optimizer;
  const auto start = Clock::now();
  const int64_t generation = optimizer.generation();  // 0-based index of the generation computed now
  const bool per_point = optim::AlgorithmOf(run.config).traits().per_point;
  const optim::Objective objective = run.Objective();

  // Batches until the generation is complete: one for batch algorithms, `samples` single points for
  // NLopt (whose generation is a block of consecutive evaluations), as optim::RunGenerations does; the
  // last batch of an evaluations budget is cut to fit, and a new best under noise is re-evaluated.
  GenerationResult result;
  std::vector<double> scores;
  while (optimizer.generation() == generation && !optimizer.Done(run.budget)) {
    auto batch =
        optim::RunBatch(optimizer, run.pool->impl().pool, objective, run.spec.seed, run.budget, run.stop);
    if (!batch) {
      if (batch.error().code == "cancelled" || run.stop.stop_requested()) return Unavailable("stopped");
      ApiError error = Internal();
      error.detail = "the evaluation failed: " + batch.error().message;
      return error;
    }
    if (batch->genomes.empty()) break;
    if (per_point) {
      for (size_t j = 0; j < batch->genomes.size(); ++j) {
        const uint64_t index =
            (static_cast<uint64_t>(batch->offset) + j) * static_cast<uint64_t>(run.config.repeats);
        result.evaluation_rows.push_back(
            {batch->offset + static_cast<int64_t>(j), batch->genomes[j], batch->scores[j],
             optim::EvaluationSeed(run.spec.seed, static_cast<uint64_t>(generation), index)});
      }
    }
    scores.insert(scores.end(), batch->scores.begin(), batch->scores.end());
  }
  if (auto failure = optimizer.failure()) {
    ApiError error = Internal();
    error.detail = "the optimiser failed: " + failure->message;
    return error;
  }
  if (scores.empty()) {
    ApiError error = Internal();
    error.detail = "the optimiser asked for nothing";
    return error;
  }

  // This generation's statistics, numbered from 1 as the store's history is.
  const optim::GenerationStats stats = optim::ComputeStats(generation, optimizer, scores);
  result.generation = generation + 1;
  result.evaluations = stats.evaluations;
  result.reevaluations = stats.reevaluations;
  result.best_m = stats.best_m;
  result.best_so_far_m = stats.best_so_far_m;
  result.mean_m = stats.mean_m;
  result.median_m = stats.median_m;
  result.worst_m = stats.worst_m;
  result.checkpoint = optimizer.Save();

  // The best policy when the reported best improved (under noise: ranked by its re-evaluated mean).
  const optim::Best& best = optimizer.reported_best();
  if (!best.genome.empty() && best.score > run.reported_best_score) {
    nlohmann::json policy = run.Policy(best.genome, best.score, best.generation + 1);
    if (best.reevaluation_seeds > 0) {
      policy["reevaluation"] = {{"seeds", best.reevaluation_seeds},
                                {"mean_m", best.score},
                                {"sd_m", best.reevaluation_sd},
                                {"training_fitness_m", best.training_score}};
    } else if (run.config.repeats == 1 && best.index >= 0) {
      // The seed of the one episode behind fitness_m: `tensegrity eval --seed` reproduces it bit for bit.
      policy["evaluation_seed"] = optim::EvaluationSeed(run.spec.seed, static_cast<uint64_t>(best.generation),
                                                        static_cast<uint64_t>(best.index));
    }
    result.best_policy = policy;
    result.best_fitness_m = best.score;
    run.reported_best_score = best.score;
  }

  // Pace and eta.
  result.wall_s = SecondsSince(start);
  ++run.generations_timed;
  run.wall_per_generation_s +=
      (result.wall_s - run.wall_per_generation_s) / static_cast<double>(run.generations_timed);
  result.eta_s = run.Eta();
  return result;
}

nlohmann::json PopulationFromCheckpoint(const nlohmann::json& checkpoint) {
  auto loaded = optim::Load(checkpoint);
  if (!loaded) return {{"populations", nlohmann::json::array()}, {"error", "checkpoint cannot be loaded"}};
  return (*loaded)->population();
}

Expected<std::vector<nlohmann::json>> EvaluateSeeds(const EvaluationSpec& spec,
                                                    std::span<const int64_t> indices, EvaluationPool& pool,
                                                    sim::SettledCache* cache, std::stop_token stop,
                                                    ObserveEvaluationFn observe) {
  std::vector<nlohmann::json> results(indices.size());
  auto policy = sim::PolicyFromJson(spec.policy, spec.robot);
  if (!policy) {
    ApiError error = Internal();
    error.detail = "the stored policy is invalid: " + policy.error().message;
    return error;
  }
  pool.ParallelFor(indices.size(), [&](size_t i) {
    if (stop.stop_requested()) return;
    const uint64_t seed = spec.seeds[static_cast<size_t>(indices[i])];
    const auto start = Clock::now();
    const sim::Evaluation evaluation =
        sim::Evaluate(spec.robot, spec.condition, spec.episode, *policy, seed, cache, stop);
    if (evaluation.stopped) return;
    if (observe) observe(SecondsSince(start));
    results[i] = sim::ToJson(evaluation, spec.condition, spec.episode);
  });
  // A stopped evaluation is never returned, so never stored.
  if (stop.stop_requested()) return Unavailable("stopped");
  return results;
}

Expected<nlohmann::json> RunJobLocally(const JobSpec& spec, int threads,
                                       const std::function<void(const LocalProgress&)>& progress) {
  EvaluationPool pool(threads);
  sim::SettledCache cache;
  auto run = JobRun::Create(spec, pool, &cache, std::nullopt, {}, nullptr);
  if (!run) return run.error();
  nlohmann::json history = nlohmann::json::array();
  nlohmann::json best = nullptr;
  while (!(*run)->Done()) {
    auto generation = (*run)->Step();
    if (!generation) return generation.error();
    history.push_back({{"generation", generation->generation},
                       {"evaluations", generation->evaluations},
                       {"reevaluations", generation->reevaluations},
                       {"best_m", generation->best_m},
                       {"best_so_far_m", generation->best_so_far_m},
                       {"mean_m", generation->mean_m},
                       {"median_m", generation->median_m},
                       {"worst_m", generation->worst_m},
                       {"wall_s", generation->wall_s}});
    if (generation->best_policy) best = *generation->best_policy;
    if (progress) {
      progress(
          {generation->generation, generation->evaluations, generation->best_so_far_m, generation->eta_s});
    }
  }
  return nlohmann::json{{"best", best}, {"history", history}};
}

}  // namespace server
