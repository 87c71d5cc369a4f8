#include "server/seeds.h"

#include <algorithm>
#include <array>
#include <ranges>
#include <utility>
#include <vector>

#include "base/fields.h"
#include "base/seeds.h"
#include "server/events.h"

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

void WriteSeedsAsStrings(json& value) { base::WriteSeedsAsStrings(value); }

std::string SeedsAsStringsText(std::string_view text) {
  // The daemon's own text: nlohmann's parser (no recursion), without the bound that input gets.
  json parsed = json::parse(text, nullptr, /*allow_exceptions=*/false);
  if (parsed.is_discarded()) return std::string(text);
  WriteSeedsAsStrings(parsed);
  return DumpJson(parsed);
}

std::string SseBlockSeedsAsStrings(const std::string& block) {
  // "event: NAME\n" then one "data: " line per line of the data, then an empty line (SseBlock).
  std::string event;
  std::string data;
  bool has_data = false;
  for (size_t start = 0; start < block.size();) {
    const size_t end = std::min(block.find('\n', start), block.size());
    const std::string_view line(block.data() + start, end - start);
    if (line.starts_with("event: ")) {
      event = line.substr(7);
    } else if (line.starts_with("data: ")) {
      data += (has_data ? "\n" : "") + std::string(line.substr(6));
      has_data = true;
    } else if (!line.empty()) {
      return block;  // not a block of SseBlock's (a comment): as it is
    }
    start = end + 1;
  }
  if (event.empty() || !has_data) return block;
  return SseBlock(event, SeedsAsStringsText(data));
}

bool IsSeedProperty(std::string_view key, const json& property) {
  return IsSeedKey(key) || (IsSeedArrayKey(key) && property.is_object() && property.contains("items"));
}

void SeedSchemasAsStrings(json& schemas) {
  ForEachObject(schemas, [](json& schema) {
    if (!schema.contains("properties") || !schema["properties"].is_object()) return;
    for (auto& [key, property] : schema["properties"].items()) {
      if (IsSeedKey(key)) {
        WidenIntegerSchema(property);
      } else if (IsSeedArrayKey(key) && property.is_object() && property.contains("items")) {
        WidenIntegerSchema(property["items"]);
      }
    }
  });
}

}  // namespace server
