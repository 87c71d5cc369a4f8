#include "jobs/job.h"

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <condition_variable>
#include <exception>
#include <map>
#include <mutex>
#include <optional>
#include <stdexcept>
#include <thread>

#include "jobs/test_fitness.h"
#include "optim/config.h"
#include "optim/driver.h"
#include "optim/evaluator.h"
#include "optim/optimizer.h"
#include "optim/registry.h"
#include "optim/rng.h"
#include "sim/controller.h"
#include "sim/policy.h"

namespace jobs {

namespace {

using Clock = std::chrono::steady_clock;

double SecondsSince(Clock::time_point start) {
  return std::chrono::duration<double>(Clock::now() - start).count();
}

// Whether the algorithm searches the hand-coded controller's reduced genome (optim::AlgorithmTraits).
bool ReducedGenome(const optim::AlgorithmConfig& config) {
  return optim::AlgorithmOf(config).traits().reduced_genome;
}

}  // namespace

// The problem is noisy when two evaluations of one policy can differ (sim::Stochastic: as the spec's fields
// declare it), and the family's phase genes wrap around (a sinusoid's gene 4i+3). The hand-coded reduced
// genome has no phase gene (and is walked as a grid).
optim::Problem SimProblem(const JobSpec& spec) {
  optim::Problem problem;
  problem.noisy = sim::Stochastic(spec.robot, spec.condition, spec.episode, spec.objective.task);
  problem.objective = spec.objective;
  if (!ReducedGenome(spec.algorithm)) problem.periodic_genes = sim::FamilyOf(spec.policy.kind).periodic_genes;
  return problem;
}

TaskSetup JobTaskSetup(const JobSpec& spec) {
  TaskSetup setup;
  setup.robot = spec.robot;
  setup.condition = spec.condition;
  setup.episode = spec.episode;
  setup.reduced_genome = ReducedGenome(spec.algorithm);
  setup.kind = spec.policy.kind;
  setup.task = spec.objective.task;
  return setup;
}

int GenomeSize(const optim::AlgorithmConfig& config, sim::PolicyKind kind) {
  return ReducedGenome(config) ? sim::kHandcodedGenomeSize : sim::FamilyOf(kind).genome_size;
}

std::optional<base::FieldError> CheckGenomeFits(const optim::AlgorithmConfig& config, sim::PolicyKind kind) {
  const sim::PolicyFamily& family = sim::FamilyOf(kind);
  if (ReducedGenome(config) && kind != sim::PolicyKind::kSinusoid) {
    return base::FieldError{
        "policy.kind",
        config.name + " searches the hand-coded sinusoid controller, not " + family.name + " policies"};
  }
  const auto required = optim::AlgorithmOf(config).required_dimension(config);
  if (!required || required->genes == GenomeSize(config, kind)) return std::nullopt;
  if (ReducedGenome(config)) {
    return base::FieldError{required->field, "the hand-coded controller has 2 axes (omega, direction)"};
  }
  const std::string layout =
      family.genes_per_cable > 0
          ? " genes (24 cables x " + std::to_string(family.genes_per_cable) + ")"
          : " genes, shared by every cable (it cannot give each cable an agent: one agent per gene is "
            "agents " +
                std::to_string(family.genome_size) + ", genes_per_agent 1)";
  return base::FieldError{required->field, "a " + family.name + " policy has a genome of " +
                                               std::to_string(family.genome_size) + layout + ", not " +
                                               std::to_string(required->genes)};
}

// ---- the episode pool -----------------------------------------------------------------------------

// optim's pool and the remote evaluator, if any.
class EpisodePoolImpl {
 public:
  EpisodePoolImpl(int threads, std::shared_ptr<RemoteEvaluator> remote_evaluator)
      : remote(std::move(remote_evaluator)), pool(remote ? std::max(1, remote->slots()) : threads) {}

