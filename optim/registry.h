// The algorithm registry (DESIGN.md §8): one row per algorithm, as pagmo2 registers its algorithms. A row
// is declared in the algorithm's own file (optim/random_search.cc, ...) and listed once in
// optim/registry.cc; it owns
//   - its typed parameters (a struct with only its own fields) and their declaration (base::Fields: name,
//     type, range, unit, default, one-line doc), from which the parser, the JSON echo, the JSON Schema and
//     the reference docs are derived;
//   - its cross-field bounds (survivors <= population / 2, ...), declared on its fields with the fields
//     they read, and its limits that depend on the genome dimension;
//   - its factory (configuration + dimension + seed + Problem -> a fresh Optimizer) and its loader (saved
//     state -> an Optimizer that continues bit for bit);
//   - the traits the daemon asks of it (AlgorithmTraits, required_dimension, LargestBatch).
// The fields every algorithm shares (`name`, `reeval`) are declared once, here.
//
// Adding an algorithm: one new file that defines its row (see internal::AlgorithmRow below and
// optim/random_search.cc, the smallest), one line in the list of optim/registry.cc, and the file in
// optim/CMakeLists.txt. tests/optim/registry_test.cc then tests the new row like every other.
#pragma once

#include <any>
#include <cstdint>
#include <functional>
#include <memory>
#include <nlohmann/json.hpp>
#include <optional>
#include <span>
#include <string>
#include <string_view>
#include <utility>
#include <vector>

#include "base/demand.h"
#include "base/fields.h"
#include "optim/config.h"
#include "optim/error.h"
#include "optim/optimizer.h"

namespace optim {

// What the daemon needs to know of an algorithm besides its configuration. Constant per row.
struct AlgorithmTraits {
  // It searches the reduced genome of the paper's hand-coded controller (sim::HandcodedGenomeToPolicy:
  // one gene per grid axis) instead of the per-cable genome: the daemon sizes the genome, maps genomes to
  // policies and stores the best's `reduced_genome` accordingly, and declares no periodic genes.
  bool reduced_genome = false;
  // It asks one point at a time, and a generation is a block of `samples` consecutive points (NLopt):
  // Optimizer::batch_offset() is the position in the block, and the daemon records every evaluation.
  bool per_point = false;
  // It walks a fixed finite set without randomness (the wave_grid grid, the one handcoded point) and ends
  // by itself
  // (Optimizer::exhausted()) once the set is done: its result does not depend on the seed, and a budget
  // beyond the set's size is never spent.
  bool exhaustive = false;
};

// The genome size an algorithm's configuration fixes (ccea: agents x genes_per_agent; wave_grid: one
// gene per grid axis): `genes`, and the field of the `algorithm` block that sets it, named in errors.
struct DimensionRequirement {
  int genes = 0;
  std::string field;  // "algorithm.agents", "algorithm.grid"
};

// What an algorithm's name meant in earlier versions, when another algorithm had it (`handcoded` was the
// grid search now called `wave_grid`): the keys only that meaning had, its name now, and the message a
// request that gives one of the keys is refused with (it names the new name). A stored block with one of
// the keys is read under the new name (UpgradeStoredAlgorithm), so that old jobs and checkpoints resume.
struct FormerMeaning {
  std::vector<std::string> keys;
  std::string now_named;
  std::string message;
};

// What an exhaustive configuration (AlgorithmTraits::exhaustive) asks in all before it ends by itself,
// known before it runs.
struct Exhaustion {
  int64_t candidates = 0;   // candidates asked in all (wave_grid: the grid's points)
  int64_t generations = 0;  // the generations that takes
  std::string what;         // the set, for messages ("the grid [1, 1] has 1 point")
};

// One registry row. Rows are constant, made once (internal::AlgorithmRow), and used from any thread.
class Algorithm {
 public:
  virtual ~Algorithm() = default;

  // The `name` that selects it ("ccea"), and one line saying what it is.
  virtual const std::string& name() const = 0;
  virtual const std::string& summary() const = 0;
  virtual const AlgorithmTraits& traits() const = 0;
  // What the name meant in earlier versions, if another algorithm had it.
  virtual const std::optional<FormerMeaning>& former_meaning() const = 0;

