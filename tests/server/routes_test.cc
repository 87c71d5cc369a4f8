// The route table (server/routes.cc) and the OpenAPI document generated from it.
#include "server/routes.h"

#include <gtest/gtest.h>

#include <regex>
#include <set>

#include "server/openapi.h"

namespace server {
namespace {

TEST(RoutesTest, EveryRouteIsInTheOpenApiDocument) {
  const std::vector<Route> routes = RouteTable();
  const nlohmann::json document = OpenApiDocument(routes, {false, "0.1.0"});
  EXPECT_EQ(document["openapi"], "3.1.0");
  size_t operations = 0;
  for (const Route& route : routes) {
    std::string method = route.method;
    for (char& c : method) c = static_cast<char>(std::tolower(c));
    ASSERT_TRUE(document["paths"].contains(route.path)) << route.path;
    ASSERT_TRUE(document["paths"][route.path].contains(method)) << route.method << " " << route.path;
    EXPECT_EQ(document["paths"][route.path][method]["operationId"], route.operation_id);
    ++operations;
  }
  // And nothing else: the document has exactly the table's operations.
  size_t documented = 0;
  for (const auto& [path, methods] : document["paths"].items()) documented += methods.size();
  EXPECT_EQ(documented, operations);
}

TEST(RoutesTest, EveryRouteOfDesignSection11IsDeclaredOnce) {
  std::set<std::string> declared;
  std::set<std::string> names;
  for (const Route& route : RouteTable()) {
    EXPECT_TRUE(declared.insert(std::string(route.method) + " " + route.path).second) << route.path;
    EXPECT_TRUE(names.insert(route.operation_id).second) << route.operation_id;
    // Stable, client-friendly operationIds: lowerCamelCase, not handler names.
    EXPECT_TRUE(std::regex_match(route.operation_id, std::regex("[a-z][A-Za-z]+"))) << route.operation_id;
  }
  for (const char* route : {"POST /v1/jobs",
                            "GET /v1/jobs",
                            "GET /v1/jobs/{id}",
                            "GET /v1/jobs/{id}/history",
                            "GET /v1/jobs/{id}/population",
                            "GET /v1/jobs/{id}/best",
                            "POST /v1/jobs/{id}/pause",
                            "POST /v1/jobs/{id}/resume",
                            "POST /v1/jobs/{id}/cancel",
                            "POST /v1/jobs/{id}/extend",
                            "DELETE /v1/jobs/{id}",
                            "GET /v1/policies",
                            "GET /v1/policies/{id}",
                            "POST /v1/policies",
                            "POST /v1/policies/{id}/evaluate",
                            "GET /v1/policies/{id}/trajectory",
                            "POST /v1/experiments",
                            "GET /v1/experiments",
                            "GET /v1/experiments/{id}",
                            "DELETE /v1/experiments/{id}",
                            "POST /v1/experiments/{id}/pause",
                            "POST /v1/experiments/{id}/resume",
                            "POST /v1/experiments/{id}/cancel",
                            "GET /healthz",
                            "GET /metrics",
                            "GET /v1/openapi.json",
                            "GET /v1/events",
                            "GET /"}) {
    EXPECT_TRUE(declared.count(route)) << "missing: " << route;
  }
}

TEST(RoutesTest, OnlyHealthTheDocumentationAndTheDashboardArePublic) {
  // The dashboard's page and files hold no data (the page asks for the token).
  const std::set<std::string> kPublic = {"/healthz", "/v1/openapi.json", "/docs", "/problems/{type}",
                                         "/",        "/assets/{name}"};
  for (const Route& route : RouteTable()) EXPECT_EQ(route.auth, !kPublic.count(route.path)) << route.path;
  const std::vector<Route> routes = RouteTable();
  EXPECT_FALSE(RequiresToken(routes, "/healthz"));
  EXPECT_FALSE(RequiresToken(routes, "/%68ealthz"));  // the same path, one letter escaped
  EXPECT_FALSE(RequiresToken(routes, "/problems/not-found"));
  EXPECT_TRUE(RequiresToken(routes, "/v1/jobs"));
  EXPECT_TRUE(RequiresToken(routes, "/problems/a/b"));
  // An escaped slash stays in its segment: one {type}, a public page (404 for a type that does not exist).
  EXPECT_FALSE(RequiresToken(routes, "/problems/a%2Fb"));
  EXPECT_TRUE(RequiresToken(routes, "/docs/x"));
  EXPECT_TRUE(RequiresToken(routes, "/healthz/"));
  EXPECT_TRUE(RequiresToken(routes, "//healthz"));
  EXPECT_TRUE(RequiresToken(routes, "/healthz%"));  // malformed escape: matches nothing
  EXPECT_FALSE(RequiresToken(routes, "/assets/app.js"));
  EXPECT_TRUE(RequiresToken(routes, "/assets/a/b"));
  EXPECT_TRUE(RequiresToken(routes, "/v1/events"));
}

// Every $ref of a document points at a schema it has.
void ExpectRefsResolve(const nlohmann::json& node, const nlohmann::json& schemas) {
  if (node.is_object()) {
    if (node.contains("$ref")) {
      const std::string ref = node["$ref"];
      const std::string prefix = "#/components/schemas/";
      ASSERT_EQ(ref.rfind(prefix, 0), 0u) << ref;
      EXPECT_TRUE(schemas.contains(ref.substr(prefix.size()))) << ref;
    }
    for (const auto& [_, child] : node.items()) ExpectRefsResolve(child, schemas);
  } else if (node.is_array()) {
    for (const auto& child : node) ExpectRefsResolve(child, schemas);
  }
}

TEST(RoutesTest, TheDocumentIsTyped) {
  const nlohmann::json document = OpenApiDocument(RouteTable(), {false, "1.2.3"});
  EXPECT_EQ(document["info"]["version"], "1.2.3");
  ASSERT_FALSE(document["servers"].empty());
  ExpectRefsResolve(document, document["components"]["schemas"]);
  const auto& create = document["paths"]["/v1/jobs"]["post"];
  EXPECT_EQ(create["requestBody"]["content"]["application/json"]["schema"]["$ref"],
            "#/components/schemas/JobSpec");
  EXPECT_TRUE(create["responses"].contains("201"));
  EXPECT_TRUE(create["responses"]["201"]["headers"].contains("Location"));
  EXPECT_TRUE(create["responses"].contains("422"));
  EXPECT_EQ(create["responses"]["422"]["content"]["application/problem+json"]["schema"]["$ref"],
            "#/components/schemas/Problem");
  EXPECT_TRUE(document["paths"]["/v1/policies/{id}/evaluate"]["post"]["responses"].contains("202"));
  // Experiments (no longer 501): a typed request and a 201 with Location.
  const auto& experiment = document["paths"]["/v1/experiments"]["post"];
  EXPECT_EQ(experiment["requestBody"]["content"]["application/json"]["schema"]["$ref"],
            "#/components/schemas/ExperimentRequest");
  EXPECT_TRUE(experiment["responses"]["201"]["headers"].contains("Location"));
  EXPECT_FALSE(experiment["responses"].contains("501"));
  EXPECT_TRUE(
      document["paths"]["/v1/experiments/{id}"]["get"]["responses"]["200"]["content"].contains("text/csv"));
  EXPECT_FALSE(document["paths"]["/v1/policies/{id}/evaluate"]["post"]["requestBody"]["required"]);
  // Query parameters are typed and enumerated.
  for (const auto& p : document["paths"]["/v1/jobs"]["get"]["parameters"]) {
    if (p["name"] == "limit") {
      EXPECT_EQ(p["schema"]["type"], "integer");
    }
    if (p["name"] == "status") {
      EXPECT_TRUE(p["schema"].contains("enum"));
    }
  }
  // Every operation documents at least one status and has a tag.
  for (const auto& [path, methods] : document["paths"].items()) {
    for (const auto& [method, operation] : methods.items()) {
      EXPECT_FALSE(operation["responses"].empty()) << method << " " << path;
      EXPECT_EQ(operation["tags"].size(), 1u) << method << " " << path;
    }
  }
}

// The dashboard writes a condition as text from the Condition schema of this document alone
// (server/web/src/util.js): every field's "x-summary" and their order (tests/sim/condition_test.cc checks
// the declarations themselves).
TEST(RoutesTest, TheConditionSchemaCarriesTheSummaryOfEveryField) {
  const nlohmann::json document = OpenApiDocument(RouteTable(), {false, "0"});
  const nlohmann::json& condition = document["components"]["schemas"]["Condition"];
  ASSERT_TRUE(condition.contains("oneOf"));  // the object or a shorthand string
  const nlohmann::json& object = condition["oneOf"][0];
  ASSERT_TRUE(object.contains("properties"));
  for (const auto& [name, field] : object["properties"].items()) {
    EXPECT_TRUE(field.contains("x-summary")) << name;
  }
  ASSERT_TRUE(object.contains("x-summary-order"));
  for (const auto& name : object["x-summary-order"]) {
    EXPECT_FALSE(object["properties"][name.get<std::string>()]["x-summary"].get<std::string>().empty())
        << name;
  }
}

// The bearer scheme is declared with or without a token (a client generated from a local daemon must
// authenticate to a cluster one): required with a token, optional (an empty alternative) without.
TEST(RoutesTest, TheBearerSchemeIsAlwaysDeclaredAndRequiredOnlyWithAToken) {
  const nlohmann::json open = OpenApiDocument(RouteTable(), {false, "0"});
  EXPECT_EQ(open["components"]["securitySchemes"]["bearer"]["scheme"], "bearer");
  EXPECT_EQ(open["security"], nlohmann::json::parse(R"([{}, {"bearer": []}])"));
  EXPECT_FALSE(open["paths"]["/v1/jobs"]["get"]["responses"].contains("401"));
  const nlohmann::json secured = OpenApiDocument(RouteTable(), {true, "0"});
  EXPECT_EQ(secured["components"]["securitySchemes"]["bearer"]["scheme"], "bearer");
  EXPECT_EQ(secured["security"], nlohmann::json::parse(R"([{"bearer": []}])"));
  EXPECT_TRUE(secured["paths"]["/v1/jobs"]["get"]["responses"].contains("401"));
  EXPECT_EQ(secured["paths"]["/healthz"]["get"]["security"], nlohmann::json::array());
}

// Dispatch refuses a query parameter a route does not declare with 422 on every route, so the document
// lists 422 on every operation, and each declared parameter once (the route table's one declaration).
TEST(RoutesTest, EveryOperationDocumentsTheUndeclaredParameter422AndItsParametersOnce) {
  const std::vector<Route> routes = RouteTable();
  const nlohmann::json document = OpenApiDocument(routes, {false, "0"});
  for (const Route& route : routes) {
    std::string method = route.method;
    for (char& c : method) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
    const nlohmann::json& operation = document["paths"][route.path][method];
    EXPECT_TRUE(operation["responses"].contains("422")) << route.operation_id;
    std::set<std::string> names;
    for (const nlohmann::json& parameter : operation.value("parameters", nlohmann::json::array())) {
      if (parameter["in"] == "query") {
        EXPECT_TRUE(names.insert(parameter["name"]).second) << parameter;
      }
    }
    EXPECT_EQ(names.size(), route.query.size()) << route.operation_id;
  }
}

TEST(RoutesTest, EveryProblemTypeHasAPage) {
  for (const ProblemType& type : ProblemTypes()) {
    EXPECT_NE(ProblemPageHtml(type.slug).find(std::to_string(type.status)), std::string::npos) << type.slug;
    // The slug is the one ProblemJson writes for that status.
    EXPECT_EQ(ProblemJson(ApiError{type.status, "", {}}, "/")["type"], "/problems/" + type.slug);
  }
  EXPECT_EQ(ProblemPageHtml("no-such-type"), "");
  const std::string docs = DocsHtml(OpenApiDocument(RouteTable(), {true, "0"}));
  EXPECT_NE(docs.find("createJob"), std::string::npos);
  EXPECT_NE(docs.find("schema-JobSpec"), std::string::npos);
}

TEST(RoutesTest, TemplatesMatchOneDecodedSegmentPerParameter) {
  const std::vector<Route> routes = RouteTable();
  const RouteMatch history = MatchRoute(routes, "GET", "/v1/jobs/12/history");
  ASSERT_NE(history.route, nullptr);
  EXPECT_STREQ(history.route->path, "/v1/jobs/{id}/history");
  EXPECT_EQ(history.params, std::vector<std::string>{"12"});
  EXPECT_EQ(MatchRoute(routes, "GET", "/v1/jobs/1/2/history").route, nullptr);
  EXPECT_EQ(MatchRoute(routes, "GET", "/v1/jobs//history").route, nullptr);
  // An escaped slash is part of the segment, and reaches the handler decoded (which refuses the id).
  const RouteMatch escaped = MatchRoute(routes, "GET", "/v1/jobs/1%2F2/history");
  ASSERT_NE(escaped.route, nullptr);
  EXPECT_EQ(escaped.params, std::vector<std::string>{"1/2"});
  EXPECT_EQ(MatchRoute(routes, "GET", "/%FF").route, nullptr);
  EXPECT_EQ(MatchRoute(routes, "GET", "/v1/jobs/%G1").allowed.size(), 0u);
}

TEST(RoutesTest, HeadMatchesGetAndAWrongMethodListsTheAllowedOnes) {
  const std::vector<Route> routes = RouteTable();
  const RouteMatch head = MatchRoute(routes, "HEAD", "/healthz");
  ASSERT_NE(head.route, nullptr);
  EXPECT_STREQ(head.route->method, "GET");
  const RouteMatch post = MatchRoute(routes, "POST", "/healthz");
  EXPECT_EQ(post.route, nullptr);
  EXPECT_EQ(post.allowed, (std::vector<std::string>{"GET", "HEAD"}));
  const RouteMatch put = MatchRoute(routes, "PUT", "/v1/jobs/3");
  EXPECT_EQ(put.route, nullptr);
  EXPECT_EQ(put.allowed, (std::vector<std::string>{"GET", "HEAD", "DELETE"}));
}

}  // namespace
}  // namespace server
