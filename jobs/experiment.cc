#include "jobs/experiment.h"

#include <algorithm>
#include <cctype>
#include <cmath>
#include <limits>
#include <span>
#include <tuple>
#include <utility>

#include "base/fields.h"
#include "jobs/spec.h"
#include "optim/stats.h"
#include "store/records.h"

namespace jobs {

namespace {

// One arm as requested in "arms".
struct ArmRequest {
  std::string name;
  nlohmann::json set = nlohmann::json::object();
};

// The request body as read.
struct ExperimentRequest {
  std::string name;
  nlohmann::json base = nlohmann::json::object();
  nlohmann::json vary;  // null when absent
  std::vector<ArmRequest> arms;
  int64_t runs = 1;
  Labels labels;
};

constexpr size_t kMaxDottedSegments = 8;

// Whether `key` is a dotted path of identifiers ("condition.noise", "algorithm.name").
bool IsDottedPath(const std::string& key) {
  size_t segments = 0;
  size_t start = 0;
  for (;;) {
    const size_t dot = key.find('.', start);
    const std::string segment = key.substr(start, dot == std::string::npos ? std::string::npos : dot - start);
    if (segment.empty() || std::isdigit(static_cast<unsigned char>(segment[0]))) return false;
    for (char c : segment) {
      if (!std::isalnum(static_cast<unsigned char>(c)) && c != '_') return false;
    }
    if (++segments > kMaxDottedSegments) return false;
    if (dot == std::string::npos) return true;
    start = dot + 1;
  }
}

constexpr const char* kDottedMessage =
    "must be a dotted path of job spec fields, e.g. \"condition.noise\" (letters, digits and _, at most 8 "
    "parts)";

// The settings {"dotted.field": value} of an arm.
nlohmann::json SetSchema() {
  return {{"type", "object"},
          {"propertyNames", {{"pattern", "^[A-Za-z_][A-Za-z0-9_]*(\\.[A-Za-z_][A-Za-z0-9_]*)*$"}}}};
}

const base::Fields<ArmRequest>& ArmFields() {
  static const auto* fields =
      &(*new base::Fields<ArmRequest>("One named arm of an experiment: the base spec with some fields set."))
           .String("name", &ArmRequest::name, kMaxExperimentNameLength, "the arm's name (unique)")
           .Required()
           .Custom(
               "set", "object", "dotted spec field -> value", SetSchema(),
               [](const nlohmann::json& v, const std::string& path, ArmRequest& out,
                  base::FieldErrors& errors) {
                 if (!v.is_object()) return errors.Add(path, "must be an object of dotted field -> value");
                 for (const auto& [key, _] : v.items()) {
                   if (!IsDottedPath(key)) errors.Add(path + "." + key, kDottedMessage);
                 }
                 out.set = v;
               },
               [](const ArmRequest& arm) { return arm.set; }, "",
               "the spec fields this arm sets over the base, by dotted path ({\"condition.noise\": 0.1})");
  return *fields;
}

const base::Fields<ExperimentRequest>& ExperimentFields() {
  static const auto* fields = [] {
    nlohmann::json base_schema = JobSpecSchema();
    base_schema.erase("required");  // "vary" or "arms" may give the algorithm
    nlohmann::json vary_schema = {
        {"type", {"object", "null"}},
        {"minProperties", 1},
        {"propertyNames", SetSchema().at("propertyNames")},
        {"additionalProperties", {{"type", "array"}, {"minItems", 1}, {"maxItems", kMaxVaryValues}}}};
    auto* f = new base::Fields<ExperimentRequest>(
        "An experiment (docs/experiments.md): POST /v1/experiments, tensegrity experiment create.");
    f->String("name", &ExperimentRequest::name, kMaxExperimentNameLength, "a label for people")
        .Embed(&ExperimentRequest::labels, LabelsFields())
        .Custom(
            "base", "object", "", base_schema,
            [](const nlohmann::json& v, const std::string& path, ExperimentRequest& out,
               base::FieldErrors& errors) {
              if (!v.is_object()) return errors.Add(path, "must be a job spec (an object)");
              out.base = v;
            },
            [](const ExperimentRequest& r) { return r.base; }, "",
            "the job spec every arm starts from (docs/jobs.md)")
        .Required()
        .Custom(
            "vary", "object", "dotted spec field -> array of values", vary_schema,
            [](const nlohmann::json& v, const std::string& path, ExperimentRequest& out,
               base::FieldErrors& errors) {
              if (v.is_null()) return;
              if (!v.is_object() || v.empty()) {
                return errors.Add(path, "must be an object of dotted field -> array of values");
              }
              for (const auto& [key, values] : v.items()) {
                if (!IsDottedPath(key)) errors.Add(path + "." + key, kDottedMessage);
                if (!values.is_array() || values.empty() || values.size() > kMaxVaryValues) {
                  errors.Add(path + "." + key,
                             "must be an array of 1 to " + std::to_string(kMaxVaryValues) + " values");
                }
              }
              out.vary = v;
            },
            [](const ExperimentRequest& r) { return r.vary; }, "",
            "the cartesian product of these fields' values, one arm each (or give \"arms\")")
        .ObjectArray("arms", &ExperimentRequest::arms, ArmFields(), 1, kMaxExperimentArms,
                     "named arms, each the base with some fields set (or give \"vary\")")
        .Integer("runs", &ExperimentRequest::runs, 1, kMaxExperimentRuns, "",
                 "runs per arm: run r uses the arm's seed + r")
        .Check([](const ExperimentRequest& r, const std::string&, base::FieldErrors& errors) {
          const bool vary = !r.vary.is_null();
          const bool arms = !r.arms.empty();
          if (vary == arms) errors.Add(vary ? "arms" : "vary", "give exactly one of \"vary\" and \"arms\"");
          for (size_t i = 0; i < r.arms.size(); ++i) {
            for (size_t j = 0; j < i; ++j) {
              if (r.arms[j].name == r.arms[i].name) {
                errors.Add("arms[" + std::to_string(i) + "].name",
                           "duplicates the name of arms[" + std::to_string(j) + "]");
              }
            }
          }
        });
    return f;
  }();
  return *fields;
}

// One setting of an arm with the request field it came from ("vary.condition.noise[2]").
struct Setting {
  std::string key;
  nlohmann::json value;
  std::string source;
};

// A value in an arm name: strings bare, anything else as JSON.
std::string ValueText(const nlohmann::json& value) {
  return value.is_string() ? value.get<std::string>() : value.dump();
}

// Sets the dotted field `key` of `spec` to `value`, creating objects on the way; false when a step on
// the way is not an object (a condition shorthand string, say).
bool SetDotted(nlohmann::json& spec, const std::string& key, const nlohmann::json& value) {
  nlohmann::json* at = &spec;
  size_t start = 0;
  for (;;) {
    const size_t dot = key.find('.', start);
    const std::string segment = key.substr(start, dot == std::string::npos ? std::string::npos : dot - start);
    if (!at->is_object()) {
      if (!at->is_null()) return false;
      *at = nlohmann::json::object();
    }
    if (dot == std::string::npos) {
      (*at)[segment] = value;
      return true;
    }
    at = &(*at)[segment];
    start = dot + 1;
  }
}

// The request field behind an error of an expanded spec on `field`: the setting on it, above it or
// below it, else the base's field.
std::string SourceOf(const std::string& field, const std::vector<Setting>& settings) {
  for (const Setting& s : settings) {
    if (field == s.key || field.starts_with(s.key + ".") || field.starts_with(s.key + "[") ||
        s.key.starts_with(field + ".")) {
      return s.source;
    }
  }
  return field.empty() || field == "spec" ? "base" : "base." + field;
}

// At most `max` bytes of `text`, not cutting a UTF-8 sequence.
std::string Truncated(std::string text, size_t max) {
  if (text.size() <= max) return text;
  size_t end = max;
  while (end > 0 && (static_cast<unsigned char>(text[end]) & 0xC0) == 0x80) --end;
  text.resize(end);
  return text;
}

using base::CsvNumber;
using base::CsvText;
constexpr auto& Figure = base::FiniteOrNull;  // NaN (and infinities) as null

}  // namespace

Result<ExperimentPlan> ParseExperimentRequest(const nlohmann::json& body) {
  if (!body.is_object()) return InvalidField("body", "must be an object");
  base::FieldErrors errors(std::numeric_limits<size_t>::max());
  const ExperimentRequest request = ExperimentFields().Read(body, "", errors);
  if (!errors.empty()) return InvalidFields(errors);

  // The arms and their settings.
  std::vector<std::pair<std::string, std::vector<Setting>>> arms;
  if (!request.vary.is_null()) {
    size_t count = 1;
    for (const auto& [key, values] : request.vary.items()) {
      count *= values.size();
      if (count > kMaxExperimentArms) {
        return InvalidField("vary", "the product of the values' counts must be at most " +
                                        std::to_string(kMaxExperimentArms) + " arms");
      }
    }
    // The cartesian product, the last key varying fastest.
    std::vector<std::string> keys;
    for (const auto& [key, _] : request.vary.items()) keys.push_back(key);
    for (size_t a = 0; a < count; ++a) {
      std::vector<Setting> settings(keys.size());
      size_t rest = a;
      for (size_t k = keys.size(); k-- > 0;) {
        const nlohmann::json& values = request.vary.at(keys[k]);
        const size_t i = rest % values.size();
        rest /= values.size();
        settings[k] = {keys[k], values[i], "vary." + keys[k] + "[" + std::to_string(i) + "]"};
      }
      std::string name;
      for (const Setting& s : settings) name += (name.empty() ? "" : ", ") + s.key + "=" + ValueText(s.value);
      arms.emplace_back(Truncated(name, kMaxExperimentNameLength), std::move(settings));
    }
  } else {
    for (size_t a = 0; a < request.arms.size(); ++a) {
      std::vector<Setting> settings;
      for (const auto& [key, value] : request.arms[a].set.items()) {
        settings.push_back({key, value, "arms[" + std::to_string(a) + "].set." + key});
      }
      arms.emplace_back(request.arms[a].name, std::move(settings));
    }
  }
  if (static_cast<int64_t>(arms.size()) * request.runs > kMaxExperimentJobs) {
    return InvalidField("runs", "arms x runs must be at most " + std::to_string(kMaxExperimentJobs) +
                                    " jobs, got " + std::to_string(arms.size()) + " x " +
                                    std::to_string(request.runs));
  }

  // Each arm's spec per run, validated by the job-spec parser.
  ExperimentPlan plan;
  plan.name = request.name;
  plan.labels = request.labels;
  plan.base = request.base;
  plan.vary = request.vary;
  if (request.vary.is_null()) plan.arms_given = body.at("arms");
  plan.runs = request.runs;
  for (auto& [name, settings] : arms) {
    ExperimentArm arm;
    arm.name = name;
    nlohmann::json spec = request.base;
    bool ok = true;
    for (const Setting& s : settings) {
      arm.set[s.key] = s.value;
      if (!SetDotted(spec, s.key, s.value)) {
        errors.Add(s.source,
                   "cannot set " + s.key + ": a field on its way is not an object in the base spec");
        ok = false;
      }
    }
    if (!ok) continue;
    // Seeds: the arm's spec seed (default 1) + run.
    // A seed that is no seed (negative, a fraction, not digits) is left as given, for ParseJobSpec to name.
    const std::optional<uint64_t> given =
        spec.contains("seed") ? base::DecimalUint64(spec.at("seed")) : std::optional<uint64_t>(1);
    const uint64_t seed = given.value_or(1);
    if (seed > std::numeric_limits<uint64_t>::max() - static_cast<uint64_t>(request.runs - 1)) {
      errors.Add(SourceOf("seed", settings), "seed + runs - 1 must fit in 64 bits");
      continue;
    }
    const std::string label = request.name.empty() ? std::string("experiment") : request.name;
    for (int64_t r = 0; r < request.runs; ++r) {
      nlohmann::json run_spec = spec;
      if (given) run_spec["seed"] = seed + static_cast<uint64_t>(r);
      run_spec["name"] = Truncated(label + " / " + name + " / run " + std::to_string(r), kMaxJobNameLength);
      auto parsed = ParseJobSpec(run_spec);
      if (!parsed) {
        for (const base::FieldError& e : parsed.error().errors)
          errors.Add(SourceOf(e.field, settings), e.message);
        if (parsed.error().errors.empty()) errors.Add("base", parsed.error().message);
        break;
      }
      arm.specs.push_back(ToJson(*parsed));
    }
    plan.arms.push_back(std::move(arm));
  }
  if (!errors.empty()) return InvalidFields(errors);
  return plan;
}

nlohmann::json ExperimentRequestSchema() { return ExperimentFields().Schema(); }

namespace {

// What a summary compares the runs on: their test fitness or their training fitness (a member of
// ExperimentRun).
using Measure = std::optional<double> ExperimentRun::*;

// Whether a run completed with a finite value of `measure`.
bool Measured(const ExperimentRun& run, Measure measure) {
  return run.state == "completed" && (run.*measure).has_value() && std::isfinite(*(run.*measure));
}

// The rows of the completed runs of arm `arm_index` with a value of `measure`, in run order.
std::vector<const ExperimentRun*> CompletedRuns(const std::vector<ExperimentRun>& runs, int64_t arm_index,
                                                Measure measure) {
  std::vector<const ExperimentRun*> out;
  for (const ExperimentRun& run : runs) {
    if (run.arm_index == arm_index && Measured(run, measure)) out.push_back(&run);
  }
  return out;
}

// The mean curve of `runs` against evaluations (by_evaluations) or generations.
std::vector<ExperimentCurvePoint> Curve(const std::vector<const ExperimentRun*>& runs, bool by_evaluations) {
  std::vector<optim::RunCurve> curves;
  for (const ExperimentRun* run : runs) {
    optim::RunCurve curve;
    for (const base::GenerationStats& row : run->history) {
      curve.x.push_back(static_cast<double>(by_evaluations ? row.evaluations : row.generation));
      curve.best_so_far.push_back(row.best_so_far_m);
    }
    curves.push_back(std::move(curve));
  }
  const std::vector<double> grid = optim::CurveGrid(curves);
  std::vector<ExperimentCurvePoint> points;
  for (const optim::CurvePoint& p : optim::MeanCurve(curves, grid)) {
    points.push_back({static_cast<int64_t>(p.x), static_cast<int64_t>(p.n), p.mean, p.se});
  }
  return points;
}

// The name of arm `index` ("" when out of range).
std::string ArmName(const std::vector<ExperimentArm>& arms, int64_t index) {
  return index >= 0 && index < static_cast<int64_t>(arms.size()) ? arms[static_cast<size_t>(index)].name : "";
}

std::vector<double> Finals(const std::vector<const ExperimentRun*>& runs, Measure measure) {
  std::vector<double> finals;
  for (const ExperimentRun* run : runs) finals.push_back(*(run->*measure));
  return finals;
}

// The real pairs of arms a and b (docs/experiments.md, "Which tests are run"): run r of each, both
// completed, whose jobs have the same algorithm and objective blocks and seed, and so the same random
// streams. Each algorithm draws from its own DerivedSeed domain of the job seed (optim/algorithms.h), so runs
// of two algorithms (or of one algorithm with different parameters or seeds) share nothing to pair on.
struct Pairs {
  std::vector<double> a;
  std::vector<double> b;
  const char* absent = nullptr;  // why there are none: kAlgorithmDiffers, kSeedDiffers or kNoPairs
};
Pairs RealPairs(const std::vector<const ExperimentRun*>& runs_a,
                const std::vector<const ExperimentRun*>& runs_b, Measure measure) {
  Pairs pairs;
  bool algorithm_differs = false;
  bool seed_differs = false;
  const auto completed = [measure](const ExperimentRun& run) { return Measured(run, measure); };
  for (const ExperimentRun* x : runs_a) {
    for (const ExperimentRun* y : runs_b) {
      if (y->run != x->run) continue;
      // The design first, whatever the states: are these two runs a pair at all?
      if (x->algorithm != y->algorithm) {
        algorithm_differs = true;
      } else if (x->seed != y->seed) {
        seed_differs = true;
      } else if (completed(*x) && completed(*y)) {
        pairs.a.push_back(*(x->*measure));
        pairs.b.push_back(*(y->*measure));
      }
    }
  }
  if (pairs.a.empty()) {
    pairs.absent = algorithm_differs ? kAlgorithmDiffers : seed_differs ? kSeedDiffers : kNoPairs;
  }
  return pairs;
}

// Whether a sample of more than one value has all its values equal: its runs are one observation.
bool AllIdentical(const std::vector<double>& finals) {
  return finals.size() > 1 &&
         std::all_of(finals.begin(), finals.end(), [&](double x) { return x == finals[0]; });
}

// A test's p-value, or NaN with the reason it is absent (null when it exists).
struct Tested {
  double p_value = std::numeric_limits<double>::quiet_NaN();
  const char* absent = nullptr;
};

// How a test's p was computed: "exact", "asymptotic", or nullptr when there is no p.
const char* PMethod(double p_value, bool exact) {
  if (!std::isfinite(p_value)) return nullptr;
  return exact ? kPMethods[0] : kPMethods[1];
}

}  // namespace

// The description of runs_for_80_power (ExperimentComparisonFields) names the cap.
static_assert(optim::kMaxRunsForPower == 1000, "update runs_for_80_power's description");

std::string FinalFigureName(const optim::SummaryFigure& figure) {
  return std::string("final_") + figure.name + "_m";
}

namespace {

// The statistics of DESIGN.md §12 on one measure (the arms' learning curves only when `curves`).
ExperimentMeasureSummary MeasureSummary(const std::vector<ExperimentArm>& arms,
                                        const std::vector<ExperimentRun>& runs, Measure measure,
                                        bool curves) {
  ExperimentMeasureSummary out;
  std::vector<std::vector<double>> finals(arms.size());
  std::vector<optim::SampleSummary> summaries(arms.size());
  std::vector<char> identical(arms.size());
  std::vector<std::vector<const ExperimentRun*>> arm_runs(arms.size());  // every run, by arm
  for (const ExperimentRun& run : runs) {
    if (run.arm_index >= 0 && run.arm_index < static_cast<int64_t>(arms.size())) {
      arm_runs[static_cast<size_t>(run.arm_index)].push_back(&run);
    }
  }
  for (size_t a = 0; a < arms.size(); ++a) {
    const std::vector<const ExperimentRun*> done = CompletedRuns(runs, static_cast<int64_t>(a), measure);
    finals[a] = Finals(done, measure);
    out.runs += static_cast<int64_t>(done.size());
    summaries[a] = optim::Summarize(finals[a]);
    identical[a] = AllIdentical(finals[a]);
    ExperimentArmSummary row;
    row.arm = arms[a].name;
    row.arm_index = static_cast<int64_t>(a);
    row.set = arms[a].set;
    row.runs =
        std::ranges::count_if(runs, [&](const ExperimentRun& r) { return r.arm_index == row.arm_index; });
    row.completed = static_cast<int64_t>(done.size());
    row.n_eff = identical[a] ? 1 : row.completed;
    row.summary = summaries[a];
    if (curves) row.curve = ExperimentCurve{Curve(done, true), Curve(done, false)};
    out.arms.push_back(std::move(row));
  }

  // Every pair of arms: the tests, each withheld (p null) with the first reason that applies.
  std::vector<Tested> welch_p, mann_whitney_p, wilcoxon_p;
  for (size_t a = 0; a < arms.size(); ++a) {
    for (size_t b = a + 1; b < arms.size(); ++b) {
      const bool one_observation = identical[a] || identical[b];
      const optim::WelchTest welch = optim::Welch(finals[a], finals[b]);
      Tested welch_test{welch.p_value};
      if (finals[a].size() < 2 || finals[b].size() < 2) {
        welch_test = {std::numeric_limits<double>::quiet_NaN(), kTooFewRuns};
      } else if (one_observation) {
        welch_test = {std::numeric_limits<double>::quiet_NaN(), kIdenticalRuns};
      }
      const optim::MannWhitneyTest mw = optim::MannWhitney(finals[a], finals[b]);
      Tested mw_test{mw.p_value};
      if (finals[a].empty() || finals[b].empty()) {
        mw_test = {std::numeric_limits<double>::quiet_NaN(), kTooFewRuns};
      } else if (one_observation) {
        mw_test = {std::numeric_limits<double>::quiet_NaN(), kIdenticalRuns};
      }
      const Pairs pairs = RealPairs(arm_runs[a], arm_runs[b], measure);
      const optim::WilcoxonTest wilcoxon = optim::Wilcoxon(pairs.a, pairs.b);
      Tested wilcoxon_test{wilcoxon.p_value, pairs.absent};
      if (pairs.absent) {
        wilcoxon_test.p_value = std::numeric_limits<double>::quiet_NaN();
      } else if (one_observation) {
        wilcoxon_test = {std::numeric_limits<double>::quiet_NaN(), kIdenticalRuns};
      } else if (std::isnan(wilcoxon.p_value)) {
        wilcoxon_test.absent = kNoDifference;
      }
      ExperimentComparison c;
      // The runs per arm for 80 % power at the observed effect.
      if (std::isnan(welch.cohens_d)) {
        c.runs_for_80_power_absent = one_observation ? kIdenticalRuns : kTooFewRuns;
      } else if (one_observation) {
        c.runs_for_80_power_absent = kIdenticalRuns;
      } else if (welch.cohens_d == 0.0) {
        c.runs_for_80_power_absent = kNoEffect;
      } else if (const size_t n = optim::RunsForPower(welch.cohens_d, kTargetPower, kPowerAlpha); n == 0) {
        c.runs_for_80_power_absent = kBeyondCap;
      } else {
        c.runs_for_80_power = static_cast<int64_t>(n);
      }
      c.a = arms[a].name;
      c.b = arms[b].name;
      c.n_a = static_cast<int64_t>(finals[a].size());
      c.n_b = static_cast<int64_t>(finals[b].size());
      if (!finals[a].empty() && !finals[b].empty())
        c.mean_difference_m = summaries[a].mean - summaries[b].mean;
      c.effect_size = welch.cohens_d;
      c.t = welch.t;
      c.df = welch.df;
      c.p_value = welch_test.p_value;
      c.welch_absent = welch_test.absent;
      c.mann_whitney_u = mw.u;
      c.a12 = mw.a12;
      c.mann_whitney_p = mw_test.p_value;
      c.mann_whitney_method = PMethod(mw_test.p_value, mw.exact);
      c.mann_whitney_absent = mw_test.absent;
      c.pairs = static_cast<int64_t>(pairs.a.size());
      if (!pairs.absent) c.wilcoxon_w = wilcoxon.statistic;
      c.wilcoxon_p = wilcoxon_test.p_value;
      c.wilcoxon_method = PMethod(wilcoxon_test.p_value, wilcoxon.exact);
      c.wilcoxon_absent = wilcoxon_test.absent;
      out.comparisons.push_back(std::move(c));
      welch_p.push_back(welch_test);
      mann_whitney_p.push_back(mw_test);
      wilcoxon_p.push_back(wilcoxon_test);
    }
  }

  // Holm's adjustment within each test's family: the comparisons' p-values that exist.
  using Family = std::tuple<const std::vector<Tested>*, double ExperimentComparison::*, int64_t*>;
  const std::array<Family, 3> families = {{
      {&welch_p, &ExperimentComparison::p_value_holm, &out.holm_family_sizes.welch},
      {&mann_whitney_p, &ExperimentComparison::mann_whitney_p_holm, &out.holm_family_sizes.mann_whitney},
      {&wilcoxon_p, &ExperimentComparison::wilcoxon_p_holm, &out.holm_family_sizes.wilcoxon},
  }};
  for (const auto& [tested, holm, size] : families) {
    std::vector<double> raw;
    for (const Tested& t : *tested) raw.push_back(t.p_value);
    const std::vector<double> adjusted = optim::HolmAdjusted(raw);
    for (size_t c = 0; c < adjusted.size(); ++c) out.comparisons[c].*holm = adjusted[c];
    *size = std::ranges::count_if(raw, [](double p) { return !std::isnan(p); });
  }
  return out;
}

constexpr double kBig = std::numeric_limits<double>::max();
constexpr int64_t kMaxCount = std::numeric_limits<int64_t>::max();

// A text that is one of `choices` or null (why a test is absent, how a p was computed), in a member that
// points at one of them (nullptr: null).
template <class S>
void Choice(base::Fields<S>& fields, const char* name, const char* S::*member,
            std::span<const char* const> choices, const char* doc) {
  nlohmann::json values = nlohmann::json::array();
  std::vector<std::string> names;
  for (const char* choice : choices) {
    values.push_back(choice);
    names.emplace_back(choice);
  }
  values.push_back(nullptr);
  const std::string range = "one of: " + base::Join(names) + " or null";
  fields.Custom(
      name, "string", range.c_str(), {{"type", {"string", "null"}}, {"enum", std::move(values)}},
      [member, choices, range](const nlohmann::json& v, const std::string& path, S& out,
                               base::FieldErrors& e) {
        if (v.is_null()) {
          out.*member = nullptr;
          return;
        }
        for (const char* choice : choices) {
          if (v.is_string() && v.get_ref<const std::string&>() == choice) {
            out.*member = choice;
            return;
          }
        }
        e.Add(path, "must be " + range);
      },
      [member](const S& value) { return value.*member ? nlohmann::json(value.*member) : nlohmann::json(); },
      "", doc);
}

// A point of a curve at x = `x` ("evaluations" or "generation").
base::Fields<ExperimentCurvePoint> CurvePointFields(const char* x, const char* description) {
  base::Fields<ExperimentCurvePoint> f(description);
  f.Integer(x, &ExperimentCurvePoint::x, 0, kMaxCount, "", x)
      .Integer("n", &ExperimentCurvePoint::n, 0, kMaxCount, "", "completed runs at this point")
      .NumberOrNull("mean_m", &ExperimentCurvePoint::mean_m, -kBig, kBig, "m", "mean best-so-far fitness")
      .NumberOrNull("se_m", &ExperimentCurvePoint::se_m, -kBig, kBig, "m",
                    "its standard error, null below 2 runs");
  return f;
}

const base::Fields<ExperimentCurve>& CurveFields() {
  static const auto* evaluations =
      new base::Fields<ExperimentCurvePoint>(CurvePointFields("evaluations", "At an evaluation count."));
  static const auto* generations =
      new base::Fields<ExperimentCurvePoint>(CurvePointFields("generation", "At a generation."));
  static const auto* fields =
      &(*new base::Fields<ExperimentCurve>("The mean learning curve with its standard error."))
           .ObjectArray("evaluations", &ExperimentCurve::evaluations, *evaluations, 0,
                        base::Fields<ExperimentCurve>::kUnbounded, "against evaluations (equal cost)")
           .ObjectArray("generations", &ExperimentCurve::generations, *generations, 0,
                        base::Fields<ExperimentCurve>::kUnbounded, "against generations");
  return *fields;
}

// The figures of optim::kSummaryFigures of the final values, as "final_<figure>_m".
const base::Fields<optim::SampleSummary>& FinalFigureFields() {
  static const auto* fields = [] {
    auto* f = new base::Fields<optim::SampleSummary>();
    for (const optim::SummaryFigure& figure : optim::kSummaryFigures) {
      f->NumberOrNull(FinalFigureName(figure).c_str(), figure.member, -kBig, kBig, "m",
                      (std::string(figure.description) + " of the final fitness").c_str());
    }
    return f;
  }();
  return *fields;
}

const base::Fields<ExperimentHolmFamilySizes>& HolmFamilySizesFields() {
  static const auto* fields =
      &(*new base::Fields<ExperimentHolmFamilySizes>(
            "Per test, the comparisons whose p exists: the family m of Holm's adjustment."))
           .Integer("welch", &ExperimentHolmFamilySizes::welch, 0, kMaxCount, "",
                    "Welch p-values in the family")
           .Integer("mann_whitney", &ExperimentHolmFamilySizes::mann_whitney, 0, kMaxCount, "",
                    "Mann-Whitney p-values in the family")
           .Integer("wilcoxon", &ExperimentHolmFamilySizes::wilcoxon, 0, kMaxCount, "",
                    "signed-rank p-values in the family");
  return *fields;
}

// The statistics on one measure, its count of runs named `runs` ("completed_runs", "tested_runs").
base::Fields<ExperimentMeasureSummary> MeasureFields(const char* runs, const char* runs_doc,
                                                     const char* arms_doc, const char* description) {
  constexpr size_t kAny = base::Fields<ExperimentMeasureSummary>::kUnbounded;
  base::Fields<ExperimentMeasureSummary> f(description);
  f.Integer(runs, &ExperimentMeasureSummary::runs, 0, kMaxCount, "", runs_doc)
      .ObjectArray("arms", &ExperimentMeasureSummary::arms, ExperimentArmSummaryFields(), 0, kAny, arms_doc)
      .ObjectArray("comparisons", &ExperimentMeasureSummary::comparisons, ExperimentComparisonFields(), 0,
                   kAny, "every pair of arms")
      .Object("holm_family_sizes", &ExperimentMeasureSummary::holm_family_sizes, HolmFamilySizesFields(),
              "per test, the comparisons whose p exists: the family m of Holm's adjustment");
  return f;
}

}  // namespace

const base::Fields<ExperimentArmSummary>& ExperimentArmSummaryFields() {
  static const base::Fields<ExperimentArmSummary> fields = [] {
    base::Fields<ExperimentArmSummary> f(
        "One arm's statistics over its completed runs (final fitness = the job's best_fitness_m).");
    const nlohmann::json nullable = {{"type", {"number", "null"}}};
    f.String("arm", &ExperimentArmSummary::arm, base::Fields<ExperimentArmSummary>::kUnbounded,
             "the arm's name")
        .Integer("arm_index", &ExperimentArmSummary::arm_index, 0, kMaxCount, "", "its index")
        .Custom(
            "set", "object", "dotted spec field -> value", {{"type", "object"}},
            [](const nlohmann::json& v, const std::string& path, ExperimentArmSummary& out,
               base::FieldErrors& e) {
              if (!v.is_object()) return e.Add(path, "must be an object");
              out.set = v;
            },
            [](const ExperimentArmSummary& arm) { return arm.set; }, "",
            "the dotted spec fields the arm sets over the base")
        .Integer("runs", &ExperimentArmSummary::runs, 0, kMaxCount, "", "its runs")
        .Integer("completed", &ExperimentArmSummary::completed, 0, kMaxCount, "",
                 "its completed runs, over which everything below is computed")
        .Integer("n_eff", &ExperimentArmSummary::n_eff, 0, kMaxCount, "",
                 "its independent observations: 1 when its completed runs are all identical (a deterministic "
                 "arm, not tested), else completed")
        .Custom(
            "ci95_m", "array", "2 numbers or null",
            {{"type", "array"}, {"items", nullable}, {"minItems", 2}, {"maxItems", 2}},
            [](const nlohmann::json& v, const std::string& path, ExperimentArmSummary& out,
               base::FieldErrors& e) {
              if (!v.is_array() || v.size() != 2) return e.Add(path, "must be an array of 2 numbers or null");
              double* ends[] = {&out.summary.ci95_low, &out.summary.ci95_high};
              for (size_t i = 0; i < 2; ++i) {
                *ends[i] = v[i].is_number() ? v[i].get<double>() : std::numeric_limits<double>::quiet_NaN();
              }
            },
            [](const ExperimentArmSummary& arm) {
              return nlohmann::json{Figure(arm.summary.ci95_low), Figure(arm.summary.ci95_high)};
            },
            "m",
            "95 % confidence interval of the mean (Student-t): final_ci95_low_m, final_ci95_high_m as a pair")
        .Embed(&ExperimentArmSummary::summary, FinalFigureFields())
        .OmittableObject("curve", &ExperimentArmSummary::curve, CurveFields(),
                         "the mean learning curve with its standard error (absent in summary.test's arms)");
    return f;
  }();
  return fields;
}

const base::Fields<ExperimentComparison>& ExperimentComparisonFields() {
  static const base::Fields<ExperimentComparison> fields = [] {
    using C = ExperimentComparison;
    constexpr size_t kAnyLength = base::Fields<C>::kUnbounded;
    base::Fields<C> f("Arm a against arm b over their completed runs' final fitness (docs/experiments.md).");
    const auto figure = [&f](const char* name, double C::*member, const char* unit, const char* doc) {
      f.NumberOrNull(name, member, -kBig, kBig, unit, doc);
    };
    const auto count = [&f](const char* name, int64_t C::*member, const char* doc) {
      f.Integer(name, member, 0, kMaxCount, "", doc);
    };
    f.String("a", &C::a, kAnyLength, "arm a (the earlier)")
        .String("b", &C::b, kAnyLength, "arm b (the later)");
    count("n_a", &C::n_a, "completed runs of a");
    count("n_b", &C::n_b, "completed runs of b");
    figure("mean_difference_m", &C::mean_difference_m, "m", "mean of a minus mean of b");
    figure("effect_size", &C::effect_size, "", "Cohen's d (pooled standard deviation)");
    figure("t", &C::t, "", "Welch's t");
    figure("df", &C::df, "", "Welch-Satterthwaite degrees of freedom");
    figure("p_value", &C::p_value, "", "Welch's two-sided p; null when welch_absent says why");
    figure("p_value_holm", &C::p_value_holm, "",
           "Welch's p, Holm-adjusted over the experiment's Welch p-values that exist");
    Choice(f, "welch_absent", &C::welch_absent, kWelchAbsent, "why Welch's p is null (null when it exists)");
    figure("mann_whitney_u", &C::mann_whitney_u, "", "Mann-Whitney U of a");
    figure("a12", &C::a12, "", "Vargha-Delaney A12 = U / (n_a n_b)");
    figure("mann_whitney_p", &C::mann_whitney_p, "",
           "Mann-Whitney two-sided p; null when mann_whitney_absent says why");
    figure("mann_whitney_p_holm", &C::mann_whitney_p_holm, "",
           "the Mann-Whitney p, Holm-adjusted over the experiment's Mann-Whitney p-values that exist");
    Choice(f, "mann_whitney_method", &C::mann_whitney_method, kPMethods, "how its p was computed");
    Choice(f, "mann_whitney_absent", &C::mann_whitney_absent, kMannWhitneyAbsent,
           "why the Mann-Whitney p is null (null when it exists)");
    count("pairs", &C::pairs,
          "real pairs: run indices completed in both arms whose jobs have the same algorithm and objective "
          "blocks and seed (the same random streams)");
    figure("wilcoxon_w", &C::wilcoxon_w, "",
           "Wilcoxon signed-rank statistic min(W+, W-) of the pairs' differences a - b");
    figure("wilcoxon_p", &C::wilcoxon_p, "",
           "Wilcoxon signed-rank two-sided p; null when wilcoxon_absent says why");
    figure("wilcoxon_p_holm", &C::wilcoxon_p_holm, "",
           "the signed-rank p, Holm-adjusted over the experiment's signed-rank p-values that exist");
    Choice(f, "wilcoxon_method", &C::wilcoxon_method, kPMethods, "how the signed-rank p was computed");
    Choice(f, "wilcoxon_absent", &C::wilcoxon_absent, kWilcoxonAbsent,
           "why there is no signed-rank test (null when there is)");
    f.OptionalInteger(
        "runs_for_80_power", &C::runs_for_80_power, 2, static_cast<int64_t>(optim::kMaxRunsForPower), "",
        "runs per arm that give the two-sided two-sample t-test at alpha 0.05 80 % power at the "
        "observed effect size (exact, noncentral t), 2 to 1000; null when runs_for_80_power_absent "
        "says why");
    Choice(f, "runs_for_80_power_absent", &C::runs_for_80_power_absent, kPowerAbsent,
           "why runs_for_80_power is null (null when it exists)");
    return f;
  }();
  return fields;
}

const base::Fields<ExperimentSummaryRecord>& ExperimentSummaryFields() {
  static const auto* training = new base::Fields<ExperimentMeasureSummary>(
      MeasureFields("completed_runs", "completed runs, over which the statistics are computed", "one per arm",
                    "The statistics on the runs' training fitness."));
  static const auto* test = new base::Fields<ExperimentMeasureSummary>(MeasureFields(
      "tested_runs", "runs with a held-out test", "one per arm (no curves)",
      "The same statistics on the runs' held-out test means (test_mean_m), over the runs tested."));
  static const auto* fields =
      &(*new base::Fields<ExperimentSummaryRecord>("The statistics of an experiment (docs/experiments.md)."))
           .Embed(&ExperimentSummaryRecord::training, *training)
           .Integer("total_runs", &ExperimentSummaryRecord::total_runs, 0, kMaxCount, "", "all runs")
           .Object(
               "test", &ExperimentSummaryRecord::test, *test,
               "the same statistics on the runs' held-out test means (test_mean_m), over the runs tested");
  return *fields;
}

ExperimentSummaryRecord SummarizeExperiment(const std::vector<ExperimentArm>& arms,
                                            const std::vector<ExperimentRun>& runs) {
  ExperimentSummaryRecord summary;
  summary.training = MeasureSummary(arms, runs, &ExperimentRun::best_fitness_m, /*curves=*/true);
  summary.total_runs = static_cast<int64_t>(runs.size());
  summary.test = MeasureSummary(arms, runs, &ExperimentRun::test_mean_m, /*curves=*/false);
  return summary;
}

nlohmann::json ExperimentSummary(const std::vector<ExperimentArm>& arms,
                                 const std::vector<ExperimentRun>& runs) {
  return ExperimentSummaryFields().Write(SummarizeExperiment(arms, runs));
}

std::string ExperimentRunsCsv(const std::vector<ExperimentArm>& arms,
                              const std::vector<ExperimentRun>& runs) {
  // The columns are named as the runs' JSON names them (docs/http.md, "One name per quantity"); the last
  // two repeat generation and best_fitness_m under their names of release 0.1, deprecated.
  std::string out =
      "arm,arm_index,run,job_id,seed,state,generation,evaluations,best_fitness_m,test_mean_m,"
      "generations,final_fitness_m\n";
  for (const ExperimentRun& run : runs) {
    const std::string arm = ArmName(arms, run.arm_index);
    const std::string generation = std::to_string(run.generation);
    const std::string best = run.best_fitness_m ? CsvNumber(*run.best_fitness_m) : std::string();
    out += CsvText(arm) + "," + std::to_string(run.arm_index) + "," + std::to_string(run.run) + "," +
           run.job_id + "," + std::to_string(run.seed) + "," + run.state + "," + generation + "," +
           std::to_string(run.evaluations) + "," + best + "," +
           (run.test_mean_m ? CsvNumber(*run.test_mean_m) : std::string()) + "," + generation + "," + best +
           "\n";
  }
  return out;
}

std::string ExperimentCurvesCsv(const std::vector<ExperimentArm>& arms,
                                const std::vector<ExperimentRun>& runs) {
  std::string out = "arm,arm_index,run,job_id,state,generation,evaluations,best_so_far_m,best_m,mean_m\n";
  for (const ExperimentRun& run : runs) {
    const std::string prefix = CsvText(ArmName(arms, run.arm_index)) + "," + std::to_string(run.arm_index) +
                               "," + std::to_string(run.run) + "," + run.job_id + "," + run.state + ",";
    for (const base::GenerationStats& row : run.history) {
      out += prefix + std::to_string(row.generation) + "," + std::to_string(row.evaluations) + "," +
             CsvNumber(row.best_so_far_m) + "," + CsvNumber(row.best_m) + "," + CsvNumber(row.mean_m) + "\n";
    }
  }
  return out;
}

std::string ExperimentComparisonsCsv(const nlohmann::json& summary) {
  const base::Fields<ExperimentComparison>& fields = ExperimentComparisonFields();
  std::string out = fields.CsvHeader();
  const std::vector<std::string> names = fields.Names();
  for (const nlohmann::json& comparison : summary.at("comparisons")) {
    for (size_t i = 0; i < names.size(); ++i) {
      if (i > 0) out += ',';
      out += base::CsvCell(comparison.value(names[i], nlohmann::json()));
    }
    out += '\n';
  }
  return out;
}

const base::Fields<ExperimentRun>& ExperimentRunFields() {
  constexpr double kBig = std::numeric_limits<double>::max();
  constexpr int64_t kMaxCount = std::numeric_limits<int64_t>::max();
  constexpr size_t kAnyLength = base::Fields<ExperimentRun>::kUnbounded;
  static const base::Fields<ExperimentRun> fields = [] {
    base::Fields<ExperimentRun> f("One job of an experiment.");
    std::vector<std::pair<std::string, std::string>> states;
    for (const std::string& name : store::JobStateNames()) states.emplace_back(name, name);
    f.Custom(
         "job_id", "string", "a positive decimal integer", {{"type", "string"}, {"pattern", "^[1-9][0-9]*$"}},
         [](const nlohmann::json& v, const std::string& path, ExperimentRun& out, base::FieldErrors& e) {
           if (!v.is_string()) return e.Add(path, "must be a string");
           out.job_id = v.get<std::string>();
         },
         [](const ExperimentRun& run) { return nlohmann::json(run.job_id); }, "", "the job")
        .String("arm", &ExperimentRun::arm, kAnyLength, "its arm")
        .Integer("arm_index", &ExperimentRun::arm_index, 0, kMaxCount, "", "its arm's index")
        .Integer("run", &ExperimentRun::run, 0, kMaxCount, "", "its run, from 0")
        .Unsigned("seed", &ExperimentRun::seed, std::numeric_limits<uint64_t>::max(), "",
                  "its seed (the arm's seed + run)")
        .Enum("state", &ExperimentRun::state, std::move(states), "the job's state")
        .Integer("generation", &ExperimentRun::generation, 0, kMaxCount, "", "generations committed")
        .Integer("evaluations", &ExperimentRun::evaluations, 0, kMaxCount, "", "episodes evaluated")
        .OptionalNumber("best_fitness_m", &ExperimentRun::best_fitness_m, -kBig, kBig, "m",
                        "its best fitness so far")
        .OptionalNumber("test_mean_m", &ExperimentRun::test_mean_m, -kBig, kBig, "m",
                        "its best's held-out test mean, null until tested")
        .OptionalNumber(
            "test_froude_number", &ExperimentRun::test_froude_number, -kBig, kBig, "",
            "its best's held-out test mean Froude number v^2 / (g R), null until tested (or tested "
            "before it was measured)");
    return f;
  }();
  return fields;
}

}  // namespace jobs
