// The held-out test of a policy (DESIGN.md §12, "test"; docs/jobs.md, "Test fitness"): the policy run on T
// fresh seeds optim::TestSeed(job seed, i) that training never used, under its condition with the start
// jitter set to the test perturbation, and summarised as the `test` block stored with the policy. The
// episodes run as an evaluation job's do (EvaluateSeeds: the episode pool, the MPI ranks under MPI),
// so POST /v1/policies/{id}/evaluate on the block's episode_seeds and condition gives the same distances.
#pragma once

#include <cstdint>
#include <nlohmann/json.hpp>
#include <optional>
#include <stop_token>

#include "jobs/error.h"
#include "jobs/job.h"
#include "jobs/spec.h"
#include "store/records.h"

namespace jobs {

// What one held-out test evaluates, validated: the episodes (as an evaluation job's spec: the policy's
// signals on its robot and episode under the test condition, one episode per test seed), the test's
// parameters, and the policy body it belongs to (without "test").
struct PolicyTestPlan {
  EvaluationSpec episodes;
  TestSpec test;
  nlohmann::json tested;
};

// The test of stored `policy` with `test` on the seeds optim::TestSeed(base_seed, i), i < test.seeds
// (base_seed: the seed of the policy's job; 0 for an imported policy). Errors: kInvalid on "seeds" when
// test.seeds is 0 (a job's test block that disables the test), on "episode" when the policy's episode
// is over the steps of an episode; kCorrupt when the stored policy cannot be read.
Result<PolicyTestPlan> PlanPolicyTest(const store::PolicyRecord& policy, uint64_t base_seed,
                                      const TestSpec& test);

// The test stored in `policy`, if it is the one `plan` computes (the same episode seeds, the same
// perturbation): the test is computed once, then read.
std::optional<nlohmann::json> StoredTest(const store::PolicyRecord& policy, const PolicyTestPlan& plan);

// Runs the plan's episodes on `pool` (EvaluateSeeds) and summarises them: the test block {"mean_m",
// "sd_m", "ci95_m" ([low, high], Student t; sd and CI null for one seed), "seeds", "perturbation":
// {"start_jitter_m"}, "episode_seeds", "distances_m"}. The same plan gives the same block bit for bit
// (any thread count, MPI ranks, interruption). Errors: kStopped when `stop` was raised; kInvalidSpec.
Result<nlohmann::json> RunPolicyTest(const PolicyTestPlan& plan, EpisodePool& pool, sim::SettledCache* cache,
                                     std::stop_token stop, ObserveEvaluationFn observe);

// The store's update that records `test` (RunPolicyTest's block) as the test of the plan's policy.
store::PolicyTestUpdate TestUpdate(const PolicyTestPlan& plan, nlohmann::json test);

// A figure of the held-out test in a stored policy's body (its "test"), if it has been tested and has
// it: TestMean is its "mean_m" [m], what an experiment compares runs by (a run's best policy,
// Store::BestPolicy).
std::optional<double> TestFigure(const nlohmann::json& policy_body, const char* key);
inline std::optional<double> TestMean(const nlohmann::json& policy_body) {
  return TestFigure(policy_body, "mean_m");
}

// The JSON Schema of the test block (the API document's PolicyTest).
nlohmann::json PolicyTestSchema();

}  // namespace jobs
