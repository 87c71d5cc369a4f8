// Seeds in replies (DESIGN.md §3, docs/http.md "Seeds"). A seed is an unsigned 64-bit integer, past the
// 2^53 that JavaScript numbers and jq 1.6 keep exactly (an evaluation seed is a hash: most are). Replies
// write seeds as JSON integers, exact in the text; a request with ?seeds=string gets every seed of its
// reply as a string of decimal digits instead, which every seed field of a request also reads. Which
// values are seeds is declared once, in base/seeds.h (the CLI's --seed-format string uses it too); here it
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

// `text` (a JSON document) with its seeds as strings (base::WriteSeedsAsStrings); `text` as it is when
// it is not JSON.
std::string SeedsAsStringsText(std::string_view text);

// Whether property `key` of an object schema, with schema `property`, is a seed or an array of seeds by
// base/seeds.h's rule (a `seeds` that is not an array is a count).
bool IsSeedProperty(std::string_view key, const nlohmann::json& property);

// The same rule on JSON Schemas: each integer schema of a seed (the keys above, as properties) becomes
// "an integer, or a string of decimal digits", as the seed fields of requests read (base/fields.h).
void SeedSchemasAsStrings(nlohmann::json& schemas);

}  // namespace server
