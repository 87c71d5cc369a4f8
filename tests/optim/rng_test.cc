#include "optim/rng.h"

#include <gtest/gtest.h>

#include <cmath>
#include <map>
#include <optional>
#include <set>
#include <string>
#include <thread>
#include <vector>

namespace optim {
namespace {

TEST(RngTest, SameSeedGivesSameSequence) {
  Rng a(42), b(42), c(43);
  bool differs = false;
  for (int i = 0; i < 100; ++i) {
    const uint64_t x = a.Next();
    EXPECT_EQ(x, b.Next());
    differs = differs || x != c.Next();
  }
  EXPECT_TRUE(differs);
}

TEST(RngTest, UniformHasTheMomentsOfU01) {
  // For U(0,1): mean 1/2, variance 1/12. With N samples the sample mean has sd sqrt(1/12 / N); the test
  // allows 5 sd (a false failure has probability ~6e-7, and the seed is fixed anyway).
  constexpr int kN = 100000;
  Rng rng(7);
  double sum = 0.0, sum_sq = 0.0;
  for (int i = 0; i < kN; ++i) {
    const double u = rng.Uniform();
    ASSERT_GE(u, 0.0);
    ASSERT_LT(u, 1.0);
    sum += u;
    sum_sq += u * u;
  }
  const double mean = sum / kN, var = sum_sq / kN - mean * mean;
  EXPECT_NEAR(mean, 0.5, 5.0 * std::sqrt(1.0 / 12.0 / kN));
  // Var of (u - 1/2)^2 is 1/80 - 1/144 = 1/180, so the sample variance has sd ~ sqrt(1/180 / N).
  EXPECT_NEAR(var, 1.0 / 12.0, 5.0 * std::sqrt(1.0 / 180.0 / kN));
}

TEST(RngTest, UniformIntCoversEveryResidueEvenly) {
  // Counts of each of 3 values in N draws are Binomial(N, 1/3): sd sqrt(N * 1/3 * 2/3).
  constexpr int kN = 30000;
  Rng rng(9);
  int counts[3] = {0, 0, 0};
  for (int i = 0; i < kN; ++i) {
    const uint64_t k = rng.UniformInt(3);
    ASSERT_LT(k, 3u);
    ++counts[k];
  }
  for (int count : counts) EXPECT_NEAR(count, kN / 3.0, 5.0 * std::sqrt(kN * (1.0 / 3.0) * (2.0 / 3.0)));
  EXPECT_EQ(rng.UniformInt(1), 0u);
}

TEST(RngTest, NormalHasZeroMeanAndUnitVariance) {
  // Sample mean sd 1/sqrt(N); sample variance sd sqrt(2/N) for a normal.
  constexpr int kN = 100000;
  Rng rng(11);
  double sum = 0.0, sum_sq = 0.0;
  for (int i = 0; i < kN; ++i) {
    const double z = rng.Normal();
    sum += z;
    sum_sq += z * z;
  }
  const double mean = sum / kN, var = sum_sq / kN - mean * mean;
  EXPECT_NEAR(mean, 0.0, 5.0 / std::sqrt(kN));
  EXPECT_NEAR(var, 1.0, 5.0 * std::sqrt(2.0 / kN));
}

TEST(RngTest, JsonRoundTripContinuesTheSequence) {
  Rng rng(5);
  for (int i = 0; i < 17; ++i) rng.Next();
  const nlohmann::json j = rng;
  Rng loaded = RngFromJson(nlohmann::json::parse(j.dump()), "rng").value();
  EXPECT_EQ(loaded, rng);
  for (int i = 0; i < 10; ++i) EXPECT_EQ(loaded.Next(), rng.Next());
}

TEST(RngTest, AllZeroStateIsRejected) {
  const nlohmann::json j = {{"xoshiro256ss", {0, 0, 0, 0}}};
  ASSERT_FALSE(RngFromJson(j, "rng").ok());
  EXPECT_EQ(RngFromJson(j, "rng").error().message, "all-zero xoshiro256** state");
}

TEST(RngTest, AStateOfAnotherShapeIsRejectedWithoutAnException) {
  for (const char* text :
       {R"({"xoshiro256ss": [1, 2]})", R"({"xoshiro256ss": [1, 2, 3, 4, 5]})", R"({"xoshiro256ss": "1234"})",
        R"({"xoshiro": [1, 2, 3, 4]})", R"("zero")", "null", "[1, 2, 3, 4]"}) {
    const nlohmann::json j = nlohmann::json::parse(text);
    std::optional<base::Result<Rng>> loaded;
    EXPECT_NO_THROW(loaded.emplace(RngFromJson(j, "rng"))) << text;
    ASSERT_TRUE(loaded.has_value());
    EXPECT_FALSE(loaded->ok()) << text;
  }
}

TEST(RngTest, StateWordsThatAreNotUint64AreRejected) {
  // Found by tests/fuzz (optim_load, corpus/optim_load/regression_rng_float_word.json): a float word
  // converted to uint64_t with undefined behaviour; negative or fractional words were truncated.
  for (const char* words :
       {"[1, 7.4e38, 3, 4]", "[1, 2.5, 3, 4]", "[1, -2, 3, 4]", "[1, 2, 3]", "[1, \"2\", 3, 4]"}) {
    const nlohmann::json j = {{"xoshiro256ss", nlohmann::json::parse(words)}};
    EXPECT_FALSE(RngFromJson(j, "rng").ok()) << words;
  }
}

TEST(RngDeathTest, UnseededGeneratorAborts) {
  Rng unseeded;
  EXPECT_FALSE(unseeded.seeded());
  EXPECT_DEATH(unseeded.Next(), "seeded");
}

TEST(EvaluationSeedTest, IsAPureFunctionOfItsArguments) {
  EXPECT_EQ(EvaluationSeed(1, 2, 3), EvaluationSeed(1, 2, 3));
  // Swapping arguments between positions gives different seeds.
  EXPECT_NE(EvaluationSeed(1, 2, 3), EvaluationSeed(1, 3, 2));
  EXPECT_NE(EvaluationSeed(1, 2, 3), EvaluationSeed(2, 1, 3));
  EXPECT_NE(EvaluationSeed(0, 0, 0), 0u);
}

TEST(EvaluationSeedTest, HasNoCollisionsOverAGridOfJobsGenerationsAndIndices) {
  std::set<uint64_t> seen;
  for (uint64_t job = 0; job < 4; ++job) {
    for (uint64_t g = 0; g < 100; ++g) {
      for (uint64_t i = 0; i < 100; ++i) seen.insert(EvaluationSeed(job, g, i));
    }
  }
  EXPECT_EQ(seen.size(), 4u * 100u * 100u);
}

TEST(EvaluationSeedTest, DoesNotDependOnTheCallingThread) {
  std::vector<uint64_t> here, there;
  for (uint64_t i = 0; i < 64; ++i) here.push_back(EvaluationSeed(9, i / 8, i % 8));
  std::thread worker([&] {
    for (uint64_t i = 0; i < 64; ++i) there.push_back(EvaluationSeed(9, i / 8, i % 8));
  });
  worker.join();
  EXPECT_EQ(here, there);
}

TEST(RngTest, ShuffleGivesEveryOrderOfThreeEquallyOften) {
  // 6 orders of {0, 1, 2}, 60000 shuffles: each order 10000 +- 5 sd (sd = sqrt(60000 * 1/6 * 5/6) = 91).
  Rng rng(5);
  std::map<std::vector<int>, int> seen;
  for (int i = 0; i < 60000; ++i) {
    std::vector<int> items = {0, 1, 2};
    rng.Shuffle(items);
    ++seen[items];
  }
  ASSERT_EQ(seen.size(), 6u);
  for (const auto& [order, count] : seen) EXPECT_NEAR(count, 10000, 5 * 91.3);
  // Deterministic: the same seed, the same order.
  Rng a(8), b(8);
  std::vector<int> x(20), y(20);
  for (int i = 0; i < 20; ++i) x[static_cast<size_t>(i)] = y[static_cast<size_t>(i)] = i;
  a.Shuffle(x);
  b.Shuffle(y);
  EXPECT_EQ(x, y);
}

TEST(ReevaluationSeedTest, IsDisjointFromEvaluationSeeds) {
  std::set<uint64_t> evaluation;
  for (uint64_t g = 0; g < 100; ++g) {
    for (uint64_t i = 0; i < 100; ++i) evaluation.insert(EvaluationSeed(3, g, i));
  }
  for (uint64_t s = 0; s < 100; ++s) {
    for (uint64_t i = 0; i < 100; ++i) EXPECT_EQ(evaluation.count(ReevaluationSeed(3, s, i)), 0u);
  }
}

// The held-out test seeds of a job are none of the seeds its training (generations x candidates x
// repeats) or its re-evaluations (streams x seeds) used, nor each other; and they are the job's own (two
// job seeds give two sets).
TEST(TestSeedTest, IsDisjointFromTrainingAndReevaluationSeeds) {
  for (uint64_t job : {0ull, 1ull, 11ull, 0xffffffffffffffffull}) {
    std::set<uint64_t> training;
    for (uint64_t g = 0; g < 200; ++g) {
      for (uint64_t i = 0; i < 200; ++i) {
        training.insert(EvaluationSeed(job, g, i));
        training.insert(ReevaluationSeed(job, g, i));
      }
    }
    std::set<uint64_t> test;
    for (uint64_t i = 0; i < 1000; ++i) {
      EXPECT_EQ(training.count(TestSeed(job, i)), 0u) << "job " << job << " test seed " << i;
      test.insert(TestSeed(job, i));
    }
    EXPECT_EQ(test.size(), 1000u);
  }
  EXPECT_NE(TestSeed(1, 0), TestSeed(2, 0));
  EXPECT_EQ(TestSeed(7, 3), TestSeed(7, 3));
}

}  // namespace
}  // namespace optim
