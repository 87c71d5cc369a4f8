#include "optim/registry.h"

#include <algorithm>
#include <array>

#include "base/demand.h"

namespace optim {

// ---- the registry: one line per algorithm, in the order names are listed ---------------------------
// Each entry names the function of the algorithm's own file that returns its row.
#define OPTIM_ALGORITHM_ROWS(ROW) \
  ROW(RandomSearchAlgorithm)      \
  ROW(CentralizedAlgorithm)       \
  ROW(CceaAlgorithm)              \
  ROW(HandcodedAlgorithm)         \
  ROW(WaveGridAlgorithm)          \
  ROW(NloptAlgorithm)             \
  ROW(CmaesAlgorithm)

namespace internal {
#define OPTIM_DECLARE_ROW(function) const Algorithm& function();
OPTIM_ALGORITHM_ROWS(OPTIM_DECLARE_ROW)
#undef OPTIM_DECLARE_ROW
}  // namespace internal

std::span<const Algorithm* const> Algorithms() {
#define OPTIM_LIST_ROW(function) &internal::function(),
  static const auto rows = std::to_array<const Algorithm*>({OPTIM_ALGORITHM_ROWS(OPTIM_LIST_ROW)});
#undef OPTIM_LIST_ROW
  return rows;
}

namespace {

std::string QuotedNames() {
  std::vector<std::string> quoted;
  for (const auto& name : AlgorithmNames()) quoted.push_back("\"" + name + "\"");
  return base::Join(quoted);
}

// The fields every algorithm shares, declared once. `name` is read by ReadAlgorithm before anything else
// (it selects the row); its declaration here gives the echo, the schema and the docs.
const base::Fields<AlgorithmConfig>& SharedFields() {
  static const auto* fields = [] {
    auto* f = new base::Fields<AlgorithmConfig>("The fields every algorithm has.");
    const std::vector<std::string> names = AlgorithmNames();
    f->Custom(
         "name", "string", ("one of: " + base::Join(names)).c_str(), {{"type", "string"}, {"enum", names}},
         [](const nlohmann::json& v, const std::string&, AlgorithmConfig& out, base::FieldErrors&) {
           out.name = v.get<std::string>();
         },
         [](const AlgorithmConfig& c) { return nlohmann::json(c.name); }, "", "the algorithm (DESIGN.md §8)")
        .Required()
        .Integer(
            "reeval", &AlgorithmConfig::reeval, 0, kMaxReeval, "",
            "under noise, fresh-seed re-evaluations of a new best before it may be reported; 0 disables");
    return f;
  }();
  return *fields;
}

}  // namespace

const Algorithm* FindAlgorithm(std::string_view name) {
  for (const Algorithm* row : Algorithms()) {
    if (row->name() == name) return row;
  }
  return nullptr;
}

const Algorithm& AlgorithmOf(const AlgorithmConfig& config) {
  const Algorithm* row = FindAlgorithm(config.name);
  BASE_DEMAND(row != nullptr);
  return *row;
}

std::vector<std::string> AlgorithmNames() {
  std::vector<std::string> names;
  for (const Algorithm* row : Algorithms()) names.push_back(row->name());
  return names;
}

AlgorithmConfig Algorithm::Defaults() const {
  AlgorithmConfig config;
  config.name = name();
  config.params = DefaultParams();
  return config;
}

nlohmann::json Algorithm::Schema() const {
  nlohmann::json schema = SharedFields().Schema(Defaults());
  schema["description"] = summary();
  schema["properties"]["name"]["enum"] = {name()};
  const nlohmann::json own = ParamsSchema();
  for (const auto& [key, property] : own.at("properties").items()) schema["properties"][key] = property;
  return schema;
}

std::vector<base::FieldDoc> Algorithm::Docs() const {
  std::vector<base::FieldDoc> rows = SharedFields().Docs(Defaults());
  rows.front().range = "\"" + name() + "\"";
  for (base::FieldDoc& row : ParamsDocs()) rows.push_back(std::move(row));
  return rows;
}

std::vector<base::FieldDoc> SharedAlgorithmDocs() { return SharedFields().Docs(); }

void CheckBudgetReachable(const AlgorithmConfig& config, int repeats, const Budget& budget,
                          const std::string& prefix, base::FieldErrors& errors) {
  const std::optional<Exhaustion> end = AlgorithmOf(config).exhaustion(config);
  if (!end) return;
  // Spent at or before the end: the budget binds (or both end together).
  if (BudgetSpent(budget, end->generations, end->candidates * repeats, repeats)) return;
  const std::string generations =
      std::to_string(end->generations) + " generation" + (end->generations == 1 ? "" : "s");
  if (budget.generations) {
    errors.Add(base::FieldPath(prefix, "generations"),
               "must be at most " + std::to_string(end->generations) + ": " + end->what + ", all asked in " +
                   generations + ", got " + std::to_string(*budget.generations));
  }
  if (budget.evaluations) {
    const int64_t most = end->candidates * repeats;
    errors.Add(base::FieldPath(prefix, "evaluations"),
               "must be at most " + std::to_string(most) + ": " + end->what +
                   (repeats > 1 ? ", each evaluated " + std::to_string(repeats) + " times (objective.repeats)"
                                : "") +
                   ", got " + std::to_string(*budget.evaluations));
  }
}

Budget DefaultBudgetFor(const AlgorithmConfig& config) {
  constexpr int64_t kDefaultGenerations = 100;
  const std::optional<Exhaustion> end = AlgorithmOf(config).exhaustion(config);
  return Budget{end ? std::min(kDefaultGenerations, end->generations) : kDefaultGenerations, std::nullopt};
}

std::optional<AlgorithmConfig> ReadAlgorithm(const nlohmann::json& j, const std::string& prefix,
                                             base::FieldErrors& errors) {
  const size_t before = errors.added();
  if (!j.is_object()) {
    errors.Add(prefix, "must be an object");
    return std::nullopt;
  }
  // The name first: it selects the row, which decides the other keys and their defaults.
  const std::string name_path = base::FieldPath(prefix, "name");
  const auto name = j.find("name");
  if (name == j.end()) {
    errors.Add(name_path, "is required (one of " + QuotedNames() + ")");
    return std::nullopt;
  }
  const Algorithm* row = name->is_string() ? FindAlgorithm(name->get_ref<const std::string&>()) : nullptr;
  if (row == nullptr) {
    errors.Add(name_path, "must be one of " + QuotedNames());
    return std::nullopt;
  }

  // The shared keys and the algorithm's own; any other key is unknown.
  nlohmann::json shared = nlohmann::json::object(), own = nlohmann::json::object();
  const std::vector<std::string> own_names = row->ParamNames();
  const std::optional<FormerMeaning>& former = row->former_meaning();
  for (const auto& [key, value] : j.items()) {
    if (key == "repeats") {
      // Moved (a spec written for an earlier version): say where it went.
      errors.Add(base::FieldPath(prefix, key),
                 "has moved to the objective block: give \"objective\": {\"repeats\": N} (DESIGN.md §8)");
    } else if (SharedFields().Has(key)) {
      shared[key] = value;
    } else if (std::find(own_names.begin(), own_names.end(), key) != own_names.end()) {
      own[key] = value;
    } else if (former && std::find(former->keys.begin(), former->keys.end(), key) != former->keys.end()) {
      errors.Add(base::FieldPath(prefix, key), former->message);
    } else {
      std::vector<std::string> known = SharedFields().Names();
      known.insert(known.end(), own_names.begin(), own_names.end());
      errors.Add(base::FieldPath(prefix, key), "is not a known field; known: " + base::Join(known));
    }
  }
  AlgorithmConfig config = SharedFields().Read(shared, prefix, errors, row->Defaults());
  config.params = row->ReadParams(own, prefix, errors);
  if (errors.added() != before) return std::nullopt;
  return config;
}

Result<AlgorithmConfig> AlgorithmFromJson(const nlohmann::json& j, const std::string& prefix) {
  base::FieldErrors errors;
  auto config = ReadAlgorithm(j, prefix, errors);
  if (!config) return InvalidField(errors.front().field, errors.front().message);
  return *std::move(config);
}

void UpgradeStoredAlgorithm(nlohmann::json& algorithm, nlohmann::json& objective_holder) {
  if (!algorithm.is_object()) return;
  const auto name = algorithm.find("name");
  const Algorithm* row = name != algorithm.end() && name->is_string()
                             ? FindAlgorithm(name->get_ref<const std::string&>())
                             : nullptr;
  if (row != nullptr && row->former_meaning()) {
    const FormerMeaning& former = *row->former_meaning();
    if (std::ranges::any_of(former.keys, [&](const std::string& key) { return algorithm.contains(key); })) {
      algorithm["name"] = former.now_named;
    }
  }
  const auto repeats = algorithm.find("repeats");
  if (repeats == algorithm.end()) return;
  if (objective_holder.is_object()) {
    nlohmann::json& objective = objective_holder["objective"];
    if (objective.is_null()) objective = nlohmann::json::object();
    if (objective.is_object() && !objective.contains("repeats")) objective["repeats"] = *repeats;
  }
  algorithm.erase(repeats);
}

nlohmann::json ToJson(const AlgorithmConfig& config) {
  nlohmann::json j = SharedFields().Write(config);
  j.update(AlgorithmOf(config).WriteParams(config.params));
  return j;
}

nlohmann::json AlgorithmSchema() {
  nlohmann::json one_of = nlohmann::json::array();
  for (const Algorithm* row : Algorithms()) one_of.push_back(row->Schema());
  return {{"description", "The algorithm and its parameters; `name` selects one (DESIGN.md §8)."},
          {"oneOf", std::move(one_of)},
          {"discriminator", {{"propertyName", "name"}}}};
}

nlohmann::json AlgorithmSchema(const std::string& ref_prefix) {
  nlohmann::json one_of = nlohmann::json::array(), mapping = nlohmann::json::object();
  for (const Algorithm* row : Algorithms()) {
    const std::string ref = ref_prefix + AlgorithmSchemaName(*row);
    one_of.push_back({{"$ref", ref}});
    mapping[row->name()] = ref;
  }
  return {{"description", "The algorithm and its parameters; `name` selects one (DESIGN.md §8)."},
          {"oneOf", std::move(one_of)},
          {"discriminator", {{"propertyName", "name"}, {"mapping", std::move(mapping)}}}};
}

std::string AlgorithmSchemaName(const Algorithm& algorithm) { return "Algorithm_" + algorithm.name(); }

std::string MarkedTable(const std::string& name, const std::vector<base::FieldDoc>& rows) {
  return "<!-- fields:" + name + " -->\n" + base::MarkdownTable(rows) + "<!-- /fields -->\n";
}

std::string AlgorithmReferenceMarkdown() {
  std::string out = std::string(kReferenceBegin) + "\n";
  out += "### Every algorithm\n\n" + MarkedTable("shared", SharedAlgorithmDocs());
  for (const Algorithm* row : Algorithms()) {
    out += "\n### `" + row->name() + "`\n\n" + row->summary() + "\n\n" +
           MarkedTable(row->name(), row->ParamsDocs());
  }
  return out + kReferenceEnd + "\n";
}

namespace internal {

std::optional<Error> CheckGenesInFlight(int64_t count, int dimension, const char* field) {
  if (count * dimension <= kMaxGenesInFlight) return std::nullopt;
  const std::string what = std::string(field).substr(std::string(field).rfind('.') + 1);
  return InvalidField(field, what + " x dimension exceeds " + std::to_string(kMaxGenesInFlight) + " genes");
}

std::optional<Error> CheckMatrixDimension(const std::string& algorithm, int dimension) {
  if (dimension <= kMaxMatrixDimension) return std::nullopt;
  return InvalidField("dimension",
                      algorithm + " supports at most " + std::to_string(kMaxMatrixDimension) + " genes");
}

}  // namespace internal
}  // namespace optim
