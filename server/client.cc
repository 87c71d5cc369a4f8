#include "server/client.h"

#include <httplib.h>

namespace server {

class ApiClientImpl {
 public:
  ApiClientImpl(const std::string& url, const std::string& token, int timeout_s)
      : client(url.size() > 1 && url.back() == '/' ? url.substr(0, url.size() - 1) : url) {
    client.set_connection_timeout(timeout_s, 0);
    client.set_read_timeout(timeout_s, 0);
    client.set_write_timeout(timeout_s, 0);
    if (!token.empty()) headers.emplace("Authorization", "Bearer " + token);
  }

  ClientResponse From(const httplib::Result& result) {
    ClientResponse response;
    if (!result) {
      // A refused or failed connect reads better in words than as httplib's enum name.
      response.error = result.error() == httplib::Error::Connection ? "connection refused or host unreachable"
                                                                    : httplib::to_string(result.error());
      return response;
    }
    response.ok = true;
    response.status = result->status;
    response.body = result->body;
    response.content_type = result->get_header_value("Content-Type");
    response.location = result->get_header_value("Location");
    return response;
  }

  httplib::Client client;
  httplib::Headers headers;
};

ApiClient::ApiClient(const std::string& url, const std::string& token, int timeout_s)
    : impl_(std::make_unique<ApiClientImpl>(url, token, timeout_s)) {}

ApiClient::~ApiClient() = default;
ApiClient::ApiClient(ApiClient&&) noexcept = default;
ApiClient& ApiClient::operator=(ApiClient&&) noexcept = default;

ClientResponse ApiClient::Get(const std::string& path) {
  return impl_->From(impl_->client.Get(path.c_str(), impl_->headers));
}

ClientResponse ApiClient::Get(const std::string& path,
                              const std::vector<std::pair<std::string, std::string>>& query) {
  const httplib::Params params(query.begin(), query.end());
  return impl_->From(impl_->client.Get(path, params, impl_->headers));
}

ClientResponse ApiClient::Post(const std::string& path, const std::string& json_body) {
  return impl_->From(impl_->client.Post(path.c_str(), impl_->headers, json_body, "application/json"));
}

ClientResponse ApiClient::Delete(const std::string& path) {
  return impl_->From(impl_->client.Delete(path.c_str(), impl_->headers));
}

}  // namespace server
