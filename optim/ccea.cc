// `ccea` (DESIGN.md §8): cooperative coevolution, one agent per cable with its own population of short
// genomes (Iscen et al. 2013, Algorithm 1). See optim/ccea.h for the steps.
#include "optim/ccea.h"

#include <algorithm>
#include <string>
#include <utility>

#include "base/demand.h"
#include "optim/algorithms.h"
#include "optim/json_util.h"
#include "optim/registry.h"

namespace optim::internal {

void to_json(nlohmann::json& j, const CceaMember& member) {
  j = nlohmann::json{{"genes", member.genes},
                     {"fitness", ScoreToJson(member.fitness)},
                     {"history_sum", ScoreToJson(member.history_sum)},
                     {"history_count", member.history_count}};
}

void to_json(nlohmann::json& j, const CceaState& state) {
  j = nlohmann::json{{"agents", state.agents}, {"teams", state.teams}, {"rng", state.rng}};
}

Result<CceaState> CceaStateFromJson(const nlohmann::json& j, const CceaConfig& config) {
  CceaState state;
  // The agents' populations.
  const auto& agents = j.at("agents");
  if (!agents.is_array() || agents.size() != static_cast<size_t>(config.agents)) {
    return InvalidState("state.agents", "state.agents must have `agents` entries");
  }
  for (size_t a = 0; a < agents.size(); ++a) {
    const auto& agent = agents[a];
    const std::string agent_field = "state.agents[" + std::to_string(a) + "]";
    if (!agent.is_array() || agent.size() != static_cast<size_t>(config.population)) {
      return InvalidState(agent_field, "every agent must have `population` members");
    }
    std::vector<CceaMember> members;
    for (size_t i = 0; i < agent.size(); ++i) {
      const auto& m = agent[i];
      const std::string field = agent_field + "[" + std::to_string(i) + "]";
      CceaMember member;
      BASE_TRY(genes,
               GenesFromJson(m.at("genes"), static_cast<size_t>(config.genes_per_agent), field + ".genes"));
      member.genes = std::move(genes).value();
      BASE_TRY(fitness, ScoreFromJson(m.at("fitness"), field + ".fitness"));
      member.fitness = *fitness;
      BASE_TRY(history_sum, ScoreFromJson(m.at("history_sum"), field + ".history_sum"));
      member.history_sum = *history_sum;
      member.history_count = m.at("history_count").get<int64_t>();
      if (member.history_count < 0) return InvalidState(field + ".history_count", "negative history_count");
      members.push_back(std::move(member));
    }
    state.agents.push_back(std::move(members));
  }
  // The current teams, one member index per agent.
  state.teams = j.at("teams").get<std::vector<std::vector<int>>>();
  if (state.teams.size() != static_cast<size_t>(config.samples)) {
    return InvalidState("state.teams", "state.teams must have `samples` teams");
  }
  for (size_t t = 0; t < state.teams.size(); ++t) {
    const std::string team_field = "state.teams[" + std::to_string(t) + "]";
    if (state.teams[t].size() != static_cast<size_t>(config.agents)) {
      return InvalidState(team_field, "a team needs one member per agent");
    }
    for (size_t a = 0; a < state.teams[t].size(); ++a) {
      const int m = state.teams[t][a];
      if (m < 0 || m >= config.population) {
        return InvalidState(team_field + "[" + std::to_string(a) + "]", "team member index out of range");
      }
    }
  }
  BASE_TRY(rng, RngFromJson(j.at("rng"), "state.rng"));
  state.rng = *rng;
  return state;
}

CceaState CceaInitialState(const CceaConfig& config, uint64_t seed) {
  CceaState state;
  state.rng = Rng(DerivedSeed(kCceaDomain, seed, 0));
  state.agents.resize(static_cast<size_t>(config.agents));
  for (auto& agent : state.agents) {
    for (int m = 0; m < config.population; ++m) {
      CceaMember member;
      member.genes = UniformGenome(config.genes_per_agent, state.rng);
      agent.push_back(std::move(member));
    }
  }
  state.teams = CceaDrawTeams(config, state.rng);
  return state;
}

std::vector<Genome> CceaTeamGenomes(const CceaState& state) {
  std::vector<Genome> genomes;
  genomes.reserve(state.teams.size());
  for (const auto& team : state.teams) {
    Genome genome;
    for (size_t a = 0; a < team.size(); ++a) {
      const auto& genes = state.agents[a][static_cast<size_t>(team[a])].genes;
      genome.insert(genome.end(), genes.begin(), genes.end());
    }
    genomes.push_back(std::move(genome));
  }
  return genomes;
}

void CceaCredit(CceaFitness fitness, const std::vector<std::vector<int>>& teams,
                std::span<const double> team_scores, std::vector<std::vector<CceaMember>>& agents) {
  BASE_DEMAND(teams.size() == team_scores.size());
  // This call's scores per member: sum, max and count.
  struct Tally {
    double sum = 0.0;
    double max = -HUGE_VAL;
    int64_t count = 0;
  };
  std::vector<std::vector<Tally>> tallies(agents.size());
  for (size_t a = 0; a < agents.size(); ++a) tallies[a].resize(agents[a].size());
  for (size_t t = 0; t < teams.size(); ++t) {
    const double score = SanitizeScore(team_scores[t]);
    BASE_DEMAND(teams[t].size() == agents.size());
    for (size_t a = 0; a < agents.size(); ++a) {
      const auto m = static_cast<size_t>(teams[t][a]);
      BASE_DEMAND(m < agents[a].size());
      Tally& tally = tallies[a][m];
      tally.sum += score;
      tally.max = std::max(tally.max, score);
      ++tally.count;
      agents[a][m].history_sum += score;
      ++agents[a][m].history_count;
    }
  }

  // The new fitness of every member that was in a team; the others keep theirs.
  for (size_t a = 0; a < agents.size(); ++a) {
    for (size_t m = 0; m < agents[a].size(); ++m) {
      const Tally& tally = tallies[a][m];
      if (tally.count == 0) continue;
      CceaMember& member = agents[a][m];
      switch (fitness) {
        case CceaFitness::kAverage:
          member.fitness = tally.sum / static_cast<double>(tally.count);
          break;
        case CceaFitness::kLeniency:
          member.fitness = tally.max;
          break;
        case CceaFitness::kHistorical:
          member.fitness = member.history_sum / static_cast<double>(member.history_count);
          break;
      }
    }
  }
}

void CceaReplaceWorst(const CceaConfig& config, std::span<const char> periodic,
                      std::vector<std::vector<CceaMember>>& agents, Rng& rng) {
  const auto genes = static_cast<size_t>(config.genes_per_agent);
  BASE_DEMAND(periodic.size() == agents.size() * genes);
  for (size_t a = 0; a < agents.size(); ++a) {
    auto& agent = agents[a];
    const int n = static_cast<int>(agent.size()), k = config.survivors;
    BASE_DEMAND(2 * k <= n);
    std::vector<double> fitness;
    for (const auto& member : agent) fitness.push_back(member.fitness);
    const std::vector<int> order = RankDescending(fitness);
    for (int i = 0; i < k; ++i) {
      const auto source = static_cast<size_t>(order[static_cast<size_t>(i)]);
      CceaMember& child = agent[static_cast<size_t>(order[static_cast<size_t>(n - k + i)])];
      child.genes = agent[source].genes;
      MutateGenes(child.genes, periodic.subspan(a * genes, genes), config.mutation_scale,
                  config.mutation_rate, rng);
      child.fitness = -HUGE_VAL;
      child.history_sum = 0.0;
      child.history_count = 0;
    }
  }
}

std::vector<std::vector<int>> CceaDrawTeams(const CceaConfig& config, Rng& rng) {
  std::vector<std::vector<int>> teams(static_cast<size_t>(config.samples));
  for (auto& team : teams) {
    team.resize(static_cast<size_t>(config.agents));
    for (int& member : team)
      member = static_cast<int>(rng.UniformInt(static_cast<uint64_t>(config.population)));
  }
  return teams;
}

CceaState CceaTell(const CceaConfig& config, std::span<const char> periodic, CceaState state,
                   std::span<const double> team_scores) {
  BASE_DEMAND(!team_scores.empty() && team_scores.size() <= state.teams.size());
  const std::vector<std::vector<int>> told(
      state.teams.begin(), state.teams.begin() + static_cast<std::ptrdiff_t>(team_scores.size()));
  CceaCredit(config.fitness, told, team_scores, state.agents);
  CceaReplaceWorst(config, periodic, state.agents, state.rng);
  state.teams = CceaDrawTeams(config, state.rng);
  return state;
}

namespace {

// The fitness assignments by name.
const std::vector<std::pair<std::string, CceaFitness>>& FitnessNames() {
  static const auto* names =
      new std::vector<std::pair<std::string, CceaFitness>>{{"average", CceaFitness::kAverage},
                                                           {"leniency", CceaFitness::kLeniency},
                                                           {"historical", CceaFitness::kHistorical}};
  return *names;
}

std::string FitnessName(CceaFitness fitness) {
  for (const auto& [name, value] : FitnessNames()) {
    if (value == fitness) return name;
  }
  BASE_DEMAND(false);
  return "";
}

const base::Fields<CceaConfig>& CceaFields() {
  static const auto* fields = [] {
    auto* f = new base::Fields<CceaConfig>("Cooperative coevolution of one population per agent.");
    f->Integer("agents", &CceaConfig::agents, 1, kMaxAgents, "",
               "agents, each evolving its own slice of the genome (24: one per cable)")
        .Integer("genes_per_agent", &CceaConfig::genes_per_agent, 1, kMaxAgents, "",
                 "genes of each agent's slice; agents x genes_per_agent is the genome size (96)")
        .Integer("population", &CceaConfig::population, 2, kMaxPopulation, "", "members of each agent (n)")
        .Integer("survivors", &CceaConfig::survivors, 1, kMaxPopulation / 2, "",
                 "k, per agent: the k worst replaced each generation by mutated copies of the k best; at "
                 "most n / 2")
        .Integer("samples", &CceaConfig::samples, 1, kMaxSamples, "",
                 "teams (one random member of each agent) drawn and evaluated per generation");
    MutationFields(*f)
        .Enum("fitness", &CceaConfig::fitness, FitnessNames(),
              "a member's fitness from its teams' scores: average or leniency (max) of this generation's, or "
              "historical (mean of all since it was created; the paper's)")
        .Check({"agents", "genes_per_agent"},
               [](const CceaConfig& p, const std::string& prefix, base::FieldErrors& errors) {
                 if (p.agents * p.genes_per_agent > kMaxDimension) {
                   errors.Add(base::FieldPath(prefix, "genes_per_agent"),
                              "agents * genes_per_agent must be at most " + std::to_string(kMaxDimension));
                 }
               });
    return SurvivorsAtMostHalf(*f);
  }();
  return *fields;
}

class Ccea final : public Optimizer {
 public:
  Ccea(const AlgorithmConfig& config, const CceaConfig& params, int dimension, uint64_t seed,
       const Problem& problem)
      : Optimizer(config, dimension, seed, problem),
        params_(params),
        state_(CceaInitialState(params, seed)) {}