  const std::shared_ptr<RemoteEvaluator> remote;
  optim::ThreadPool pool;
};

EpisodePool::EpisodePool(int threads, std::shared_ptr<RemoteEvaluator> remote)
    : impl_(std::make_unique<EpisodePoolImpl>(threads, std::move(remote))) {}
EpisodePool::~EpisodePool() = default;
int EpisodePool::size() const { return impl_->pool.size(); }
optim::ThreadPool& EpisodePool::threads() { return impl_->pool; }

// An exception of fn never leaves a pool thread: the first one (lowest index) is rethrown here, on the
// caller's thread, once every call has ended.
void EpisodePool::ParallelFor(size_t count, const std::function<void(size_t)>& fn) {
  std::mutex mutex;
  std::condition_variable done;
  size_t remaining = count;
  std::vector<std::exception_ptr> errors(count);
  for (size_t i = 0; i < count; ++i) {
    impl_->pool.Submit([&, i] {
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

EncodedSetup EpisodePool::Encode(const TaskSetup& setup) const {
  return impl_->remote ? EncodeSetup(setup) : EncodedSetup{};
}

std::optional<sim::Evaluation> EpisodePool::RunEpisode(const TaskSetup& setup, const EncodedSetup& encoded,
                                                       std::span<const double> genome, uint64_t seed,
                                                       sim::SettledCache* cache, std::stop_token stop,
                                                       const ObserveEvaluationFn& observe) {
  if (impl_->remote) {
    TaskOutcome outcome = impl_->remote->Run(encoded, genome, seed, std::move(stop));
    if (outcome.status == TaskStatus::kStopped) return std::nullopt;
    if (outcome.status == TaskStatus::kFailed) throw std::runtime_error(outcome.error);
    if (observe) observe(outcome.seconds, outcome.rank);
    return outcome.evaluation;
  }
  const auto start = Clock::now();
  sim::Evaluation evaluation = RunTask(setup, genome, seed, cache, std::move(stop));
  if (evaluation.stopped) return std::nullopt;
  if (observe) observe(SecondsSince(start), 0);
  return evaluation;
}

std::unique_ptr<EpisodePool> MakeEpisodePool(int threads, std::shared_ptr<RemoteEvaluator> remote) {
  return std::make_unique<EpisodePool>(threads, std::move(remote));
}

// ---- one run --------------------------------------------------------------------------------------

namespace {

Error Failure(ErrorCode code, std::string message, std::string field = "") {
  return Error{code, std::move(field), std::move(message)};
}

}  // namespace

class JobRunImpl {
 public:
  JobSpec spec;
  optim::AlgorithmConfig config;
  optim::Budget budget;
  TaskSetup setup;       // what every evaluation of the run depends on besides genome and seed
  EncodedSetup encoded;  // its wire form (with a remote evaluator)
  std::unique_ptr<optim::Optimizer> optimizer;
  EpisodePool* pool = nullptr;
  sim::SettledCache* cache = nullptr;
  std::stop_token stop;
  ObserveEvaluationFn observe;
  double reported_best_score = -HUGE_VAL;  // the best score whose policy was last reported
  double wall_per_generation_s = 0;        // running mean, for eta
  int64_t generations_timed = 0;

  optim::ThreadPool& threads() { return pool->threads(); }

  // The objective of DESIGN.md §6: the task's fitness of the genome's policy in one seeded episode (the
  // distance rolled by default; sim::TaskFitness_m); none when the episode was stopped (the batch then
  // ends as cancelled and the generation is abandoned).
  optim::Objective Objective() const {
    return [this](std::span<const double> genome, uint64_t seed) -> std::optional<double> {
      auto evaluation = pool->RunEpisode(setup, encoded, genome, seed, cache, stop, observe);
      if (!evaluation) return std::nullopt;
      return sim::TaskFitness_m(setup.task, *evaluation);
    };
  }

  // The best policy as the store keeps it (DESIGN.md §12): the cables plus the optimiser's exact genome,
  // and how fitness_m came about (the `evaluation_seed` of its one episode, or its `reevaluation` under
  // noise).
  store::NewPolicy Policy(const optim::Best& best) const {
    const sim::Policy policy = TaskPolicy(setup, best.genome);
    store::NewPolicy stored;
    // The optimiser's exact genome, not the one re-derived from the cables (an ulp off, and distance is
    // chaotic): PolicyFromJson prefers it, so the stored policy re-evaluates bit for bit. A reduced
    // (handcoded, wave_grid) genome is kept instead: its policy may lie outside the 96-gene box, so the
    // cables alone describe it exactly. Another family than the sinusoid: its kind, parameters and genome.
    if (policy.kind == sim::PolicyKind::kSinusoid) {
      stored.policy = {{"cables", sim::ToJson(policy, spec.robot).at("cables")}};
    } else {
      stored.policy = sim::ToJson(policy, spec.robot);
    }
    stored.policy[ReducedGenome(config) ? "reduced_genome" : "genome"] = best.genome;
    // The task its fitness measures, when not the distance (a policy without one was trained for distance):
    // its evaluations default to it.
    if (spec.objective.task != base::Task{})
      stored.policy["task"] = base::TaskFields().Write(spec.objective.task);
    if (best.reevaluation_seeds > 0) {
      stored.policy["reevaluation"] = {{"seeds", best.reevaluation_seeds},
                                       {"mean_m", best.score},
                                       {"sd_m", best.reevaluation_sd},
                                       {"training_fitness_m", best.training_score}};
    } else if (spec.objective.repeats == 1 && best.index >= 0) {
      // The seed of the one episode behind fitness_m: `tensegrity eval --seed` reproduces it bit for bit.
      stored.policy["evaluation_seed"] =
          optim::CandidateEpisodeSeed(spec.objective, spec.seed, static_cast<uint64_t>(best.generation),
                                      static_cast<uint64_t>(best.index), 0);
    }
    stored.fitness_m = best.score;
    stored.generation = best.generation + 1;  // the history's numbering (from 1)
    stored.condition = sim::ToJson(spec.condition);
    stored.robot = sim::ToJson(spec.robot);
    stored.episode = sim::ToJson(spec.episode);
    return stored;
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

Result<std::unique_ptr<JobRun>> JobRun::Create(const JobSpec& spec, EpisodePool& pool,
                                               sim::SettledCache* cache,
                                               const std::optional<nlohmann::json>& checkpoint,
                                               std::span<const base::EvaluationRecord> evaluations,
                                               std::stop_token stop, ObserveEvaluationFn observe) {
  auto impl = std::make_unique<JobRunImpl>();
  impl->spec = spec;
  impl->config = spec.algorithm;
  impl->budget = spec.budget;
  impl->setup = JobTaskSetup(spec);
  impl->encoded = pool.Encode(impl->setup);
  impl->pool = &pool;
  impl->cache = cache;
  impl->stop = std::move(stop);
  impl->observe = std::move(observe);
  if (checkpoint) {
    auto loaded = optim::Load(*checkpoint, evaluations);
    if (!loaded) {
      return Failure(ErrorCode::kInvalidState, "the checkpoint cannot be loaded: " + loaded.error().message,
                     loaded.error().field);
    }
    impl->optimizer = std::move(loaded).value();
    impl->reported_best_score = impl->optimizer->reported_best().score;
  } else {
    auto made = optim::MakeOptimizer(impl->config, GenomeSize(impl->config, spec.policy.kind), spec.seed,
                                     SimProblem(spec));
    if (!made) return Failure(ErrorCode::kInvalidField, made.error().message, made.error().field);
    impl->optimizer = std::move(made).value();
  }
  return std::unique_ptr<JobRun>(new JobRun(std::move(impl)));
}

JobRun::JobRun(std::unique_ptr<JobRunImpl> impl) : impl_(std::move(impl)) {}
JobRun::~JobRun() = default;

bool JobRun::Done() const { return impl_->optimizer->Done(impl_->budget); }
int64_t JobRun::generation() const { return impl_->optimizer->generation(); }
int64_t JobRun::evaluations() const { return impl_->optimizer->evaluations(); }

void JobRun::UpdateBudget(const optim::Budget& budget) { impl_->budget = budget; }

namespace {

// A failure of optim's generation step as a job's error.
Error GenerationFailure(const base::Error& error) {
  if (error.code == base::ErrorCode::kCancelled) return Failure(ErrorCode::kCancelled, "stopped");
  if (error.code == base::ErrorCode::kObjectiveFailed) {
    return Failure(ErrorCode::kObjectiveFailed, "the evaluation failed: " + error.message);
  }
  return Failure(ErrorCode::kOptimizerFailed, "the optimiser failed: " + error.message);
}

}  // namespace

Result<bool> JobRun::Run(const std::function<bool(store::GenerationCommit&&)>& on_commit,
                         const std::function<bool()>& safe_point) {
  JobRunImpl& run = *impl_;
  if (safe_point && !safe_point()) return false;
  bool stopped = false;
  // The budget is read at every generation: a safe point's UpdateBudget takes effect at the next.
  auto outcome = optim::RunGenerations(
      *run.optimizer, run.threads(), run.Objective(), run.spec.seed, run.budget,
      [&](const optim::GenerationOutcome& generation) {
        stopped = !on_commit(CommitOf(generation)) || (safe_point && !safe_point());
        return !stopped;
      },
      run.stop);
  if (!outcome) return GenerationFailure(outcome.error());
  if (stopped) return false;
  if (!Done()) return Failure(ErrorCode::kOptimizerFailed, "the optimiser asked for nothing");
  return true;
}

store::GenerationCommit JobRun::CommitOf(optim::GenerationOutcome generation) {
  JobRunImpl& run = *impl_;
  optim::Optimizer& optimizer = *run.optimizer;
  store::GenerationCommit result;
  result.stats = generation.stats;
  result.evaluations = std::move(generation.evaluations);
  result.checkpoint = store::Checkpoint{optim::kStateSchemaVersion, optimizer.Save()};

  // The best policy when the reported best improved (under noise: ranked by its re-evaluated mean).
  const optim::Best& best = optimizer.reported_best();
  if (!best.genome.empty() && best.score > run.reported_best_score) {
    result.best_policy = run.Policy(best);
    result.best_fitness_m = best.score;
    run.reported_best_score = best.score;
  }

  // Pace (wall_s: the generation's batches, as RunGeneration timed them) and eta.
  ++run.generations_timed;
  run.wall_per_generation_s +=
      (result.stats.wall_s - run.wall_per_generation_s) / static_cast<double>(run.generations_timed);
  result.eta_s = run.Eta();
  return result;
}

nlohmann::json PopulationFromCheckpoint(const nlohmann::json& checkpoint,
                                        std::span<const base::EvaluationRecord> evaluations,
                                        optim::MemberPage page) {
  auto loaded = optim::Load(checkpoint, evaluations);
  if (!loaded) {
    return {{"populations", nlohmann::json::array()},
            {"members_total", 0},
            {"error", "checkpoint cannot be loaded"}};
  }
  return (*loaded)->population(page);
}

Result<std::vector<nlohmann::json>> EvaluateSeeds(const EvaluationSpec& spec,
                                                  std::span<const int64_t> indices, EpisodePool& pool,
                                                  sim::SettledCache* cache, std::stop_token stop,
                                                  ObserveEvaluationFn observe) {
  std::vector<nlohmann::json> results(indices.size());
  // One set-up per level of the chunk (its condition), with its wire form.
  std::map<size_t, std::pair<TaskSetup, EncodedSetup>> setups;
  for (const int64_t index : indices) {
    const size_t level = static_cast<size_t>(index) / spec.seeds.size();
    if (setups.contains(level)) continue;
    auto setup =
        PolicySetup(spec.robot, spec.ConditionOf(static_cast<size_t>(index)), spec.episode, spec.policy);
    if (!setup) {
      return Failure(ErrorCode::kInvalidField, "the stored policy is invalid: " + setup.error().message,
                     setup.error().field);
    }
    setup->task = spec.task;
    EncodedSetup encoded = pool.Encode(*setup);
    setups.emplace(level, std::pair{std::move(setup).value(), std::move(encoded)});
  }
  std::atomic<bool> stopped{false};
  pool.ParallelFor(indices.size(), [&](size_t i) {
    if (stop.stop_requested()) {
      stopped = true;
      return;
    }
    const size_t k = static_cast<size_t>(indices[i]);
    const auto& [setup, encoded] = setups.at(k / spec.seeds.size());
    auto evaluation = pool.RunEpisode(setup, encoded, {}, spec.SeedOf(k), cache, stop, observe);
    if (!evaluation) {
      stopped = true;
      return;
    }
    results[i] = sim::ToJson(*evaluation, setup.condition, spec.episode);
    results[i]["fitness_m"] = sim::TaskFitness_m(spec.task, *evaluation);
  });
  // A stopped evaluation is never returned, so never stored.
  if (stopped) return Failure(ErrorCode::kCancelled, "stopped");
  return results;
}

namespace {

// The best policy as `tensegrity optimize` prints it: the policy JSON of §12 without id, job_id and
// created_at.
nlohmann::json LocalPolicyJson(const store::NewPolicy& policy) {
  nlohmann::json body = policy.policy;
  body["fitness_m"] = policy.fitness_m ? nlohmann::json(*policy.fitness_m) : nlohmann::json();
  body["generation"] = policy.generation ? nlohmann::json(*policy.generation) : nlohmann::json();
  body["condition"] = policy.condition;
  body["robot"] = policy.robot;
  body["episode"] = policy.episode;
  return body;
}

}  // namespace

Result<nlohmann::json> RunJobLocally(const JobSpec& spec, int threads,
                                     const std::function<void(const LocalProgress&)>& progress) {
  EpisodePool pool(threads);
  sim::SettledCache cache;
  BASE_TRY(run, JobRun::Create(spec, pool, &cache, std::nullopt, {}, {}, nullptr));
  std::vector<base::GenerationStats> history;
  nlohmann::json best = nullptr;
  std::optional<store::NewPolicy> generation_best;
  auto ran = (*run)->Run([&](store::GenerationCommit&& generation) {
    history.push_back(generation.stats);
    if (generation.best_policy) {
      best = LocalPolicyJson(*generation.best_policy);
      generation_best = generation.best_policy;
    }
    if (progress) {
      progress({generation.stats.generation, generation.stats.evaluations, generation.stats.best_so_far_m,
                generation.eta_s});
    }
    return true;
  });
  if (!ran) return ran.error();
  // The held-out test of the best, as the daemon's runner stores it when the job completes.
  if (generation_best && spec.test.seeds > 0) {
    store::PolicyRecord record;
    record.policy = generation_best->policy;
    record.condition = generation_best->condition;
    record.robot = generation_best->robot;
    record.episode = generation_best->episode;
    auto plan = PlanPolicyTest(record, spec.seed, spec.test);
    if (!plan) return Failure(ErrorCode::kInvalidField, base::Describe(plan.error()));
    BASE_TRY(test, RunPolicyTest(*plan, pool, &cache, {}, nullptr));
    best["test"] = std::move(test).value();
  }
  return nlohmann::json{
      {"best", best},
      {"history", base::HistoryJson(history, sim::FroudePerSquareMetre(spec.robot, spec.episode))}};
}

}  // namespace jobs
