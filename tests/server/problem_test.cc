// Problem details (server/problem.cc): the RFC 9457 shape and the status mapping.
#include "server/problem.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <set>
#include <utility>
#include <vector>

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
}

TEST(ProblemTest, ARefusedSpecIsMappedHereAndOnlyHere) {
  // jobs/ speaks no HTTP: its refusals become problems at the door.
  base::FieldErrors errors;
  errors.Add("algorithm.samples", "must be at least 2");
  errors.Add("seed", "must be a non-negative integer");
  const ApiError invalid = ProblemOf(base::InvalidFields(errors));
  EXPECT_EQ(invalid.status, 422);
  ASSERT_EQ(invalid.errors.size(), 2u);
  EXPECT_EQ(invalid.errors[1], (FieldError{"seed", "must be a non-negative integer"}));
  EXPECT_NE(invalid.detail.find("algorithm.samples: must be at least 2"), std::string::npos);
  const ApiError conflict = ProblemOf(base::Conflict("", "The job completed before its budget was spent"));
  EXPECT_EQ(conflict.status, 409);
  EXPECT_EQ(conflict.detail, "The job completed before its budget was spent");
  const ApiError corrupt = ProblemOf(base::Corrupt("", "the stored policy is invalid"));
  EXPECT_EQ(corrupt.status, 500);
  EXPECT_EQ(corrupt.detail, Internal().detail);  // a stored value's trouble is the log's, not the client's
}

TEST(ProblemTest, EveryErrorCodeHasOneProblemThatLeaksNoInternals) {
  // The one mapping of the one error vocabulary (base/error.h) to HTTP: every code, in declaration order.
  using C = base::ErrorCode;
  const std::vector<std::pair<C, int>> want = {{C::kInvalidField, 422},
                                               {C::kInvalidId, 404},
                                               {C::kNotFound, 404},
                                               {C::kConflict, 409},
                                               {C::kUnsafe, 500},
                                               {C::kInvalidState, 500},
                                               {C::kReplayMismatch, 500},
                                               {C::kCorrupt, 500},
                                               {C::kUnsupportedSchema, 500},
                                               {C::kCancelled, 503},
                                               {C::kObjectiveFailed, 500},
                                               {C::kOptimizerFailed, 500},
                                               {C::kIoError, 503},
                                               {C::kBusy, 503},
                                               {C::kLimitReached, 503},
                                               {C::kInsufficientSpace, 507},
                                               {C::kInternal, 500}};
  std::set<std::string> names;
  for (int c = 0; c <= static_cast<int>(C::kInternal); ++c) {
    const C code = static_cast<C>(c);
    const std::string name = base::ToString(code);
    EXPECT_NE(name, "unknown") << c;
    EXPECT_TRUE(names.insert(name).second) << name << " names two codes";
    const auto row = std::find_if(want.begin(), want.end(), [&](const auto& r) { return r.first == code; });
    ASSERT_NE(row, want.end()) << name << " has no expected status in this test";
    const ApiError problem =
        ProblemOf(base::Error{code, "secret_field", "SELECT secret FROM sqlite_master"}, "job");
    EXPECT_EQ(problem.status, row->second) << name;
    if (problem.status == 500) {  // 503 and 507 quote the store's words for the operator
      EXPECT_EQ(problem.detail.find("SELECT"), std::string::npos) << name << ": " << problem.detail;
    }
  }
  EXPECT_EQ(names.size(), want.size());
  // What the client is told names the resource and the field.
  EXPECT_EQ(ProblemOf(base::NotFound("id", "no row"), "policy").detail, "No policy with that id.");
  EXPECT_EQ(ProblemOf(base::InvalidField("", "must be an object")).errors,
            (std::vector<FieldError>{{"body", "must be an object"}}));
  EXPECT_EQ(ProblemOf(base::InvalidId("page_token", "is not a page token")).status, 422);
}

TEST(ProblemTest, InternalErrorLeaksNothing) {
  const nlohmann::json problem = ProblemJson(Internal(), "/v1/jobs/1");
  EXPECT_EQ(problem["status"], 500);
  EXPECT_TRUE(problem["errors"].empty());
}

TEST(ProblemTest, ErrorListIsCappedWithACount) {
  // kMaxProblemErrors + 1 entries: the first kMaxProblemErrors fields, then one counting the rest.
  std::vector<FieldError> errors;
  for (int i = 0; i < 1000; ++i) {
    std::string key = "k";  // not "k" + to_string: GCC 12 warns falsely (-Wrestrict)
    key += std::to_string(i);
    errors.push_back({key, "unknown field"});
  }
  const nlohmann::json problem = ProblemJson(Unprocessable(errors), "/v1/jobs");
  ASSERT_EQ(problem["errors"].size(), kMaxProblemErrors + 1);
  EXPECT_EQ(problem["errors"][kMaxProblemErrors - 1]["field"], "k99");
  EXPECT_EQ(problem["errors"][kMaxProblemErrors]["field"], "errors");
  EXPECT_NE(problem["errors"][kMaxProblemErrors]["message"].get<std::string>().find("900 more"),
            std::string::npos);
  // At the edge: exactly kMaxProblemErrors entries get no count entry.
  errors.resize(kMaxProblemErrors);
  EXPECT_EQ(ProblemJson(Unprocessable(errors), "/v1/jobs")["errors"].size(), kMaxProblemErrors);
}

TEST(ProblemTest, DumpReplacesInvalidUtf8) {
  // 0xFF is never valid UTF-8; the plain dump throws type_error.316 on it, which aborted the daemon.
  const nlohmann::json problem = ProblemJson(NotFound("No job with id '\xff'."), "/v1/jobs/\xff\xc3");
  EXPECT_THROW(problem.dump(), nlohmann::json::type_error);
  const std::string text = DumpJson(problem);
  const nlohmann::json parsed = nlohmann::json::parse(text);
  EXPECT_EQ(parsed["instance"], "/v1/jobs/\xEF\xBF\xBD\xEF\xBF\xBD");  // two U+FFFD
}

}  // namespace
}  // namespace server
