#include "optim/config.h"

#include <algorithm>

#include "optim/json_util.h"

namespace optim {
namespace {

using internal::FieldReader;

// Joins names for error messages: "a, b, c".
template <class Names>
std::string Join(const Names& names) {
  std::string out;
  for (const auto& name : names) {
    if (!out.empty()) out += ", ";
    out += std::string(name);
  }
  return out;
}

// The keys each algorithm accepts besides name, repeats and reeval.
std::vector<std::string> AlgorithmKeys(const std::string& name) {
  if (name == "random") return {"samples"};
  if (name == "centralized") {
    return {"population",    "survivors", "mutation_scale",
            "mutation_rate", "crossover", "reevaluate_survivors"};
  }
  if (name == "ccea") {
    return {"agents",  "genes_per_agent", "population",    "survivors",
            "samples", "mutation_scale",  "mutation_rate", "fitness"};
  }
  if (name == "handcoded") return {"grid", "samples"};
  if (name == "nlopt") return {"nlopt_algorithm", "samples", "xtol_rel", "initial_step", "population"};
  if (name == "cmaes") return {"population", "sigma0"};
  return {};
}

// The defaults of one algorithm (fields it does not use keep the struct's initialisers).
AlgorithmConfig Defaults(const std::string& name) {
  AlgorithmConfig config;
  config.name = name;
  if (name == "handcoded") config.samples = 16;
  if (name == "nlopt" || name == "cmaes") config.population = 0;
  return config;
}

// Reads the survivors count, which depends on the population read before it.
void ReadPopulationAndSurvivors(FieldReader& reader, AlgorithmConfig& config) {
  reader.Int("population", &config.population, 2, kMaxPopulation);
  if (reader.failed()) return;
  reader.Int("survivors", &config.survivors, 1, kMaxPopulation / 2);
  if (!reader.failed() && config.survivors > config.population / 2) {
    reader.Fail(reader.Path("survivors"),
                "must be at most population / 2 = " + std::to_string(config.population / 2) + ", got " +
                    std::to_string(config.survivors));
  }
}

void ReadMutation(FieldReader& reader, AlgorithmConfig& config) {
  reader.Number("mutation_scale", &config.mutation_scale, 0.0, 1.0);
  reader.Number("mutation_rate", &config.mutation_rate, 0.0, 1.0);
}

void ReadCceaFitness(FieldReader& reader, AlgorithmConfig& config) {
  std::string fitness = ToString(config.fitness);
  reader.String("fitness", &fitness);
  if (reader.failed()) return;
  if (fitness == "average") {
    config.fitness = CceaFitness::kAverage;
  } else if (fitness == "leniency") {
    config.fitness = CceaFitness::kLeniency;
  } else if (fitness == "historical") {
    config.fitness = CceaFitness::kHistorical;
  } else {
    reader.Fail(reader.Path("fitness"),
                "unknown fitness '" + fitness + "' (one of: average, leniency, historical)");
  }
}

void ReadGrid(FieldReader& reader, AlgorithmConfig& config) {
  const nlohmann::json* grid = reader.Raw("grid");
  if (grid == nullptr) return;
  const std::string path = reader.Path("grid");
  if (!grid->is_array() || grid->empty() || grid->size() > static_cast<size_t>(kMaxGridAxes)) {
    reader.Fail(path, "must be an array of 1 to " + std::to_string(kMaxGridAxes) + " integers");
    return;
  }
  std::vector<int> axes;
  int64_t points = 1;
  for (size_t i = 0; i < grid->size(); ++i) {
    const auto& value = (*grid)[i];
    const std::string element = path + "[" + std::to_string(i) + "]";
    if (!value.is_number_integer()) {
      reader.Fail(element, "must be an integer");
      return;
    }
    if (value.is_number_unsigned() ? value.get<uint64_t>() > 10000u
                                   : (value.get<int64_t>() < 1 || value.get<int64_t>() > 10000)) {
      reader.Fail(element, "must be in [1, 10000]");
      return;
    }
    axes.push_back(value.get<int>());
    points *= axes.back();
  }
  if (points > kMaxGridPoints) {
    reader.Fail(path,
                "has " + std::to_string(points) + " points, more than " + std::to_string(kMaxGridPoints));
    return;
  }
  config.grid = axes;
}

void ReadNloptAlgorithm(FieldReader& reader, AlgorithmConfig& config) {
  reader.String("nlopt_algorithm", &config.nlopt_algorithm);
  if (reader.failed()) return;
  if (std::find(kNloptAlgorithmNames.begin(), kNloptAlgorithmNames.end(), config.nlopt_algorithm) ==
      kNloptAlgorithmNames.end()) {
    reader.Fail(reader.Path("nlopt_algorithm"), "unknown NLopt algorithm '" + config.nlopt_algorithm +
                                                    "' (one of: " + Join(kNloptAlgorithmNames) + ")");
  }
}

// Reads an optional population where 0 means "the algorithm's default" and otherwise [min, max].
void ReadAutoPopulation(FieldReader& reader, AlgorithmConfig& config, int min) {
  reader.Int("population", &config.population, 0, kMaxPopulation);
  if (!reader.failed() && config.population != 0 && config.population < min) {
    reader.Fail(reader.Path("population"), "must be 0 (default) or in [" + std::to_string(min) + ", " +
                                               std::to_string(kMaxPopulation) + "]");
  }
}

}  // namespace

std::string ToString(CceaFitness fitness) {
  switch (fitness) {
    case CceaFitness::kAverage:
      return "average";
    case CceaFitness::kLeniency:
      return "leniency";
    case CceaFitness::kHistorical:
      return "historical";
  }
  OPTIM_DEMAND(false);
  return "";
}

Result<AlgorithmConfig> AlgorithmFromJson(const nlohmann::json& j, const std::string& prefix) {
  FieldReader reader(j, prefix);
  // The name comes first: it decides which keys exist and their defaults.
  std::string name;
  reader.String("name", &name);
  if (reader.failed()) return *reader.Finish();
  if (!j.contains("name"))
    return InvalidField(reader.Path("name"), "is required (one of: " + Join(kAlgorithmNames) + ")");
  if (std::find(kAlgorithmNames.begin(), kAlgorithmNames.end(), name) == kAlgorithmNames.end()) {
    return InvalidField(reader.Path("name"),
                        "unknown algorithm '" + name + "' (one of: " + Join(kAlgorithmNames) + ")");
  }
  AlgorithmConfig config = Defaults(name);
  reader.Int("repeats", &config.repeats, 1, kMaxRepeats);
  reader.Int("reeval", &config.reeval, 0, kMaxReeval);

  // The algorithm's own keys.
  if (name == "random") {
    reader.Int("samples", &config.samples, 1, kMaxSamples);
  } else if (name == "centralized") {
    ReadPopulationAndSurvivors(reader, config);
    ReadMutation(reader, config);
    reader.Bool("crossover", &config.crossover);
    reader.Bool("reevaluate_survivors", &config.reevaluate_survivors);
  } else if (name == "ccea") {
    reader.Int("agents", &config.agents, 1, kMaxAgents);
    reader.Int("genes_per_agent", &config.genes_per_agent, 1, kMaxAgents);
    if (!reader.failed() && config.agents * config.genes_per_agent > kMaxDimension) {
      reader.Fail(reader.Path("genes_per_agent"),
                  "agents * genes_per_agent must be at most " + std::to_string(kMaxDimension));
    }
    ReadPopulationAndSurvivors(reader, config);
    reader.Int("samples", &config.samples, 1, kMaxSamples);
    ReadMutation(reader, config);
    ReadCceaFitness(reader, config);
  } else if (name == "handcoded") {
    ReadGrid(reader, config);
    reader.Int("samples", &config.samples, 1, kMaxSamples);
  } else if (name == "nlopt") {
    ReadNloptAlgorithm(reader, config);
    reader.Int("samples", &config.samples, 1, kMaxSamples);
    reader.Number("xtol_rel", &config.xtol_rel, 0.0, 1.0);
    reader.Number("initial_step", &config.initial_step, 0.0, 1.0);
    ReadAutoPopulation(reader, config, 1);
  } else if (name == "cmaes") {
    ReadAutoPopulation(reader, config, 2);
    reader.Number("sigma0", &config.sigma0, 0.0, 1.0);
    if (!reader.failed() && !(config.sigma0 > 0.0)) reader.Fail(reader.Path("sigma0"), "must be in (0, 1]");
  }
  std::vector<std::string> allowed = {"name", "repeats", "reeval"};
  for (auto& key : AlgorithmKeys(name)) allowed.push_back(key);
  if (auto error = reader.Finish("for '" + name + "': " + Join(allowed))) return *error;
  return config;
}

nlohmann::json ToJson(const AlgorithmConfig& config) {
  nlohmann::json j = {{"name", config.name}, {"repeats", config.repeats}, {"reeval", config.reeval}};
  const std::string& name = config.name;
  if (name == "random") {
    j["samples"] = config.samples;
  } else if (name == "centralized") {
    j["population"] = config.population;
    j["survivors"] = config.survivors;
    j["mutation_scale"] = config.mutation_scale;
    j["mutation_rate"] = config.mutation_rate;
    j["crossover"] = config.crossover;
    j["reevaluate_survivors"] = config.reevaluate_survivors;
  } else if (name == "ccea") {
    j["agents"] = config.agents;
    j["genes_per_agent"] = config.genes_per_agent;
    j["population"] = config.population;
    j["survivors"] = config.survivors;
    j["samples"] = config.samples;
    j["mutation_scale"] = config.mutation_scale;
    j["mutation_rate"] = config.mutation_rate;
    j["fitness"] = ToString(config.fitness);
  } else if (name == "handcoded") {
    j["grid"] = config.grid;
    j["samples"] = config.samples;
  } else if (name == "nlopt") {
    j["nlopt_algorithm"] = config.nlopt_algorithm;
    j["samples"] = config.samples;
    j["xtol_rel"] = config.xtol_rel;
    j["initial_step"] = config.initial_step;
    j["population"] = config.population;
  } else if (name == "cmaes") {
    j["population"] = config.population;
    j["sigma0"] = config.sigma0;
  }
  return j;
}

std::optional<int> RequiredDimension(const AlgorithmConfig& config) {
  if (config.name == "ccea") return config.agents * config.genes_per_agent;
  if (config.name == "handcoded") return static_cast<int>(config.grid.size());
  return std::nullopt;
}

Result<Budget> BudgetFromJson(const nlohmann::json& j, const std::string& prefix) {
  Budget budget;
  if (j.is_null()) {
    budget.generations = 100;
    return budget;
  }
  FieldReader reader(j, prefix);
  int64_t generations = 0, evaluations = 0;
  reader.Integer("generations", &generations, 1, kMaxGenerations);
  reader.Integer("evaluations", &evaluations, 1, kMaxEvaluations);
  if (auto error = reader.Finish("generations, evaluations")) return *error;
  if (j.contains("generations")) budget.generations = generations;
  if (j.contains("evaluations")) budget.evaluations = evaluations;
  if (!budget.generations && !budget.evaluations) budget.generations = 100;
  return budget;
}

nlohmann::json ToJson(const Budget& budget) {
  nlohmann::json j = nlohmann::json::object();
  if (budget.generations) j["generations"] = *budget.generations;
  if (budget.evaluations) j["evaluations"] = *budget.evaluations;
  return j;
}

}  // namespace optim
