// The HTTP wire (server/http_server.cc): percent-decoding and what binding reports. Framing, half-close,
// timeouts and streams are checked on the real daemon with raw sockets (tests/e2e/http_wire.py,
// tests/e2e/http_limits_test.sh).
#include "server/http_server.h"

#include <gtest/gtest.h>

namespace server {
namespace {

TEST(PercentDecodeTest, DecodesEscapesAndRefusesMalformedOnes) {
  EXPECT_EQ(*PercentDecode("%41b%2fc", false), "Ab/c");
  EXPECT_EQ(*PercentDecode("a+b", false), "a+b");
  EXPECT_EQ(*PercentDecode("a+b", true), "a b");
  EXPECT_EQ(*PercentDecode("%FF%00", false), std::string("\xff\0", 2));  // bytes, whatever they are
  for (const char* bad : {"%", "%4", "%G1", "a%", "%%"}) EXPECT_FALSE(PercentDecode(bad, false)) << bad;
}

TEST(HttpServerTest, ReportsTheAddressItBoundAndWhetherItIsLoopback) {
  // Judged on the socket's own address, not on the text given (the listening rule, docs/http.md).
  for (const char* host : {"127.0.0.1", "localhost", "127.0.0.2"}) {
    auto server = HttpServer::Listen(host, 0, {}, {});
    ASSERT_TRUE(server.ok()) << host << ": " << server.error();
    EXPECT_TRUE((*server)->bound().loopback) << host;
    EXPECT_GT((*server)->bound().port, 0);
  }
  auto any = HttpServer::Listen("0.0.0.0", 0, {}, {});
  ASSERT_TRUE(any.ok()) << any.error();
  EXPECT_FALSE((*any)->bound().loopback);
  EXPECT_EQ((*any)->bound().address, "0.0.0.0");
  auto unresolvable = HttpServer::Listen("127.attacker.invalid", 0, {}, {});
  ASSERT_FALSE(unresolvable.ok());
  EXPECT_NE(unresolvable.error().find("cannot resolve"), std::string::npos) << unresolvable.error();
}

}  // namespace
}  // namespace server
