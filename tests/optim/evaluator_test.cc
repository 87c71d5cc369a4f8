#include "optim/evaluator.h"

#include <gtest/gtest.h>

#include <atomic>
#include <cmath>
#include <future>
#include <map>
#include <mutex>
#include <set>
#include <stdexcept>
#include <thread>

#include "optim/rng.h"
#include "tests/optim/test_objectives.h"

namespace optim {
namespace {

// An objective whose value is its seed's top 53 bits (exact in a double), so results name their seeds.
double SeedValue(std::span<const double> /*genome*/, uint64_t seed) {
  return static_cast<double>(seed >> 11);
}

std::vector<Genome> SomeGenomes(int count, int dimension) {
  Rng rng(123);
  std::vector<Genome> genomes;
  for (int i = 0; i < count; ++i) {
    Genome g(static_cast<size_t>(dimension));
    for (double& x : g) x = rng.Uniform();
    genomes.push_back(g);
  }
  return genomes;
}

TEST(EvaluateBatchTest, EachEvaluationGetsTheSeedOfItsIndex) {
  ThreadPool pool(2);
  const auto genomes = SomeGenomes(10, 3);
  auto scores = EvaluateBatch(pool, SeedValue, genomes, /*job_seed=*/7, /*generation=*/4, ObjectiveSpec{});
  ASSERT_TRUE(scores.ok());
  for (size_t j = 0; j < genomes.size(); ++j) {
    EXPECT_EQ(scores.value()[j], static_cast<double>(EvaluationSeed(7, 4, j) >> 11));
  }
  // An offset batch (nlopt asks one point at a time) continues the indices.
  auto offset = EvaluateBatch(pool, SeedValue, std::span(genomes).subspan(0, 1), 7, 4, ObjectiveSpec{},
                              /*first_index=*/6);
  EXPECT_EQ(offset.value()[0], static_cast<double>(EvaluationSeed(7, 4, 6) >> 11));
}

TEST(EvaluateBatchTest, RepeatsAreAveragedInRepeatOrder) {
  // Reference: repeat r of genome j has index j * R + r; the mean sums r = 0..R-1 in order.
  constexpr int kRepeats = 3;
  ThreadPool pool(2);
  const auto genomes = SomeGenomes(5, 2);
  auto noisy = [](std::span<const double> g, uint64_t seed) { return testing::NoisySphere(g, seed); };
  auto scores = EvaluateBatch(pool, noisy, genomes, 11, 2, ObjectiveSpec{kRepeats});
  ASSERT_TRUE(scores.ok());
  for (size_t j = 0; j < genomes.size(); ++j) {
    double sum = 0.0;
    for (int r = 0; r < kRepeats; ++r) sum += noisy(genomes[j], EvaluationSeed(11, 2, j * kRepeats + r));
    EXPECT_EQ(scores.value()[j], sum / kRepeats);
  }
}

// With common random numbers every candidate of a generation sees the same `repeats` seeds, those of
// repeats 0..R-1 of the generation (EvaluationSeed index r), in every batch of it (nlopt's offsets too);
// another generation sees others. Without them each candidate has seeds of its own.
TEST(EvaluateBatchTest, CommonRandomNumbersGiveEveryCandidateTheSameSeeds) {
  constexpr int kRepeats = 3;
  ThreadPool pool(2);
  const auto genomes = SomeGenomes(4, 2);
  // The seeds each candidate saw: an objective that records them (and scores by the seed alone).
  std::mutex mu;
  std::map<const double*, std::set<uint64_t>> seen;
  auto recording = [&](std::span<const double> g, uint64_t seed) {
    std::lock_guard lock(mu);
    seen[g.data()].insert(seed);
    return SeedValue(g, seed);
  };
  const ObjectiveSpec crn{kRepeats, /*common_random_numbers=*/true};
  auto scores = EvaluateBatch(pool, recording, genomes, 11, 2, crn);
  ASSERT_TRUE(scores.ok());
  std::set<uint64_t> expected;
  double sum = 0.0;
  for (uint64_t r = 0; r < kRepeats; ++r) {
    expected.insert(EvaluationSeed(11, 2, r));
    sum += SeedValue({}, EvaluationSeed(11, 2, r));
  }
  ASSERT_EQ(seen.size(), genomes.size());
  for (const Genome& g : genomes) EXPECT_EQ(seen[g.data()], expected);
  // Equal draws, so equal scores for candidates whose score depends on the seed alone.
  for (double score : scores.value()) EXPECT_EQ(score, sum / kRepeats);
  // A later batch of the same generation (an offset) sees the same seeds; the next generation others.
  seen.clear();
  ASSERT_TRUE(EvaluateBatch(pool, recording, std::span(genomes).subspan(0, 1), 11, 2, crn, 3).ok());
  EXPECT_EQ(seen[genomes[0].data()], expected);
  seen.clear();
  ASSERT_TRUE(EvaluateBatch(pool, recording, std::span(genomes).subspan(0, 1), 11, 3, crn).ok());
  for (uint64_t seed : seen[genomes[0].data()]) EXPECT_FALSE(expected.contains(seed));
  // Without them, no two candidates share a seed.
  seen.clear();
  ASSERT_TRUE(EvaluateBatch(pool, recording, genomes, 11, 2, ObjectiveSpec{kRepeats}).ok());
  std::set<uint64_t> all;
  for (const auto& [genome, seeds] : seen) {
    EXPECT_EQ(seeds.size(), size_t{kRepeats});
    all.insert(seeds.begin(), seeds.end());
  }
  EXPECT_EQ(all.size(), genomes.size() * kRepeats);
}

TEST(EvaluateBatchTest, ResultsAreBitIdenticalForAnyThreadCount) {
  const auto genomes = SomeGenomes(64, 96);
  std::vector<std::vector<double>> results;
  for (int threads : {1, 2, 3}) {
    ThreadPool pool(threads);
    EXPECT_EQ(pool.size(), threads);
    results.push_back(EvaluateBatch(pool, testing::NoisySphere, genomes, 5, 9, ObjectiveSpec{2}).value());
  }
  EXPECT_EQ(results[0], results[1]);
  EXPECT_EQ(results[0], results[2]);
}

TEST(EvaluateBatchTest, DefaultPoolUsesEveryCore) {
  ThreadPool pool;
  EXPECT_EQ(pool.size(), static_cast<int>(std::max(1u, std::thread::hardware_concurrency())));
}

TEST(EvaluateBatchTest, ConcurrentBatchesOnOneSharedPoolGiveTheirOwnResults) {
  // Two "jobs" submit to the same pool at once; each gets what it would get alone.
  ThreadPool pool(2);
  const auto a = SomeGenomes(40, 8), b = SomeGenomes(30, 8);
  const auto alone_a = EvaluateBatch(pool, testing::NoisySphere, a, 1, 0, ObjectiveSpec{}).value();
  const auto alone_b = EvaluateBatch(pool, testing::NoisySphere, b, 2, 0, ObjectiveSpec{}).value();
  std::vector<double> together_a, together_b;
  std::thread job_a(
      [&] { together_a = EvaluateBatch(pool, testing::NoisySphere, a, 1, 0, ObjectiveSpec{}).value(); });
  std::thread job_b(
      [&] { together_b = EvaluateBatch(pool, testing::NoisySphere, b, 2, 0, ObjectiveSpec{}).value(); });
  job_a.join();
  job_b.join();
  EXPECT_EQ(together_a, alone_a);
  EXPECT_EQ(together_b, alone_b);
}

TEST(EvaluateBatchTest, StopRequestReturnsEarlyWithCancelled) {
  // The only worker is held by a gate task, so the batch's tasks are all still queued when the stop is
  // requested: the call must return "cancelled" without waiting for the gate, and the skipped tasks
  // must never call the objective.
  ThreadPool pool(1);
  std::promise<void> gate;
  std::shared_future<void> gate_open = gate.get_future().share();
  pool.Submit([gate_open] { gate_open.wait(); });
  std::atomic<int> calls = 0;
  auto counting = [&](std::span<const double>, uint64_t) {
    ++calls;
    return 0.0;
  };
  const auto genomes = SomeGenomes(20, 2);
  std::stop_source stop;
  Result<std::vector<double>> result = Error{};
  std::thread job(
      [&] { result = EvaluateBatch(pool, counting, genomes, 1, 0, ObjectiveSpec{}, 0, stop.get_token()); });
  stop.request_stop();
  job.join();  // returns while the gate still blocks the pool
  ASSERT_FALSE(result.ok());
  EXPECT_EQ(result.error().code, base::ErrorCode::kCancelled);
  gate.set_value();
  // The pool still works after a cancelled batch, and the skipped tasks called nothing.
  EXPECT_TRUE(EvaluateBatch(pool, SeedValue, genomes, 1, 0, ObjectiveSpec{}).ok());
  EXPECT_EQ(calls.load(), 0);
}

TEST(EvaluateBatchTest, ThrowingObjectiveFailsTheBatch) {
  ThreadPool pool(2);
  auto throwing = [](std::span<const double> g, uint64_t) -> double {
    if (g[0] > 0.5) throw std::runtime_error("boom");
    return 1.0;
  };
  std::vector<Genome> genomes = {{0.1}, {0.9}, {0.2}};
  auto result = EvaluateBatch(pool, throwing, genomes, 1, 0, ObjectiveSpec{});
  ASSERT_FALSE(result.ok());
  EXPECT_EQ(result.error().code, base::ErrorCode::kObjectiveFailed);
  EXPECT_NE(result.error().message.find("evaluation 1"), std::string::npos);
}

TEST(ReevaluateTest, ReturnsMeanAndSampleSdOfFreshSeeds) {
  // Reference: scores are the objective at ReevaluationSeed(job, stream, i); mean and sd (n - 1) summed
  // in seed order.
  constexpr int kReeval = 8;
  ThreadPool pool(2);
  const Genome genome = {0.3, 0.6};
  auto uniform_of_seed = [](std::span<const double>, uint64_t seed) { return Rng(seed).Uniform(); };
  auto result = Reevaluate(pool, uniform_of_seed, genome, 4, 17, kReeval);
  ASSERT_TRUE(result.ok());
  double sum = 0.0;
  std::vector<double> expected;
  for (int i = 0; i < kReeval; ++i) {
    expected.push_back(uniform_of_seed(genome, ReevaluationSeed(4, 17, i)));
    sum += expected.back();
  }
  const double mean = sum / kReeval;
  double squares = 0.0;
  for (double s : expected) squares += (s - mean) * (s - mean);
  EXPECT_EQ(result->scores, expected);
  EXPECT_EQ(result->mean, mean);
  EXPECT_EQ(result->sd, std::sqrt(squares / (kReeval - 1)));
  // One re-evaluation has no spread.
  EXPECT_EQ(Reevaluate(pool, uniform_of_seed, genome, 4, 17, 1)->sd, 0.0);
}

TEST(ReevaluateTest, UsesSeedsDistinctFromTheGenerationSeeds) {
  ThreadPool pool(1);
  const Genome genome = {0.5};
  auto reeval = Reevaluate(pool, SeedValue, genome, 3, 0, 50).value();
  auto batch = EvaluateBatch(pool, SeedValue, std::vector<Genome>(50, genome), 3, 0, ObjectiveSpec{}).value();
  for (double r : reeval.scores) EXPECT_EQ(std::count(batch.begin(), batch.end(), r), 0);
}

}  // namespace
}  // namespace optim
