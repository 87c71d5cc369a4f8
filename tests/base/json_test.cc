// base::ParseJson and base::ParseMessagePack: the same documents as nlohmann's own parser up to
// kMaxJsonDepth levels, refused with a kTooDeep error past it (while parsing: a document nested 10^6
// levels is refused, not built), and syntax errors as values.
#include "base/json.h"

#include <gtest/gtest.h>

#include <cstdint>
#include <string>
#include <vector>

namespace base {
namespace {

// `depth` nested objects {"a": ... 1 ...}: depth 1 is {"a":1}.
std::string NestedObjects(size_t depth) {
  std::string text;
  for (size_t i = 0; i < depth; ++i) text += "{\"a\":";
  text += "1";
  text += std::string(depth, '}');
  return text;
}

// `depth` nested arrays [[...[1]...]].
std::string NestedArrays(size_t depth) { return std::string(depth, '[') + "1" + std::string(depth, ']'); }

TEST(JsonTest, ReadsWhatNlohmannReads) {
  for (const char* text :
       {"{}", "[]", "null", "true", "-0", "1e300", "18446744073709551615", "-9223372036854775808",
        "\"\\u00e9\\ud83d\\ude00\"", R"({"a": [1, 2.5, {"b": null}], "c": "x", "a": 3})", " \t\n[1]\n"}) {
    auto parsed = ParseJson(text);
    ASSERT_TRUE(parsed.ok()) << text << ": " << parsed.error().message;
    EXPECT_EQ(*parsed, nlohmann::json::parse(text)) << text;
  }
}

TEST(JsonTest, KeepsTheLastOfRepeatedKeysAsNlohmannDoes) {
  EXPECT_EQ(*ParseJson(R"({"a": 1, "a": {"b": 2}})"), nlohmann::json::parse(R"({"a": {"b": 2}})"));
}

TEST(JsonTest, ReadsTheDeepestAllowedDocument) {
  for (const std::string& text :
       {NestedObjects(kMaxJsonDepth), NestedArrays(kMaxJsonDepth), NestedObjects(kMaxJsonDepth - 1)}) {
    auto parsed = ParseJson(text);
    ASSERT_TRUE(parsed.ok()) << parsed.error().message;
    EXPECT_EQ(*parsed, nlohmann::json::parse(text));
  }
}

TEST(JsonTest, RefusesOneLevelMoreNamingTheDepth) {
  for (size_t depth : {kMaxJsonDepth + 1, size_t{1000}, size_t{100000}, size_t{1000000}}) {
    for (const std::string& text : {NestedObjects(depth), NestedArrays(depth)}) {
      auto parsed = ParseJson(text);
      ASSERT_FALSE(parsed.ok()) << depth;
      EXPECT_EQ(parsed.error().kind, JsonError::Kind::kTooDeep);
      EXPECT_EQ(parsed.error().message, "nests deeper than 64 levels of objects and arrays");
    }
  }
}

TEST(JsonTest, RefusesDepthInsideAnOtherwiseShallowDocument) {
  // Depth counts along one path: a wide document of depth 2 is fine, one deep branch is not.
  std::string wide = "[";
  for (int i = 0; i < 10000; ++i) wide += std::string(i ? "," : "") + "[1]";
  wide += "]";
  EXPECT_TRUE(ParseJson(wide).ok());
  const std::string deep = R"({"name": "x", "algorithm": )" + NestedObjects(kMaxJsonDepth) + "}";
  ASSERT_FALSE(ParseJson(deep).ok());
  EXPECT_EQ(ParseJson(deep).error().kind, JsonError::Kind::kTooDeep);
  // Depth past the bound is refused even when the text is broken further on.
  EXPECT_EQ(ParseJson(NestedArrays(kMaxJsonDepth + 1).substr(0, 70)).error().kind, JsonError::Kind::kTooDeep);
}

TEST(JsonTest, SyntaxErrorsAreValuesWithTheirOffset) {
  for (const char* text : {"", " ", "{", "[1,]", "{\"a\" 1}", "nul", "[1] x", "\"\xff\"", "{\"a\":1}}"}) {
    auto parsed = ParseJson(text);
    ASSERT_FALSE(parsed.ok()) << text;
    EXPECT_EQ(parsed.error().kind, JsonError::Kind::kSyntax) << text;
    EXPECT_TRUE(parsed.error().message.starts_with("is not valid JSON (at byte ")) << parsed.error().message;
  }
  // "[1,]": the parser stops at the "]" (byte 3, from 0).
  EXPECT_EQ(ParseJson("[1,]").error().offset, 3u);
}

TEST(JsonTest, MessagePackRoundTripsAndIsBoundedToo) {
  const nlohmann::json value = nlohmann::json::parse(R"({"a": [1, -2, 2.5, "x", null, true, {"b": []}]})");
  const std::vector<uint8_t> bytes = nlohmann::json::to_msgpack(value);
  auto parsed = ParseMessagePack(std::string_view(reinterpret_cast<const char*>(bytes.data()), bytes.size()));
  ASSERT_TRUE(parsed.ok()) << parsed.error().message;
  EXPECT_EQ(*parsed, value);

  // 0x91 is a MessagePack array of one element: n of them, then 1, nest n levels.
  for (size_t depth : {kMaxJsonDepth, kMaxJsonDepth + 1, size_t{1000000}}) {
    const std::string nested = std::string(depth, '\x91') + '\x01';
    auto read = ParseMessagePack(nested);
    EXPECT_EQ(read.ok(), depth <= kMaxJsonDepth) << depth;
    if (!read.ok()) {
      EXPECT_EQ(read.error().kind, JsonError::Kind::kTooDeep);
    }
  }
  // Truncated: an array of two elements with one.
  EXPECT_EQ(ParseMessagePack("\x92\x01").error().kind, JsonError::Kind::kSyntax);
}

}  // namespace
}  // namespace base