  // ---- its own parameters (the fields besides name and reeval) ----
  // The declared keys, in order.
  virtual std::vector<std::string> ParamNames() const = 0;
  // Reads the JSON object `own` (only this algorithm's keys; dotted path `prefix`) over the defaults,
  // with the cross-field bounds judged on the values given (each skipped when a field it reads was
  // refused). Problems go to `errors`; the value is meaningful only when none was added.
  virtual std::any ReadParams(const nlohmann::json& own, const std::string& prefix,
                              base::FieldErrors& errors) const = 0;
  // The JSON object of `params` (one of ReadParams' values) with every field.
  virtual nlohmann::json WriteParams(const std::any& params) const = 0;
  // The defaults.
  virtual std::any DefaultParams() const = 0;
  // The JSON Schema properties of the parameters (with defaults and descriptions), and their doc rows.
  virtual nlohmann::json ParamsSchema() const = 0;
  virtual std::vector<base::FieldDoc> ParamsDocs() const = 0;

  // What its population() view adds to the common members ({"algorithm", "generation", "members_total",
  // "populations", "next_after"}): the JSON Schema of each added key ({"key": schema}), an empty object
  // when it adds none. The OpenAPI Population schema is built from these; a test holds every view to them.
  virtual const nlohmann::json& population_extras() const = 0;

  // ---- traits that depend on the configuration ----
  // The genome size the configuration fixes, if it fixes one.
  virtual std::optional<DimensionRequirement> required_dimension(const AlgorithmConfig& config) const = 0;
  // The batch bound of the job step limit (server CheckJobSteps, docs/jobs.md) on a genome of `dimension`
  // genes: the largest of the algorithm's `samples` and `population` fields (those it has; at least 1;
  // cmaes's default population is its lambda for that dimension). Not multiplied by repeats.
  virtual int64_t LargestBatch(const AlgorithmConfig& config, int dimension) const = 0;
  // The algorithm's limits on the dimension (matrix sizes, genes held at once), as an invalid_field
  // Error naming "dimension" or the field that makes it too large. required_dimension is checked apart.
  virtual std::optional<Error> CheckDimension(const AlgorithmConfig& config, int dimension) const = 0;
  // What the configuration asks before it ends by itself, when that is known before it runs (wave_grid:
  // its grid; handcoded: its one point); none for the others (an NLopt run may still end by itself:
  // Optimizer::exhausted()).
  virtual std::optional<Exhaustion> exhaustion(const AlgorithmConfig& config) const = 0;

  // ---- factory and loader (called by MakeOptimizer and Load once the envelope is checked) ----
  virtual std::unique_ptr<Optimizer> Make(const AlgorithmConfig& config, int dimension, uint64_t seed,
                                          const Problem& problem) const = 0;
  // Rebuilds from a Save() JSON whose envelope (config, dimension, seed, problem) was checked, and (for an
  // optimiser that replays_evaluations(), nlopt) the evaluations told before the save. A malformed state
  // is an invalid_state Error naming the offending key ("state.members[3]"); only nlohmann::json's own
  // exceptions (a missing key, a value of the wrong type) are left to optim::Load, which turns them into
  // an Error.
  virtual Result<std::unique_ptr<Optimizer>> Load(const AlgorithmConfig& config, int dimension, uint64_t seed,
                                                  const Problem& problem, const nlohmann::json& saved,
                                                  std::span<const EvaluationRecord> evaluations) const = 0;

