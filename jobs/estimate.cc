#include "jobs/estimate.h"

#include <time.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <set>
#include <string>
#include <vector>

#include "base/rng.h"
#include "jobs/job.h"
#include "jobs/task.h"
#include "optim/driver.h"
#include "optim/evaluator.h"
#include "optim/registry.h"
#include "optim/rng.h"

namespace jobs {

namespace {

// Generations the optimiser is asked for before the rest is counted in closed form: the first (every
// algorithm's own start, e.g. centralized evaluates its whole population) and one that shows the batch of
// every later generation.
constexpr int kCountedGenerations = 2;

// The calling thread's CPU time [s]: what one evaluation thread spends, whatever else the machine runs.
double ThreadCpuSeconds() {
  timespec now{};
  clock_gettime(CLOCK_THREAD_CPUTIME_ID, &now);
  return static_cast<double>(now.tv_sec) + 1e-9 * static_cast<double>(now.tv_nsec);
}

// Whether every seed settles the same way under `condition` (no start jitter): then the settled-state
// cache shares one settle between all of them.
bool SettleShared(const JobSpec& spec, const sim::Condition& condition) {
  return sim::SettleKey(spec.robot, condition, spec.episode, 0) ==
         sim::SettleKey(spec.robot, condition, spec.episode, 1);
}

// The job's test condition: its condition with the test's start jitter (jobs/test_fitness.h).
sim::Condition TestCondition(const JobSpec& spec) {
  sim::Condition condition = spec.condition;
  condition.start_jitter_m = spec.test.start_jitter_m;
  return condition;
}

// Batches of `n` episodes on `slots` slots: the waves they take.
double Waves(int64_t n, int slots) {
  return n <= 0 ? 0.0 : std::ceil(static_cast<double>(n) / static_cast<double>(std::max(slots, 1)));
}

}  // namespace

Result<JobEpisodes> CountJobEpisodes(const JobSpec& spec) {
  const optim::Problem problem = SimProblem(spec);
  auto made =
      optim::MakeOptimizer(spec.algorithm, GenomeSize(spec.algorithm, spec.policy.kind), spec.seed, problem);
  if (!made) return Error{ErrorCode::kInvalidField, made.error().field, made.error().message};
  optim::Optimizer& optimizer = **made;
  const int repeats = spec.objective.repeats;

  // The first generations through the run's own generation step, on made-up scores (a hash of each
  // episode's seed: varied, so that no optimiser sees a flat objective and stops).
  optim::ThreadPool pool(1);
  const optim::Objective made_up = [](std::span<const double>, uint64_t seed) -> std::optional<double> {
    return static_cast<double>(seed >> 11) * 0x1.0p-53;
  };
  int64_t batches[kCountedGenerations] = {0, 0};
  int64_t generations = 0;
  for (int g = 0; g < kCountedGenerations && !optimizer.Done(spec.budget); ++g) {
    const int64_t before = optimizer.candidates();
    auto generation = optim::RunGeneration(optimizer, pool, made_up, spec.seed, spec.budget);
    if (!generation.ok()) {
      return Error{ErrorCode::kInvalidField, generation.error().field, generation.error().message};
    }
    if (!generation.value()) break;  // the algorithm has nothing more to ask
    batches[g] = optimizer.candidates() - before;
    ++generations;
  }

  JobEpisodes counted;
  counted.first_batch = batches[0];
  counted.later_batch = batches[1];
  if (optimizer.Done(spec.budget) || generations < kCountedGenerations || batches[1] <= 0) {
    // The whole run was asked.
    counted.generations = generations;
    counted.candidates = optimizer.candidates();
  } else {
    // The rest in closed form: the candidates after g generations are first + (g - 1) x later, cut to the
    // evaluations budget (whole candidates of `repeats` episodes) and to the algorithm's own end.
    const int64_t first = batches[0], later = batches[1];
    int64_t cap = std::numeric_limits<int64_t>::max();
    if (spec.budget.evaluations) cap = std::min(cap, *spec.budget.evaluations / repeats);
    if (auto end = optim::AlgorithmOf(spec.algorithm).exhaustion(spec.algorithm)) {
      cap = std::min(cap, end->candidates);
    }
    if (spec.budget.generations) cap = std::min(cap, first + (*spec.budget.generations - 1) * later);
    counted.candidates = cap;
    counted.generations = 1 + (cap - first + later - 1) / later;
  }
  counted.training = counted.candidates * repeats;

  // Re-evaluations of a new best: one Tell per generation, or per candidate for an algorithm that asks
  // one point at a time.
  const int reeval = spec.algorithm.reeval;
  if (problem.noisy && reeval > 0 && counted.candidates > 0) {
    const bool per_point = optim::AlgorithmOf(spec.algorithm).traits().per_point;
    counted.reevaluations_min = reeval;
    counted.reevaluations_max = (per_point ? counted.candidates : counted.generations) * reeval;
  }
  counted.test = counted.candidates > 0 ? spec.test.seeds : 0;

  // Settles: one per settle key (sim::SettleKey); a key that holds the seed is one per distinct seed.
  counted.training_settles_shared = SettleShared(spec, spec.condition);
  const sim::Condition test_condition = TestCondition(spec);
  counted.test_settles_shared = SettleShared(spec, test_condition);
  std::set<std::string> shared_keys;
  if (counted.training_settles_shared) {
    shared_keys.insert(sim::SettleKey(spec.robot, spec.condition, spec.episode, 0));
  } else {
    const int64_t training_seeds =
        spec.objective.common_random_numbers ? counted.generations * repeats : counted.training;
    counted.settles += training_seeds + counted.reevaluations_max;
  }
  if (counted.test > 0) {
    if (counted.test_settles_shared) {
      shared_keys.insert(sim::SettleKey(spec.robot, test_condition, spec.episode, 0));
    } else {
      counted.settles += counted.test;
    }
  }
  counted.settles += static_cast<int64_t>(shared_keys.size());
  return counted;
}

std::string StepCostKey(const JobSpec& spec) {
  TaskSetup setup = JobTaskSetup(spec);
  setup.episode.settle_s = std::min(setup.episode.settle_s, kProbeSettle_s);
  setup.episode.duration_s = std::min(setup.episode.duration_s, kProbeControl_s);
  setup.episode.ramp_s = std::min(setup.episode.ramp_s, setup.episode.duration_s);
  return EncodeSetup(setup).text;
}

StepCost MeasureStepCost(const JobSpec& spec) {
  // The spec's set-up, its episode shortened, and a random genome of its family.
  TaskSetup setup = JobTaskSetup(spec);
  setup.episode.settle_s = std::min(setup.episode.settle_s, kProbeSettle_s);
  setup.episode.duration_s = std::min(setup.episode.duration_s, kProbeControl_s);
  setup.episode.ramp_s = std::min(setup.episode.ramp_s, setup.episode.duration_s);
  base::Rng rng(spec.seed);
  std::vector<double> genome(static_cast<size_t>(GenomeSize(spec.algorithm, spec.policy.kind)));
  for (double& gene : genome) gene = rng.Uniform();

  // The episode from a fresh world, settle included (no cache), on this thread's CPU clock, kProbeRuns
  // times: the fastest counts (the first run of a process also pays for its first allocations and page
  // faults, about 2-3 times the step cost of the runs after it).
  StepCost cost;
  cost.probe_steps = std::max<int64_t>(1, std::llround(EpisodeSteps(setup.episode)));
  double fastest_s = HUGE_VAL;
  for (int run = 0; run < kProbeRuns; ++run) {
    const double start_s = ThreadCpuSeconds();
    RunTask(setup, genome, optim::EvaluationSeed(spec.seed, 0, 0), nullptr, {});
    fastest_s = std::min(fastest_s, ThreadCpuSeconds() - start_s);
  }
  cost.core_s_per_step = fastest_s / static_cast<double>(cost.probe_steps);
  return cost;
}

JobEstimate EstimateJob(const JobSpec& spec, const JobEpisodes& episodes, const StepCost& cost, int slots,
                        int ranks) {
  JobEstimate e;
  e.generations = episodes.generations;
  e.training_episodes = episodes.training;
  e.reevaluation_episodes_min = episodes.reevaluations_min;
  e.reevaluation_episodes_max = episodes.reevaluations_max;
  e.test_episodes = episodes.test;
  e.episodes = episodes.training + episodes.reevaluations_max + episodes.test;
  e.exact = episodes.reevaluations_min == episodes.reevaluations_max;

  // Steps: every episode's settle and control, less the settles the cache shares.
  e.steps_per_episode = std::llround(EpisodeSteps(spec.episode));
  e.settle_steps = std::llround(spec.episode.settle_s / spec.episode.dt_s);
  const auto control_steps = static_cast<double>(e.steps_per_episode - e.settle_steps);
  e.physics_steps = static_cast<double>(e.episodes) * static_cast<double>(e.steps_per_episode);
  e.settles_shared = episodes.training_settles_shared;
  e.settles = episodes.settles;
  e.simulated_steps = static_cast<double>(e.episodes) * control_steps +
                      static_cast<double>(e.settles) * static_cast<double>(e.settle_steps);
  e.limit_steps =
      JobStepBound(spec.algorithm, spec.objective.repeats, spec.budget, spec.episode, spec.policy.kind);

  // Core time at the measured per-step cost.
  e.core_s_per_step = cost.core_s_per_step;
  e.probe_steps = cost.probe_steps;
  e.core_seconds = e.simulated_steps * cost.core_s_per_step;

  // Wall time: the batches in waves of `slots` episodes, an episode taking its control steps and, unless
  // shared, its settle.
  e.slots = std::max(slots, 1);
  e.ranks = std::max(ranks, 1);
  const double settle_s = static_cast<double>(e.settle_steps) * cost.core_s_per_step;
  const double control_s = control_steps * cost.core_s_per_step;
  const double training_episode_s = control_s + (episodes.training_settles_shared ? 0.0 : settle_s);
  const double test_episode_s = control_s + (episodes.test_settles_shared ? 0.0 : settle_s);
  const int repeats = spec.objective.repeats;
  double training_waves = 0.0;
  if (optim::AlgorithmOf(spec.algorithm).traits().per_point) {
    training_waves = static_cast<double>(episodes.candidates) * Waves(repeats, slots);
  } else {
    const int64_t first = std::min(episodes.first_batch, episodes.candidates);
    const int64_t rest = episodes.candidates - first;
    const int64_t later = std::max<int64_t>(episodes.later_batch, 1);
    training_waves = Waves(first * repeats, slots) +
                     static_cast<double>(rest / later) * Waves(later * repeats, slots) +
                     Waves((rest % later) * repeats, slots);
  }
  const int reeval = std::max(spec.algorithm.reeval, 1);
  const double reevaluation_waves =
      static_cast<double>(episodes.reevaluations_max / reeval) * Waves(reeval, slots);
  const double shared_settles_s = (episodes.training_settles_shared ? settle_s : 0.0) +
                                  (episodes.test > 0 && episodes.test_settles_shared ? settle_s : 0.0);
  e.wall_seconds = (training_waves + reevaluation_waves) * training_episode_s +
                   Waves(episodes.test, slots) * test_episode_s + shared_settles_s;
  return e;
}

const base::Fields<JobEstimate>& JobEstimateFields() {
  constexpr int64_t kCount = std::numeric_limits<int64_t>::max();
  constexpr double kBig = std::numeric_limits<double>::max();
  static const auto* fields =
      &(*new base::Fields<JobEstimate>(
            "What a job of the spec would cost (POST /v1/jobs?dry_run=true; docs/jobs.md, \"Cost before "
            "running\"): its episodes, their physics steps, and the core and wall time they take at a "
            "per-step cost measured on this daemon."))
           .Integer("generations", &JobEstimate::generations, 0, kCount, "", "generations the job runs")
           .Integer("episodes", &JobEstimate::episodes, 0, kCount, "",
                    "every episode: training + reevaluation + test episodes, re-evaluations at their most "
                    "(exact unless `exact` is false)")
           .Bool("exact", &JobEstimate::exact,
                 "whether episodes is exact; false when re-evaluations of a new best (a noisy objective) "
                 "make it an upper bound")
           .Integer("training_episodes", &JobEstimate::training_episodes, 0, kCount, "",
                    "episodes charged to the budget (candidates x objective.repeats): progress.evaluations "
                    "once completed")
           .Integer("reevaluation_episodes_min", &JobEstimate::reevaluation_episodes_min, 0, kCount, "",
                    "re-evaluations of a new best at least (algorithm.reeval under noise, else 0)")
           .Integer("reevaluation_episodes_max", &JobEstimate::reevaluation_episodes_max, 0, kCount, "",
                    "re-evaluations of a new best at most (reeval per generation; per candidate for nlopt): "
                    "progress.reevaluations")
           .Integer("test_episodes", &JobEstimate::test_episodes, 0, kCount, "",
                    "the held-out test of the best (test.seeds): progress.test_evaluations")
           .Integer("steps_per_episode", &JobEstimate::steps_per_episode, 0, kCount, "",
                    "(settle_s + duration_s) / dt_s")
           .Integer("settle_steps", &JobEstimate::settle_steps, 0, kCount, "", "settle_s / dt_s of them")
           .Number("physics_steps", &JobEstimate::physics_steps, 0, kBig, "", "episodes x steps_per_episode")
           .Bool("settles_shared", &JobEstimate::settles_shared,
                 "whether the training episodes share one settle (no start jitter: the settled-state cache "
                 "simulates it once)")
           .Integer("settles", &JobEstimate::settles, 0, kCount, "",
                    "settles simulated (one per shared settle, else one per distinct seed)")
           .Number("simulated_steps", &JobEstimate::simulated_steps, 0, kBig, "",
                   "physics_steps less the settles the cache shares: what core_seconds counts")
           .Number("limit_steps", &JobEstimate::limit_steps, 0, kBig, "",
                   "what the job step limit counts (at most 1e11; docs/jobs.md, \"Limits on physics steps\")")
           .Number("core_s_per_step", &JobEstimate::core_s_per_step, 0, kBig, "s",
                   "CPU time of one physics step, measured on this daemon by a probe episode of the spec's "
                   "robot, condition and controller (at most 1 s settle + 2 s control)")
           .Integer("probe_steps", &JobEstimate::probe_steps, 0, kCount, "", "the probe episode's steps")
           .Number("core_seconds", &JobEstimate::core_seconds, 0, kBig, "s",
                   "simulated_steps x core_s_per_step: CPU time of the episodes")
           .Number("wall_seconds", &JobEstimate::wall_seconds, 0, kBig, "s",
                   "on `slots` evaluation slots with the daemon otherwise idle: each batch in waves of "
                   "`slots` episodes")
           .Integer("slots", &JobEstimate::slots, 1, kCount, "",
                    "episodes at once: the daemon's --threads, or its MPI evaluator slots")
           .Integer("ranks", &JobEstimate::ranks, 1, kCount, "", "MPI processes (1 without MPI)");
  return *fields;
}

}  // namespace jobs
