// The cost of an optimisation job before it runs (POST /v1/jobs?dry_run=true, `tensegrity submit
// --dry-run`; docs/jobs.md, "Cost before running"): the episodes its budget implies, the physics steps
// they take, and the core and wall time they cost at a per-step cost measured on this machine.
#pragma once

#include <cstdint>
#include <nlohmann/json.hpp>

#include "base/fields.h"
#include "jobs/error.h"
#include "jobs/spec.h"

namespace jobs {

// The episodes a job of a spec runs, counted before it runs.
struct JobEpisodes {
  // Generations it runs (its history rows) and the candidates it evaluates in them.
  int64_t generations = 0;
  int64_t candidates = 0;
  // Episodes charged to the budget, candidates x repeats: the job's progress.evaluations once completed.
  int64_t training = 0;
  // Re-evaluations of a new best on `reeval` fresh seeds (a noisy objective with reeval > 0): at least one
  // (the first candidate told is a new best), at most one per Tell of the optimiser (one per generation;
  // one per candidate for an algorithm that asks one point at a time, nlopt). progress.reevaluations.
  int64_t reevaluations_min = 0;
  int64_t reevaluations_max = 0;
  // The held-out test of the reported best (the spec's test.seeds): progress.test_evaluations.
  int64_t test = 0;
  // Settles simulated: 1 for a group of episodes whose settle does not depend on the seed (no start
  // jitter: the settled-state cache shares it, sim::SettledCache), else one per distinct seed (with common
  // random numbers the candidates of a generation share their `repeats` seeds).
  bool training_settles_shared = false;
  bool test_settles_shared = false;
  int64_t settles = 0;
  // The candidates of the first generation and of every later one (the optimiser's own batches).
  int64_t first_batch = 0;
  int64_t later_batch = 0;
};

// Counts the episodes of `spec` (validated by ParseJobSpec): the optimiser of the spec is made and
// asked for its first two generations with made-up scores (no physics), which gives its batches, and the
// budget (generations, evaluations, cut to fit as the run cuts it), the end the algorithm reaches by
// itself when that is known before it runs (optim Exhaustion) and the repeats give the rest in closed
// form. Assumes every generation after the second asks what the second asked (true of every registered
// algorithm), and that an NLopt run does not end by itself earlier. Errors: kInvalidField when the
// optimiser cannot be made (as a submission of the spec would fail).
Result<JobEpisodes> CountJobEpisodes(const JobSpec& spec);

// A per-step cost measured on this machine: a probe episode of the spec's own robot, condition, episode
// step and controller family (a random genome drawn from the spec's seed), shortened to at most
// kProbeSettle_s + kProbeControl_s, timed by the calling thread's CPU clock, the fastest of kProbeRuns
// runs (about 20 ms each at the default step).
inline constexpr double kProbeSettle_s = 1.0;
inline constexpr double kProbeControl_s = 2.0;
inline constexpr int kProbeRuns = 2;
struct StepCost {
  double core_s_per_step = 0.0;  // [s] of one core, world construction included
  int64_t probe_steps = 0;
};
// The probe's set-up as text: two specs with the same key have the same probe (the cache key of a caller
// that keeps measured costs).
std::string StepCostKey(const JobSpec& spec);
StepCost MeasureStepCost(const JobSpec& spec);

// The estimate of a job: its episodes, their steps, and their cost on `slots` evaluation slots (the
// daemon's --threads, or its MPI evaluator slots over `ranks` processes) with the daemon otherwise idle.
struct JobEstimate {
  int64_t generations = 0;
  int64_t episodes = 0;  // training + reevaluations_max + test: at most (exact when reevaluations are fixed)
  bool exact = true;     // false when re-evaluations make `episodes` an upper bound
  int64_t training_episodes = 0;
  int64_t reevaluation_episodes_min = 0;
  int64_t reevaluation_episodes_max = 0;
  int64_t test_episodes = 0;
  int64_t steps_per_episode = 0;  // (settle_s + duration_s) / dt_s
  int64_t settle_steps = 0;       // settle_s / dt_s of it
  double physics_steps = 0.0;     // episodes x steps_per_episode
  bool settles_shared = false;    // training's settle shared by every training episode
  int64_t settles = 0;            // settles simulated
  double simulated_steps = 0.0;   // physics_steps less the settles the cache shares
  double limit_steps = 0.0;       // what the job step limit counts (JobStepBound), at most kMaxStepsPerJob
  double core_s_per_step = 0.0;
  int64_t probe_steps = 0;
  double core_seconds = 0.0;  // simulated_steps x core_s_per_step
  double wall_seconds = 0.0;  // the batches in waves of `slots` episodes
  int64_t slots = 1;
  int64_t ranks = 1;
};

// The estimate of `spec` from its counted `episodes` and a measured `cost`, on `slots` slots of `ranks`
// processes. Wall time: each batch of n episodes takes ceil(n / slots) episode times (a generation is a
// barrier, docs/mpi.md), an episode time being its simulated steps x the per-step cost.
JobEstimate EstimateJob(const JobSpec& spec, const JobEpisodes& episodes, const StepCost& cost, int slots,
                        int ranks);

// The reply record's declaration (its JSON and its schema for the API document).
const base::Fields<JobEstimate>& JobEstimateFields();

}  // namespace jobs