  // ---- derived from the above and the shared fields ----
  // The configuration with every default (name, reeval 10, the parameters' defaults).
  AlgorithmConfig Defaults() const;
  // The JSON Schema of this algorithm's `algorithm` block: an object whose `name` is this row's name
  // (required) with the shared fields and its own, no others.
  nlohmann::json Schema() const;
  // One row per field of the block, the shared ones first (name, reeval), with its defaults.
  std::vector<base::FieldDoc> Docs() const;
};

// The registered algorithms, in the order of optim/registry.cc (the order names are listed in).
std::span<const Algorithm* const> Algorithms();
// The row named `name`, or nullptr.
const Algorithm* FindAlgorithm(std::string_view name);
// The row of a configuration made by AlgorithmFromJson or Algorithm::Defaults (aborts on any other).
const Algorithm& AlgorithmOf(const AlgorithmConfig& config);
// The registered names, in registry order.
std::vector<std::string> AlgorithmNames();

// Reads an `algorithm` block (dotted path `prefix`) into `errors`, collecting every problem: not an
// object; `name` missing or not registered (the message lists the registered names); keys that are
// neither shared nor the algorithm's ("is not a known field; known: ...", or for a key of the name's former
// meaning, that meaning's message); wrong types and ranges, and the
// algorithm's cross-field bounds. Returns the configuration when no problem was added.
std::optional<AlgorithmConfig> ReadAlgorithm(const nlohmann::json& j, const std::string& prefix,
                                             base::FieldErrors& errors);

// The limits of `budget` that `config` can never reach, because the algorithm ends by itself first (its
// Algorithm::exhaustion(), asked `repeats` times per candidate): an error on `prefix`.generations and/or
// `prefix`.evaluations, for each such limit given, naming the set and the most that can be spent. None
// when the budget is spent first, or the algorithm's end is not known before it runs.
void CheckBudgetReachable(const AlgorithmConfig& config, int repeats, const Budget& budget,
                          const std::string& prefix, base::FieldErrors& errors);

// The budget of an empty `budget` block for `config`: 100 generations, or fewer when its exhaustion()
// ends it sooner (wave_grid: the generations its grid takes; handcoded: 1).
Budget DefaultBudgetFor(const AlgorithmConfig& config);

// The fields every algorithm shares (name, reeval): their doc rows.
std::vector<base::FieldDoc> SharedAlgorithmDocs();

// The JSON Schema (JSON Schema 2020-12, as OpenAPI 3.1 uses) of the `algorithm` block: {"oneOf": [one
// Algorithm::Schema() per row], "discriminator": {"propertyName": "name"}}.
nlohmann::json AlgorithmSchema();
// The same with every row as a reference: {"oneOf": [{"$ref": ref_prefix + AlgorithmSchemaName(row)}],
// "discriminator": {"propertyName": "name", "mapping": {name: ref}}}, for an OpenAPI document whose
// components hold each row's Schema() under AlgorithmSchemaName(row) (ref_prefix e.g.
// "#/components/schemas/").
nlohmann::json AlgorithmSchema(const std::string& ref_prefix);
// The component name of a row's schema: "Algorithm_" + name ("Algorithm_ccea").
std::string AlgorithmSchemaName(const Algorithm& algorithm);

// The reference section of docs/algorithms.md, between the lines kReferenceBegin and kReferenceEnd: a
// heading for the shared fields and for each algorithm (its summary below it), each with its markdown
// table (base::MarkdownTable) between a marker comment `<!-- fields:NAME -->` (NAME "shared" or the
// algorithm's) and `<!-- /fields -->`. Pure.
inline constexpr const char* kReferenceBegin =
    "<!-- algorithm-reference: generated by optim::AlgorithmReferenceMarkdown -->";
inline constexpr const char* kReferenceEnd = "<!-- /algorithm-reference -->";
std::string AlgorithmReferenceMarkdown();
// The marked table of one block, as AlgorithmReferenceMarkdown lists it.
std::string MarkedTable(const std::string& name, const std::vector<base::FieldDoc>& rows);

namespace internal {

// How a row is declared, in the algorithm's own file: its typed parameters P (a struct with default member
// initialisers: the defaults), their fields, and the functions that give the row its behaviour. Only
// `name`, `summary`, `fields`, `make` and `load` are required.
template <class P>
struct AlgorithmSpec {
  using Factory = std::function<std::unique_ptr<Optimizer>(
      const AlgorithmConfig& config, const P& params, int dimension, uint64_t seed, const Problem& problem)>;
  using Loader = std::function<Result<std::unique_ptr<Optimizer>>(
      const AlgorithmConfig& config, const P& params, int dimension, uint64_t seed, const Problem& problem,
      const nlohmann::json& saved, std::span<const EvaluationRecord> evaluations)>;

  std::string name{};
  std::string summary{};
  AlgorithmTraits traits{};
  std::optional<FormerMeaning> former_meaning{};
  // The parameters' fields, with their cross-field bounds (base::Fields::Check, each naming the fields it
  // reads, so that it is judged on the values given and skipped when one of them was refused).
  const base::Fields<P>* fields = nullptr;
  // See Algorithm::population_extras (absent: none).
  nlohmann::json population_extras = nlohmann::json::object();
  // See Algorithm::required_dimension, LargestBatch, CheckDimension and exhaustion (absent: none, 1,
  // none, none).
  std::function<std::optional<DimensionRequirement>(const P& params)> required_dimension{};
  std::function<int64_t(const P& params, int dimension)> largest_batch{};
  std::function<std::optional<Error>(const P& params, int dimension)> check_dimension{};
  std::function<std::optional<Exhaustion>(const P& params)> exhaustion{};
  Factory make{};
  Loader load{};
};

// The row of an AlgorithmSpec: the type-erased registry entry. Holds P in AlgorithmConfig::params.
template <class P>
class AlgorithmRow final : public Algorithm {
 public:
  explicit AlgorithmRow(AlgorithmSpec<P> spec) : spec_(std::move(spec)) {
    BASE_DEMAND(spec_.fields != nullptr && spec_.make && spec_.load);
  }

