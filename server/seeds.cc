#include "server/seeds.h"

#include <algorithm>
#include <array>
#include <ranges>
#include <utility>
#include <vector>

#include "base/fields.h"
#include "base/seeds.h"

namespace server {

namespace {

using nlohmann::json;

using base::ForEachObject;
using base::IsSeedArrayKey;
using base::IsSeedKey;

// An integer schema (or a nullable one) as "that, or a string of decimal digits"; any other as it is.
void WidenIntegerSchema(json& schema) {
  if (!schema.is_object() || !schema.contains("type")) return;
  const json& type = schema["type"];
  if (type != "integer" && !(type.is_array() && std::ranges::find(type, json("integer")) != type.end()))
    return;
  schema = {{"anyOf", {std::move(schema), {{"type", "string"}, {"pattern", base::kDecimalStringPattern}}}}};
}

}  // namespace

Param SeedsParam() {
  return {"seeds",
          {{"type", "string"}, {"enum", {"integer", "string"}}, {"default", "integer"}},
          "string: every seed of the reply (seed, evaluation_seed, layout_seed, the elements of seeds and "
          "episode_seeds) as a string of decimal digits, for readers that keep numbers as doubles "
          "(JavaScript, jq 1.6); integer: as JSON integers"};
}

Expected<bool> SeedsAsStrings(const HttpRequest& request) {
  const std::optional<std::string> value = request.Query("seeds");
  if (!value || *value == "integer") return false;
  if (*value == "string") return true;
  return Unprocessable({{"seeds", "must be integer or string"}});
}

std::string SeedsAsStringsText(std::string_view text) {
  // The daemon's own text: nlohmann's parser (no recursion), without the bound that input gets.
  json parsed = json::parse(text, nullptr, /*allow_exceptions=*/false);
  if (parsed.is_discarded()) return std::string(text);
  base::WriteSeedsAsStrings(parsed);
  return DumpJson(parsed);
}

bool IsSeedProperty(std::string_view key, const json& property) {
  return IsSeedKey(key) || (IsSeedArrayKey(key) && property.is_object() && property.contains("items"));
}

void SeedSchemasAsStrings(json& schemas) {
  ForEachObject(schemas, [](json& schema) {
    if (!schema.contains("properties") || !schema["properties"].is_object()) return;
    for (auto& [key, property] : schema["properties"].items()) {
      if (IsSeedProperty(key, property)) WidenIntegerSchema(IsSeedKey(key) ? property : property["items"]);
    }
  });
}

}  // namespace server
