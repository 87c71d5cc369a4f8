#include "jobs/spec.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <utility>

#include "jobs/job.h"
#include "optim/config.h"
#include "optim/registry.h"
#include "sim/controller.h"
#include "sim/evaluate.h"
#include "sim/policy.h"

namespace jobs {

namespace {

// Every error of a request is kept (the problem document caps the list it shows).
constexpr size_t kAllErrors = std::numeric_limits<size_t>::max();

// True when some error in `errors` is on `block` or below it.
bool HasErrorIn(const base::FieldErrors& errors, const std::string& block) {
  return std::ranges::any_of(errors.list(), [&](const base::FieldError& e) {
    return e.field == block || e.field.starts_with(block + ".") || e.field.starts_with(block + "[");
  });
}

// A step count for messages ("4e+08" would hide the scale less well than "400000000").
std::string StepsText(double steps) { return std::to_string(static_cast<long long>(std::llround(steps))); }

}  // namespace

double EpisodeSteps(const sim::Episode& episode) {
  return std::round(episode.settle_s / episode.dt_s) + std::round(episode.duration_s / episode.dt_s);
}

std::optional<base::FieldError> CheckEpisodeSteps(const sim::Episode& episode, const std::string& field) {
  const double steps = EpisodeSteps(episode);
  if (steps <= kMaxStepsPerEpisode) return std::nullopt;
  return base::FieldError{field, "(settle_s + duration_s) / dt_s must be at most " +
                                     StepsText(kMaxStepsPerEpisode) + " physics steps, got " +
                                     StepsText(steps)};
}

double JobStepBound(const optim::AlgorithmConfig& algorithm, int repeats, const optim::Budget& budget,
                    const sim::Episode& episode, sim::PolicyKind kind) {
  // Episodes: the evaluation budget, or the generations times the largest batch (the algorithm's
  // bound, times repeats), whichever is smaller. The family's full genome bounds every algorithm's batch
  // (cmaes's default lambda grows with it).
  const int dimension = sim::FamilyOf(kind).genome_size;
  const double batch =
      static_cast<double>(optim::AlgorithmOf(algorithm).LargestBatch(algorithm, dimension)) * repeats;
  double episodes = HUGE_VAL;
  if (budget.evaluations) episodes = static_cast<double>(*budget.evaluations);
  if (budget.generations) episodes = std::min(episodes, static_cast<double>(*budget.generations) * batch);
  return episodes * EpisodeSteps(episode);
}

std::optional<base::FieldError> CheckJobSteps(const optim::AlgorithmConfig& algorithm, int repeats,
                                              const optim::Budget& budget, const sim::Episode& episode,
                                              sim::PolicyKind kind) {
  const double steps = JobStepBound(algorithm, repeats, budget, episode, kind);
  if (steps <= kMaxStepsPerJob) return std::nullopt;
  return base::FieldError{"budget", "episodes x (settle_s + duration_s) / dt_s must be at most " +
                                        StepsText(kMaxStepsPerJob) + " physics steps per job, got about " +
                                        StepsText(steps)};
}

namespace {

// The budget block's schema: optim's declaration, null admitted (the default budget).
nlohmann::json BudgetSchema() {
  nlohmann::json schema = optim::BudgetFields().Schema();
  schema["type"] = {"object", "null"};
  return schema;
}

}  // namespace

const base::Fields<TestSpec>& TestFields() {
  static const auto* fields =
      &(*new base::Fields<TestSpec>(
            "The held-out test of the job's reported best: when the job completes, its best policy is "
            "evaluated on `seeds` fresh seeds that training never used, under the job's condition with its "
            "start jitter set to `start_jitter_m` (the test perturbation); stored with the policy as its "
            "`test`."))
           .Integer("seeds", &TestSpec::seeds, 0, kMaxTestSeeds, "",
                    "test episodes, each on its own seed; 0: no test")
           .Number("start_jitter_m", &TestSpec::start_jitter_m, 0.0, sim::kMaxStartJitter_m, "m",
                   "the test condition's start jitter (the condition's start_jitter_m replaced)");
  return *fields;
}

const base::Fields<PolicyBlock>& PolicyBlockFields() {
  static const auto* fields = [] {
    std::vector<std::pair<std::string, sim::PolicyKind>> kinds;
    std::string doc = "the controller family:";
    for (const sim::PolicyFamily& family : sim::PolicyFamilies()) {
      kinds.emplace_back(family.name, family.kind);
      doc += " " + family.name + " (" + std::to_string(family.genome_size) + " genes)";
    }
    auto* f = new base::Fields<PolicyBlock>("The controller family an optimisation job searches.");
    f->Enum("kind", &PolicyBlock::kind, kinds, doc.c_str());
    return f;
  }();
  return *fields;
}

namespace {

// The characters of a tag and of a user attribute's key: safe in a query string and in a SQL JSON path.
bool AllOf(std::string_view text, std::string_view extra) {
  return std::ranges::all_of(text, [&](char c) {
    return (c >= 'a' && c <= 'z') || (c >= 'A' && c <= 'Z') || (c >= '0' && c <= '9') ||
           extra.find(c) != std::string_view::npos;
  });
}

const char kTagRule[] = "a tag is 1 to 64 characters of A-Z a-z 0-9 _ . : / + -";
const char kKeyRule[] = "a user attribute's key is 1 to 64 characters of A-Z a-z 0-9 _ . -";

}  // namespace

bool IsTag(std::string_view text) {
  return !text.empty() && text.size() <= kMaxTagLength && AllOf(text, "_.:/+-");
}

bool IsUserAttrKey(std::string_view text) {
  return !text.empty() && text.size() <= kMaxUserAttrKeyLength && AllOf(text, "_.-");
}

const base::Fields<Labels>& LabelsFields() {
  static const auto* fields = [] {
    const nlohmann::json tags_schema = {
        {"type", "array"},
        {"maxItems", kMaxTags},
        {"uniqueItems", true},
        {"items", {{"type", "string"}, {"pattern", "^[A-Za-z0-9_.:/+-]{1,64}$"}}}};
    const nlohmann::json attrs_schema = {{"type", "object"},
                                         {"maxProperties", kMaxUserAttrs},
                                         {"propertyNames", {{"pattern", "^[A-Za-z0-9_.-]{1,64}$"}}},
                                         {"additionalProperties",
                                          {{"oneOf",
                                            {{{"type", "string"}, {"maxLength", kMaxUserAttrStringLength}},
                                             {{"type", "number"}},
                                             {{"type", "boolean"}}}}}}};
    auto* f = new base::Fields<Labels>("Labels to find jobs and experiments by.");
    f->Custom(
         "tags", "array", "0-32 distinct tags of 1-64 characters [A-Za-z0-9_.:/+-]", tags_schema,
         [](const nlohmann::json& v, const std::string& path, Labels& out, base::FieldErrors& errors) {
           if (v.is_null()) return;
           if (!v.is_array()) return errors.Add(path, "must be an array of tags (strings)");
           if (v.size() > kMaxTags) {
             return errors.Add(path, "must hold at most " + std::to_string(kMaxTags) + " tags, got " +
                                         std::to_string(v.size()));
           }
           for (size_t i = 0; i < v.size(); ++i) {
             const std::string at = path + "[" + std::to_string(i) + "]";
             if (!v[i].is_string() || !IsTag(v[i].get_ref<const std::string&>())) {
               errors.Add(at, kTagRule);
             } else if (std::ranges::find(out.tags, v[i].get<std::string>()) != out.tags.end()) {
               errors.Add(at, "repeats the tag '" + v[i].get<std::string>() + "'");
             } else {
               out.tags.push_back(v[i].get<std::string>());
             }
           }
         },
         [](const Labels& labels) { return nlohmann::json(labels.tags); }, "",
         "labels to find it by (GET ...?tag=); never read by the run")
        .Custom(
            "user_attrs", "object", "0-32 keys [A-Za-z0-9_.-]{1,64} -> string (<= 256 bytes), number or bool",
            attrs_schema,
            [](const nlohmann::json& v, const std::string& path, Labels& out, base::FieldErrors& errors) {
              if (v.is_null()) return;
              if (!v.is_object())
                return errors.Add(path, "must be an object of key -> string, number or bool");
              if (v.size() > kMaxUserAttrs) {
                return errors.Add(path, "must hold at most " + std::to_string(kMaxUserAttrs) +
                                            " attributes, got " + std::to_string(v.size()));
              }
              for (const auto& [key, value] : v.items()) {
                const std::string at = path + "." + key.substr(0, kMaxUserAttrKeyLength + 1);
                if (!IsUserAttrKey(key)) {
                  errors.Add(at, kKeyRule);
                } else if (value.is_string() &&
                           value.get_ref<const std::string&>().size() > kMaxUserAttrStringLength) {
                  errors.Add(
                      at, "a string value is at most " + std::to_string(kMaxUserAttrStringLength) + " bytes");
                } else if (!value.is_string() && !value.is_number() && !value.is_boolean()) {
                  errors.Add(at, "must be a string, a number or a bool");
                } else {
                  out.user_attrs[key] = value;
                }
              }
            },
            [](const Labels& labels) { return nlohmann::json(labels.user_attrs); }, "",
            "attributes to find it by (GET ...?attr=KEY:VALUE); never read by the run");
    return f;
  }();
  return *fields;
}

namespace {

// The top level of a job spec. The optimiser blocks are optim's: read (and normalised) by optim's
// parsers, their schemas are optim's declarations (the algorithm registry's, the budget's).
const base::Fields<JobSpec>& JobSpecFields() {
  static const auto* fields =
      &(*new base::Fields<JobSpec>("An optimisation job (DESIGN.md §12): POST /v1/jobs, tensegrity submit."))
           .String("name", &JobSpec::name, kMaxJobNameLength, "a label for people")
           .Embed(&JobSpec::labels, LabelsFields())
           .Unsigned("seed", &JobSpec::seed, UINT64_MAX, "", "the seed of the whole run")
           .Custom(
               "algorithm", "object", "", optim::AlgorithmSchema(),
               [](const nlohmann::json& v, const std::string& path, JobSpec& out, base::FieldErrors& errors) {
                 // optim's reader names every bad field and judges each cross-field bound on the values
                 // given (the genome size the controller family needs is checked once both are read).
                 auto config = optim::ReadAlgorithm(v, path, errors);
                 if (!config) return;
                 out.algorithm = std::move(*config);
               },
               // A spec always has one (the field is required); the default spec has none.
               [](const JobSpec& spec) {
                 return spec.algorithm.name.empty() ? nlohmann::json(nullptr) : optim::ToJson(spec.algorithm);
               },
               "", "the optimiser: {\"name\": ...} and its settings, every default filled in")
           .Required()
           .Custom(
               "budget", "object", "", BudgetSchema(),
               [](const nlohmann::json& v, const std::string& path, JobSpec& out, base::FieldErrors& errors) {
                 if (auto budget = optim::ReadBudget(v, path, errors)) out.budget = *budget;
               },
               [](const JobSpec& spec) { return optim::ToJson(spec.budget); }, "",
               "when the run stops: \"generations\" and/or \"evaluations\"")
           .Object("objective", &JobSpec::objective, optim::ObjectiveFields(),
                   "what a candidate's score is: the mean of `repeats` episodes perturbed as the condition "
                   "declares, optionally on common random numbers")
           .Nullable()
           .Object("robot", &JobSpec::robot, sim::RobotFields(), "the robot and its world")
           .Object("condition", &JobSpec::condition, sim::ConditionFields(),
                   "the test condition, or a shorthand string")
           .Nullable()
           .Object("episode", &JobSpec::episode, sim::EpisodeFields(), "episode timing")
           .Nullable()
           .Object("test", &JobSpec::test, TestFields(), "the held-out test of the reported best")
           .Nullable()
           .Object("policy", &JobSpec::policy, PolicyBlockFields(),
                   "the controller family the optimiser searches (docs/model.md, \"Controllers\")")
           .Nullable();
  return *fields;
}

// A job spec with every default: the budget as optim normalises an empty block.
JobSpec DefaultJobSpec() {
  JobSpec spec;
  if (auto budget = optim::BudgetFromJson(nlohmann::json::object())) spec.budget = *budget;
  return spec;
}

// The sweep block of an evaluation request: the values of each swept condition field, as given.
struct Sweep {
  std::vector<double> noise;
  std::vector<double> start_jitter_m;
  std::vector<double> obstacles;  // densities per 100 m^2
  std::vector<int> broken_cable;  // "each": 0 .. kNumCables - 1
  std::vector<double> slope_deg;
  std::vector<double> terrain;  // RMS heights, m
};

// One sweepable field (SweepFieldNames): its values in a Sweep, and what a level of value `v` changes in
// the base condition's JSON. A new one is a Sweep member, its SweepFields row and a row here.
struct SweepDimension {
  std::string name;
  std::vector<nlohmann::json> (*values)(const Sweep& sweep);
  void (*apply)(nlohmann::json& condition, const nlohmann::json& v);
};

template <auto member>
std::vector<nlohmann::json> Values(const Sweep& sweep) {
  return {(sweep.*member).begin(), (sweep.*member).end()};
}

const std::vector<SweepDimension>& SweepDimensions() {
  static const auto* dimensions = new std::vector<SweepDimension>{
      {"noise", Values<&Sweep::noise>, [](nlohmann::json& c, const nlohmann::json& v) { c["noise"] = v; }},
      {"start_jitter_m", Values<&Sweep::start_jitter_m>,
       [](nlohmann::json& c, const nlohmann::json& v) { c["start_jitter_m"] = v; }},
      {"obstacles", Values<&Sweep::obstacles>,
       [](nlohmann::json& c, const nlohmann::json& v) {
         if (c["obstacles"].is_null()) c["obstacles"] = sim::ObstaclesFields().Write(sim::Obstacles{});
         c["obstacles"]["density_per_100m2"] = v;
       }},
      {"broken_cable", Values<&Sweep::broken_cable>,
       [](nlohmann::json& c, const nlohmann::json& v) { c["broken_cables"] = {v}; }},
      {"slope_deg", Values<&Sweep::slope_deg>,
       [](nlohmann::json& c, const nlohmann::json& v) { c["slope_deg"] = v; }},
      {"terrain", Values<&Sweep::terrain>,
       [](nlohmann::json& c, const nlohmann::json& v) {
         if (c["terrain"].is_null()) c["terrain"] = sim::TerrainFields().Write(sim::Terrain{});
         c["terrain"]["amplitude_m"] = v;
       }},
  };
  return *dimensions;
}

const base::Fields<Sweep>& SweepFields() {
  constexpr double kAny = std::numeric_limits<double>::max();
  // The values' ranges are the condition's (each level is read by sim::ConditionFields).
  static const auto* fields =
      &(*new base::Fields<Sweep>(
            "Levels of a robustness sweep: each value is the base condition with that one field changed; "
            "every level runs on the same seeds."))
           .NumberArray(
               "noise", &Sweep::noise, -kAny, kAny, 1, kMaxSweepLevels, "",
               "noise levels (each a condition.noise), e.g. [0, 0.01, 0.02, 0.05, 0.1, 0.25, 0.5, 1]")
           .Nullable()
           .NumberArray("start_jitter_m", &Sweep::start_jitter_m, -kAny, kAny, 1, kMaxSweepLevels, "m",
                        "start jitter levels (each a condition.start_jitter_m)")
           .Nullable()
           .NumberArray("obstacles", &Sweep::obstacles, -kAny, kAny, 1, kMaxSweepLevels, "1/(100 m^2)",
                        "obstacle densities (each a condition.obstacles.density_per_100m2, over the base "
                        "condition's obstacles or the default field)")
           .Nullable()
           .Custom(
               "broken_cable", "array", "\"each\" or 1-24 of [0, 23]",
               {{"oneOf",
                 {{{"type", "string"}, {"enum", {"each"}}},
                  {{"type", "array"},
                   {"minItems", 1},
                   {"maxItems", sim::kNumCables},
                   {"items", {{"type", "integer"}, {"minimum", 0}, {"maximum", sim::kNumCables - 1}}}}}}},
               [](const nlohmann::json& v, const std::string& path, Sweep& out, base::FieldErrors& errors) {
                 out.broken_cable.clear();
                 if (v.is_string() && v.get<std::string>() == "each") {
                   for (int i = 0; i < sim::kNumCables; ++i) out.broken_cable.push_back(i);
                   return;
                 }
                 if (!v.is_array() || v.empty() || v.size() > static_cast<size_t>(sim::kNumCables)) {
                   return errors.Add(path, "must be \"each\" or a list of 1 to 24 cable indices");
                 }
                 for (size_t i = 0; i < v.size(); ++i) {
                   const std::string at = path + "[" + std::to_string(i) + "]";
                   if (!v[i].is_number_integer() || v[i].get<int64_t>() < 0 ||
                       v[i].get<int64_t>() >= sim::kNumCables) {
                     errors.Add(at, "must be a cable index in [0, 23]");
                   } else if (std::ranges::find(out.broken_cable, v[i].get<int>()) !=
                              out.broken_cable.end()) {
                     errors.Add(at, "is listed twice");
                   } else {
                     out.broken_cable.push_back(v[i].get<int>());
                   }
                 }
               },
               [](const Sweep& sweep) { return nlohmann::json(sweep.broken_cable); }, "",
               "cables broken one at a time (condition.broken_cables = [i]): \"each\" (all 24 in turn) or "
               "a list")
           .NumberArray("slope_deg", &Sweep::slope_deg, -kAny, kAny, 1, kMaxSweepLevels, "deg",
                        "ground slopes (each a condition.slope_deg, rising toward the base condition's "
                        "slope_direction_rad)")
           .Nullable()
           .NumberArray("terrain", &Sweep::terrain, -kAny, kAny, 1, kMaxSweepLevels, "m",
                        "terrain RMS heights (each a condition.terrain.amplitude_m, over the base "
                        "condition's terrain or the default one)")
           .Nullable();
  return *fields;
}

// The body of an evaluation request.
struct EvaluationRequest {
  sim::Condition condition;
  sim::Episode episode;
  base::Task task;
  std::vector<uint64_t> seeds = {0};
  std::optional<int64_t> count;
  uint64_t seed = 0;
  std::optional<Sweep> sweep;
};

const base::Fields<EvaluationRequest>& EvaluationRequestFields() {
  static const auto* fields =
      &(*new base::Fields<EvaluationRequest>(
            "An evaluation of a stored policy: POST /v1/policies/{id}/evaluate. The condition, episode and "
            "task default to the policy's own. The seeds are `seeds`, or `count` consecutive ones from "
            "`seed`; a `sweep` runs each of its levels on those seeds."))
           .Object("condition", &EvaluationRequest::condition, sim::ConditionFields(),
                   "the test condition, or a shorthand string; with a sweep, the base of every level")
           .Nullable()
           .Object("episode", &EvaluationRequest::episode, sim::EpisodeFields(), "episode timing")
           .Nullable()
           .Object("task", &EvaluationRequest::task, base::TaskFields(),
                   "what each episode's fitness measures (objective.task); default: the policy's own")
           .Nullable()
           .IntegerArray("seeds", &EvaluationRequest::seeds, 0, UINT64_MAX, 1, kMaxEvaluationSeeds, "",
                         "one episode per seed (not with count)")
           .OptionalInteger("count", &EvaluationRequest::count, 1, kMaxEvaluationSeeds, "",
                            "instead of seeds: the N seeds seed, seed + 1, ..., seed + N - 1")
           .Unsigned("seed", &EvaluationRequest::seed, UINT64_MAX, "", "with count: the first seed")
           .OptionalObject("sweep", &EvaluationRequest::sweep, SweepFields(),
                           "levels of a robustness sweep, each run on every seed; at most 10000 episodes "
                           "(levels x seeds) in all");
  return *fields;
}

// The levels of a sweep over `base`, in the order of SweepDimensions(); each level's condition is read by
// sim::ConditionFields, so a bad value is named as "sweep.noise[2]".
std::vector<EvaluationLevel> SweepLevels(const Sweep& sweep, const sim::Condition& base,
                                         base::FieldErrors& errors) {
  std::vector<EvaluationLevel> levels;
  const nlohmann::json base_json = sim::ToJson(base);
  const auto level = [&](const std::string& field, size_t i, const nlohmann::json& value,
                         const nlohmann::json& condition) {
    base::FieldErrors one;
    sim::Condition derived = sim::ConditionFields().Read(condition, "", one);
    if (!one.empty()) {
      return errors.Add("sweep." + field + "[" + std::to_string(i) + "]",
                        one.front().field + " " + one.front().message);
    }
    levels.push_back({field, value, std::move(derived)});
  };
  for (const SweepDimension& dimension : SweepDimensions()) {
    const std::vector<nlohmann::json> values = dimension.values(sweep);
    for (size_t i = 0; i < values.size(); ++i) {
      nlohmann::json c = base_json;
      dimension.apply(c, values[i]);
      level(dimension.name, i, values[i], c);
    }
  }
  return levels;
}

// The most a single extension adds to either budget.
constexpr int64_t kMaxExtension = 1000000000;

const base::Fields<ExtendRequest>& ExtendRequestFields() {
  static const auto* fields =
      &(*new base::Fields<ExtendRequest>(
            "What to ADD to a job's budget (POST /v1/jobs/{id}/extend), at least one of the two: a budget "
            "key the job has no limit for yet counts from its progress; a completed job is queued again."))
           .OptionalInteger("generations", &ExtendRequest::generations, 1, kMaxExtension, "",
                            "generations to add")
           .OptionalInteger("evaluations", &ExtendRequest::evaluations, 1, kMaxExtension, "",
                            "evaluations to add")
           .AtLeastOneOf({"generations", "evaluations"});
  return *fields;
}

// The longest backup path accepted (PATH_MAX on Linux).
constexpr size_t kMaxPathBytes = 4096;

const base::Fields<BackupRequest>& BackupRequestFields() {
  static const auto* fields =
      &(*new base::Fields<BackupRequest>(
            "Where to write a consistent copy of the database (POST /v1/backup)."))
           .String("path", &BackupRequest::path, kMaxPathBytes,
                   "the absolute path of a new .db file on the daemon's machine, in its backup "
                   "folder (--backup-dir; default: the database's folder) or below it")
           .Required();
  return *fields;
}

// The body of a policy import, as read (the signals are checked on the robot afterwards).
struct PolicyImportBody {
  sim::PolicySignals signals;
  std::optional<sim::RobotSpec> robot;
  std::optional<sim::Condition> condition;
  std::optional<sim::Episode> episode;
  std::optional<base::Task> task;
  std::optional<double> fitness_m;
  nlohmann::json informational = nlohmann::json::object();  // the informational keys, as given
};

using ImportFields = base::Fields<PolicyImportBody>;

// Whether `v` is a container (object or array, by `is`) of numbers (an object's may be null: a sd of one
// value), as an exported policy's informational blocks are: nothing nested is kept.
template <bool (nlohmann::json::*is)() const noexcept>
bool IsFlat(const nlohmann::json& v) {
  if (!(v.*is)()) return false;
  return std::ranges::all_of(
      v, [&](const nlohmann::json& x) { return x.is_number() || (v.is_object() && x.is_null()); });
}

// An informational key of an exported policy, kept as given when `valid`.
ImportFields::ReadFn Informational(const char* key, bool (*valid)(const nlohmann::json&),
                                   const char* message) {
  return [key, valid, message](const nlohmann::json& v, const std::string& path, PolicyImportBody& out,
                               base::FieldErrors& errors) {
    if (!valid(v)) return errors.Add(path, message);
    out.informational[key] = v;
  };
}

const ImportFields& PolicyImportFields() {
  constexpr double kAny = std::numeric_limits<double>::max();
  const auto ignore = [](const nlohmann::json&, const std::string&, PolicyImportBody&, base::FieldErrors&) {};
  const auto none = [](const PolicyImportBody&) { return nlohmann::json(nullptr); };
  static const auto* fields = [&] {
    auto* f = new ImportFields(
        "A policy to store (POST /v1/policies, tensegrity eval --policy): its signals, optionally with the "
        "robot, condition and episode it was found for.");
    f->Embed(&PolicyImportBody::signals, sim::PolicySignalsFields())
        .OptionalObject("robot", &PolicyImportBody::robot, sim::RobotFields(),
                        "the robot the policy drives; null: the default robot")
        .OptionalObject("condition", &PolicyImportBody::condition, sim::ConditionFields(),
                        "the condition it was found for")
        .OptionalObject("episode", &PolicyImportBody::episode, sim::EpisodeFields(),
                        "the episode it was found for")
        .OptionalObject("task", &PolicyImportBody::task, base::TaskFields(),
                        "the task it was trained for (objective.task); null: distance")
        .OptionalNumber("fitness_m", &PolicyImportBody::fitness_m, -kAny, kAny, "m", "its fitness");
    // A seed as a reply may write it (?seeds=string: its decimal digits), kept as the integer it spells.
    const auto evaluation_seed = [](const nlohmann::json& v, const std::string& path, PolicyImportBody& out,
                                    base::FieldErrors& errors) {
      const std::optional<uint64_t> seed = base::DecimalUint64(v);
      if (!seed)
        return errors.Add(path, "must be an unsigned 64-bit integer, or a string of its decimal digits");
      out.informational["evaluation_seed"] = *seed;
    };
    f->Custom("evaluation_seed", "integer", "[0, 18446744073709551615]",
              {{"anyOf",
                {{{"type", "integer"}, {"minimum", 0}, {"maximum", UINT64_MAX}},
                 {{"type", "string"}, {"pattern", base::kDecimalStringPattern}}}}},
              evaluation_seed, none, "", "informational: the seed of the evaluation that scored it")
        .Custom("reevaluation", "object", "",
                {{"type", "object"}, {"additionalProperties", {{"type", {"number", "null"}}}}},
                Informational("reevaluation", IsFlat<&nlohmann::json::is_object>,
                              "must be an object of numbers (seeds, mean_m, sd_m, training_fitness_m)"),
                none, "", "informational: its re-evaluation on fresh seeds")
        .Custom(
            "reduced_genome", "array", "", {{"type", "array"}, {"items", {{"type", "number"}}}},
            Informational("reduced_genome", IsFlat<&nlohmann::json::is_array>, "must be an array of numbers"),
            none, "", "informational: the genome of a reduced controller (hand-coded)");
    // A held-out test belongs to the stored policy it was run for (its seeds derive from that policy's
    // job): an imported copy is tested anew (POST /v1/policies/{id}/test).
    for (const char* key : {"id", "job_id", "generation", "name", "created_at", "updated_at", "test"}) {
      f->Custom(key, "any", "", nlohmann::json::object(), ignore, none, "",
                "ignored (a field of an exported policy record)");
    }
    return f;
  }();
  return *fields;
}

}  // namespace

nlohmann::json ToJson(const JobSpec& spec) { return JobSpecFields().Write(spec); }

const std::vector<std::string>& SweepFieldNames() {
  static const auto* names = [] {
    auto* list = new std::vector<std::string>;
    for (const SweepDimension& dimension : SweepDimensions()) list->push_back(dimension.name);
    return list;
  }();
  return *names;
}

namespace {

// Reads a job spec. A `submitted` one gets the request's limits (the declared ranges, the steps of an
// episode and of the job) and the budget rules of its algorithm: an empty budget is
// optim::DefaultBudgetFor it, a given one must be reachable (optim::CheckBudgetReachable). One read back
// from the store was accepted under the limits and rules of its time, and is only decoded
// (base::Limits::kStored).
Result<JobSpec> ReadJobSpec(const nlohmann::json& spec, bool submitted) {
  if (!spec.is_object()) return InvalidField("spec", "must be an object");
  base::FieldErrors errors(kAllErrors, submitted ? base::Limits::kApply : base::Limits::kStored);
  JobSpec parsed = JobSpecFields().Read(spec, "", errors, DefaultJobSpec());
  const bool algorithm_read = !parsed.algorithm.name.empty() && !HasErrorIn(errors, "algorithm");
  if (algorithm_read && !HasErrorIn(errors, "policy")) {
    if (auto error = CheckGenomeFits(parsed.algorithm, parsed.policy.kind))
      errors.Add(error->field, error->message);
  }
  if (submitted && algorithm_read && !HasErrorIn(errors, "budget")) {
    const auto given = spec.find("budget");
    if (given == spec.end() || given->is_null() || given->empty()) {
      parsed.budget = optim::DefaultBudgetFor(parsed.algorithm);
    } else {
      optim::CheckBudgetReachable(parsed.algorithm, parsed.objective.repeats, parsed.budget, "budget",
                                  errors);
    }
  }
  // The physics steps of one episode and of the whole job (for blocks that read without error).
  if (submitted && !HasErrorIn(errors, "episode")) {
    if (auto error = CheckEpisodeSteps(parsed.episode, "episode")) errors.Add(error->field, error->message);
  }
  if (submitted && algorithm_read && !HasErrorIn(errors, "budget") && !HasErrorIn(errors, "episode")) {
    if (auto error = CheckJobSteps(parsed.algorithm, parsed.objective.repeats, parsed.budget, parsed.episode,
                                   parsed.policy.kind)) {
      errors.Add(error->field, error->message);
    }
  }
  if (!errors.empty()) return InvalidFields(errors);
  return parsed;
}

}  // namespace

Result<JobSpec> ParseJobSpec(const nlohmann::json& spec) { return ReadJobSpec(spec, /*submitted=*/true); }

nlohmann::json UpgradeStoredSpec(nlohmann::json stored) {
  if (stored.is_object() && stored.contains("algorithm")) {
    nlohmann::json algorithm = std::move(stored["algorithm"]);
    optim::UpgradeStoredAlgorithm(algorithm, stored);
    stored["algorithm"] = std::move(algorithm);
  }
  sim::UpgradeStoredBlocks(stored);
  return stored;
}

nlohmann::json PolicyFileInTodaysTerms(nlohmann::json file) {
  if (file.is_object() && file.contains("created_at")) sim::UpgradeStoredBlocks(file);
  return file;
}

Result<JobSpec> JobSpecFromStored(const nlohmann::json& stored) {
  return ReadJobSpec(UpgradeStoredSpec(stored), /*submitted=*/false);
}

std::optional<std::string> EndedByItself(const optim::AlgorithmConfig& algorithm, int repeats,
                                         const optim::Budget& budget, int64_t generation,
                                         int64_t evaluations) {
  if (optim::BudgetSpent(budget, generation, evaluations, repeats)) return std::nullopt;
  const std::optional<optim::Exhaustion> end = optim::AlgorithmOf(algorithm).exhaustion(algorithm);
  return "its algorithm has nothing more to ask (" +
         (end ? end->what + ", all asked"
              : std::string("its run ended by itself, and a restart would repeat it")) +
         ")";
}

std::optional<Error> CheckExtension(const optim::AlgorithmConfig& algorithm, int repeats,
                                    const optim::Budget& budget, const optim::Budget& extended,
                                    int64_t generation, int64_t evaluations, bool completed) {
  // Completed with budget left: the algorithm ended by itself, and would end again at once.
  if (completed) {
    if (auto reason = EndedByItself(algorithm, repeats, budget, generation, evaluations)) {
      return base::Conflict("", "The job completed before its budget was spent: " + *reason +
                                    ", so a larger budget would run nothing.");
    }
  }
  // A limit the algorithm can never reach.
  base::FieldErrors errors(kAllErrors);
  optim::CheckBudgetReachable(algorithm, repeats, extended, "", errors);
  if (!errors.empty()) return InvalidFields(errors);
  // Still spent: the other limit binds, or too few evaluations for one more candidate.
  if (!optim::BudgetSpent(extended, generation, evaluations, repeats)) return std::nullopt;
  if (extended.generations && generation >= *extended.generations) {
    return InvalidField("generations", "is spent (" + std::to_string(generation) + " of " +
                                           std::to_string(*extended.generations) +
                                           " run): give generations to add too");
  }
  const int64_t left = *extended.evaluations - evaluations;
  return InvalidField("evaluations", "leaves " + std::to_string(left) +
                                         " evaluations, and one more candidate needs " +
                                         std::to_string(repeats) + " (objective.repeats): give at least " +
                                         std::to_string(repeats - left) + " evaluations to add");
}

nlohmann::json JobSpecSchema() { return JobSpecFields().Schema(DefaultJobSpec()); }
nlohmann::json EvaluationRequestSchema() { return EvaluationRequestFields().Schema(); }
nlohmann::json ExtendRequestSchema() { return ExtendRequestFields().Schema(); }
nlohmann::json BackupRequestSchema() { return BackupRequestFields().Schema(); }
nlohmann::json PolicyImportSchema() { return PolicyImportFields().Schema(); }

std::vector<SpecBlock> JobSpecBlocks() {
  const std::vector<base::FieldDoc> job = JobSpecFields().Docs(DefaultJobSpec());
  // The rows of `all` below `prefix` (without those below any of `except`), or the top level when prefix
  // is "".
  const auto rows = [](const std::vector<base::FieldDoc>& all, const std::string& prefix,
                       const std::vector<std::string>& except = {}) {
    std::vector<base::FieldDoc> out;
    for (const base::FieldDoc& row : all) {
      const bool in = prefix.empty() ? row.name.find_first_of(".[") == std::string::npos
                                     : row.name.starts_with(prefix + ".");
      const bool excepted = std::ranges::any_of(
          except, [&](const std::string& block) { return row.name.starts_with(block + "."); });
      if (in && !excepted) out.push_back(row);
    }
    return out;
  };
  const auto prefixed = [](const std::string& prefix, std::vector<base::FieldDoc> docs) {
    for (base::FieldDoc& row : docs) row.name = base::FieldPath(prefix, row.name);
    return docs;
  };
  return {
      {"job", JobSpecFields().description(), rows(job, "")},
      {"condition", sim::ConditionFields().description(),
       rows(job, "condition", {"condition.obstacles", "condition.terrain", "condition.sensors"})},
      {"obstacles", sim::ObstaclesFields().description(), rows(job, "condition.obstacles")},
      {"terrain", sim::TerrainFields().description(), rows(job, "condition.terrain")},
      {"sensors", sim::SensorFields().description(), rows(job, "condition.sensors")},
      {"controller", PolicyBlockFields().description(), rows(job, "policy")},
      {"episode", sim::EpisodeFields().description(), rows(job, "episode")},
      {"robot", sim::RobotFields().description(), rows(job, "robot")},
      {"algorithm",
       "The optimiser's settings every algorithm shares; each algorithm's own are in docs/algorithms.md.",
       prefixed("algorithm", optim::SharedAlgorithmDocs())},
      {"budget", optim::BudgetFields().description(), optim::BudgetFields().Docs(optim::Budget{}, "budget")},
      {"objective", optim::ObjectiveFields().description(), rows(job, "objective")},
      {"test", TestFields().description(), rows(job, "test")},
      {"evaluate", EvaluationRequestFields().description(),
       [&] {
         // The top level and the sweep's lists (the condition and episode have tables of their own).
         const std::vector<base::FieldDoc> all = EvaluationRequestFields().Docs();
         std::vector<base::FieldDoc> out = rows(all, "");
         for (base::FieldDoc& row : rows(all, "sweep")) out.push_back(std::move(row));
         return out;
       }()},
      {"policy", PolicyImportFields().description(), PolicyImportFields().Docs()},
  };
}

namespace {

// The seeds (`count` from `seed`, else `seeds`) and the sweep's levels of an evaluation request, with
// the limits on its episodes and physics steps.
void ReadEvaluationSeedsAndSweep(const nlohmann::json& body, const EvaluationRequest& request,
                                 base::FieldErrors& errors, EvaluationSpec& spec) {
  const auto given = [&](const char* key) { return body.contains(key) && !body.at(key).is_null(); };
  if (given("count") && given("seeds")) errors.Add("count", "give seeds or count, not both");
  if (given("seed") && !given("count")) errors.Add("seed", "is the first seed of count");
  if (request.count && !HasErrorIn(errors, "seed") && !HasErrorIn(errors, "count")) {
    const uint64_t n = static_cast<uint64_t>(*request.count);
    if (request.seed > UINT64_MAX - (n - 1)) {
      errors.Add("seed", "seed + count - 1 must be at most 18446744073709551615");
    } else {
      spec.seeds.clear();
      for (uint64_t i = 0; i < n; ++i) spec.seeds.push_back(request.seed + i);
    }
  }
  if (request.sweep && !HasErrorIn(errors, "condition")) {
    spec.levels = SweepLevels(*request.sweep, spec.condition, errors);
    if (spec.levels.empty() && !HasErrorIn(errors, "sweep")) {
      errors.Add("sweep", "needs at least one of " + base::Join(SweepFieldNames()));
    }
  }
  if (HasErrorIn(errors, "sweep") || HasErrorIn(errors, "seeds") || HasErrorIn(errors, "count") ||
      HasErrorIn(errors, "episode")) {
    return;
  }
  // At most kMaxEvaluationEpisodes episodes of at most kMaxStepsPerEpisode steps: 2e10 steps, within
  // kMaxStepsPerJob.
  static_assert(kMaxEvaluationEpisodes * kMaxStepsPerEpisode <= kMaxStepsPerJob);
  const size_t episodes = spec.EpisodeCount();
  if (episodes > static_cast<size_t>(kMaxEvaluationEpisodes)) {
    errors.Add("sweep", "levels x seeds must be at most " + std::to_string(kMaxEvaluationEpisodes) +
                            " episodes, got " + std::to_string(episodes));
  }
}

}  // namespace

nlohmann::json ToJson(const EvaluationSpec& spec) {
  nlohmann::json j = {{"policy_id", spec.policy_id},          {"policy", spec.policy},
                      {"robot", sim::ToJson(spec.robot)},     {"condition", sim::ToJson(spec.condition)},
                      {"episode", sim::ToJson(spec.episode)}, {"seeds", spec.seeds}};
  // An evaluation of the distance is stored as before tasks existed, a plain one as before sweeps did.
  if (spec.task != base::Task{}) j["task"] = base::TaskFields().Write(spec.task);
  if (!spec.levels.empty()) j["levels"] = EvaluationLevelsJson(spec);
  return j;
}

nlohmann::json EvaluationLevelsJson(const EvaluationSpec& spec) {
  nlohmann::json levels = nlohmann::json::array();
  for (size_t k = 0; k < spec.LevelCount(); ++k) {
    const bool plain = spec.levels.empty();
    levels.push_back({{"level", k},
                      {"field", plain ? nlohmann::json(nullptr) : nlohmann::json(spec.levels[k].field)},
                      {"value", plain ? nlohmann::json(nullptr) : spec.levels[k].value},
                      {"condition", sim::ToJson(plain ? spec.condition : spec.levels[k].condition)}});
  }
  return levels;
}

Result<EvaluationSpec> ParseEvaluationRequest(const std::string& policy_id,
                                              const nlohmann::json& stored_policy,
                                              const nlohmann::json& body) {
  if (!body.is_object()) return InvalidField("body", "must be an object");
  nlohmann::json policy = stored_policy;
  sim::UpgradeStoredBlocks(policy);
  base::FieldErrors errors(kAllErrors);
  EvaluationSpec spec;
  spec.policy_id = policy_id;

  // The policy's robot, then the request's condition and episode over the policy's own.
  if (policy.contains("robot") && policy.at("robot").is_object()) {
    auto robot = sim::RobotFromJson(policy.at("robot"), "policy.robot", base::Limits::kStored);
    if (!robot) return base::Corrupt("", "the stored policy's robot is invalid");
    spec.robot = *robot;
  }
  EvaluationRequest defaults;
  if (policy.contains("condition") && !policy.at("condition").is_null()) {
    defaults.condition = sim::ConditionFields().Read(policy.at("condition"), "condition", errors);
  }
  if (policy.contains("episode") && !policy.at("episode").is_null()) {
    defaults.episode = sim::EpisodeFields().Read(policy.at("episode"), "episode", errors);
  }
  if (policy.contains("task") && !policy.at("task").is_null()) {
    defaults.task = base::TaskFields().Read(policy.at("task"), "task", errors);
  }
  const EvaluationRequest request = EvaluationRequestFields().Read(body, "", errors, defaults);
  spec.condition = request.condition;
  spec.episode = request.episode;
  spec.task = request.task;
  spec.seeds = request.seeds;
  if (!HasErrorIn(errors, "episode")) {
    if (auto error = CheckEpisodeSteps(spec.episode, "episode")) errors.Add(error->field, error->message);
  }
  ReadEvaluationSeedsAndSweep(body, request, errors, spec);

  // The policy's signals exactly as stored: its cables, and its genome only when it has one (the exact
  // one of its optimiser). A genome derived from the cables may be an ulp off, or clamped into the gene
  // box (a hand-coded policy keeps a reduced genome instead), and PolicyFromJson prefers a genome to the
  // cables: the episodes would then run another policy than the one stored.
  auto typed = sim::PolicyFromJson(policy, spec.robot);
  if (!typed) return base::Corrupt("", "the stored policy is invalid");
  spec.policy = sim::ExactPolicyJson(*typed, policy, spec.robot);

  if (!errors.empty()) return InvalidFields(errors);
  return spec;
}

Result<ExtendRequest> ParseExtendRequest(const nlohmann::json& body) {
  base::FieldErrors errors(kAllErrors);
  const ExtendRequest request = ExtendRequestFields().Read(body, "", errors);
  if (!errors.empty())
    return body.is_object() ? InvalidFields(errors) : InvalidField("body", "must be an object");
  return request;
}

Result<BackupRequest> ParseBackupRequest(const nlohmann::json& body) {
  base::FieldErrors errors(kAllErrors);
  const BackupRequest request = BackupRequestFields().Read(body, "", errors);
  if (!errors.empty())
    return body.is_object() ? InvalidFields(errors) : InvalidField("body", "must be an object");
  return request;
}

Result<PolicyImport> ParsePolicyImport(const nlohmann::json& file) {
  if (!file.is_object()) return InvalidField("body", "must be an object");
  const nlohmann::json body = PolicyFileInTodaysTerms(file);
  base::FieldErrors errors(kAllErrors);
  const PolicyImportBody read = PolicyImportFields().Read(body, "", errors);
  PolicyImport out;
  // The signals are checked on the given robot, or on the default one when none is given or it is bad.
  const sim::RobotSpec robot =
      HasErrorIn(errors, "robot") ? sim::RobotSpec{} : read.robot.value_or(sim::RobotSpec{});
  if (read.robot) out.robot = sim::ToJson(*read.robot);
  if (read.condition) out.condition = sim::ToJson(*read.condition);
  if (read.episode) out.episode = sim::ToJson(*read.episode);
  out.fitness_m = read.fitness_m;
  if (!HasErrorIn(errors, "cables") && !HasErrorIn(errors, "genome")) {
    if (auto typed = sim::PolicyFromSignals(read.signals, robot, "", errors)) {
      out.policy = sim::ToJson(*typed, robot);
      // A given genome is kept exactly (the derived one may be an ulp off). A genome derived from given
      // cables is kept only when it gives back exactly those cables: evaluation prefers the genome, and
      // an ulp off (or a policy outside the genome's box, as hand-coded ones may be) would make the
      // imported policy evaluate differently from the one exported.
      if (!read.signals.genome.empty()) {
        out.policy["genome"] = body.at("genome");
      } else {
        auto derived = sim::PolicyFromJson({{"genome", out.policy.at("genome")}}, robot);
        if (!derived || sim::ToJson(*derived, robot).at("cables") != out.policy.at("cables")) {
          out.policy.erase("genome");
        }
      }
      out.policy.update(read.informational);
      if (read.task && *read.task != base::Task{}) out.policy["task"] = base::TaskFields().Write(*read.task);
    }
  }
  if (!errors.empty()) return InvalidFields(errors);
  return out;
}

Result<EvaluationSpec> EvaluationSpecFromStored(const nlohmann::json& stored_spec) {
  // Decoded, never judged against today's request limits, and never thrown from: a stored spec that is
  // not what ToJson wrote is corrupt.
  const Error corrupt = base::Corrupt("", "the stored evaluation spec is invalid");
  if (!stored_spec.is_object()) return corrupt;
  nlohmann::json stored = stored_spec;
  sim::UpgradeStoredBlocks(stored);
  const auto member = [&](const char* key) -> const nlohmann::json* {
    const auto it = stored.find(key);
    return it == stored.end() ? nullptr : &*it;
  };
  const nlohmann::json* policy = member("policy");
  const nlohmann::json* robot_json = member("robot");
  const nlohmann::json* condition_json = member("condition");
  const nlohmann::json* episode_json = member("episode");
  const nlohmann::json* seeds = member("seeds");
  const nlohmann::json* policy_id = member("policy_id");
  const nlohmann::json* levels = member("levels");
  const nlohmann::json* task = member("task");
  if (!policy || !robot_json || !condition_json || !episode_json || !seeds || !seeds->is_array() ||
      seeds->empty() || (policy_id && !policy_id->is_string()) || (levels && !levels->is_array())) {
    return corrupt;
  }
  auto robot = sim::RobotFromJson(*robot_json, "robot", base::Limits::kStored);
  auto condition = sim::ConditionFromJson(*condition_json, "condition", base::Limits::kStored);
  auto episode = sim::EpisodeFromJson(*episode_json, "episode", base::Limits::kStored);
  if (!robot || !condition || !episode) return corrupt;
  EvaluationSpec spec;
  spec.policy_id = policy_id ? policy_id->get<std::string>() : "";
  spec.policy = *policy;
  spec.robot = *robot;
  spec.condition = *condition;
  spec.episode = *episode;
  // A spec stored before tasks existed evaluated the distance.
  if (task) {
    base::FieldErrors errors(1, base::Limits::kStored);
    spec.task = base::TaskFields().Read(*task, "task", errors);
    if (!errors.empty()) return corrupt;
  }
  for (const auto& seed : *seeds) {
    if (!seed.is_number_integer() || (!seed.is_number_unsigned() && seed.get<int64_t>() < 0)) return corrupt;
    spec.seeds.push_back(seed.get<uint64_t>());
  }
  for (const auto& level : levels ? *levels : nlohmann::json::array()) {
    if (!level.is_object() || !level.contains("field") || !level["field"].is_string() ||
        !level.contains("value") || !level.contains("condition")) {
      return corrupt;
    }
    auto level_condition = sim::ConditionFromJson(level["condition"], "condition", base::Limits::kStored);
    if (!level_condition) return corrupt;
    spec.levels.push_back({level["field"].get<std::string>(), level["value"], *level_condition});
  }
  return spec;
}

}  // namespace jobs
