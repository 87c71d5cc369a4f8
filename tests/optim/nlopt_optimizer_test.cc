#include <gtest/gtest.h>

#include <cmath>
#include <thread>

#include "tests/optim/test_objectives.h"

namespace optim {
namespace {

using nlohmann::json;

json Nlopt(const std::string& algorithm, int samples = 10) {
  return {{"name", "nlopt"}, {"nlopt_algorithm", algorithm}, {"samples", samples}};
}

// A saved run: its checkpoint and the evaluations it replays (as the daemon's table holds them).
struct Saved {
  json state;
  std::vector<EvaluationRecord> evaluations;
};

// A saved CRS2 run of 60 evaluations on the sphere in 8 dimensions.
Saved SavedRun(int evaluations = 60) {
  ThreadPool pool(1);
  auto optimizer = testing::Make(Nlopt("GN_CRS2_LM"), 8, 3);
  Saved saved;
  testing::RunToBudget(*optimizer, pool, testing::ShiftedSphere, 3, Budget{std::nullopt, evaluations},
                       &saved.evaluations);
  saved.state = optimizer->Save();
  return saved;
}

TEST(NloptTest, AsksOnePointAtATimeAndCountsGenerationsInBlocksOfSamples) {
  auto optimizer = testing::Make(Nlopt("LN_SBPLX", 4), 5, 1);
  for (int i = 0; i < 9; ++i) {
    const auto batch = optimizer->Ask();
    ASSERT_EQ(batch.size(), 1u);
    EXPECT_EQ(optimizer->batch_offset(), i % 4);
    optimizer->Tell(std::vector<double>{testing::ShiftedSphere(batch[0], 0)});
  }
  EXPECT_EQ(optimizer->evaluations(), 9);
  EXPECT_EQ(optimizer->generation(), 2);                  // floor(9 / 4)
  EXPECT_EQ(optimizer->Save()["state"], json::object());  // the evaluations are the caller's to keep
}

TEST(NloptTest, TheCheckpointDoesNotGrowWithTheGenerations) {
  // 2 and 30 generations of 10 evaluations in 8 dimensions: the evaluations (9 numbers each, 2700 after
  // 30 generations) are not in the checkpoint, which holds the counters and the best only.
  ThreadPool pool(1);
  auto optimizer = testing::Make(Nlopt("LN_SBPLX"), 8, 2);
  testing::RunToBudget(*optimizer, pool, testing::ShiftedSphere, 2, Budget{2, std::nullopt});
  const size_t early = json::to_msgpack(optimizer->Save()).size();
  testing::RunToBudget(*optimizer, pool, testing::ShiftedSphere, 2, Budget{30, std::nullopt});
  ASSERT_EQ(optimizer->evaluations(), 300);
  const size_t late = json::to_msgpack(optimizer->Save()).size();
  EXPECT_LE(late, early + 16) << early << " bytes after 2 generations, " << late << " after 30";
}

TEST(NloptTest, AStateThatHoldsItsEvaluationsStillLoads) {
  // Checkpoints written before the evaluations left them hold [{"x", "score"}] in "state.records": they
  // load without evaluations and continue as the run would have.
  ThreadPool pool(1);
  const Saved saved = SavedRun();
  json legacy = saved.state;
  legacy["state"]["records"] = json::array();
  for (const EvaluationRecord& e : saved.evaluations) {
    legacy["state"]["records"].push_back({{"x", e.genome}, {"score", e.score}});
  }
  auto from_legacy = Load(legacy);
  ASSERT_TRUE(from_legacy.ok()) << from_legacy.error().message;
  auto from_table = Load(saved.state, saved.evaluations);
  ASSERT_TRUE(from_table.ok()) << from_table.error().message;
  EXPECT_EQ(from_legacy.value()->Save(), saved.state);
  EXPECT_EQ(from_legacy.value()->Ask(), from_table.value()->Ask());
  // Without its evaluations a state of 60 evaluations does not load.
  auto bare = Load(saved.state);
  ASSERT_FALSE(bare.ok());
  EXPECT_EQ(bare.error().code, base::ErrorCode::kInvalidState);
}

TEST(NloptTest, EveryAlgorithmImprovesOnItsFirstGeneration) {
  // Each listed algorithm, 400 evaluations on the 8-d sphere: the best must beat the best of the first
  // generation (50 evaluations) - DIRECT, the local methods and the population methods all make progress
  // on a convex quadratic at this budget.
  ThreadPool pool(1);
  for (const auto name : kNloptAlgorithmNames) {
    auto optimizer = testing::Make(Nlopt(std::string(name), 50), 8, 2);
    const auto rows =
        testing::RunToBudget(*optimizer, pool, testing::ShiftedSphere, 2, Budget{std::nullopt, 400});
    ASSERT_EQ(rows.size(), 8u) << name;
    EXPECT_GT(optimizer->best().score, rows.front()["best_m"].get<double>()) << name;
    EXPECT_FALSE(optimizer->failure().has_value()) << name;
  }
}

TEST(NloptTest, ConvergedRunsRestartAndStayReplayable) {
  // A loose xtol_rel ends Nelder-Mead runs quickly; the optimiser starts new runs from fresh random points.
  ThreadPool pool(1);
  auto optimizer = testing::Make(
      {{"name", "nlopt"}, {"nlopt_algorithm", "LN_NELDERMEAD"}, {"xtol_rel", 0.05}, {"samples", 10}}, 3, 4);
  std::vector<EvaluationRecord> evaluations;
  testing::RunToBudget(*optimizer, pool, testing::ShiftedSphere, 4, Budget{std::nullopt, 300}, &evaluations);
  EXPECT_GT(optimizer->population()["restarts"].get<int>(), 1);
  auto loaded = Load(json::parse(optimizer->Save().dump()), evaluations);
  ASSERT_TRUE(loaded.ok()) << loaded.error().message;
  EXPECT_EQ(loaded.value()->population()["restarts"], optimizer->population()["restarts"]);
  EXPECT_EQ(loaded.value()->Ask(), optimizer->Ask());
}

TEST(NloptTest, SaveLoadAfterACutGenerationContinuesBitForBit) {
  // A budget of 37 cuts generation 4 (10-evaluation generations) at 7 points and closes it; raised to 90
  // (an extension), the run goes on with generation 5. Saved at the cut and loaded with the evaluations,
  // it must continue exactly as the optimiser that was never saved.
  ThreadPool pool(1);
  auto whole = testing::Make(Nlopt("LN_BOBYQA"), 8, 5);
  testing::RunToBudget(*whole, pool, testing::NoisySphere, 5, Budget{std::nullopt, 37});
  EXPECT_EQ(whole->generation(), 4);
  EXPECT_EQ(whole->batch_offset(), 0);
  testing::RunToBudget(*whole, pool, testing::NoisySphere, 5, Budget{std::nullopt, 90});
  auto first = testing::Make(Nlopt("LN_BOBYQA"), 8, 5);
  std::vector<EvaluationRecord> evaluations;
  testing::RunToBudget(*first, pool, testing::NoisySphere, 5, Budget{std::nullopt, 37}, &evaluations);
  ASSERT_EQ(evaluations.size(), 37u);
  auto loaded = Load(json::parse(first->Save().dump()), evaluations);
  ASSERT_TRUE(loaded.ok()) << loaded.error().message;
  first.reset();
  auto second = std::move(loaded).value();
  EXPECT_EQ(second->generation(), 4);
  EXPECT_EQ(second->batch_offset(), 0);
  testing::RunToBudget(*second, pool, testing::NoisySphere, 5, Budget{std::nullopt, 90});
  EXPECT_EQ(second->Save(), whole->Save());
  EXPECT_EQ(second->best().genome, whole->best().genome);
}

TEST(NloptTest, TamperedRecordedPointIsReported) {
  Saved saved = SavedRun();
  ASSERT_TRUE(Load(saved.state, saved.evaluations).ok());
  // One ulp in one gene of evaluation 37.
  double& gene = saved.evaluations[37].genome[5];
  gene = std::nextafter(gene, 2.0);
  auto loaded = Load(saved.state, saved.evaluations);
  ASSERT_FALSE(loaded.ok());
  EXPECT_EQ(loaded.error().code, base::ErrorCode::kReplayMismatch);
  EXPECT_EQ(loaded.error().field, "evaluations[37].genome");
}

TEST(NloptTest, RemovedOrExtraRecordsAreReported) {
  const Saved saved = SavedRun();
  // A missing evaluation shifts every later one: the next proposed point mismatches.
  std::vector<EvaluationRecord> removed = saved.evaluations;
  removed.erase(removed.begin() + 20);
  json fewer = saved.state;
  fewer["evaluations"] = 59;
  auto loaded = Load(fewer, removed);
  ASSERT_FALSE(loaded.ok());
  EXPECT_EQ(loaded.error().code, base::ErrorCode::kReplayMismatch);
  EXPECT_EQ(loaded.error().field, "evaluations[20].genome");
  // A changed score that makes an evaluation the best changes NLopt's path or the best: either is
  // reported.
  std::vector<EvaluationRecord> rescored = saved.evaluations;
  rescored[30].score = 1.0;
  EXPECT_FALSE(Load(saved.state, rescored).ok());
  // Counters that disagree with the evaluations are reported, and so are evaluations missing at the end.
  json miscounted = saved.state;
  miscounted["evaluations"] = 61;
  EXPECT_EQ(Load(miscounted, saved.evaluations).error().field, "evaluations");
  std::vector<EvaluationRecord> truncated = saved.evaluations;
  truncated.pop_back();
  EXPECT_EQ(Load(saved.state, truncated).error().code, base::ErrorCode::kInvalidState);
}

TEST(NloptTest, DestructionStopsTheWorkerMidRun) {
  // Destroying while NLopt waits for a score, right after a Tell (NLopt computing), and mid-replay-free
  // continuation of a heavy 96-d COBYLA run: each must join the worker without hanging.
  {
    auto waiting = testing::Make(Nlopt("GN_CRS2_LM"), 8, 1);
    ASSERT_EQ(waiting->Ask().size(), 1u);
  }
  {
    auto computing = testing::Make(Nlopt("LN_COBYLA"), 96, 1);
    for (int i = 0; i < 100; ++i)
      computing->Tell(std::vector<double>{testing::ShiftedSphere(computing->Ask()[0], 0)});
  }
  { auto never_asked = testing::Make(Nlopt("LN_BOBYQA"), 96, 1); }
  SUCCEED();
}

TEST(NloptTest, ConcurrentRunsInOneProcessAreIndependent) {
  // NLopt's generator is thread-local and seeded per worker, so two jobs running at once (as in the
  // daemon) produce what each produces alone.
  auto alone = [](uint64_t seed) {
    ThreadPool pool(1);
    auto optimizer = testing::Make(Nlopt("GN_ISRES"), 8, seed);
    testing::RunToBudget(*optimizer, pool, testing::ShiftedSphere, seed, Budget{std::nullopt, 200});
    return optimizer->Save();
  };
  const json a = alone(1), b = alone(2);
  ThreadPool shared(2);
  json together_a, together_b;
  std::thread job_a([&] {
    auto optimizer = testing::Make(Nlopt("GN_ISRES"), 8, 1);
    testing::RunToBudget(*optimizer, shared, testing::ShiftedSphere, 1, Budget{std::nullopt, 200});
    together_a = optimizer->Save();
  });
  std::thread job_b([&] {
    auto optimizer = testing::Make(Nlopt("GN_ISRES"), 8, 2);
    testing::RunToBudget(*optimizer, shared, testing::ShiftedSphere, 2, Budget{std::nullopt, 200});
    together_b = optimizer->Save();
  });
  job_a.join();
  job_b.join();
  EXPECT_EQ(together_a, a);
  EXPECT_EQ(together_b, b);
  EXPECT_NE(a, b);
}

TEST(NloptTest, EvaluationBudgetStopsExactly) {
  ThreadPool pool(1);
  auto optimizer = testing::Make(Nlopt("GN_CRS2_LM", 10), 8, 1);
  const auto rows =
      testing::RunToBudget(*optimizer, pool, testing::ShiftedSphere, 1, Budget{std::nullopt, 35});
  EXPECT_EQ(optimizer->evaluations(), 35);
  // Three complete generations and the cut fourth one (5 evaluations), with a row as every generation
  // of a job has.
  ASSERT_EQ(rows.size(), 4u);
  EXPECT_EQ(rows.back()["generation"], 4);
  EXPECT_EQ(rows.back()["evaluations"], 35);
}

}  // namespace
}  // namespace optim
