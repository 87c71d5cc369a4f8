#include "optim/ccea.h"

#include <gtest/gtest.h>

#include <cmath>

#include "tests/optim/test_objectives.h"

namespace optim::internal {
namespace {

constexpr double kInf = HUGE_VAL;

// Two agents of three one-gene members each, all new (fitness -inf, empty history).
std::vector<std::vector<CceaMember>> TwoAgents() {
  std::vector<std::vector<CceaMember>> agents(2);
  for (int a = 0; a < 2; ++a) {
    for (int m = 0; m < 3; ++m) agents[a].push_back(CceaMember{{0.1 * (m + 1)}, -kInf, 0.0, 0});
  }
  return agents;
}

// Round 1: teams (a0 m0, a1 m0) -> 1, (a0 m0, a1 m1) -> 2, (a0 m1, a1 m1) -> 4. Member a0 m2 and a1 m2 are
// in no team. Scores are small integers, so every mean below is exact.
const std::vector<std::vector<int>> kRound1Teams = {{0, 0}, {0, 1}, {1, 1}};
const std::vector<double> kRound1Scores = {1.0, 2.0, 4.0};
// Round 2: (a0 m0, a1 m2) -> 8, (a0 m2, a1 m2) -> 16. a0 m1, a1 m0 and a1 m1 are in no team.
const std::vector<std::vector<int>> kRound2Teams = {{0, 2}, {2, 2}};
const std::vector<double> kRound2Scores = {8.0, 16.0};

TEST(CceaCreditTest, AverageIsTheMeanOfThisGenerationsScores) {
  auto agents = TwoAgents();
  CceaCredit(CceaFitness::kAverage, kRound1Teams, kRound1Scores, agents);
  EXPECT_EQ(agents[0][0].fitness, 1.5);  // (1 + 2) / 2
  EXPECT_EQ(agents[0][1].fitness, 4.0);
  EXPECT_EQ(agents[0][2].fitness, -kInf);  // in no team and new: -inf
  EXPECT_EQ(agents[1][0].fitness, 1.0);
  EXPECT_EQ(agents[1][1].fitness, 3.0);  // (2 + 4) / 2
  EXPECT_EQ(agents[1][2].fitness, -kInf);

  CceaCredit(CceaFitness::kAverage, kRound2Teams, kRound2Scores, agents);
  EXPECT_EQ(agents[0][0].fitness, 8.0);  // only this generation's score counts
  EXPECT_EQ(agents[0][1].fitness, 4.0);  // in no team: keeps its previous fitness
  EXPECT_EQ(agents[0][2].fitness, 16.0);
  EXPECT_EQ(agents[1][0].fitness, 1.0);   // kept
  EXPECT_EQ(agents[1][1].fitness, 3.0);   // kept
  EXPECT_EQ(agents[1][2].fitness, 12.0);  // (8 + 16) / 2
}

TEST(CceaCreditTest, LeniencyIsTheMaxOfThisGenerationsScores) {
  auto agents = TwoAgents();
  CceaCredit(CceaFitness::kLeniency, kRound1Teams, kRound1Scores, agents);
  EXPECT_EQ(agents[0][0].fitness, 2.0);  // max(1, 2)
  EXPECT_EQ(agents[0][1].fitness, 4.0);
  EXPECT_EQ(agents[0][2].fitness, -kInf);
  EXPECT_EQ(agents[1][0].fitness, 1.0);
  EXPECT_EQ(agents[1][1].fitness, 4.0);  // max(2, 4)

  // A worse score this generation lowers leniency fitness: it is this generation's max, not all-time.
  CceaCredit(CceaFitness::kLeniency, {{1, 1}}, std::vector<double>{0.5}, agents);
  EXPECT_EQ(agents[0][1].fitness, 0.5);
  EXPECT_EQ(agents[1][1].fitness, 0.5);
  EXPECT_EQ(agents[0][0].fitness, 2.0);  // in no team: kept
}

TEST(CceaCreditTest, HistoricalIsTheMeanOfAllScoresSinceCreation) {
  auto agents = TwoAgents();
  CceaCredit(CceaFitness::kHistorical, kRound1Teams, kRound1Scores, agents);
  EXPECT_EQ(agents[0][0].fitness, 1.5);
  EXPECT_EQ(agents[0][0].history_count, 2);
  CceaCredit(CceaFitness::kHistorical, kRound2Teams, kRound2Scores, agents);
  EXPECT_EQ(agents[0][0].fitness, 11.0 / 3.0);  // (1 + 2 + 8) / 3
  EXPECT_EQ(agents[0][0].history_sum, 11.0);
  EXPECT_EQ(agents[0][0].history_count, 3);
  EXPECT_EQ(agents[0][1].fitness, 4.0);  // in no team: kept, history unchanged
  EXPECT_EQ(agents[0][1].history_count, 1);
  EXPECT_EQ(agents[1][2].fitness, 12.0);  // (8 + 16) / 2
  EXPECT_EQ(agents[1][1].fitness, 3.0);   // (2 + 4) / 2, kept
}

TEST(CceaCreditTest, NanScoresCountAsMinusInfinity) {
  auto agents = TwoAgents();
  CceaCredit(CceaFitness::kLeniency, {{0, 0}, {0, 1}}, std::vector<double>{NAN, 3.0}, agents);
  EXPECT_EQ(agents[0][0].fitness, 3.0);
  EXPECT_EQ(agents[1][0].fitness, -kInf);
}

// One agent of four one-gene members with fitness [3, -inf, 5, 1] and some history.
CceaConfig FourMembersKeepTwo(double mutation_scale) {
  return testing::Config({{"name", "ccea"},
                          {"agents", 1},
                          {"genes_per_agent", 1},
                          {"population", 4},
                          {"survivors", 2},
                          {"samples", 3},
                          {"mutation_scale", mutation_scale}})
      .Params<CceaConfig>();
}

std::vector<std::vector<CceaMember>> FourMembers() {
  return {{CceaMember{{0.10}, 3.0, 6.0, 2}, CceaMember{{0.20}, -kInf, 0.0, 0},
           CceaMember{{0.30}, 5.0, 10.0, 2}, CceaMember{{0.40}, 1.0, 1.0, 1}}};
}

TEST(CceaReplaceWorstTest, SurvivorsKeepHistoryAndCopiesClearIt) {
  // Ranking: m2 (5) > m0 (3) > m3 (1) > m1 (-inf). The best two survive untouched; m3 becomes a copy of
  // m2 (best over the 2nd from the bottom) and m1 a copy of m0 (2nd best over the bottom). With
  // mutation_scale 0 the copies' genes equal their sources exactly.
  auto agents = FourMembers();
  Rng rng(1);
  CceaReplaceWorst(FourMembersKeepTwo(0.0), std::vector<char>(1, 0), agents, rng);
  const auto& members = agents[0];
  EXPECT_EQ(members[2].fitness, 5.0);
  EXPECT_EQ(members[2].history_sum, 10.0);
  EXPECT_EQ(members[2].history_count, 2);
  EXPECT_EQ(members[0].fitness, 3.0);
  EXPECT_EQ(members[0].history_count, 2);
  EXPECT_EQ(members[3].genes, members[2].genes);
  EXPECT_EQ(members[1].genes, members[0].genes);
  for (int copy : {1, 3}) {
    EXPECT_EQ(members[copy].fitness, -kInf);
    EXPECT_EQ(members[copy].history_sum, 0.0);
    EXPECT_EQ(members[copy].history_count, 0);
  }
}

TEST(CceaReplaceWorstTest, MutationStaysWithinScaleAndBox) {
  constexpr double kScale = 0.05;
  auto agents = FourMembers();
  Rng rng(2);
  CceaReplaceWorst(FourMembersKeepTwo(kScale), std::vector<char>(1, 0), agents, rng);
  const auto& members = agents[0];
  EXPECT_LE(std::abs(members[3].genes[0] - 0.30), kScale);
  EXPECT_LE(std::abs(members[1].genes[0] - 0.10), kScale);
  EXPECT_NE(members[3].genes[0], 0.30);  // mutation_rate 1: every gene moves (a zero draw has p = 2^-53)
}

TEST(CceaReplaceWorstTest, PeriodicGenesWrapAroundInsteadOfClipping) {
  // Member 1 becomes a copy of member 0 (gene 0.10); with scale 0.5 its gene moves into [-0.4, 0.6).
  // Clipped, the negative part piles up at exactly 0; wrapped, it lands in [0.6, 1).
  constexpr double kScale = 0.5;
  int clipped_to_zero = 0, wrapped_high = 0, plain_high = 0, periodic_zero = 0;
  for (uint64_t seed = 1; seed <= 200; ++seed) {
    for (const char periodic : {0, 1}) {
      auto agents = FourMembers();
      Rng rng(seed);
      CceaReplaceWorst(FourMembersKeepTwo(kScale), std::vector<char>(1, periodic), agents, rng);
      const double gene = agents[0][1].genes[0];
      ASSERT_GE(gene, 0.0);
      ASSERT_LT(gene, 1.0);
      if (periodic) {
        wrapped_high += gene >= 0.6;
        periodic_zero += gene == 0.0;
      } else {
        clipped_to_zero += gene == 0.0;
        plain_high += gene >= 0.6;
      }
    }
  }
  EXPECT_GT(clipped_to_zero, 0);
  EXPECT_EQ(plain_high, 0);
  EXPECT_GT(wrapped_high, 0);
  EXPECT_EQ(periodic_zero, 0);
}

TEST(CceaTellTest, HistoricalFitnessAccumulatesOverGenerationsForSurvivors) {
  // Score each team by a fixed function of its genome; after every Tell each survivor's history count
  // grows by the teams it was in, and every copy starts empty.
  const CceaConfig config = testing::Config({{"name", "ccea"},
                                             {"agents", 3},
                                             {"genes_per_agent", 2},
                                             {"population", 6},
                                             {"survivors", 2},
                                             {"samples", 20},
                                             {"fitness", "historical"}})
                                .Params<CceaConfig>();
  CceaState state = CceaInitialState(config, 5);
  for (int generation = 0; generation < 5; ++generation) {
    std::vector<double> scores;
    for (const auto& genome : CceaTeamGenomes(state)) scores.push_back(testing::ShiftedSphere(genome, 0));
    // Expected history counts after crediting: previous count + appearances in this generation's teams.
    std::vector<std::vector<int64_t>> expected_count(3, std::vector<int64_t>(6));
    for (int a = 0; a < 3; ++a) {
      for (int m = 0; m < 6; ++m) expected_count[a][m] = state.agents[a][m].history_count;
    }
    for (const auto& team : state.teams) {
      for (int a = 0; a < 3; ++a) ++expected_count[a][team[a]];
    }
    const CceaState before = state;
    state = CceaTell(config, std::vector<char>(6, 0), state, scores);
    for (int a = 0; a < 3; ++a) {
      for (int m = 0; m < 6; ++m) {
        const auto& member = state.agents[a][m];
        if (member.history_count == 0) {
          EXPECT_EQ(member.fitness, -kInf);  // a fresh copy
        } else {
          // A survivor: its genes are unchanged and its history is the old one plus this generation's.
          EXPECT_EQ(member.genes, before.agents[a][m].genes);
          EXPECT_EQ(member.history_count, expected_count[a][m]);
          EXPECT_EQ(member.fitness, member.history_sum / static_cast<double>(member.history_count));
        }
      }
    }
  }
}

TEST(CceaTellTest, TeamsAreOneMemberPerAgentAndGenomesConcatenateThem) {
  const CceaConfig config = testing::Config({{"name", "ccea"}}).Params<CceaConfig>();
  const CceaState state = CceaInitialState(config, 3);
  const auto genomes = CceaTeamGenomes(state);
  ASSERT_EQ(genomes.size(), 50u);
  for (size_t t = 0; t < genomes.size(); ++t) {
    ASSERT_EQ(genomes[t].size(), 96u);
    for (int a = 0; a < 24; ++a) {
      const auto& genes = state.agents[a][state.teams[t][a]].genes;
      for (int g = 0; g < 4; ++g) EXPECT_EQ(genomes[t][4 * a + g], genes[g]);
    }
  }
}

TEST(CceaStateTest, JsonRoundTrip) {
  const CceaConfig config =
      testing::Config({{"name", "ccea"}, {"fitness", "historical"}}).Params<CceaConfig>();
  CceaState state = CceaInitialState(config, 8);
  std::vector<double> scores(50);
  for (size_t i = 0; i < scores.size(); ++i) scores[i] = static_cast<double>(i) / 7.0;
  state = CceaTell(config, std::vector<char>(96, 0), state, scores);
  const nlohmann::json j = state;
  const CceaState loaded = CceaStateFromJson(nlohmann::json::parse(j.dump()), config).value();
  EXPECT_EQ(nlohmann::json(loaded), j);
  EXPECT_EQ(loaded.rng, state.rng);
  // Shape errors are returned as invalid_state Errors naming the value, not thrown or crashed on.
  const auto expect_invalid = [&](const nlohmann::json& broken, const std::string& field) {
    Result<CceaState> result = CceaStateFromJson(broken, config);
    ASSERT_FALSE(result.ok()) << field;
    EXPECT_EQ(result.error().code, ErrorCode::kInvalidState) << field;
    EXPECT_EQ(result.error().field, field) << result.error().message;
  };
  nlohmann::json broken = j;
  broken["teams"][0][0] = 10;
  expect_invalid(broken, "state.teams[0][0]");
  broken = j;
  broken["agents"].erase(0);
  expect_invalid(broken, "state.agents");
  broken = j;
  broken["agents"][1][2]["genes"][3] = -0.5;
  expect_invalid(broken, "state.agents[1][2].genes[3]");
  broken = j;
  broken["agents"][0][1]["history_count"] = -1;
  expect_invalid(broken, "state.agents[0][1].history_count");
}

}  // namespace
}  // namespace optim::internal
