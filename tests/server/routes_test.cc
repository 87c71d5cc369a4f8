// The route table (server/routes.cc) and the OpenAPI document generated from it.
#include "server/routes.h"

#include <gtest/gtest.h>

#include <regex>
#include <set>

namespace server {
namespace {

TEST(RoutesTest, EveryRouteIsInTheOpenApiDocument) {
  const std::vector<Route> routes = RouteTable();
  const nlohmann::json document = OpenApiDocument(routes);
  EXPECT_EQ(document["openapi"], "3.0.3");
  size_t operations = 0;
  for (const Route& route : routes) {
    std::string method = route.method;
    for (char& c : method) c = static_cast<char>(std::tolower(c));
    ASSERT_TRUE(document["paths"].contains(route.path)) << route.path;
    ASSERT_TRUE(document["paths"][route.path].contains(method)) << route.method << " " << route.path;
    EXPECT_EQ(document["paths"][route.path][method]["operationId"], route.name);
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
    EXPECT_TRUE(names.insert(route.name).second) << route.name;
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
                            "GET /v1/experiments/{id}",
                            "GET /healthz",
                            "GET /metrics",
                            "GET /v1/openapi.json",
                            "GET /"}) {
    EXPECT_TRUE(declared.count(route)) << "missing: " << route;
  }
}

TEST(RoutesTest, OnlyHealthzIsPublic) {
  for (const Route& route : RouteTable())
    EXPECT_EQ(route.auth, std::string(route.path) != "/healthz") << route.path;
}

TEST(RoutesTest, PatternsMatchOneSegmentPerParameter) {
  const std::regex pattern(RoutePattern("/v1/jobs/{id}/history"));
  EXPECT_TRUE(std::regex_match("/v1/jobs/12/history", pattern));
  EXPECT_FALSE(std::regex_match("/v1/jobs/1/2/history", pattern));
  EXPECT_FALSE(std::regex_match("/v1/jobs//history", pattern));
}

}  // namespace
}  // namespace server
