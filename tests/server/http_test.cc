// Checked parameter helpers (server/http.cc).
#include "server/http.h"

#include <gtest/gtest.h>

namespace server {
namespace {

TEST(HttpTest, IntParamsAreCheckedAtAndPastTheEdges) {
  EXPECT_EQ(*ParseIntegerParam<int64_t>("1", "limit", 1, 1000), 1);
  EXPECT_EQ(*ParseIntegerParam<int64_t>("1000", "limit", 1, 1000), 1000);
  for (const char* bad : {"0", "1001", "", "1.5", "10abc", " 5", "-", "99999999999999999999"}) {
    auto parsed = ParseIntegerParam<int64_t>(bad, "limit", 1, 1000);
    ASSERT_FALSE(parsed.ok()) << bad;
    EXPECT_EQ(parsed.error().status, 422);
    EXPECT_EQ(parsed.error().errors.at(0).field, "limit");
  }
}

TEST(HttpTest, UnsignedParamsTakeTheWholeRange) {
  // A seed is any uint64 (evaluation seeds are hashes): the largest one reads back, a sign does not.
  EXPECT_EQ(*ParseIntegerParam<uint64_t>("18446744073709551615", "seed", 0, UINT64_MAX), UINT64_MAX);
  EXPECT_EQ(*ParseIntegerParam<uint64_t>("0", "seed", 0, UINT64_MAX), 0u);
  for (const char* bad : {"-1", "18446744073709551616", "", "+1", "1e3"}) {
    auto parsed = ParseIntegerParam<uint64_t>(bad, "seed", 0, UINT64_MAX);
    ASSERT_FALSE(parsed.ok()) << bad;
    EXPECT_EQ(parsed.error().errors.at(0).field, "seed");
  }
}

TEST(HttpTest, DoubleParamsAreChecked) {
  EXPECT_EQ(*ParseDoubleParam("30", "fps", 1, 1000), 30.0);
  for (const char* bad : {"0.5", "nan", "inf", "x", ""})
    EXPECT_FALSE(ParseDoubleParam(bad, "fps", 1, 1000).ok()) << bad;
}

TEST(HttpTest, ConstantTimeEqualsIsEquality) {
  EXPECT_TRUE(ConstantTimeEquals("Bearer abc", "Bearer abc"));
  EXPECT_FALSE(ConstantTimeEquals("Bearer abc", "Bearer abd"));
  EXPECT_FALSE(ConstantTimeEquals("Bearer abc", "Bearer abcd"));
  EXPECT_FALSE(ConstantTimeEquals("", "Bearer abc"));
  EXPECT_TRUE(ConstantTimeEquals("", ""));
}

TEST(HttpTest, JsonBodyErrorsAre400) {
  HttpRequest request;
  request.body = "{\"a\": ";
  EXPECT_EQ(ParseJsonBody(request).error().status, 400);
  request.body = "";
  EXPECT_EQ(ParseJsonBody(request).error().status, 400);
  request.body = "{\"a\": 1}";
  EXPECT_TRUE(ParseJsonBody(request).ok());
}

}  // namespace
}  // namespace server
