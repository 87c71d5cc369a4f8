// The API document users build on: /v1/openapi.json (OpenAPI 3.1), generated from the route table
// (server/routes.cc) and the field declarations of the request bodies; the readable reference served at
// /docs; and the pages behind the problem `type` URIs (/problems/{type}).
#pragma once

#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "server/routes.h"

namespace server {

// What the document says about the running daemon: whether routes need a bearer token (security is
// declared only then) and the version it reports.
struct OpenApiOptions {
  bool token_required = false;
  std::string version;
};

// The OpenAPI 3.1 document of `routes`: one operation per route with its stable operationId, tag,
// summary and description, typed and enumerated parameters, the request body schema, every status code
// the route answers with the schema of each body, and the component schemas.
nlohmann::json OpenApiDocument(const std::vector<Route>& routes, const OpenApiOptions& options);

// Whether the component schema `name` ("Job") holds a seed anywhere, through its references: its
// route takes ?seeds= (server/seeds.h).
bool SchemaHoldsSeeds(const std::string& name);

// One problem type of the API: its slug (`type` is "/problems/" + slug), HTTP status and what it means.
struct ProblemType {
  std::string slug;
  int status;
  std::string meaning;
};

// Every problem type the daemon answers with.
const std::vector<ProblemType>& ProblemTypes();

// The HTML page describing problem type `slug`, or "" when there is no such type.
std::string ProblemPageHtml(const std::string& slug);

// A readable HTML reference of an OpenAPI document (no scripts, nothing fetched): the operations by tag
// with their parameters, bodies and responses, and the schemas as field tables.
std::string DocsHtml(const nlohmann::json& document);

}  // namespace server
