// Internal: the cooperative coevolution of DESIGN.md §8 (Iscen et al. 2013, Algorithm 1) as pure steps on
// an explicit state, so that tests can drive it with hand-built teams and scores. The Optimizer for
// `ccea` (MakeOptimizer) is a thin wrapper around these functions.
#pragma once

#include <cstdint>
#include <nlohmann/json.hpp>
#include <span>
#include <vector>

#include "optim/config.h"
#include "optim/optimizer.h"
#include "optim/rng.h"

namespace optim::internal {

// How a CCEA member's fitness is assigned from the scores of the teams it was in (DESIGN.md §8).
enum class CceaFitness {
  kAverage,     // mean of this generation's scores
  kLeniency,    // max of this generation's scores
  kHistorical,  // mean of all scores since the member was created
};

// The parameters of `ccea` (their declaration, with ranges and docs, is in ccea.cc).
struct CceaConfig {
  // Agents and genes per agent; the genome has agents * genes_per_agent genes, agent i owning genes
  // [i * genes_per_agent, (i + 1) * genes_per_agent).
  int agents = 24;
  int genes_per_agent = 4;
  int population = 10;  // members per agent, n
  int survivors = 5;    // k, per agent: the k worst replaced by mutated copies of the k best; k <= n / 2
  int samples = 50;     // teams drawn and evaluated per generation
  double mutation_scale = 0.1;
  double mutation_rate = 1.0;
  // The paper's Algorithm 1: the historical average.
  CceaFitness fitness = CceaFitness::kHistorical;
};

// One member of an agent's population.
struct CceaMember {
  // The agent's genes (genes_per_agent of them, in [0, 1]).
  Genome genes;
  // The fitness used for ranking: -infinity for a member never in a team since it was created.
  double fitness = -HUGE_VAL;
  // Sum and count of every score credited since the member was created (its history; `historical`
  // fitness is their quotient). Survivors keep it; new copies start empty.
  double history_sum = 0.0;
  int64_t history_count = 0;
};

// The changing part of a CCEA run (the configuration is separate and fixed).
struct CceaState {
  // agents[a][m]: member m of agent a.
  std::vector<std::vector<CceaMember>> agents;
  // teams[t][a]: the member of agent a in team t of the current generation (the current Ask() batch).
  std::vector<std::vector<int>> teams;
  Rng rng;
};

void to_json(nlohmann::json& j, const CceaMember& member);
void to_json(nlohmann::json& j, const CceaState& state);
// Restores a state saved by to_json (the "state" of a saved optimiser), checking its shape against
// `config`; a malformed one is an invalid_state Error naming the offending value ("state.agents[1][2]",
// "state.teams[0][3]"). A missing key or a value of the wrong type throws nlohmann::json::exception,
// which optim::Load, its one caller, turns into an Error.
Result<CceaState> CceaStateFromJson(const nlohmann::json& j, const CceaConfig& config);

// The first generation: `population` uniform random members per agent (fitness -infinity, empty history)
// and the first `samples` teams, from a generator seeded with DerivedSeed(kCceaDomain, seed, 0).
CceaState CceaInitialState(const CceaConfig& config, uint64_t seed);

// The genomes of the current teams: team t is the concatenation over agents a = 0..A-1 of the genes of
// member teams[t][a] of agent a.
std::vector<Genome> CceaTeamGenomes(const CceaState& state);

// Credits team_scores[t] to every member of teams[t] (scores in team order), appends each to the
// member's history, and sets the fitness of every member that was in at least one team: kAverage the
// mean of this call's scores, kLeniency their max, kHistorical history_sum / history_count. Members in
// no team keep their fitness. NaN scores count as -infinity. Precondition: team_scores.size() ==
// teams.size() and every index is in range.
void CceaCredit(CceaFitness fitness, const std::vector<std::vector<int>>& teams,
                std::span<const double> team_scores, std::vector<std::vector<CceaMember>>& agents);

// Per agent: ranks the members by fitness (best first, stable), and overwrites the `survivors` worst
// with copies of the `survivors` best (i-th best over i-th from the bottom), each mutated
// (MutateGenes), with fitness -infinity and an empty history. Draws from rng in agent, copy, gene order.
// `periodic` marks the genes that wrap around (one entry per gene of the whole genome, agent-major).
void CceaReplaceWorst(const CceaConfig& config, std::span<const char> periodic,
                      std::vector<std::vector<CceaMember>>& agents, Rng& rng);

// Draws `samples` teams, each one uniform member per agent (in team, then agent order).
std::vector<std::vector<int>> CceaDrawTeams(const CceaConfig& config, Rng& rng);

// One generation (Algorithm 1): credit, replace the worst, draw the next teams.
// team_scores may cover only the first teams (a truncated last generation): the others count as not
// drawn. Precondition: 1 <= team_scores.size() <= state.teams.size().
CceaState CceaTell(const CceaConfig& config, std::span<const char> periodic, CceaState state,
                   std::span<const double> team_scores);

}  // namespace optim::internal