  const std::string& name() const override { return spec_.name; }
  const std::string& summary() const override { return spec_.summary; }
  const AlgorithmTraits& traits() const override { return spec_.traits; }
  const std::optional<FormerMeaning>& former_meaning() const override { return spec_.former_meaning; }

  std::vector<std::string> ParamNames() const override { return spec_.fields->Names(); }
  std::any ReadParams(const nlohmann::json& own, const std::string& prefix,
                      base::FieldErrors& errors) const override {
    return spec_.fields->Read(own, prefix, errors);
  }
  nlohmann::json WriteParams(const std::any& params) const override {
    return spec_.fields->Write(std::any_cast<const P&>(params));
  }
  std::any DefaultParams() const override { return P{}; }
  nlohmann::json ParamsSchema() const override { return spec_.fields->Schema(); }
  std::vector<base::FieldDoc> ParamsDocs() const override { return spec_.fields->Docs(); }
  const nlohmann::json& population_extras() const override { return spec_.population_extras; }

  std::optional<DimensionRequirement> required_dimension(const AlgorithmConfig& config) const override {
    return spec_.required_dimension ? spec_.required_dimension(Of(config)) : std::nullopt;
  }
  int64_t LargestBatch(const AlgorithmConfig& config, int dimension) const override {
    return spec_.largest_batch ? spec_.largest_batch(Of(config), dimension) : 1;
  }
  std::optional<Error> CheckDimension(const AlgorithmConfig& config, int dimension) const override {
    return spec_.check_dimension ? spec_.check_dimension(Of(config), dimension) : std::nullopt;
  }
  std::optional<Exhaustion> exhaustion(const AlgorithmConfig& config) const override {
    return spec_.exhaustion ? spec_.exhaustion(Of(config)) : std::nullopt;
  }
  std::unique_ptr<Optimizer> Make(const AlgorithmConfig& config, int dimension, uint64_t seed,
                                  const Problem& problem) const override {
    return spec_.make(config, Of(config), dimension, seed, problem);
  }
  Result<std::unique_ptr<Optimizer>> Load(const AlgorithmConfig& config, int dimension, uint64_t seed,
                                          const Problem& problem, const nlohmann::json& saved,
                                          std::span<const EvaluationRecord> evaluations) const override {
    return spec_.load(config, Of(config), dimension, seed, problem, saved, evaluations);
  }

 private:
  static const P& Of(const AlgorithmConfig& config) { return config.Params<P>(); }

  AlgorithmSpec<P> spec_;
};

// The factory and loader of an Optimizer class T constructed as T(config, params, dimension, seed, problem)
// whose `Status LoadState(saved)` restores a Save() JSON (an invalid_state Error on a malformed one); it
// replays no evaluations.
template <class T, class P>
std::unique_ptr<Optimizer> MakeOf(const AlgorithmConfig& config, const P& params, int dimension,
                                  uint64_t seed, const Problem& problem) {
  return std::make_unique<T>(config, params, dimension, seed, problem);
}
template <class T, class P>
Result<std::unique_ptr<Optimizer>> LoadOf(const AlgorithmConfig& config, const P& params, int dimension,
                                          uint64_t seed, const Problem& problem, const nlohmann::json& saved,
                                          std::span<const EvaluationRecord> /*evaluations*/) {
  auto optimizer = std::make_unique<T>(config, params, dimension, seed, problem);
  if (Status loaded = optimizer->LoadState(saved); !loaded) return loaded.error();
  return std::unique_ptr<Optimizer>(std::move(optimizer));
}

// The checks algorithms share, as check_dimension parts: `count` x dimension genes held at once must
// stay within kMaxGenesInFlight (else an Error on `field`, e.g. "algorithm.population" saying
// "population x dimension exceeds ..."), and a dimension^2-sized matrix needs dimension <=
// kMaxMatrixDimension (else an Error on "dimension" naming the algorithm).
std::optional<Error> CheckGenesInFlight(int64_t count, int dimension, const char* field);
std::optional<Error> CheckMatrixDimension(const std::string& algorithm, int dimension);

}  // namespace internal
}  // namespace optim
