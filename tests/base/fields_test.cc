// base::Fields: one declaration gives the parser (every error, field-named), the JSON with every field,
// the JSON Schema and the reference rows; the extensions (unsigned, arrays, optional and nullable
// blocks, shorthands, cross-field checks, embedded blocks).
#include "base/fields.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <limits>
#include <map>
#include <optional>
#include <string>
#include <vector>

#include "tests/base/record_schema.h"

namespace base {
namespace {

struct Inner {
  double x = 1.0;
  int64_t n = 2;
};

struct Outer {
  std::string name;
  uint64_t seed = 1;
  std::vector<int> picks;
  std::vector<uint64_t> seeds = {0};
  std::vector<double> genes;
  std::vector<Inner> items;
  Inner inner;
  std::optional<Inner> maybe;
  std::optional<double> level;
  double free = 0.0;
};

const Fields<Inner>& InnerFields() {
  static const auto* fields =
      &(*new Fields<Inner>("An inner block."))
           .Number("x", &Inner::x, 0.0, 10.0, "m", "a length")
           .Integer("n", &Inner::n, 0, 5, "", "a count")
           .Shorthand(
               [](const std::string& text, const std::string& path, FieldErrors& errors) {
                 Inner i;
                 if (text == "big") {
                   i.x = 10.0;
                 } else {
                   errors.Add(path, "unknown shorthand");
                 }
                 return i;
               },
               {{"type", "string"}, {"enum", {"big"}}})
           .Check([](const Inner& i, const std::string& prefix, FieldErrors& errors) {
             if (i.n > 0 && i.x > 9.0) errors.Add(FieldPath(prefix, "n"), "must be 0 when x > 9");
           });
  return *fields;
}

const Fields<Outer>& OuterFields() {
  constexpr double kAny = std::numeric_limits<double>::max();
  static const auto* fields =
      &(*new Fields<Outer>("An outer block."))
           .String("name", &Outer::name, 8, "a label")
           .Unsigned("seed", &Outer::seed, UINT64_MAX, "", "a seed")
           .IntegerArray("picks", &Outer::picks, 0, 23, 0, Fields<Outer>::kUnbounded, "", "indices")
           .IntegerArray("seeds", &Outer::seeds, 0, UINT64_MAX, 1, 3, "", "seeds")
           .NumberArray("genes", &Outer::genes, 0.0, 1.0, 2, 2, "", "two genes")
           .Nullable()
           .ObjectArray("items", &Outer::items, InnerFields(), 0, 2, "items")
           .Object("inner", &Outer::inner, InnerFields(), "inner")
           .Nullable()
           .OptionalObject("maybe", &Outer::maybe, InnerFields(), "maybe")
           .OptionalNumber("level", &Outer::level, -kAny, kAny, "m", "any level")
           .Number("free", &Outer::free, 0.0, kAny, "", "non-negative");
  return *fields;
}

std::vector<std::string> Paths(const FieldErrors& errors) {
  std::vector<std::string> paths;
  for (const FieldError& e : errors.list()) paths.push_back(e.field);
  return paths;
}

TEST(FieldsTest, ReadsEveryKindAndKeepsDefaults) {
  FieldErrors errors;
  const Outer o = OuterFields().Read({{"name", "a"},
                                      {"seed", UINT64_MAX},
                                      {"picks", {3, 3, 23}},
                                      {"seeds", {5, 6}},
                                      {"genes", {0.25, 1}},
                                      {"items", {{{"x", 2}}, "big"}},
                                      {"inner", nullptr},
                                      {"maybe", {{"n", 4}}},
                                      {"level", -1e300}},
                                     "", errors);
  ASSERT_TRUE(errors.empty()) << errors.front().field << ": " << errors.front().message;
  EXPECT_EQ(o.seed, UINT64_MAX);
  EXPECT_EQ(o.picks, (std::vector<int>{3, 3, 23}));
  EXPECT_EQ(o.seeds, (std::vector<uint64_t>{5, 6}));
  EXPECT_EQ(o.genes, (std::vector<double>{0.25, 1.0}));
  ASSERT_EQ(o.items.size(), 2u);
  EXPECT_EQ(o.items[0].x, 2.0);
  EXPECT_EQ(o.items[1].x, 10.0);  // the shorthand
  EXPECT_EQ(o.inner.x, 1.0);      // null: the default
  ASSERT_TRUE(o.maybe.has_value());
  EXPECT_EQ(o.maybe->n, 4);
  EXPECT_EQ(o.maybe->x, 1.0);
  EXPECT_EQ(*o.level, -1e300);

  FieldErrors none;
  const Outer defaults = OuterFields().Read(nlohmann::json::object(), "", none);
  EXPECT_TRUE(none.empty());
  EXPECT_EQ(defaults.seeds, (std::vector<uint64_t>{0}));
  EXPECT_FALSE(defaults.maybe.has_value());
}

TEST(FieldsTest, ReportsEveryBadFieldByItsPath) {
  FieldErrors errors;
  OuterFields().Read({{"name", "far too long"},
                      {"seed", -1},
                      {"picks", {1, 24, "x"}},
                      {"seeds", nlohmann::json::array()},
                      {"genes", {0.5, 2}},
                      {"items", {{{"x", 11}}, {{"y", 1}}}},
                      {"inner", "small"},
                      {"maybe", {{"x", 10}, {"n", 1}}},
                      {"free", -1},
                      {"typo", 1}},
                     "top", errors);
  EXPECT_EQ(Paths(errors),
            (std::vector<std::string>{"top.name", "top.seed", "top.picks[1]", "top.picks[2]", "top.seeds",
                                      "top.genes[1]", "top.items[0].x", "top.items[1].y", "top.inner",
                                      "top.maybe.n", "top.free", "top.typo"}));
  const auto message = [&](const std::string& field) {
    for (const FieldError& e : errors.list()) {
      if (e.field == field) return e.message;
    }
    return std::string();
  };
  EXPECT_EQ(message("top.seed"), "must be in [0, 18446744073709551615], got -1");
  EXPECT_EQ(message("top.picks[1]"), "must be in [0, 23], got 24");
  EXPECT_EQ(message("top.picks[2]"), "must be an integer");
  EXPECT_EQ(message("top.seeds"), "must be an array of 1 to 3 integers or decimal strings");
  EXPECT_EQ(message("top.genes[1]"), "must be in [0, 1], got 2");
  EXPECT_EQ(message("top.inner"), "unknown shorthand");
  EXPECT_EQ(message("top.maybe.n"), "must be 0 when x > 9");  // the cross-field check
  EXPECT_EQ(message("top.free"), "must be at least 0, got -1");
  EXPECT_EQ(message("top.typo").rfind("is not a known field; known: name, seed, picks", 0), 0u);
}

// A stored value is decoded (base::Limits::kStored): ranges, lengths and ranges of sizes are not judged
// (they were, under the limits of its time), types, exact sizes, unknown keys and cross checks are.
TEST(FieldsTest, AStoredValueIsDecodedWithoutItsLimits) {
  const auto sorted = [](const FieldErrors& errors) {
    std::vector<std::string> paths = Paths(errors);
    std::sort(paths.begin(), paths.end());
    return paths;
  };
  const nlohmann::json loose = {
      {"name", "a name longer than 8"},    {"seeds", {1, 2, 3, 4, 5}},         {"picks", {99}},
      {"items", {{{"x", 1.0}, {"n", 9}}}}, {"inner", {{"x", 50.0}, {"n", 0}}}, {"free", -1.0}};
  FieldErrors applied;
  (void)OuterFields().Read(loose, "", applied);
  EXPECT_EQ(sorted(applied),
            (std::vector<std::string>{"free", "inner.x", "items[0].n", "name", "picks[0]", "seeds"}));
  FieldErrors stored(100, Limits::kStored);
  const Outer decoded = OuterFields().Read(loose, "", stored);
  ASSERT_TRUE(stored.empty()) << stored.front().field << ": " << stored.front().message;
  EXPECT_EQ(decoded.name, "a name longer than 8");
  EXPECT_EQ(decoded.seeds.size(), 5u);
  EXPECT_EQ(decoded.picks, std::vector<int>{99});
  EXPECT_EQ(decoded.items.at(0).n, 9);
  EXPECT_EQ(decoded.inner.x, 50.0);
  EXPECT_EQ(decoded.free, -1.0);
  // What is not a limit still fails: a type, an exact size, an unknown key, a cross check.
  FieldErrors wrong(100, Limits::kStored);
  (void)OuterFields().Read(
      {{"seed", "one"}, {"genes", {0.5}}, {"extra", 1}, {"inner", {{"x", 9.5}, {"n", 1}}}}, "", wrong);
  EXPECT_EQ(sorted(wrong), (std::vector<std::string>{"extra", "genes", "inner.n", "seed"}));
}

TEST(FieldsTest, CrossFieldChecksRunOnlyOnBlocksThatReadCleanly) {
  FieldErrors errors;
  InnerFields().Read({{"x", 10}, {"n", 9}}, "inner", errors);
  ASSERT_EQ(errors.size(), 1u);
  EXPECT_EQ(errors.front().field, "inner.n");
  EXPECT_EQ(errors.front().message, "must be in [0, 5], got 9");
}

TEST(FieldsTest, ChecksThatNameTheirFieldsRunWhenOnlyOtherFieldsWereRefused) {
  struct Pair {
    int64_t low = 0, high = 10;
    std::string label;
  };
  const Fields<Pair> fields =
      Fields<Pair>("A pair.")
          .Integer("low", &Pair::low, 0, 100, "", "the low end")
          .Integer("high", &Pair::high, 0, 100, "", "the high end")
          .String("label", &Pair::label, 3, "a label")
          .Check({"low", "high"}, [](const Pair& p, const std::string& prefix, FieldErrors& errors) {
            if (p.low > p.high) errors.Add(FieldPath(prefix, "high"), "must be at least low");
          });
  const auto problems = [&](const nlohmann::json& j) {
    FieldErrors errors;
    fields.Read(j, "p", errors);
    std::vector<std::string> out;
    for (const FieldError& e : errors.list()) out.push_back(e.field + ": " + e.message);
    return out;
  };
  // Judged on the values given, also when another field was refused.
  EXPECT_EQ(problems({{"low", 20}, {"high", 30}, {"label", "toolong"}}),
            std::vector<std::string>{"p.label: must be at most 3 bytes"});
  EXPECT_EQ(problems({{"low", 20}, {"high", 5}, {"label", "toolong"}}),
            (std::vector<std::string>{"p.label: must be at most 3 bytes", "p.high: must be at least low"}));
  // Judged on a default for a field not given.
  EXPECT_EQ(problems({{"low", 20}}), std::vector<std::string>{"p.high: must be at least low"});
  // Skipped when a field it reads was refused: never judged on the default standing in for it.
  EXPECT_EQ(problems({{"low", 20}, {"high", -1}}),
            std::vector<std::string>{"p.high: must be in [0, 100], got -1"});
  EXPECT_EQ(problems({{"low", "x"}, {"high", 5}}), std::vector<std::string>{"p.low: must be an integer"});
}

TEST(FieldsTest, AtLeastOneOfRefusesAnEmptyBlockAndSaysSoInItsSchema) {
  const Fields<Inner> fields = Fields<Inner>("Either.")
                                   .Number("x", &Inner::x, 0.0, 10.0, "m", "a length")
                                   .Integer("n", &Inner::n, 0, 5, "", "a count")
                                   .AtLeastOneOf({"x", "n"});
  for (const nlohmann::json& given : {nlohmann::json{{"x", 2}}, nlohmann::json{{"n", 1}}}) {
    FieldErrors errors;
    fields.Read(given, "b", errors);
    EXPECT_TRUE(errors.empty()) << given;
  }
  FieldErrors errors;
  fields.Read(nlohmann::json::object(), "b", errors);
  ASSERT_EQ(errors.size(), 1u);
  EXPECT_EQ(errors.front().field, "b.x");
  EXPECT_EQ(errors.front().message, "is required, unless n is given");
  EXPECT_EQ(fields.Schema()["anyOf"], nlohmann::json::parse(R"([{"required": ["x"]}, {"required": ["n"]}])"));
}

// A declaration that names a field the block does not have is a programmer error: building the table
// aborts (BASE_DEMAND_MSG) with a message naming the field.
TEST(FieldsDeathTest, ADeclarationNamingAnUndeclaredFieldAborts) {
  EXPECT_DEATH(Fields<Inner>("").Integer("n", &Inner::n, 0, 5, "", "").Check({"m"}, nullptr),
               "Fields::Check: no field m");
  EXPECT_DEATH(Fields<Inner>("").Integer("n", &Inner::n, 0, 5, "", "").Check({}, nullptr),
               "Fields::Check: a check reads at least one field");
  EXPECT_DEATH(Fields<Inner>("").Number("x", &Inner::x, 0.0, 1.0, "", "").AtLeastOneOf({"y"}),
               "Fields::AtLeastOneOf: no field y");
  EXPECT_DEATH(Fields<Inner>("").Number("x", &Inner::x, 0.0, 1.0, "", "").Nullable(),
               "Fields::Nullable: field x has no empty value");
}

TEST(FieldsTest, IntegersOutsideInt64AreOutOfRangeNotNonIntegers) {
  FieldErrors errors;
  InnerFields().Read({{"n", UINT64_MAX}}, "", errors);
  ASSERT_EQ(errors.size(), 1u);
  EXPECT_EQ(errors.front().message, "must be in [0, 5], got 18446744073709551615");
}

TEST(FieldsTest, WriteEchoesEveryFieldAndReadsBack) {
  Outer o;
  o.maybe = Inner{3.0, 1};
  o.items = {Inner{}};
  o.genes = {0.5, 0.5};
  const nlohmann::json j = OuterFields().Write(o);
  EXPECT_EQ(j.size(), 10u);
  EXPECT_TRUE(j.at("level").is_null());
  EXPECT_EQ(j.at("maybe"), (nlohmann::json{{"x", 3.0}, {"n", 1}}));
  FieldErrors errors;
  const Outer again = OuterFields().Read(j, "", errors);
  EXPECT_TRUE(errors.empty());
  EXPECT_EQ(OuterFields().Write(again), j);
}

TEST(FieldsTest, EmbedDeclaresAnotherBlocksFieldsInline) {
  struct Wrapper {
    Inner inner;
    bool flag = false;
  };
  Fields<Wrapper> fields;
  fields.Embed(&Wrapper::inner, InnerFields()).Bool("flag", &Wrapper::flag, "a flag");
  EXPECT_EQ(fields.Names(), (std::vector<std::string>{"x", "n", "flag"}));
  FieldErrors errors;
  const Wrapper w = fields.Read({{"x", 3}, {"flag", true}}, "", errors);
  EXPECT_TRUE(errors.empty());
  EXPECT_EQ(w.inner.x, 3.0);
  EXPECT_TRUE(w.flag);
  fields.Read({{"x", 10}, {"n", 1}}, "", errors);  // Inner's check comes along
  ASSERT_EQ(errors.size(), 1u);
  EXPECT_EQ(errors.front().field, "n");
}

// Integers past 2^53 (seeds) also read as strings of decimal digits, exactly; nothing else does.
TEST(FieldsTest, SeedsReadAsDecimalStringsExactly) {
  EXPECT_EQ(DecimalUint64(nlohmann::json("18446744073709551615")), UINT64_MAX);
  EXPECT_EQ(DecimalUint64(nlohmann::json("9007199254740993")), 9007199254740993ULL);  // 2^53 + 1
  EXPECT_EQ(DecimalUint64(nlohmann::json(7)), 7u);
  for (const char* bad : {"", "-1", "+1", " 1", "1 ", "1.0", "0x10", "18446744073709551616", "1e3"})
    EXPECT_FALSE(DecimalUint64(nlohmann::json(bad)).has_value()) << bad;
  EXPECT_FALSE(DecimalUint64(nlohmann::json(-1)).has_value());
  EXPECT_FALSE(DecimalUint64(nlohmann::json(1.5)).has_value());
  FieldErrors errors;
  const Outer o = OuterFields().Read(
      nlohmann::json::parse(R"({"name": "x", "seed": "18446744073709551614", "seeds": ["3", 4]})"), "top",
      errors);
  EXPECT_TRUE(errors.empty()) << errors.list().front().field << ": " << errors.list().front().message;
  EXPECT_EQ(o.seed, UINT64_MAX - 1);
  EXPECT_EQ(o.seeds, (std::vector<uint64_t>{3, 4}));
  FieldErrors bad;
  (void)OuterFields().Read(nlohmann::json::parse(R"({"name": "x", "seed": "-1", "picks": ["3"]})"), "top",
                           bad);
  std::map<std::string, std::string> messages;
  for (const FieldError& e : bad.list()) messages[e.field] = e.message;
  EXPECT_EQ(messages["top.seed"], "must be an integer or a string of decimal digits, got \"-1\"");
  EXPECT_EQ(messages["top.picks[0]"], "must be an integer");  // a small range: no strings
}

TEST(FieldsTest, SchemaDescribesTypesBoundsDefaultsAndAlternatives) {
  const nlohmann::json s = OuterFields().Schema();
  EXPECT_EQ(s.at("additionalProperties"), false);
  const nlohmann::json& p = s.at("properties");
  // A 64-bit seed is an integer or a string of its decimal digits (past 2^53, what doubles hold exactly).
  EXPECT_EQ(p.at("seed").at("anyOf").at(0).at("maximum"), UINT64_MAX);
  EXPECT_EQ(p.at("seed").at("anyOf").at(1),
            (nlohmann::json{{"type", "string"}, {"pattern", "^[0-9]{1,20}$"}}));
  EXPECT_EQ(p.at("seeds").at("items").at("anyOf").at(0).at("type"), "integer");
  EXPECT_EQ(p.at("seeds").at("maxItems"), 3);
  EXPECT_EQ(p.at("seeds").at("default"), nlohmann::json::array({0}));
  EXPECT_FALSE(p.at("picks").contains("maxItems"));
  EXPECT_EQ(p.at("genes").at("type"), (nlohmann::json{"array", "null"}));
  EXPECT_FALSE(p.at("level").contains("minimum"));
  EXPECT_EQ(p.at("free").at("minimum"), 0.0);
  EXPECT_FALSE(p.at("free").contains("maximum"));
  // A block with a shorthand is one of its object form and the string; a nullable one also admits null.
  const nlohmann::json& inner = p.at("inner");
  ASSERT_TRUE(inner.contains("oneOf"));
  EXPECT_EQ(inner.at("oneOf").at(1), (nlohmann::json{{"type", "null"}}));
  EXPECT_EQ(inner.at("oneOf").at(0).at("oneOf").at(1).at("enum"), nlohmann::json::array({"big"}));
  EXPECT_EQ(inner.at("description"), "inner");
}

TEST(FieldsTest, SummariesAreInTheSchemaInTheirDeclaredOrder) {
  // Declared out of alphabetical order, as a JSON object's keys come out: the order is a list of its own.
  struct Block {
    double b = 0.0;
    double a = 0.0;
    double hidden = 0.0;
    double plain = 0.0;
  };
  Fields<Block> fields;
  fields.Number("b", &Block::b, 0.0, 1.0, "m", "first")
      .Summary("b {} m and {a}")
      .Number("a", &Block::a, 0.0, 1.0, "", "second")
      .Summary("a {}")
      .Number("hidden", &Block::hidden, 0.0, 1.0, "", "shown in no summary")
      .Summary("")
      .Number("plain", &Block::plain, 0.0, 1.0, "", "declares nothing");
  const nlohmann::json s = fields.Schema();
  EXPECT_EQ(s.at("properties").at("b").at("x-summary"), "b {} m and {a}");
  EXPECT_EQ(s.at("properties").at("a").at("x-summary"), "a {}");
  EXPECT_EQ(s.at("properties").at("hidden").at("x-summary"), "");
  EXPECT_FALSE(s.at("properties").at("plain").contains("x-summary"));
  EXPECT_EQ(s.at("x-summary-order"), (nlohmann::json{"b", "a"}));
  // A block without summaries says nothing of them; an embedded block brings its own along.
  EXPECT_FALSE(OuterFields().Schema().contains("x-summary-order"));
  struct Wrapper {
    Block block;
  };
  Fields<Wrapper> wrapper;
  wrapper.Embed(&Wrapper::block, fields);
  EXPECT_EQ(wrapper.Schema().at("properties"), s.at("properties"));
  EXPECT_EQ(wrapper.Schema().at("x-summary-order"), s.at("x-summary-order"));
}

TEST(FieldsTest, DocsExpandNestedBlocksAndArraysOfBlocks) {
  std::vector<std::string> names;
  for (const FieldDoc& row : OuterFields().Docs({}, "top")) names.push_back(row.name);
  EXPECT_NE(std::find(names.begin(), names.end(), "top.items[].x"), names.end());
  EXPECT_NE(std::find(names.begin(), names.end(), "top.maybe.n"), names.end());
  const std::string text = TextTable(OuterFields().Docs());
  EXPECT_NE(text.find("seeds"), std::string::npos);
  EXPECT_NE(text.find("1 to 3 items of [0, 18446744073709551615] (default [0])"), std::string::npos) << text;
  EXPECT_NE(text.find("genes"), std::string::npos);
  EXPECT_NE(text.find("2 items of [0, 1] or null"), std::string::npos) << text;
}

// A response record: what Write gives, its RecordSchema and its CSV come from one declaration.
struct Record {
  int64_t count = 0;
  double figure = 0.0;
  std::optional<double> level;
  std::string text;
  Inner inner;
  std::optional<Inner> maybe;
  std::vector<Inner> items;
};

const Fields<Record>& RecordFields() {
  constexpr double kAny = std::numeric_limits<double>::max();
  static const auto* fields =
      &(*new Fields<Record>("A record."))
           .Integer("count", &Record::count, 1, std::numeric_limits<int64_t>::max(), "", "a count from 1")
           .NumberOrNull("figure", &Record::figure, -kAny, kAny, "m", "a figure, null when undefined")
           .OptionalNumber("level", &Record::level, 0.0, 1.0, "", "a level, null when unset")
           .String("text", &Record::text, Fields<Record>::kUnbounded, "any text")
           .Object("inner", &Record::inner, InnerFields(), "a nested record")
           .OptionalObject("maybe", &Record::maybe, InnerFields(), "a nested record or null")
           .ObjectArray("items", &Record::items, InnerFields(), 0, Fields<Record>::kUnbounded, "records")
           .Nullable();
  return *fields;
}

TEST(FieldsTest, NumberOrNullWritesAFigureThatIsNotFiniteAsNullAndReadsNullAsNaN) {
  Record r;
  for (double undefined : {std::numeric_limits<double>::quiet_NaN(), std::numeric_limits<double>::infinity(),
                           -std::numeric_limits<double>::infinity()}) {
    r.figure = undefined;
    EXPECT_TRUE(RecordFields().Write(r).at("figure").is_null());
  }
  r.figure = 0.1;
  EXPECT_EQ(RecordFields().Write(r).at("figure"), 0.1);
  FieldErrors errors;
  const Record read = RecordFields().Read({{"figure", nullptr}}, "", errors);
  EXPECT_TRUE(errors.empty());
  EXPECT_TRUE(std::isnan(read.figure));
  RecordFields().Read({{"figure", "x"}}, "", errors);
  EXPECT_EQ(Paths(errors), (std::vector<std::string>{"figure"}));
  const nlohmann::json property = RecordFields().Schema().at("properties").at("figure");
  EXPECT_EQ(property.at("type"), (nlohmann::json{"number", "null"}));
  EXPECT_FALSE(property.contains("minimum"));
  EXPECT_EQ(RecordFields().Docs()[1].range, "or null");
}

TEST(FieldsTest, AnIntegerSideAtTheLimitOfInt64AndAStringOfAnyLengthAreUnbounded) {
  const nlohmann::json p = RecordFields().Schema().at("properties");
  EXPECT_EQ(p.at("count"),
            (nlohmann::json{
                {"type", "integer"}, {"minimum", 1}, {"default", 0}, {"description", "a count from 1"}}));
  EXPECT_EQ(p.at("text"), (nlohmann::json{{"type", "string"}, {"default", ""}, {"description", "any text"}}));
  EXPECT_EQ(RecordFields().Docs()[0].range, "at least 1");
  EXPECT_EQ(RecordFields().Docs()[3].range, "");
  Fields<Inner> any;
  any.Integer("n", &Inner::n, std::numeric_limits<int64_t>::min(), std::numeric_limits<int64_t>::max(), "",
              "any integer");
  EXPECT_EQ(any.Schema().at("properties").at("n").at("type"), "integer");
  EXPECT_FALSE(any.Schema().at("properties").at("n").contains("maximum"));
  EXPECT_EQ(any.Docs()[0].range, "");
  // A bounded side is still judged.
  FieldErrors errors;
  RecordFields().Read({{"count", 0}}, "", errors);
  EXPECT_EQ(Paths(errors), (std::vector<std::string>{"count"}));
}

TEST(FieldsTest, ARecordsWriteHasExactlyTheKeysOfItsRecordSchemaAndConforms) {
  const nlohmann::json schema = RecordFields().RecordSchema();
  EXPECT_EQ(schema.at("description"), "A record.");
  EXPECT_EQ(schema.at("additionalProperties"), false);
  EXPECT_EQ(schema.at("required"), nlohmann::json(RecordFields().Names()));
  // No property has a default, nested records included, and every nested record requires its fields.
  for (const auto& [name, property] : schema.at("properties").items())
    EXPECT_FALSE(property.contains("default")) << name;
  const nlohmann::json inner = InnerFields().RecordSchema();
  EXPECT_EQ(inner.at("required"), (nlohmann::json{"x", "n"}));
  EXPECT_FALSE(inner.contains("oneOf"));  // the shorthand is for requests
  EXPECT_EQ(schema.at("properties").at("inner").at("required"), inner.at("required"));
  EXPECT_EQ(schema.at("properties").at("maybe").at("type"), (nlohmann::json{"object", "null"}));
  EXPECT_EQ(schema.at("properties").at("maybe").at("required"), inner.at("required"));
  EXPECT_EQ(schema.at("properties").at("items").at("type"), (nlohmann::json{"array", "null"}));
  EXPECT_EQ(schema.at("properties").at("items").at("items").at("required"), inner.at("required"));
  EXPECT_FALSE(schema.at("properties").at("items").at("items").at("properties").at("x").contains("default"));

  // Unset and undefined values (null), then set ones: each Write has the schema's keys and conforms.
  Record r;
  r.count = 3;
  r.figure = std::numeric_limits<double>::quiet_NaN();
  for (int pass = 0; pass < 2; ++pass) {
    SCOPED_TRACE(pass);
    const nlohmann::json j = RecordFields().Write(r);
    EXPECT_EQ(testing::Keys(j), testing::Keys(schema.at("properties")));
    EXPECT_EQ(testing::SchemaMismatches(schema, j), std::vector<std::string>{});
    r.figure = -2.5;
    r.level = 0.5;
    r.text = std::string(300, 'x');
    r.maybe = Inner{};
    r.items = {Inner{}, Inner{}};
  }
  // The check sees a mismatch (so that its silence above means something).
  nlohmann::json bad = RecordFields().Write(r);
  bad["count"] = 0;
  bad["extra"] = 1;
  EXPECT_EQ(testing::SchemaMismatches(schema, bad).size(), 2u);
}

// A record with a member only some records have: absent (not null) while unset.
struct Sometimes {
  int64_t count = 0;
  std::optional<Inner> extra;
};

const Fields<Sometimes>& SometimesFields() {
  static const auto* fields =
      &(*new Fields<Sometimes>("A record that may lack extra."))
           .Integer("count", &Sometimes::count, 0, 10, "", "a count")
           .OmittableObject("extra", &Sometimes::extra, InnerFields(), "a nested record, absent when unset");
  return *fields;
}

TEST(FieldsTest, AnOmittableObjectIsAbsentWhileUnsetAndNotRequired) {
  const nlohmann::json schema = SometimesFields().RecordSchema();
  EXPECT_EQ(schema.at("required"), (nlohmann::json{"count"}));
  // Its record schema is the nested record's, not nullable, and the request schema gives no default.
  EXPECT_EQ(schema.at("properties").at("extra").at("type"), "object");
  EXPECT_EQ(schema.at("properties").at("extra").at("required"), InnerFields().RecordSchema().at("required"));
  EXPECT_EQ(schema.at("properties").at("extra").at("description"), "a nested record, absent when unset");
  EXPECT_FALSE(SometimesFields().Schema().at("properties").at("extra").contains("default"));
  EXPECT_FALSE(SometimesFields().Schema().contains("required"));
  EXPECT_EQ(SometimesFields().Docs()[1].range, "or absent");

  Sometimes value;
  value.count = 2;
  const nlohmann::json without = SometimesFields().Write(value);
  EXPECT_EQ(without, (nlohmann::json{{"count", 2}}));
  EXPECT_EQ(testing::SchemaMismatches(schema, without), std::vector<std::string>{});
  value.extra = Inner{};
  value.extra->n = 3;
  const nlohmann::json with = SometimesFields().Write(value);
  EXPECT_EQ(testing::Keys(with), (std::vector<std::string>{"count", "extra"}));
  EXPECT_EQ(with.at("extra"), InnerFields().Write(*value.extra));
  EXPECT_EQ(testing::SchemaMismatches(schema, with), std::vector<std::string>{});
  // Null is never written, so the record's schema refuses it.
  nlohmann::json null_extra = without;
  null_extra["extra"] = nullptr;
  EXPECT_EQ(testing::SchemaMismatches(schema, null_extra).size(), 1u);
  // An unset member is an empty CSV field.
  std::string row;
  SometimesFields().AppendCsvRow(Sometimes{}, row);
  EXPECT_EQ(row, "0,\n");

  // Reads: absent is unset, a block reads over M{}, null is refused; and so through an Embed.
  FieldErrors errors;
  EXPECT_FALSE(SometimesFields().Read({{"count", 1}}, "", errors).extra.has_value());
  EXPECT_EQ(SometimesFields().Read(with, "", errors).extra->n, 3);
  EXPECT_TRUE(errors.empty());
  SometimesFields().Read(null_extra, "s", errors);
  EXPECT_EQ(Paths(errors), (std::vector<std::string>{"s.extra"}));
  struct Outer2 {
    Sometimes inner;
  };
  Fields<Outer2> embedding;
  embedding.Embed(&Outer2::inner, SometimesFields());
  EXPECT_EQ(embedding.Write(Outer2{}), (nlohmann::json{{"count", 0}}));
  EXPECT_EQ(embedding.RecordSchema().at("required"), (nlohmann::json{"count"}));
}

TEST(FieldsTest, ARecordsCsvRowIsItsWriteInDeclaredOrder) {
  Fields<Record> fields("A flat record.");
  fields.Integer("count", &Record::count, 0, 10, "", "a count")
      .NumberOrNull("figure", &Record::figure, -1e9, 1e9, "", "a figure")
      .OptionalNumber("level", &Record::level, 0.0, 1.0, "", "a level")
      .String("text", &Record::text, Fields<Record>::kUnbounded, "text");
  EXPECT_EQ(fields.CsvHeader(), "count,figure,level,text\n");
  std::string csv;
  Record r;
  r.count = 3;
  r.figure = 0.1 + 0.2;
  r.text = "a, \"b\"";
  fields.AppendCsvRow(r, csv);
  r.figure = std::numeric_limits<double>::quiet_NaN();
  r.level = 1e-7;
  r.text.clear();
  fields.AppendCsvRow(r, csv);
  // Integers as integers, numbers in the shortest exact text, null (not finite, unset) an empty field,
  // text quoted when it must be (base/wire.h).
  EXPECT_EQ(csv, "3,0.30000000000000004,,\"a, \"\"b\"\"\"\n3,,1e-07,\n");
}

TEST(FieldsTest, OptionalStringReadsAndWritesNullAsUnset) {
  struct Note {
    std::optional<std::string> text;
  };
  Fields<Note> fields;
  fields.OptionalString("text", &Note::text, 4, "a short note");
  EXPECT_TRUE(fields.Write(Note{}).at("text").is_null());
  EXPECT_EQ(fields.Write(Note{"abc"}).at("text"), "abc");
  FieldErrors errors;
  EXPECT_EQ(fields.Read({{"text", "ab"}}, "", errors).text, "ab");
  EXPECT_FALSE(fields.Read({{"text", nullptr}}, "", errors, Note{"x"}).text.has_value());
  EXPECT_TRUE(errors.empty());
  fields.Read({{"text", "abcde"}}, "", errors);
  fields.Read({{"text", 1}}, "", errors);
  ASSERT_EQ(errors.size(), 2u);
  EXPECT_EQ(errors.list()[0].message, "must be at most 4 bytes");
  EXPECT_EQ(errors.list()[1].message, "must be a string or null");
  EXPECT_EQ(
      fields.RecordSchema().at("properties").at("text"),
      (nlohmann::json{{"type", {"string", "null"}}, {"maxLength", 4}, {"description", "a short note"}}));
  EXPECT_EQ(fields.Docs()[0].range, "at most 4 bytes or null");
  Fields<Note> any;
  any.OptionalString("text", &Note::text, Fields<Note>::kUnbounded, "any note");
  EXPECT_FALSE(any.RecordSchema().at("properties").at("text").contains("maxLength"));
}

}  // namespace
}  // namespace base
