// Problem details (server/problem.cc): the RFC 9457 shape and the status mapping.
#include "server/problem.h"

#include <gtest/gtest.h>

namespace server {
namespace {

TEST(ProblemTest, ProblemJsonHasEveryMember) {
  const nlohmann::json problem =
      ProblemJson(Unprocessable({{"algorithm.samples", "must be positive"}, {"seed", "bad"}}), "/v1/jobs");
  for (const char* key : {"type", "title", "status", "detail", "instance", "errors"}) {
    EXPECT_TRUE(problem.contains(key)) << key;
  }
  EXPECT_EQ(problem["status"], 422);
  EXPECT_EQ(problem["instance"], "/v1/jobs");
  ASSERT_EQ(problem["errors"].size(), 2u);
  EXPECT_EQ(problem["errors"][0]["field"], "algorithm.samples");
  EXPECT_EQ(problem["errors"][0]["message"], "must be positive");
}

TEST(ProblemTest, StatusesOfTheCommonErrors) {
  EXPECT_EQ(BadRequest("x").status, 400);
  EXPECT_EQ(Unauthorized("x").status, 401);
  EXPECT_EQ(NotFound("x").status, 404);
  EXPECT_EQ(Conflict("x").status, 409);
  EXPECT_EQ(PayloadTooLarge("x").status, 413);
  EXPECT_EQ(InvalidField("a", "b").status, 422);
  EXPECT_EQ(Internal().status, 500);
  EXPECT_EQ(NotImplemented("x").status, 501);
}

TEST(ProblemTest, SimErrorsMapToStatuses) {
  EXPECT_EQ(FromSimError(sim::Error{"invalid_field", "robot.x", "bad"}).status, 422);
  EXPECT_EQ(FromSimError(sim::Error{"invalid_field", "robot.x", "bad"}).errors.at(0).field, "robot.x");
  EXPECT_EQ(FromSimError(sim::Error{"parse_error", "", "bad"}).status, 400);
  // An I/O error says nothing of its cause to the client.
  const ApiError io = FromSimError(sim::Error{"io_error", "", "/secret/path: denied"});
  EXPECT_EQ(io.status, 500);
  EXPECT_EQ(io.detail.find("/secret"), std::string::npos);
}

TEST(ProblemTest, InternalErrorLeaksNothing) {
  const nlohmann::json problem = ProblemJson(Internal(), "/v1/jobs/1");
  EXPECT_EQ(problem["status"], 500);
  EXPECT_TRUE(problem["errors"].empty());
}

}  // namespace
}  // namespace server
