// Seeds as strings in replies (server/seeds.h): which values are seeds, and the schemas that say so.
#include "server/seeds.h"

#include <gtest/gtest.h>

#include <cstdint>
#include <nlohmann/json.hpp>
#include <set>
#include <string>

#include "base/fields.h"
#include "base/seeds.h"
#include "server/events.h"
#include "server/openapi.h"
#include "server/routes.h"

namespace server {
namespace {

using nlohmann::json;

TEST(SeedsTest, EverySeedBecomesItsDecimalDigitsAndNothingElseChanges) {
  json reply = {
      {"id", "7"},
      {"spec", {{"seed", UINT64_MAX}, {"generations", 5}, {"user_attrs", {{"seed", 3}, {"seeds", {1, 2}}}}}},
      {"policy", {{"evaluation_seed", uint64_t{9007199254740993}}, {"reevaluation", {{"seeds", 10}}}}},
      {"test", {{"seeds", 10}, {"episode_seeds", {uint64_t{1} << 63, 5}}, {"mean_m", 1.5}}},
      {"condition", {{"obstacles", {{"layout_seed", 42}}}}},
      {"seeds", {json::array({0, 1})}},  // an array of arrays: only its own integer elements are seeds
      {"runs", {{{"seed", 12}, {"run", 0}}, {{"seed", nullptr}, {"run", 1}}}},
  };
  base::WriteSeedsAsStrings(reply);
  EXPECT_EQ(reply["spec"]["seed"], "18446744073709551615");
  EXPECT_EQ(reply["spec"]["generations"], 5);
  EXPECT_EQ(reply["spec"]["user_attrs"], (json{{"seed", 3}, {"seeds", {1, 2}}})) << "the user's own keys";
  EXPECT_EQ(reply["policy"]["evaluation_seed"], "9007199254740993");
  EXPECT_EQ(reply["policy"]["reevaluation"]["seeds"], 10) << "a count of seeds is not a seed";
  EXPECT_EQ(reply["test"]["seeds"], 10);
  EXPECT_EQ(reply["test"]["episode_seeds"], (json{"9223372036854775808", "5"}));
  EXPECT_EQ(reply["test"]["mean_m"], 1.5);
  EXPECT_EQ(reply["condition"]["obstacles"]["layout_seed"], "42");
  EXPECT_EQ(reply["seeds"], (json{json::array({0, 1})}));
  EXPECT_EQ(reply["runs"][0]["seed"], "12");
  EXPECT_EQ(reply["runs"][0]["run"], 0);
  EXPECT_TRUE(reply["runs"][1]["seed"].is_null());
  EXPECT_EQ(reply["id"], "7");

  // Each string reads back, exactly, as the seed it spells (what a request's seed field takes).
  EXPECT_EQ(base::DecimalUint64(reply["spec"]["seed"]), UINT64_MAX);
  EXPECT_EQ(base::DecimalUint64(reply["policy"]["evaluation_seed"]), 9007199254740993u);
}

TEST(SeedsTest, TextsAreRewrittenOnlyWhenTheyAreJson) {
  EXPECT_EQ(SeedsAsStringsText(R"({"seed":18446744073709551615,"x":[1]})"),
            R"({"seed":"18446744073709551615","x":[1]})");
  EXPECT_EQ(SeedsAsStringsText("not json {"), "not json {");
  // An event's data, as the event stream writes it with ?seeds=string.
  EXPECT_EQ(SseBlock("job", SeedsAsStringsText(R"({"id":"3","spec":{"seed":9007199254740993}})")),
            SseBlock("job", R"({"id":"3","spec":{"seed":"9007199254740993"}})"));
}

TEST(SeedsTest, TheParameterIsIntegerOrString) {
  HttpRequest request;
  EXPECT_FALSE(*SeedsAsStrings(request));
  request.query.emplace("seeds", "string");
  EXPECT_TRUE(*SeedsAsStrings(request));
  request.query.clear();
  request.query.emplace("seeds", "integer");
  EXPECT_FALSE(*SeedsAsStrings(request));
  request.query.clear();
  request.query.emplace("seeds", "str");
  auto bad = SeedsAsStrings(request);
  ASSERT_FALSE(bad.ok());
  EXPECT_EQ(bad.error().errors.at(0).field, "seeds");
}

TEST(SeedsTest, TheRoutesWhoseRepliesHoldSeedsTakeItAndTheirSchemasSaySeedsMayBeStrings) {
  std::set<std::string> taking;
  for (const Route& route : RouteTable()) {
    if (std::ranges::any_of(route.query, [](const Param& p) { return p.name == std::string("seeds"); }))
      taking.insert(route.operation_id);
  }
  for (const char* id :
       {"createJob", "listJobs", "getJob", "getJobBest", "pauseJob", "extendJob", "listPolicies", "getPolicy",
        "importPolicy", "evaluatePolicy", "testPolicy", "createExperiment", "getExperiment", "streamEvents"})
    EXPECT_TRUE(taking.contains(id)) << id;
  for (const char* id :
       {"getHealth", "getMetrics", "getOpenApi", "getJobHistory", "getJobEvents", "getDocs", "getDashboard",
        "backupDatabase", "deleteJob", "getPolicyTrajectory", "listExperiments"})
    EXPECT_FALSE(taking.contains(id)) << id << ": its reply holds no seed";
  const json document = OpenApiDocument(RouteTable(), {});
  const json& schemas = document["components"]["schemas"];
  // A seed in a reply's schema: an integer or its digits.
  const auto is_widened = [](const json& schema) {
    return schema.contains("anyOf") && schema["anyOf"].size() == 2 &&
           schema["anyOf"][1]["pattern"] == base::kDecimalStringPattern;
  };
  const auto is_integer = [](const json& schema) {
    const json type = schema.value("type", json());
    return type == "integer" || (type.is_array() && std::ranges::find(type, json("integer")) != type.end());
  };
  EXPECT_TRUE(is_widened(schemas["Policy"]["properties"]["evaluation_seed"]));
  EXPECT_EQ(schemas["Policy"]["properties"]["evaluation_seed"]["anyOf"][0]["type"], (json{"integer", "null"}))
      << "a nullable seed stays nullable";
  EXPECT_TRUE(is_widened(schemas["JobSpec"]["properties"]["seed"]));
  // Counts of seeds stay integers.
  EXPECT_EQ(schemas["PolicyTestRequest"]["properties"]["seeds"]["type"], "integer");
  // Nothing integer is left under a seed's name anywhere in the document's schemas.
  std::vector<const json*> stack = {&schemas};
  int seen = 0;
  while (!stack.empty()) {
    const json& node = *stack.back();
    stack.pop_back();
    if (node.is_object() && node.contains("properties") && node["properties"].is_object()) {
      for (const auto& [key, property] : node["properties"].items()) {
        if (key == "seed" || key == "evaluation_seed" || key == "layout_seed") {
          EXPECT_FALSE(is_integer(property)) << key << ": " << property.dump();
          ++seen;
        }
        if ((key == "seeds" || key == "episode_seeds") && property.contains("items")) {
          EXPECT_FALSE(is_integer(property["items"])) << key << ": " << property.dump();
          ++seen;
        }
      }
    }
    if (node.is_structured()) {
      for (const auto& child : node) stack.push_back(&child);
    }
  }
  EXPECT_GE(seen, 6);
}

}  // namespace
}  // namespace server
