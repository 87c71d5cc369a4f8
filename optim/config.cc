#include "optim/config.h"

#include <algorithm>
#include <limits>

#include "optim/rng.h"

namespace optim {
namespace {

// A budget limit: a JSON integer in [1, max] (not null: an absent key is unset).
void AddLimit(base::Fields<Budget>& fields, const char* name, std::optional<int64_t> Budget::*member,
              int64_t max, const char* doc) {
  fields.Custom(
      name, "integer", ("[1, " + std::to_string(max) + "]").c_str(),
      {{"type", "integer"}, {"minimum", 1}, {"maximum", max}},
      [member, max](const nlohmann::json& v, const std::string& path, Budget& out, base::FieldErrors& e) {
        if (auto x = base::Fields<Budget>::ReadInteger(v, path, 1, max, e)) out.*member = *x;
      },
      [member](const Budget& b) {
        return b.*member ? nlohmann::json(*(b.*member)) : nlohmann::json(nullptr);
      },
      "", doc);
}

// The budget of an empty block.
Budget DefaultBudget() { return Budget{100, std::nullopt}; }

}  // namespace

const base::Fields<ObjectiveSpec>& ObjectiveFields() {
  static const auto* fields =
      &(*new base::Fields<ObjectiveSpec>(
            "What a candidate's score is: the mean of `repeats` episodes, each perturbed as the condition "
            "declares (start_jitter_m, noise, obstacles without a layout_seed; DESIGN.md §8), each scored "
            "by the task."))
           .Integer("repeats", &ObjectiveSpec::repeats, 1, kMaxRepeats, "",
                    "episodes of each candidate on distinct seeds, averaged into its score")
           .Bool("common_random_numbers", &ObjectiveSpec::common_random_numbers,
                 "every candidate of a generation sees the same `repeats` episode seeds (compared on equal "
                 "draws); false: each candidate draws its own")
           .Object("task", &ObjectiveSpec::task, base::TaskFields(),
                   "what an episode's score measures: the distance rolled (the default), the displacement "
                   "along a goal heading or the progress toward a target")
           .Nullable();
  return *fields;
}

uint64_t CandidateEpisodeSeed(const ObjectiveSpec& objective, uint64_t job_seed, uint64_t generation,
                              uint64_t index, uint64_t repeat) {
  const auto repeats = static_cast<uint64_t>(objective.repeats);
  return EvaluationSeed(job_seed, generation,
                        objective.common_random_numbers ? repeat : index * repeats + repeat);
}

const base::Fields<Budget>& BudgetFields() {
  static const auto* fields = [] {
    auto* f = new base::Fields<Budget>(
        "When the run stops: after `generations` generations or `evaluations` evaluations (episodes, "
        "repeats included), whichever comes first; an empty block means 100 generations.");
    AddLimit(*f, "generations", &Budget::generations, kMaxGenerations, "generations to run");
    AddLimit(*f, "evaluations", &Budget::evaluations, kMaxEvaluations,
             "simulated episodes to spend, never overshot (re-evaluations of the best not charged)");
    return f;
  }();
  return *fields;
}

std::optional<Budget> ReadBudget(const nlohmann::json& j, const std::string& prefix,
                                 base::FieldErrors& errors) {
  if (j.is_null()) return DefaultBudget();
  const size_t before = errors.added();
  Budget budget = BudgetFields().Read(j, prefix, errors);
  if (errors.added() != before) return std::nullopt;
  if (!budget.generations && !budget.evaluations) budget = DefaultBudget();
  return budget;
}

Result<Budget> BudgetFromJson(const nlohmann::json& j, const std::string& prefix, base::Limits limits) {
  base::FieldErrors errors(100, limits);
  auto budget = ReadBudget(j, prefix, errors);
  if (!budget) return InvalidField(errors.front().field, errors.front().message);
  return *budget;
}

int64_t CandidatesLeft(const Budget& budget, int64_t evaluations, int repeats) {
  if (!budget.evaluations) return std::numeric_limits<int64_t>::max();
  return std::max<int64_t>(0, (*budget.evaluations - evaluations) / repeats);
}

bool BudgetSpent(const Budget& budget, int64_t generations, int64_t evaluations, int repeats) {
  if (budget.generations && generations >= *budget.generations) return true;
  return CandidatesLeft(budget, evaluations, repeats) == 0;
}

nlohmann::json ToJson(const Budget& budget) {
  nlohmann::json j = nlohmann::json::object();
  if (budget.generations) j["generations"] = *budget.generations;
  if (budget.evaluations) j["evaluations"] = *budget.evaluations;
  return j;
}

}  // namespace optim
