// Tests every row of the algorithm registry the same way, so that a new row is tested by being listed:
// its defaults parse, its echo round-trips field by field, its schema and docs have every field, and its
// factory and loader make optimisers whose Save/Load round trip continues bit for bit. Also the registry's
// lookups, the schema of the whole block, and the generated reference tables of docs/algorithms.md.
#include "optim/registry.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <fstream>
#include <set>
#include <sstream>

#include "tests/optim/test_objectives.h"

namespace optim {
namespace {

using nlohmann::json;

// The genome size a row's default configuration accepts: the one it requires, else a small one (fast).
int DimensionFor(const Algorithm& row, const AlgorithmConfig& config) {
  const auto required = row.required_dimension(config);
  return required ? required->genes : 6;
}

// Candidate non-default values of one field, from its schema: each end of its range and a value inside,
// the other boolean, every enum value.
std::vector<json> CandidateValues(const json& property) {
  std::vector<json> values;
  if (property.contains("enum")) {
    for (const auto& value : property["enum"]) values.push_back(value);
  } else if (property["type"] == "boolean") {
    values = {true, false};
  } else if (property["type"] == "integer") {
    const int64_t lo = property["minimum"], hi = property["maximum"];
    values = {lo, lo + 1, lo + 2, hi};
  } else if (property["type"] == "number" && property.contains("exclusiveMinimum")) {
    const double lo = property["exclusiveMinimum"], hi = property["maximum"];
    values = {(lo + hi) / 2, hi};  // the lower end itself is refused
  } else if (property["type"] == "number") {
    const double lo = property["minimum"], hi = property["maximum"];
    values = {lo, (lo + hi) / 2, hi};
  }
  return values;
}

TEST(RegistryTest, NamesAreUniqueAndFound) {
  std::set<std::string> names;
  for (const Algorithm* row : Algorithms()) {
    EXPECT_TRUE(names.insert(row->name()).second) << row->name();
    EXPECT_EQ(FindAlgorithm(row->name()), row);
    EXPECT_FALSE(row->summary().empty()) << row->name();
  }
  EXPECT_EQ(AlgorithmNames().size(), Algorithms().size());
  EXPECT_EQ(FindAlgorithm("simulated_annealing"), nullptr);
  // DESIGN.md §8's algorithms, in the order names are listed.
  EXPECT_EQ(AlgorithmNames(), (std::vector<std::string>{"random", "centralized", "ccea", "handcoded",
                                                        "wave_grid", "nlopt", "cmaes"}));
}

TEST(RegistryTest, AFormerMeaningNamesTheAlgorithmThatHasItsKeysNow) {
  // A request with a key of the old meaning is refused with a message naming the algorithm that takes it;
  // a stored block with it is read as that algorithm, which must accept the key.
  for (const Algorithm* row : Algorithms()) {
    const auto& former = row->former_meaning();
    if (!former) continue;
    const Algorithm* now = FindAlgorithm(former->now_named);
    ASSERT_NE(now, nullptr) << row->name();
    EXPECT_NE(former->message.find("\"" + former->now_named + "\""), std::string::npos) << row->name();
    const std::vector<std::string> own = row->ParamNames(), theirs = now->ParamNames();
    for (const std::string& key : former->keys) {
      EXPECT_EQ(std::find(own.begin(), own.end(), key), own.end()) << row->name() << "." << key;
      EXPECT_NE(std::find(theirs.begin(), theirs.end(), key), theirs.end()) << now->name() << "." << key;
    }
  }
  EXPECT_EQ(FindAlgorithm("handcoded")->former_meaning()->now_named, "wave_grid");
}

TEST(RegistryTest, UnknownNameListsTheRegisteredNames) {
  for (const json& block : {json{{"name", "simulated_annealing"}}, json::object(), json{{"name", 3}}}) {
    auto config = AlgorithmFromJson(block);
    ASSERT_FALSE(config.ok()) << block;
    EXPECT_EQ(config.error().field, "algorithm.name");
    for (const auto& name : AlgorithmNames()) EXPECT_NE(config.error().message.find(name), std::string::npos);
  }
}

TEST(RegistryTest, EveryRowParsesItsDefaultsAndEchoesEveryField) {
  for (const Algorithm* row : Algorithms()) {
    SCOPED_TRACE(row->name());
    auto parsed = AlgorithmFromJson({{"name", row->name()}});
    ASSERT_TRUE(parsed.ok()) << parsed.error().field << ": " << parsed.error().message;
    const json echo = ToJson(*parsed);
    EXPECT_EQ(echo, ToJson(row->Defaults()));
    // The echo has exactly the shared fields and the row's own.
    std::set<std::string> keys;
    for (const auto& [key, value] : echo.items()) keys.insert(key);
    std::set<std::string> declared = {"name", "reeval"};
    for (const auto& name : row->ParamNames()) EXPECT_TRUE(declared.insert(name).second) << name;
    EXPECT_EQ(keys, declared);
    // Read(Write(x)) gives x back.
    auto again = AlgorithmFromJson(echo);
    ASSERT_TRUE(again.ok()) << again.error().field << ": " << again.error().message;
    EXPECT_EQ(ToJson(*again), echo);
  }
}

TEST(RegistryTest, EveryFieldRoundTripsEveryValueItAccepts) {
  // Each field on its own (over the defaults), set to each candidate value its schema allows: when the
  // parse accepts it (cross-field bounds may refuse some), the echo gives it back unchanged.
  for (const Algorithm* row : Algorithms()) {
    SCOPED_TRACE(row->name());
    const json schema = row->Schema();
    int changed = 0;
    for (const auto& [key, property] : schema["properties"].items()) {
      if (key == "name") continue;
      for (const json& value : CandidateValues(property)) {
        json block = {{"name", row->name()}, {key, value}};
        auto config = AlgorithmFromJson(block);
        if (!config.ok()) continue;
        EXPECT_EQ(ToJson(*config)[key], value) << key;
        changed += value != property["default"];
      }
    }
    EXPECT_GT(changed, 0);
  }
}

TEST(RegistryTest, SchemaAndDocsHaveEveryFieldWithItsDefault) {
  for (const Algorithm* row : Algorithms()) {
    SCOPED_TRACE(row->name());
    const json schema = row->Schema();
    const json defaults = ToJson(row->Defaults());
    EXPECT_EQ(schema["type"], "object");
    EXPECT_EQ(schema["additionalProperties"], false);
    EXPECT_EQ(schema["required"], json({"name"}));
    EXPECT_EQ(schema["properties"]["name"]["enum"], json({row->name()}));
    EXPECT_EQ(schema["properties"].size(), defaults.size());
    const std::vector<base::FieldDoc> docs = row->Docs();
    EXPECT_EQ(docs.size(), defaults.size());
    for (const base::FieldDoc& doc : docs) {
      ASSERT_TRUE(defaults.contains(doc.name)) << doc.name;
      ASSERT_TRUE(schema["properties"].contains(doc.name)) << doc.name;
      EXPECT_FALSE(doc.doc.empty()) << doc.name;
      EXPECT_FALSE(schema["properties"][doc.name]["description"].get<std::string>().empty()) << doc.name;
      if (doc.name == "name") continue;  // required: no default
      EXPECT_EQ(doc.default_value, defaults[doc.name]) << doc.name;
      EXPECT_EQ(schema["properties"][doc.name]["default"], defaults[doc.name]) << doc.name;
    }
  }
}

TEST(RegistryTest, FactoryAndLoaderRoundTripAFreshAndAToldOptimizer) {
  ThreadPool pool(2);
  for (const Algorithm* row : Algorithms()) {
    SCOPED_TRACE(row->name());
    const AlgorithmConfig config = row->Defaults();
    const int dimension = DimensionFor(*row, config);
    auto made = MakeOptimizer(config, dimension, 11);
    ASSERT_TRUE(made.ok()) << made.error().field << ": " << made.error().message;
    std::unique_ptr<Optimizer> optimizer = std::move(made).value();
    std::vector<EvaluationRecord> evaluations;  // what an optimiser that replays_evaluations() gets back
    for (int generation = 0; generation < 2; ++generation) {
      // Fresh, then after one generation: the saved state loads into an optimiser that saves the same
      // state and asks the same batch.
      const json saved = optimizer->Save();
      auto loaded = Load(json::parse(saved.dump()), evaluations);
      ASSERT_TRUE(loaded.ok()) << loaded.error().field << ": " << loaded.error().message;
      EXPECT_EQ((*loaded)->Save(), saved);
      EXPECT_EQ((*loaded)->Ask(), optimizer->Ask());
      EXPECT_EQ((*loaded)->config().name, row->name());
      if (optimizer->exhausted()) break;  // handcoded: its one candidate told
      // One generation on the sphere.
      const Budget budget{generation + 1, std::nullopt};
      testing::RunToBudget(*optimizer, pool, testing::ShiftedSphere, 11, budget, &evaluations);
      ASSERT_EQ(optimizer->generation(), generation + 1);
    }
  }
}

TEST(RegistryTest, TraitsDescribeWhatTheOptimizersDo) {
  ThreadPool pool(2);
  for (const Algorithm* row : Algorithms()) {
    SCOPED_TRACE(row->name());
    const AlgorithmConfig config = row->Defaults();
    const int dimension = DimensionFor(*row, config);
    auto a = MakeOptimizer(config, dimension, 1);
    auto b = MakeOptimizer(config, dimension, 2);
    ASSERT_TRUE(a.ok() && b.ok());
    // per_point: one point per Ask, its position in the generation's block is batch_offset().
    const std::vector<Genome> batch = (*a)->Ask();
    if (row->traits().per_point) {
      EXPECT_EQ(batch.size(), 1u);
      testing::RunToBudget(**a, pool, testing::ShiftedSphere, 1, Budget{1, std::nullopt});
      EXPECT_EQ((*a)->batch_offset(), 0);
      EXPECT_EQ((*a)->candidates(), ToJson(config)["samples"].get<int64_t>());
    } else {
      // A whole generation at once: its largest batch (handcoded: its one candidate).
      EXPECT_EQ(static_cast<int64_t>(batch.size()), row->LargestBatch(config, dimension));
      EXPECT_EQ((*a)->batch_offset(), 0);
    }
    // exhaustive: the seed changes nothing, and the run ends by itself before a large budget.
    if (row->traits().exhaustive) {
      EXPECT_EQ((*b)->Ask(), batch);
      testing::RunToBudget(**b, pool, testing::ShiftedSphere, 2, Budget{kMaxGenerations, std::nullopt});
      EXPECT_TRUE((*b)->exhausted());
      EXPECT_LT((*b)->generation(), kMaxGenerations);
    } else {
      EXPECT_NE((*b)->Ask(), batch);
    }
    // reduced_genome: the configuration fixes the (small) reduced genome.
    if (row->traits().reduced_genome) {
      ASSERT_TRUE(row->required_dimension(config).has_value());
      EXPECT_LT(row->required_dimension(config)->genes, 96);
    }
  }
}

TEST(RegistryTest, LargestBatchIsTheLargerOfSamplesAndPopulation) {
  // docs/jobs.md: a job's episodes are bounded by generations x max(samples, population) x repeats; a
  // population of 0 (cmaes) is Hansen's default lambda = 4 + floor(3 ln d) for d genes.
  for (int dimension : {2, 96}) {
    const int64_t lambda = 4 + static_cast<int64_t>(std::floor(3.0 * std::log(dimension)));  // 6, 17
    for (const Algorithm* row : Algorithms()) {
      const json echo = ToJson(row->Defaults());
      int64_t expected = 1;
      for (const char* key : {"samples", "population"}) {
        if (echo.contains(key)) expected = std::max(expected, echo[key].get<int64_t>());
      }
      if (echo.contains("population") && echo["population"] == 0) expected = std::max(expected, lambda);
      EXPECT_EQ(row->LargestBatch(row->Defaults(), dimension), expected) << row->name() << " " << dimension;
    }
  }
}

TEST(RegistryTest, AlgorithmSchemaIsAOneOfOverTheRows) {
  const json schema = AlgorithmSchema();
  ASSERT_EQ(schema["oneOf"].size(), Algorithms().size());
  EXPECT_EQ(schema["discriminator"]["propertyName"], "name");
  for (size_t i = 0; i < Algorithms().size(); ++i) EXPECT_EQ(schema["oneOf"][i], Algorithms()[i]->Schema());
  const json by_ref = AlgorithmSchema("#/components/schemas/");
  ASSERT_EQ(by_ref["oneOf"].size(), Algorithms().size());
  EXPECT_EQ(by_ref["oneOf"][2]["$ref"], "#/components/schemas/Algorithm_ccea");
  EXPECT_EQ(by_ref["discriminator"]["mapping"]["ccea"], "#/components/schemas/Algorithm_ccea");
}

// ---- docs/algorithms.md ---------------------------------------------------------------------------

std::string ReadText(const std::string& path) {
  std::ifstream in(path);
  std::stringstream text;
  text << in.rdbuf();
  return text.str();
}

// `text` with its reference section (kReferenceBegin to kReferenceEnd) replaced by the one generated
// now, or with it appended when there is none.
std::string Regenerated(const std::string& text) {
  const std::string generated = AlgorithmReferenceMarkdown();
  const size_t begin = text.find(kReferenceBegin);
  const size_t end = text.find(kReferenceEnd);
  if (begin == std::string::npos || end == std::string::npos || end < begin) return text + "\n" + generated;
  const size_t after = text.find('\n', end);
  return text.substr(0, begin) + generated + (after == std::string::npos ? "" : text.substr(after + 1));
}

TEST(RegistryDocsTest, DocsAlgorithmsMdHoldsTheGeneratedTables) {
  // The reference section of docs/algorithms.md is AlgorithmReferenceMarkdown() verbatim, once. To update it
  // after changing a declaration: TENSEGRITY_UPDATE_DOCS=1 build/release/tests/optim/optim_registry_test.
  const std::string path = std::string(TENSEGRITY_SOURCE_DIR) + "/docs/algorithms.md";
  const std::string text = ReadText(path);
  ASSERT_FALSE(text.empty()) << path;
  if (std::getenv("TENSEGRITY_UPDATE_DOCS") != nullptr) {
    std::ofstream(path) << Regenerated(text);
    GTEST_SKIP() << "rewrote " << path;
  }
  EXPECT_EQ(text, Regenerated(text))
      << "docs/algorithms.md is out of date; regenerate it with "
         "TENSEGRITY_UPDATE_DOCS=1 build/release/tests/optim/optim_registry_test";
  EXPECT_EQ(text.find(kReferenceBegin), text.rfind(kReferenceBegin));
  for (const Algorithm* row : Algorithms()) {
    EXPECT_NE(text.find(MarkedTable(row->name(), row->ParamsDocs())), std::string::npos) << row->name();
  }
}

TEST(RegistryDocsTest, MarkedTablesListEveryField) {
  const std::string markdown = AlgorithmReferenceMarkdown();
  for (const Algorithm* row : Algorithms()) {
    EXPECT_NE(markdown.find("<!-- fields:" + row->name() + " -->"), std::string::npos);
    for (const auto& name : row->ParamNames())
      EXPECT_NE(markdown.find("| `" + name + "` |"), std::string::npos);
  }
  for (const char* shared : {"name", "reeval"}) {
    EXPECT_NE(markdown.find("| `" + std::string(shared) + "` |"), std::string::npos);
  }
}

}  // namespace
}  // namespace optim
