#include "optim/driver.h"

#include <gtest/gtest.h>

#include <atomic>
#include <cmath>
#include <optional>

#include "tests/optim/test_objectives.h"

namespace optim {
namespace {

using nlohmann::json;

TEST(ComputeStatsTest, GivesBestMeanMedianWorst) {
  // Odd count: median is the middle value; even: the mean of the middle two. Exact dyadic values.
  const std::vector<double> odd = {3.0, -1.0, 2.0, 8.0, 0.5};
  const GenerationStats s = ComputeStats(4, 50, odd, 9.0);
  EXPECT_EQ(s.generation, 4);
  EXPECT_EQ(s.evaluations, 50);
  EXPECT_EQ(s.best_m, 8.0);
  EXPECT_EQ(s.worst_m, -1.0);
  EXPECT_EQ(s.mean_m, 12.5 / 5.0);
  EXPECT_EQ(s.median_m, 2.0);
  EXPECT_EQ(s.best_so_far_m, 9.0);
  const std::vector<double> even = {4.0, 1.0, 2.0, 8.0};
  EXPECT_EQ(ComputeStats(0, 4, even, 8.0).median_m, 3.0);
  EXPECT_EQ(ComputeStats(0, 4, even, 8.0).mean_m, 3.75);
}

TEST(ComputeStatsTest, JsonHasTheHistoryRowKeysAndNullForNonFinite) {
  const std::vector<double> scores = {NAN, 1.0};
  const json row = base::HistoryRowJson(ComputeStats(0, 2, scores, 1.0), 0.0);
  for (const char* key :
       {"generation", "evaluations", "reevaluations", "best_m", "best_so_far_m", "mean_m", "median_m",
        "worst_m", "wall_s", "best_froude_number", "best_so_far_froude_number"}) {
    EXPECT_TRUE(row.contains(key)) << key;
  }
  EXPECT_EQ(row.size(), 11u);
  EXPECT_EQ(row["best_m"], 1.0);
  EXPECT_TRUE(row["worst_m"].is_null());  // NaN counts as -inf, shown as null
}

TEST(RunGenerationsTest, RowsMatchTheScoresAndBestSoFarIsMonotone) {
  ThreadPool pool(2);
  auto optimizer = testing::Make({{"name", "centralized"}}, 10, 1);
  std::vector<GenerationStats> rows;
  auto outcome = RunGenerations(*optimizer, pool, testing::ShiftedSphere, 1, Budget{20, std::nullopt},
                                [&](const GenerationOutcome& g) {
                                  rows.push_back(g.stats);
                                  EXPECT_TRUE(g.evaluations.empty());  // centralized replays nothing
                                  return true;
                                });
  ASSERT_TRUE(outcome.ok());
  EXPECT_EQ(outcome->reason, StopReason::kBudget);
  EXPECT_EQ(outcome->generations_run, 20);
  ASSERT_EQ(rows.size(), 20u);
  for (size_t g = 0; g < rows.size(); ++g) {
    EXPECT_EQ(rows[g].generation, static_cast<int64_t>(g) + 1);  // numbered from 1
    // Deterministic: the 10 first members, then only the 5 new copies of each generation.
    EXPECT_EQ(rows[g].evaluations, static_cast<int64_t>(10 + 5 * g));
    EXPECT_LE(rows[g].worst_m, rows[g].median_m);
    EXPECT_LE(rows[g].median_m, rows[g].best_m);
    EXPECT_LE(rows[g].best_m, rows[g].best_so_far_m);
    EXPECT_GE(rows[g].wall_s, 0.0);
    if (g > 0) {
      EXPECT_GE(rows[g].best_so_far_m, rows[g - 1].best_so_far_m);
    }
  }
  EXPECT_EQ(rows.back().best_so_far_m, optimizer->best().score);
}

TEST(RunGenerationsTest, CallbackCanStopAndTheRunResumesWhereItStopped) {
  // Stopping in the callback after generation 3 and calling again equals one uninterrupted call.
  ThreadPool pool(2);
  auto whole = testing::Make({{"name", "ccea"}}, 96, 2);
  const auto reference = testing::RunToBudget(*whole, pool, testing::NoisySphere, 2, Budget{6, std::nullopt});

  auto split = testing::Make({{"name", "ccea"}}, 96, 2);
  std::vector<json> rows;
  auto record = [&](const GenerationOutcome& g) {
    GenerationStats copy = g.stats;
    copy.wall_s = 0.0;
    rows.push_back(base::HistoryRowJson(copy, 0.0));
    return g.stats.generation != 4;
  };
  auto first = RunGenerations(*split, pool, testing::NoisySphere, 2, Budget{6, std::nullopt}, record);
  ASSERT_TRUE(first.ok());
  EXPECT_EQ(first->reason, StopReason::kCallback);
  EXPECT_EQ(first->generations_run, 4);
  auto second = RunGenerations(*split, pool, testing::NoisySphere, 2, Budget{6, std::nullopt}, record);
  ASSERT_TRUE(second.ok());
  EXPECT_EQ(second->generations_run, 2);
  EXPECT_EQ(rows, reference);
  EXPECT_EQ(split->Save(), whole->Save());
}

TEST(RunGenerationsTest, EvaluationBudgetIsNeverOvershot) {
  // 120 evaluations with 50 per generation: generations 0 and 1 take 100, generation 2 is cut to its
  // first 20 teams (120), and the run ends there.
  ThreadPool pool(2);
  auto optimizer = testing::Make({{"name", "ccea"}}, 96, 3);
  const auto rows =
      testing::RunToBudget(*optimizer, pool, testing::ShiftedSphere, 3, Budget{std::nullopt, 120});
  ASSERT_EQ(rows.size(), 3u);
  EXPECT_EQ(rows[2]["evaluations"], 120);
  EXPECT_EQ(optimizer->evaluations(), 120);
  EXPECT_EQ(optimizer->generation(), 3);
  EXPECT_TRUE(optimizer->Done(Budget{std::nullopt, 120}));
  // Whichever comes first: 2 generations are reached before 1000 evaluations.
  auto both = testing::Make({{"name", "ccea"}}, 96, 3);
  testing::RunToBudget(*both, pool, testing::ShiftedSphere, 3, Budget{2, 1000});
  EXPECT_EQ(both->generation(), 2);
}

TEST(RunGenerationsTest, EvaluationsCountEveryRepeatAndTheBudgetCutsWholeCandidates) {
  // random, 10 samples, 3 repeats: 30 episodes per generation. A budget of 50 episodes allows generation
  // 0 (30) and then floor((50 - 30) / 3) = 6 candidates (18 episodes): 48, and not one more candidate.
  ThreadPool pool(2);
  auto optimizer = testing::Make({{"name", "random"}, {"samples", 10}}, 4, 1, testing::WithRepeats(3));
  const Budget budget{std::nullopt, 50};
  const auto rows = testing::RunToBudget(*optimizer, pool, testing::NoisySphere, 1, budget);
  ASSERT_EQ(rows.size(), 2u);
  EXPECT_EQ(rows[0]["evaluations"], 30);
  EXPECT_EQ(rows[1]["evaluations"], 48);
  EXPECT_EQ(optimizer->candidates(), 16);
  EXPECT_EQ(optimizer->CandidatesLeft(budget), 0);
  // The cut batch is the prefix of the full one: its scores are those of the first 6 genomes.
  auto fresh = testing::Make({{"name", "random"}, {"samples", 10}}, 4, 1, testing::WithRepeats(3));
  testing::RunToBudget(*fresh, pool, testing::NoisySphere, 1, Budget{1, std::nullopt});
  const auto full = fresh->Ask();
  auto scores = EvaluateBatch(pool, testing::NoisySphere, std::span(full).first(6), 1, 1, ObjectiveSpec{3});
  ASSERT_TRUE(scores.ok());
  double best = rows[0]["best_m"].get<double>();
  for (double s : scores.value()) best = std::max(best, s);
  EXPECT_EQ(optimizer->best().score, best);
}

TEST(RunGenerationsTest, DeterministicCentralizedEvaluatesOnlyItsNewCopies) {
  // Today's figure before the fix was 10 per generation (everyone again); a deterministic objective gives
  // survivors the same score bit for bit, so only the k = 5 copies are evaluated after generation 0.
  ThreadPool pool(2);
  auto optimizer = testing::Make({{"name", "centralized"}}, 8, 4);
  const auto rows =
      testing::RunToBudget(*optimizer, pool, testing::ShiftedSphere, 4, Budget{4, std::nullopt});
  ASSERT_EQ(rows.size(), 4u);
  for (size_t g = 0; g < rows.size(); ++g) EXPECT_EQ(rows[g]["evaluations"], 10 + 5 * static_cast<int>(g));
  EXPECT_EQ(optimizer->reevaluations(), 0);
}

// A noisy objective whose noise (uniform in [0, 1)) dwarfs the sphere's spread: the luckiest draw is far
// above any genome's mean.
double VeryNoisySphere(std::span<const double> x, uint64_t seed) {
  Rng rng(seed);
  return testing::ShiftedSphere(x, seed) + rng.Uniform();
}

TEST(RunGenerationsTest, UnderNoiseTheReportedBestIsItsReevaluatedMean) {
  ThreadPool pool(2);
  const Problem noisy{true, {}, {}};
  auto optimizer = testing::Make({{"name", "random"}, {"samples", 20}, {"reeval", 8}}, 3, 5, noisy);
  const auto rows = testing::RunToBudget(*optimizer, pool, VeryNoisySphere, 5, Budget{5, std::nullopt});
  const Best& reported = optimizer->reported_best();
  ASSERT_FALSE(reported.genome.empty());
  EXPECT_EQ(reported.reevaluation_seeds, 8);
  // Every re-evaluation is counted apart from the evaluations, 8 per new best draw.
  EXPECT_EQ(optimizer->evaluations(), 100);
  EXPECT_GT(optimizer->reevaluations(), 0);
  EXPECT_EQ(optimizer->reevaluations() % 8, 0);
  EXPECT_EQ(rows.back()["reevaluations"], optimizer->reevaluations());
  // The luckiest draw is biased upward: the reported mean is below it, and the row reports the mean.
  EXPECT_LT(reported.score, optimizer->best().score);
  EXPECT_EQ(rows.back()["best_so_far_m"], reported.score);
  EXPECT_EQ(reported.training_score,
            reported.genome == optimizer->best().genome ? optimizer->best().score : reported.training_score);
  // Deterministic problems report the best told, with no re-evaluation.
  auto plain = testing::Make({{"name", "random"}, {"samples", 20}, {"reeval", 8}}, 3, 5);
  testing::RunToBudget(*plain, pool, VeryNoisySphere, 5, Budget{5, std::nullopt});
  EXPECT_EQ(plain->reevaluations(), 0);
  EXPECT_EQ(plain->reported_best().score, plain->best().score);
}

TEST(ReevaluationTest, ANewBestDrawIsReevaluatedOnItsOwnStreamAndRankedByTheMean) {
  // By hand: after a Tell with a new best draw the optimiser asks for that genome's re-evaluation; the
  // reported best is the mean of exactly those scores (Reevaluate on the requested stream).
  ThreadPool pool(2);
  auto optimizer =
      testing::Make({{"name", "random"}, {"samples", 10}, {"reeval", 4}}, 3, 6, Problem{true, {}, {}});
  for (int generation = 0; generation < 3; ++generation) {
    const auto batch = optimizer->Ask();
    auto scores =
        EvaluateBatch(pool, VeryNoisySphere, batch, 6, static_cast<uint64_t>(generation), ObjectiveSpec{});
    ASSERT_TRUE(scores.ok());
    const double best_before = optimizer->best().score;
    const double reported_before = optimizer->reported_best().score;
    optimizer->Tell(scores.value());
    const bool new_draw = optimizer->best().score > best_before;
    ASSERT_EQ(optimizer->pending_reevaluation().has_value(), new_draw);
    if (!new_draw) continue;
    EXPECT_EQ(optimizer->pending_reevaluation()->genome, optimizer->best().genome);
    auto again = Reevaluate(pool, VeryNoisySphere, optimizer->pending_reevaluation()->genome, 6,
                            optimizer->pending_reevaluation()->stream, 4);
    ASSERT_TRUE(again.ok());
    optimizer->TellReevaluation(again.value().mean, again.value().sd);
    EXPECT_FALSE(optimizer->pending_reevaluation().has_value());
    if (again.value().mean > reported_before) {
      EXPECT_EQ(optimizer->reported_best().score, again.value().mean);
      EXPECT_EQ(optimizer->reported_best().training_score, optimizer->best().score);
      EXPECT_EQ(optimizer->reported_best().reevaluation_sd, again.value().sd);
    } else {
      EXPECT_EQ(optimizer->reported_best().score, reported_before);
    }
  }
  EXPECT_EQ(optimizer->reevaluations() % 4, 0);
}

TEST(RunGenerationsTest, StopTokenCancels) {
  ThreadPool pool(2);
  auto optimizer = testing::Make({{"name", "random"}}, 4, 1);
  std::stop_source stop;
  int generations = 0;
  auto outcome = RunGenerations(
      *optimizer, pool, testing::ShiftedSphere, 1, Budget{100, std::nullopt},
      [&](const GenerationOutcome&) {
        if (++generations == 2) stop.request_stop();
        return true;
      },
      stop.get_token());
  ASSERT_FALSE(outcome.ok());
  EXPECT_EQ(outcome.error().code, base::ErrorCode::kCancelled);
  // The optimizer keeps the state of its last Tell: the checkpoint of generation 2 is valid.
  EXPECT_EQ(optimizer->generation(), 2);
}

TEST(RunGenerationsTest, AStoppedEvaluationCancelsTheGeneration) {
  // An objective that reports its evaluation stopped (no score) ends the batch as "cancelled", whatever
  // the caller's token says, and nothing of the generation is told.
  ThreadPool pool(2);
  auto optimizer = testing::Make({{"name", "random"}, {"samples", 6}}, 4, 1);
  std::atomic<int> calls{0};
  auto stopping = [&](std::span<const double> x, uint64_t seed) -> std::optional<double> {
    if (++calls > 8) return std::nullopt;
    return testing::ShiftedSphere(x, seed);
  };
  auto outcome = RunGenerations(*optimizer, pool, stopping, 1, Budget{5, std::nullopt}, nullptr);
  ASSERT_FALSE(outcome.ok());
  EXPECT_EQ(outcome.error().code, base::ErrorCode::kCancelled);
  EXPECT_EQ(optimizer->generation(), 1);
  EXPECT_EQ(optimizer->evaluations(), 6);
}

TEST(RunGenerationTest, NloptReportsEveryEvaluationWithItsSeedAndTheCutLastGenerationGetsARow) {
  // nlopt asks one point at a time: a generation is `samples` of them, each reported (for the replay)
  // with its generation (from 1), index and first episode's seed; with repeats 2 the seed of candidate
  // j is that of episode 2j. A budget of 25 evaluations = 12 candidates: generations of 5, 5 and 2.
  ThreadPool pool(1);
  auto optimizer = testing::Make({{"name", "nlopt"}, {"nlopt_algorithm", "LN_SBPLX"}, {"samples", 5}}, 4, 3,
                                 testing::WithRepeats(2));
  const Budget budget{std::nullopt, 25};
  std::vector<GenerationOutcome> generations;
  while (!optimizer->Done(budget)) {
    auto generation = RunGeneration(*optimizer, pool, testing::NoisySphere, 3, budget);
    ASSERT_TRUE(generation.ok());
    ASSERT_TRUE(generation.value().has_value());
    generations.push_back(*generation.value());
  }
  ASSERT_EQ(generations.size(), 3u);
  const std::vector<size_t> sizes = {5, 5, 2};
  for (size_t g = 0; g < generations.size(); ++g) {
    EXPECT_EQ(generations[g].stats.generation, static_cast<int64_t>(g) + 1);
    ASSERT_EQ(generations[g].evaluations.size(), sizes[g]);
    for (size_t j = 0; j < sizes[g]; ++j) {
      const EvaluationRecord& e = generations[g].evaluations[j];
      EXPECT_EQ(e.generation, static_cast<int64_t>(g) + 1);
      EXPECT_EQ(e.idx, static_cast<int64_t>(j));
      EXPECT_EQ(e.seed, EvaluationSeed(3, g, 2 * j));
      EXPECT_EQ(e.genome.size(), 4u);
    }
  }
  EXPECT_EQ(generations.back().stats.evaluations, 24);
}

TEST(RunGenerationTest, NloptExtendedAfterACutGenerationNumbersItsGenerationsOn) {
  // A budget of 8 evaluations cuts generation 2 (samples 5) at 3 points; extending the budget to 18
  // goes on with generation 3 (5 points, from offset 0) and 4, never a second generation 2 (the store
  // refuses a generation number twice). Saved at the cut and loaded with the evaluations, the run
  // continues with the same points and rows.
  ThreadPool pool(1);
  const json config = {{"name", "nlopt"}, {"nlopt_algorithm", "LN_SBPLX"}, {"samples", 5}};
  auto optimizer = testing::Make(config, 4, 7);
  std::vector<EvaluationRecord> evaluations;
  auto rows =
      testing::RunToBudget(*optimizer, pool, testing::NoisySphere, 7, Budget{std::nullopt, 8}, &evaluations);
  ASSERT_EQ(rows.size(), 2u);
  EXPECT_EQ(rows[1]["generation"], 2);
  EXPECT_EQ(rows[1]["evaluations"], 8);
  const json saved = optimizer->Save();
  EXPECT_EQ(saved["generation"], 2);

  std::vector<EvaluationRecord> more;
  auto extended =
      testing::RunToBudget(*optimizer, pool, testing::NoisySphere, 7, Budget{std::nullopt, 18}, &more);
  ASSERT_EQ(extended.size(), 2u);
  EXPECT_EQ(extended[0]["generation"], 3);
  EXPECT_EQ(extended[0]["evaluations"], 13);
  EXPECT_EQ(extended[1]["generation"], 4);
  ASSERT_EQ(more.size(), 10u);
  EXPECT_EQ(more[0].generation, 3);
  EXPECT_EQ(more[0].idx, 0);
  EXPECT_EQ(more[0].seed, EvaluationSeed(7, 2, 0));

  auto loaded = Load(saved, evaluations);
  ASSERT_TRUE(loaded.ok()) << loaded.error().message;
  std::vector<EvaluationRecord> again;
  auto resumed =
      testing::RunToBudget(*loaded.value(), pool, testing::NoisySphere, 7, Budget{std::nullopt, 18}, &again);
  EXPECT_EQ(resumed, extended);
  ASSERT_EQ(again.size(), more.size());
  for (size_t i = 0; i < more.size(); ++i) {
    EXPECT_EQ(again[i].genome, more[i].genome) << i;
    EXPECT_EQ(again[i].seed, more[i].seed) << i;
  }
  // The evaluations of a later checkpoint replay too (the cut generation 2 inside them).
  std::vector<EvaluationRecord> all = evaluations;
  all.insert(all.end(), more.begin(), more.end());
  auto reloaded = Load(optimizer->Save(), all);
  ASSERT_TRUE(reloaded.ok()) << reloaded.error().message;
  EXPECT_EQ(reloaded.value()->generation(), 4);
  EXPECT_EQ(reloaded.value()->Save(), optimizer->Save());
}

TEST(RunGenerationsTest, ObjectiveFailureIsReturned) {
  ThreadPool pool(1);
  auto optimizer = testing::Make({{"name", "random"}}, 4, 1);
  auto failing = [](std::span<const double>, uint64_t) -> double { throw std::runtime_error("sim crashed"); };
  auto outcome = RunGenerations(*optimizer, pool, failing, 1, Budget{5, std::nullopt}, nullptr);
  ASSERT_FALSE(outcome.ok());
  EXPECT_EQ(outcome.error().code, base::ErrorCode::kObjectiveFailed);
  EXPECT_EQ(optimizer->generation(), 0);
}

TEST(RunGenerationsTest, RepeatsAverageSeededEvaluations) {
  // With repeats 3 the scores told are means of three evaluations at indices 3j..3j+2 (reference:
  // EvaluateBatch, itself checked against a hand computation in evaluator_test).
  ThreadPool pool(2);
  auto optimizer = testing::Make({{"name", "random"}, {"samples", 5}}, 4, 8, testing::WithRepeats(3));
  const auto batch = optimizer->Ask();
  const auto expected = EvaluateBatch(pool, testing::NoisySphere, batch, 8, 0, ObjectiveSpec{3}).value();
  const auto rows = testing::RunToBudget(*optimizer, pool, testing::NoisySphere, 8, Budget{1, std::nullopt});
  EXPECT_EQ(rows[0]["best_m"], *std::max_element(expected.begin(), expected.end()));
}

}  // namespace
}  // namespace optim
