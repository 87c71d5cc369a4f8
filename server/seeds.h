// Seeds in replies (DESIGN.md §3, docs/http.md "Seeds"). A seed is an unsigned 64-bit integer, past the
// 2^53 that JavaScript numbers and jq 1.6 keep exactly (an evaluation seed is a hash: most are). Replies
// write seeds as JSON integers, exact in the text; a request with ?seeds=string gets every seed of its
// reply as a string of decimal digits instead, which every seed field of a request also reads. Which
// values are seeds is declared once, in base/seeds.h (the CLI's --seeds string uses it too); here it
// drives the replies, the API document's schemas and which routes take the parameter.
#pragma once

#include <nlohmann/json.hpp>
#include <string>
#include <string_view>

#include "server/http.h"
#include "server/problem.h"
#include "server/routes.h"

namespace server {

// The query parameter ?seeds=integer|string (default integer). RouteTable declares it on every route
// whose reply can hold a seed (SchemaHoldsSeeds), the event stream included.
Param SeedsParam();

// Whether `request` asks for seeds as strings; a value other than "integer" or "string" is a 422 naming
// `seeds`.
Expected<bool> SeedsAsStrings(const HttpRequest& request);

// Writes every seed in `value` as a string of its decimal digits: the integer values of the keys `seed`,
// `evaluation_seed` and `layout_seed`, and the integer elements of the arrays under `seeds` and
// `episode_seeds` (an integer under `seeds` is a count, and stays a number). A `user_attrs` object is
// the user's own and is left as it is.
void WriteSeedsAsStrings(nlohmann::json& value);

// `text` (a JSON document) with its seeds as strings; `text` as it is when it is not JSON.
std::string SeedsAsStringsText(std::string_view text);

// A server-sent event block of SseBlock's with its data's seeds as strings; any other block as it is.
std::string SseBlockSeedsAsStrings(const std::string& block);

// Whether property `key` of an object schema, with schema `property`, is a seed or an array of seeds by
// the rule above (a `seeds` that is not an array is a count).
bool IsSeedProperty(std::string_view key, const nlohmann::json& property);

// The same rule on JSON Schemas: each integer schema of a seed (the keys above, as properties) becomes
// "an integer, or a string of decimal digits", as the seed fields of requests read (base/fields.h).
void SeedSchemasAsStrings(nlohmann::json& schemas);

}  // namespace server
