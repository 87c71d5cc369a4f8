#include <gtest/gtest.h>

#include <cmath>

#include "tests/optim/test_objectives.h"

namespace optim {
namespace {

// Random search is the sanity floor. Its best error after N uniform samples must lie more than 2 sd
// below the mean error E0 of one uniform sample (closed forms in test_objectives.h; the error is a sum of
// 96 independent terms, nearly normal). For one sample P(error < E0 - 2 sd) ~ 0.023, so all N = 5000
// missing it has probability ~ 0.977^5000 ~ 1e-50.
TEST(RandomSearchTest, BestOfManySamplesIsFarBelowTheMeanError) {
  ThreadPool pool(2);
  auto optimizer = testing::Make({{"name", "random"}}, 96, 1);
  testing::RunToBudget(*optimizer, pool, testing::ShiftedSphere, 1, Budget{std::nullopt, 5000});
  const double e0 = testing::SphereUniformMeanError(96);
  const double sd = std::sqrt(testing::SphereUniformVariance(96));
  EXPECT_LT(-optimizer->best().score, e0 - 2.0 * sd);

  // The same on the Rastrigin, with moments by quadrature.
  auto rastrigin = testing::Make({{"name", "random"}}, 96, 2);
  testing::RunToBudget(*rastrigin, pool, testing::SeparableRastrigin, 2, Budget{std::nullopt, 5000});
  const auto [r0, variance] = testing::RastriginUniformMoments(96);
  EXPECT_LT(-rastrigin->best().score, r0 - 2.0 * std::sqrt(variance));
}

TEST(RandomSearchTest, SamplesAreUniformInTheBox) {
  // Over 50 x 96 genes, the mean gene is 1/2 within 5 sd (sd sqrt(1/12 / 4800)).
  auto optimizer = testing::Make({{"name", "random"}}, 96, 3);
  double sum = 0.0;
  int count = 0;
  for (const auto& genome : optimizer->Ask()) {
    for (double gene : genome) {
      sum += gene;
      ++count;
    }
  }
  EXPECT_EQ(count, 50 * 96);
  EXPECT_NEAR(sum / count, 0.5, 5.0 * std::sqrt(1.0 / 12.0 / count));
  // Different generations get different batches.
  const auto first = optimizer->Ask();
  optimizer->Tell(std::vector<double>(first.size(), 0.0));
  EXPECT_NE(optimizer->Ask(), first);
}

}  // namespace
}  // namespace optim
