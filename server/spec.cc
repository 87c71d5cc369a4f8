#include "server/spec.h"

#include <algorithm>
#include <cmath>
#include <set>
#include <unordered_set>
#include <utility>

#include "optim/config.h"
#include "optim/registry.h"
#include "server/job.h"
#include "sim/policy.h"

namespace server {

namespace {

// The field errors of one request, at most one per field, in the order found. The set makes each
// addition O(1): a linear scan made 95,000 unknown keys cost 12.6 s. Thread safety: none.
class FieldErrors {
 public:
  // Adds an error unless one for the same field is already there.
  void Add(std::string field, std::string message) {
    if (!fields_.insert(field).second) return;
    list_.push_back({std::move(field), std::move(message)});
  }
  bool empty() const { return list_.empty(); }
  std::vector<FieldError> Take() { return std::move(list_); }

 private:
  std::vector<FieldError> list_;
  std::unordered_set<std::string> fields_;
};

// Parses one block with `parse` (a function json -> Result with .error().field/.message). When the whole
// block fails and it is an object, each key is parsed on its own (on top of `base`, e.g. the algorithm
// name) so that every bad key is named, not only the first; cross-field errors come from the whole parse.
template <class Parse>
auto ParseBlock(const nlohmann::json& block, const std::string& prefix, Parse parse, FieldErrors& errors,
                const nlohmann::json& base = nlohmann::json::object()) -> decltype(parse(block)) {
  auto whole = parse(block);
  if (whole) return whole;
  if (block.is_object()) {
    for (const auto& [key, value] : block.items()) {
      if (base.contains(key)) continue;
      nlohmann::json single = base;
      single[key] = value;
      auto one = parse(single);
      if (!one)
        errors.Add(one.error().field.empty() ? prefix + "." + key : one.error().field, one.error().message);
    }
  }
  errors.Add(whole.error().field.empty() ? prefix : whole.error().field, whole.error().message);
  return whole;
}

// A step count for messages ("4e+08" would hide the scale less well than "400000000").
std::string StepsText(double steps) { return std::to_string(static_cast<long long>(std::llround(steps))); }

}  // namespace

double EpisodeSteps(const sim::Episode& episode) {
  return std::round(episode.settle_s / episode.dt_s) + std::round(episode.duration_s / episode.dt_s);
}

std::optional<FieldError> CheckEpisodeSteps(const sim::Episode& episode, const std::string& field) {
  const double steps = EpisodeSteps(episode);
  if (steps <= kMaxStepsPerEpisode) return std::nullopt;
  return FieldError{field, "(settle_s + duration_s) / dt_s must be at most " +
                               StepsText(kMaxStepsPerEpisode) + " physics steps, got " + StepsText(steps)};
}

std::optional<FieldError> CheckJobSteps(const nlohmann::json& algorithm, const nlohmann::json& budget,
                                        const sim::Episode& episode) {
  // Episodes: the evaluation budget, or the generations times the largest batch (the algorithm's
  // bound, times repeats), whichever is smaller.
  double batch = 1;
  if (auto config = optim::AlgorithmFromJson(algorithm); config.ok()) {
    batch = static_cast<double>(optim::AlgorithmOf(*config).LargestBatch(*config)) * config->repeats;
  }
  double episodes = HUGE_VAL;
  if (budget.contains("evaluations") && budget.at("evaluations").is_number()) {
    episodes = budget.at("evaluations").get<double>();
  }
  if (budget.contains("generations") && budget.at("generations").is_number()) {
    episodes = std::min(episodes, budget.at("generations").get<double>() * batch);
  }
  const double steps = episodes * EpisodeSteps(episode);
  if (steps <= kMaxStepsPerJob) return std::nullopt;
  return FieldError{"budget", "episodes x (settle_s + duration_s) / dt_s must be at most " +
                                  StepsText(kMaxStepsPerJob) + " physics steps per job, got about " +
                                  StepsText(steps)};
}

nlohmann::json ToJson(const JobSpec& spec) {
  return {{"name", spec.name},
          {"algorithm", spec.algorithm},
          {"budget", spec.budget},
          {"robot", sim::ToJson(spec.robot)},
          {"condition", sim::ToJson(spec.condition)},
          {"episode", sim::ToJson(spec.episode)},
          {"seed", spec.seed}};
}

Expected<JobSpec> ParseJobSpec(const nlohmann::json& spec) {
  if (!spec.is_object()) return InvalidField("spec", "must be a JSON object");
  FieldErrors errors;
  JobSpec parsed;

  // Unknown keys first, so that a typo ("budjet") is named rather than silently defaulted.
  static constexpr const char* kKeys[] = {"name",   "algorithm", "condition", "episode",
                                          "budget", "robot",     "seed"};
  for (const auto& [key, value] : spec.items()) {
    bool known = false;
    for (const char* k : kKeys) known = known || key == k;
    if (!known) errors.Add(key, "unknown field");
  }

  // name: a string of bounded length.
  if (spec.contains("name")) {
    const auto& name = spec.at("name");
    if (!name.is_string()) {
      errors.Add("name", "must be a string");
    } else if (name.get<std::string>().size() > kMaxJobNameLength) {
      errors.Add("name", "must be at most " + std::to_string(kMaxJobNameLength) + " bytes");
    } else {
      parsed.name = name.get<std::string>();
    }
  }

  // seed: a non-negative integer (not 1.5, not "1", not -1).
  if (spec.contains("seed")) {
    const auto& seed = spec.at("seed");
    if (seed.is_number_unsigned() || (seed.is_number_integer() && seed.get<int64_t>() >= 0)) {
      parsed.seed = seed.get<uint64_t>();
    } else {
      errors.Add("seed", "must be a non-negative integer");
    }
  }

  // The sim blocks, each with its defaults.
  if (spec.contains("robot")) {
    auto robot = ParseBlock(
        spec.at("robot"), "robot", [](const nlohmann::json& j) { return sim::RobotFromJson(j, "robot"); },
        errors);
    if (robot) parsed.robot = *robot;
  }
  if (spec.contains("condition")) {
    auto condition = ParseBlock(
        spec.at("condition"), "condition",
        [](const nlohmann::json& j) { return sim::ConditionFromJson(j, "condition"); }, errors);
    if (condition) parsed.condition = *condition;
  }
  if (spec.contains("episode")) {
    auto episode = ParseBlock(
        spec.at("episode"), "episode",
        [](const nlohmann::json& j) { return sim::EpisodeFromJson(j, "episode"); }, errors);
    if (episode) parsed.episode = *episode;
  }

  // The optimiser blocks (optim's validation, defaults filled).
  if (!spec.contains("algorithm")) {
    errors.Add("algorithm", "is required (an object with a \"name\")");
  } else {
    const auto& algorithm = spec.at("algorithm");
    nlohmann::json base = nlohmann::json::object();
    if (algorithm.is_object() && algorithm.contains("name")) base["name"] = algorithm.at("name");
    auto normalised = ParseBlock(algorithm, "algorithm", NormaliseAlgorithm, errors, base);
    if (normalised) parsed.algorithm = *normalised;
  }
  auto budget = ParseBlock(spec.value("budget", nlohmann::json::object()), "budget", NormaliseBudget, errors);
  if (budget) parsed.budget = *budget;

  // The physics steps of one episode and of the whole job.
  if (auto error = CheckEpisodeSteps(parsed.episode, "episode")) errors.Add(error->field, error->message);
  if (parsed.algorithm.is_object() && parsed.budget.is_object()) {
    if (auto error = CheckJobSteps(parsed.algorithm, parsed.budget, parsed.episode)) {
      errors.Add(error->field, error->message);
    }
  }

  if (!errors.empty()) return Unprocessable(errors.Take());
  return parsed;
}

Expected<JobSpec> JobSpecFromStored(const nlohmann::json& stored) { return ParseJobSpec(stored); }

nlohmann::json ToJson(const EvaluationSpec& spec) {
  return {{"policy_id", spec.policy_id},          {"policy", spec.policy},
          {"robot", sim::ToJson(spec.robot)},     {"condition", sim::ToJson(spec.condition)},
          {"episode", sim::ToJson(spec.episode)}, {"seeds", spec.seeds}};
}

Expected<EvaluationSpec> ParseEvaluationRequest(const std::string& policy_id, const nlohmann::json& policy,
                                                const nlohmann::json& body) {
  if (!body.is_object()) return InvalidField("body", "must be a JSON object");
  FieldErrors errors;
  EvaluationSpec spec;
  spec.policy_id = policy_id;
  for (const auto& [key, value] : body.items()) {
    if (key != "condition" && key != "episode" && key != "seeds") errors.Add(key, "unknown field");
  }

  // The policy's robot, then the request's condition and episode over the policy's own.
  if (policy.contains("robot") && policy.at("robot").is_object()) {
    auto robot = sim::RobotFromJson(policy.at("robot"), "policy.robot");
    if (!robot) return Internal();
    spec.robot = *robot;
  }
  nlohmann::json condition = body.contains("condition") ? body.at("condition")
                             : policy.contains("condition") && !policy.at("condition").is_null()
                                 ? policy.at("condition")
                                 : nlohmann::json::object();
  auto parsed_condition = ParseBlock(
      condition, "condition", [](const nlohmann::json& j) { return sim::ConditionFromJson(j, "condition"); },
      errors);
  if (parsed_condition) spec.condition = *parsed_condition;
  nlohmann::json episode = body.contains("episode") ? body.at("episode")
                           : policy.contains("episode") && !policy.at("episode").is_null()
                               ? policy.at("episode")
                               : nlohmann::json::object();
  auto parsed_episode = ParseBlock(
      episode, "episode", [](const nlohmann::json& j) { return sim::EpisodeFromJson(j, "episode"); }, errors);
  if (parsed_episode) spec.episode = *parsed_episode;
  if (auto error = CheckEpisodeSteps(spec.episode, "episode")) errors.Add(error->field, error->message);

  // seeds: non-negative integers, at least one, bounded.
  if (!body.contains("seeds")) {
    spec.seeds = {0};
  } else if (!body.at("seeds").is_array() || body.at("seeds").empty()) {
    errors.Add("seeds", "must be a non-empty array of non-negative integers");
  } else if (body.at("seeds").size() > static_cast<size_t>(kMaxEvaluationSeeds)) {
    errors.Add("seeds", "must hold at most " + std::to_string(kMaxEvaluationSeeds) + " seeds");
  } else {
    for (size_t i = 0; i < body.at("seeds").size(); ++i) {
      const auto& seed = body.at("seeds")[i];
      if (!seed.is_number_unsigned()) {
        errors.Add("seeds[" + std::to_string(i) + "]", "must be a non-negative integer");
      } else {
        spec.seeds.push_back(seed.get<uint64_t>());
      }
    }
  }

  // The policy body as stored: cables and genome (both present for stored policies).
  nlohmann::json signals = nlohmann::json::object();
  if (policy.contains("cables")) signals["cables"] = policy.at("cables");
  if (policy.contains("genome")) signals["genome"] = policy.at("genome");
  auto typed = sim::PolicyFromJson(signals, spec.robot);
  if (!typed) return Internal();
  spec.policy = sim::ToJson(*typed, spec.robot);
  // The stored genome is the exact one (the derived one may be an ulp off).
  if (signals.contains("genome")) spec.policy["genome"] = signals.at("genome");

  if (!errors.empty()) return Unprocessable(errors.Take());
  return spec;
}

Expected<EvaluationSpec> EvaluationSpecFromStored(const nlohmann::json& stored) {
  EvaluationSpec spec;
  spec.policy_id = stored.value("policy_id", "");
  spec.policy = stored.at("policy");
  auto robot = sim::RobotFromJson(stored.at("robot"));
  auto condition = sim::ConditionFromJson(stored.at("condition"));
  auto episode = sim::EpisodeFromJson(stored.at("episode"));
  if (!robot || !condition || !episode || !stored.at("seeds").is_array()) return Internal();
  spec.robot = *robot;
  spec.condition = *condition;
  spec.episode = *episode;
  for (const auto& seed : stored.at("seeds")) spec.seeds.push_back(seed.get<uint64_t>());
  return spec;
}

}  // namespace server
