#include "server/http.h"

#include <algorithm>
#include <cctype>
#include <charconv>
#include <cmath>
#include <cstdlib>
#include <type_traits>
#include <utility>

namespace server {

std::optional<std::string> HttpRequest::Query(const std::string& name) const {
  auto it = query.find(name);
  if (it == query.end()) return std::nullopt;
  return it->second;
}

std::optional<std::string> HttpRequest::Header(const std::string& name) const {
  for (const auto& [key, value] : headers) {
    if (key.size() == name.size() && std::equal(key.begin(), key.end(), name.begin(), [](char a, char b) {
          return std::tolower(static_cast<unsigned char>(a)) == std::tolower(static_cast<unsigned char>(b));
        }))
      return value;
  }
  return std::nullopt;
}

Reply JsonReply(const nlohmann::json& body, int status) {
  Reply reply;
  reply.status = status;
  reply.body = DumpJson(body);
  return reply;
}

Expected<nlohmann::json> ParseJsonBody(const HttpRequest& request) {
  // The bounded parser (base/json.h): report where the syntax broke, or the depth bound, never what the
  // parser said about internals.
  if (request.body.empty()) return BadRequest("The request body is empty; a JSON object is expected.");
  auto body = base::ParseJson(request.body);
  if (!body) return BadRequest("The request body " + body.error().message + ".");
  return std::move(body).value();
}

template <class T>
Expected<T> ParseIntegerParam(const std::string& text, const std::string& field, T min, T max) {
  T value = 0;
  const char* end = text.data() + text.size();
  auto [ptr, ec] = std::from_chars(text.data(), end, value);
  if (text.empty() || ec != std::errc() || ptr != end) {
    return InvalidField(
        field, std::string(std::is_signed_v<T> ? "must be an integer" : "must be an unsigned integer") +
                   ", got '" + text.substr(0, 40) + "'");
  }
  if (value < min || value > max) {
    return InvalidField(field, "must be in [" + std::to_string(min) + ", " + std::to_string(max) + "], got " +
                                   std::to_string(value));
  }
  return value;
}
template Expected<int64_t> ParseIntegerParam(const std::string&, const std::string&, int64_t, int64_t);
template Expected<uint64_t> ParseIntegerParam(const std::string&, const std::string&, uint64_t, uint64_t);

Expected<double> ParseDoubleParam(const std::string& text, const std::string& field, double min, double max) {
  char* end = nullptr;
  const double value = text.empty() ? 0.0 : std::strtod(text.c_str(), &end);
  if (text.empty() || end != text.c_str() + text.size() || !std::isfinite(value)) {
    return InvalidField(field, "must be a number, got '" + text.substr(0, 40) + "'");
  }
  if (value < min || value > max) {
    return InvalidField(field, "must be in [" + nlohmann::json(min).dump() + ", " +
                                   nlohmann::json(max).dump() + "], got " + nlohmann::json(value).dump());
  }
  return value;
}

bool ConstantTimeEquals(const std::string& a, const std::string& b) {
  // Fold every byte of the longer string so the time does not reveal the first mismatch.
  const size_t n = std::max(a.size(), b.size());
  unsigned char diff = a.size() == b.size() ? 0 : 1;
  for (size_t i = 0; i < n; ++i) {
    const unsigned char x = i < a.size() ? static_cast<unsigned char>(a[i]) : 0;
    const unsigned char y = i < b.size() ? static_cast<unsigned char>(b[i]) : 0;
    diff |= static_cast<unsigned char>(x ^ y);
  }
  return diff == 0;
}

}  // namespace server
