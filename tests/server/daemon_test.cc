// The daemon in process (server/daemon.cc): status codes and problem+json of the HTTP layer, token
// auth, and ids validated before they reach the store. A fresh temp database and a free port each.
#include "server/daemon.h"

#include <gtest/gtest.h>

#include <filesystem>
#include <thread>

#include "server/client.h"
#include "server/problem.h"

namespace server {
namespace {

class DaemonTest : public ::testing::Test {
 protected:
  void Start(const std::string& token = "") {
    dir_ = std::filesystem::temp_directory_path() /
           ("tensegrity-daemon-test-" + std::to_string(::testing::UnitTest::GetInstance()->random_seed()) +
            "-" + ::testing::UnitTest::GetInstance()->current_test_info()->name());
    std::filesystem::remove_all(dir_);
    DaemonOptions options;
    options.db_path = (dir_ / "nested" / "t.db").string();  // the folder is created
    options.port = 0;
    options.threads = 1;
    options.token = token;
    auto daemon = Daemon::Create(options);
    ASSERT_TRUE(daemon.ok()) << daemon.error().message;
    daemon_ = std::move(daemon).value();
    serving_ = std::thread([this] { daemon_->Serve(); });
    url_ = "http://127.0.0.1:" + std::to_string(daemon_->port());
    // Wait until it answers (polling, not sleeping a fixed time).
    ApiClient client(url_, token);
    for (int i = 0; i < 500 && !client.Get("/healthz").ok; ++i)
      std::this_thread::sleep_for(std::chrono::milliseconds(2));
  }
  void TearDown() override {
    if (daemon_) {
      daemon_->Stop(1000);
      serving_.join();
      daemon_.reset();
    }
    std::filesystem::remove_all(dir_);
  }

  // The reply must be problem+json with `status`.
  static nlohmann::json Problem(const ClientResponse& response, int status) {
    EXPECT_TRUE(response.ok) << response.error;
    EXPECT_EQ(response.status, status) << response.body;
    EXPECT_EQ(response.content_type, "application/problem+json") << response.body;
    nlohmann::json body = nlohmann::json::parse(response.body, nullptr, false);
    EXPECT_FALSE(body.is_discarded()) << response.body;
    if (body.is_discarded()) return {};
    EXPECT_EQ(body.value("status", 0), status);
    for (const char* key : {"type", "title", "detail", "instance", "errors"})
      EXPECT_TRUE(body.contains(key)) << key;
    return body;
  }

