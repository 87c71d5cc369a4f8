#include <gtest/gtest.h>

#include <cmath>

#include "tests/optim/test_objectives.h"

namespace optim {
namespace {

using nlohmann::json;

TEST(CmaesTest, DefaultPopulationIsHansensLambda) {
  // lambda = 4 + floor(3 ln d): d = 96 gives 4 + floor(13.69) = 17; d = 10 gives 4 + 6 = 10.
  EXPECT_EQ(testing::Make({{"name", "cmaes"}}, 96, 1)->Ask().size(), 17u);
  EXPECT_EQ(testing::Make({{"name", "cmaes"}}, 10, 1)->Ask().size(), 10u);
  EXPECT_EQ(testing::Make({{"name", "cmaes"}, {"population", 30}}, 10, 1)->Ask().size(), 30u);
}

TEST(CmaesTest, ConvergesOnASmallSphere) {
  // CMA-ES converges linearly on the sphere; on d = 10 with 4000 evaluations (400 generations) the error
  // falls many orders of magnitude below sigma0^2 d = 0.9. 1e-8 leaves a wide margin (trials reach
  // ~1e-26) while failing any broken update, which stalls far above it.
  ThreadPool pool(1);
  auto optimizer = testing::Make({{"name", "cmaes"}}, 10, 6);
  testing::RunToBudget(*optimizer, pool, testing::ShiftedSphere, 6, Budget{std::nullopt, 4000});
  EXPECT_LT(-optimizer->best().score, 1e-8);
}

TEST(CmaesTest, AdaptsToAnIllConditionedEllipsoid) {
  // f = -sum 10^(6 i / (d-1)) (x_i - c_i)^2 (condition number 1e6; ~2e4 at the first generation). An
  // isotropic search is limited by the narrowest axis (the centralized EA ends near 16 with the same
  // budget); with covariance adaptation the error falls below 1e-6 within 6000 evaluations on d = 8
  // (trial: ~1e-27).
  auto ellipsoid = [](std::span<const double> x, uint64_t) {
    double sum = 0.0;
    for (size_t i = 0; i < x.size(); ++i) {
      const double scale = std::pow(10.0, 6.0 * static_cast<double>(i) / static_cast<double>(x.size() - 1));
      sum += scale * (x[i] - testing::Centre(i)) * (x[i] - testing::Centre(i));
    }
    return -sum;
  };
  ThreadPool pool(1);
  auto optimizer = testing::Make({{"name", "cmaes"}}, 8, 2);
  testing::RunToBudget(*optimizer, pool, ellipsoid, 2, Budget{std::nullopt, 6000});
  EXPECT_LT(-optimizer->best().score, 1e-6);
}

TEST(CmaesTest, PeriodicGenesWrapInsteadOfClipping) {
  // sigma0 = 1 puts many samples outside [0, 1]: the plain gene 0 is clipped onto exactly 0 or 1, the
  // periodic gene 1 is wrapped into [0, 1) and never lands exactly on an end.
  auto optimizer = testing::Make({{"name", "cmaes"}, {"sigma0", 1.0}}, 2, 4, Problem{false, {1}, {}});
  int clipped = 0, periodic_at_an_end = 0;
  for (int generation = 0; generation < 5; ++generation) {
    const auto batch = optimizer->Ask();
    std::vector<double> scores;
    for (const auto& genome : batch) {
      clipped += genome[0] == 0.0 || genome[0] == 1.0;
      periodic_at_an_end += genome[1] == 0.0 || genome[1] == 1.0;
      EXPECT_GE(genome[1], 0.0);
      EXPECT_LT(genome[1], 1.0);
      scores.push_back(-genome[0]);
    }
    optimizer->Tell(scores);
  }
  EXPECT_GT(clipped, 0);
  EXPECT_EQ(periodic_at_an_end, 0);
  // The mean stays in the box too (the saved state requires it).
  EXPECT_TRUE(Load(optimizer->Save()).ok());
}

TEST(CmaesTest, CandidatesAreClippedIntoTheBox) {
  // A huge sigma0 puts most raw samples outside [0,1]; Ask must still hand out genes in the box.
  auto optimizer = testing::Make({{"name", "cmaes"}, {"sigma0", 1.0}}, 20, 3);
  int on_face = 0;
  for (const auto& genome : optimizer->Ask()) {
    for (double gene : genome) {
      EXPECT_GE(gene, 0.0);
      EXPECT_LE(gene, 1.0);
      on_face += gene == 0.0 || gene == 1.0;
    }
  }
  EXPECT_GT(on_face, 0);
}

}  // namespace
}  // namespace optim