  std::vector<Genome> Ask() override { return CceaTeamGenomes(state_); }

  void Tell(std::span<const double> scores) override {
    RecordScores(Ask(), scores);
    state_ = CceaTell(params_, periodic_mask(), std::move(state_), scores);
    ++generation_;
  }

  nlohmann::json Save() const override { return SaveEnvelope(state_); }

  nlohmann::json population(MemberPage page) const override {
    PopulationPager pager(page);
    for (size_t a = 0; a < state_.agents.size(); ++a) {
      const auto& agent = state_.agents[a];
      pager.Add("agent " + std::to_string(a), agent.size(), [&](size_t i) {
        return MemberView(agent[i].genes, agent[i].fitness, agent[i].history_count);
      });
    }
    return std::move(pager).Finish(
        {{"algorithm", "ccea"}, {"generation", generation_}, {"fitness", FitnessName(params_.fitness)}});
  }

  // Restores the state; an invalid_state Error when it is malformed.
  Status LoadState(const nlohmann::json& saved) {
    if (Status loaded = LoadProgress(saved); !loaded) return loaded;
    BASE_TRY(state, CceaStateFromJson(saved.at("state"), params_));
    state_ = std::move(state).value();
    return CheckCandidateCount(params_.samples);
  }

 private:
  const CceaConfig params_;
  CceaState state_;
};

}  // namespace

const Algorithm& CceaAlgorithm() {
  static const auto* row = new AlgorithmRow<CceaConfig>({
      .name = "ccea",
      .summary = "Cooperative coevolution: one population per agent (a cable), teams evaluated together "
                 "(Iscen et al. 2013, Algorithm 1).",
      .fields = &CceaFields(),
      .population_extras = nlohmann::json::object(
          {{"fitness",
            {{"type", "string"},
             {"description", "the agents' fitness assignment (generational average, leniency, ...)"}}}}),
      .required_dimension = [](const CceaConfig& p) -> std::optional<DimensionRequirement> {
        return DimensionRequirement{p.agents * p.genes_per_agent, "algorithm.agents"};
      },
      // The step limit's bound, as documented in docs/jobs.md (a generation evaluates `samples` teams).
      .largest_batch = [](const CceaConfig& p, int) -> int64_t { return std::max(p.samples, p.population); },
      .check_dimension =
          [](const CceaConfig& p, int dimension) {
            if (auto error = CheckGenesInFlight(p.samples, dimension, "algorithm.samples")) return error;
            return CheckGenesInFlight(p.population, dimension, "algorithm.population");
          },
      .make = MakeOf<Ccea, CceaConfig>,
      .load = LoadOf<Ccea, CceaConfig>,
  });
  return *row;
}

}  // namespace optim::internal
