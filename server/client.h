// A small HTTP client of the tensegrityd API for the `tensegrity` CLI and tests, so that only server/
// includes httplib.
#pragma once

#include <memory>
#include <string>
#include <utility>
#include <vector>

namespace server {

// One answer. `ok` is false when no HTTP answer arrived (connection refused, timeout); then `error` says
// why and `status` is 0.
struct ClientResponse {
  bool ok = false;
  int status = 0;
  std::string body;
  std::string content_type;
  std::string location;
  std::string error;
};

class ApiClientImpl;

// Thread safety: none (one per thread).
class ApiClient {
 public:
  // `url` is "http://host:port" (a trailing slash is ignored); `token`, when not empty, is sent as
  // "Authorization: Bearer <token>".
  ApiClient(const std::string& url, const std::string& token, int timeout_s = 30);
  ~ApiClient();
  ApiClient(ApiClient&&) noexcept;  // a moved-from client may only be destroyed
  ApiClient& operator=(ApiClient&&) noexcept;

  ClientResponse Get(const std::string& path);
  // GET with query parameters (name, value), percent-encoded here.
  ClientResponse Get(const std::string& path, const std::vector<std::pair<std::string, std::string>>& query);
  ClientResponse Post(const std::string& path, const std::string& json_body);
  ClientResponse Delete(const std::string& path);

 private:
  std::unique_ptr<ApiClientImpl> impl_;
};

}  // namespace server