  std::filesystem::path dir_;
  std::unique_ptr<Daemon> daemon_;
  std::thread serving_;
  std::string url_;
};

TEST_F(DaemonTest, UnknownRouteIsA404ProblemAndAWrongMethodA405) {
  Start();
  ApiClient client(url_, "");
  Problem(client.Get("/v1/nothing"), 404);
  // The path exists with other methods (the Allow header lists them: tests/e2e/http_hardening_test.sh).
  const nlohmann::json wrong = Problem(client.Delete("/v1/jobs"), 405);
  EXPECT_NE(wrong.value("detail", "").find("POST"), std::string::npos) << wrong.dump();
}

TEST_F(DaemonTest, IdsThatAreNotIdsAre404BeforeTheStore) {
  Start();
  ApiClient client(url_, "");
  for (const char* id : {"abc", "0", "007", "-1", "1.0", "%2e%2e", "1%20OR%201=1", "9999999999999999999",
                         "..%2F..%2Fetc%2Fpasswd", "1'"}) {
    std::string path = "/v1/jobs/";
    path.append(id);
    const auto response = client.Get(path);
    EXPECT_TRUE(response.status == 404 || response.status == 400) << id << ": " << response.status;
    Problem(response, response.status);
  }
  Problem(client.Get("/v1/jobs/12345"), 404);
  Problem(client.Get("/v1/policies/xyz"), 404);
}

TEST_F(DaemonTest, MalformedAndInvalidBodies) {
  Start();
  ApiClient client(url_, "");
  Problem(client.Post("/v1/jobs", "{not json"), 400);
  auto invalid = Problem(client.Post("/v1/jobs", R"({"algorithm": {"name": "nope"}, "extra": 1})"), 422);
  std::set<std::string> fields;
  for (const auto& e : invalid["errors"]) fields.insert(e["field"].get<std::string>());
  EXPECT_TRUE(fields.count("algorithm.name"));
  EXPECT_TRUE(fields.count("extra"));
}

TEST_F(DaemonTest, BodyOverTheLimitIs413) {
  Start();
  ApiClient client(url_, "");
  // 1 MiB + 1 byte: just past the default limit; 1 MiB - 1 KiB of padding is under it.
  std::string over = "{\"name\": \"";
  over.append(size_t{1} << 20, 'x');
  over.append("\"}");
  Problem(client.Post("/v1/jobs", over), 413);
  std::string under = "{\"name\": \"";
  under.append((size_t{1} << 20) - 1024, 'x');
  under.append("\"}");
  auto response = client.Post("/v1/jobs", under);
  EXPECT_EQ(response.status, 422) << response.body;  // read and validated (name too long, no algorithm)
  EXPECT_TRUE(client.Get("/healthz").ok);
}

TEST_F(DaemonTest, TokenIsRequiredEverywhereButHealthAndTheDocumentation) {
  Start("s3cret");
  ApiClient none(url_, "");
  ApiClient wrong(url_, "s3creT");
  ApiClient right(url_, "s3cret");
  EXPECT_EQ(none.Get("/healthz").status, 200);
  Problem(none.Get("/v1/jobs"), 401);
  Problem(wrong.Get("/v1/jobs"), 401);
  Problem(none.Post("/v1/jobs", "{}"), 401);
  Problem(none.Get("/metrics"), 401);
  // The dashboard page and its files hold no data (the page asks for the token).
  EXPECT_EQ(none.Get("/").status, 200);
  EXPECT_EQ(none.Get("/assets/app.js").status, 200);
  // The API document, its readable form and the problem pages describe the API and hold no data.
  EXPECT_EQ(none.Get("/v1/openapi.json").status, 200);
  EXPECT_EQ(none.Get("/docs").status, 200);
  EXPECT_EQ(none.Get("/problems/conflict").status, 200);
  EXPECT_EQ(right.Get("/v1/jobs").status, 200);
  EXPECT_EQ(right.Get("/v1/openapi.json").status, 200);
}

TEST_F(DaemonTest, ExperimentsAreServed) {
  Start();
  ApiClient client(url_, "");
  // An empty request names the missing base; an unknown id is a 404 (no longer 501).
  Problem(client.Post("/v1/experiments", "{}"), 422);
  Problem(client.Get("/v1/experiments/1"), 404);
  EXPECT_EQ(client.Get("/v1/experiments").status, 200);
}

TEST_F(DaemonTest, EveryTableRouteIsInstalled) {
  Start();
  ApiClient client(url_, "");
  // Each documented GET path answers with something other than the "no route" 404.
  const auto doc = nlohmann::json::parse(client.Get("/v1/openapi.json").body);
  for (const auto& [path, methods] : doc["paths"].items()) {
    std::string concrete;
    const auto brace = path.find("{id}");
    if (brace == std::string::npos) {
      concrete = path;
    } else {
      concrete.append(path, 0, brace).append("1").append(path, brace + 4, std::string::npos);
    }
    for (const auto& [method, operation] : methods.items()) {
      // An event stream never ends by itself (GET /v1/events; tests/e2e/events_test.sh reads it).
      if (operation.dump().find("text/event-stream") != std::string::npos) continue;
      ClientResponse response = method == "get"      ? client.Get(concrete)
                                : method == "delete" ? client.Delete(concrete)
                                                     : client.Post(concrete, "{}");
      ASSERT_TRUE(response.ok) << path;
      EXPECT_EQ(response.body.find("No route matches"), std::string::npos) << method << " " << path;
    }
  }
}

}  // namespace
}  // namespace server
