#include "sim/json_fields.h"

#include <cmath>

namespace sim::internal {

FieldReader::FieldReader(const nlohmann::json& object, std::string prefix)
    : object_(object), prefix_(std::move(prefix)) {
  if (!object_.is_object()) error_ = InvalidField(prefix_, "must be a JSON object");
}

const nlohmann::json* FieldReader::Raw(const char* key) {
  known_.insert(key);
  if (error_ || !object_.contains(key)) return nullptr;
  return &object_.at(key);
}

void FieldReader::Fail(const std::string& key, const std::string& message) {
  if (!error_) error_ = InvalidField(Path(key), message);
}

void FieldReader::Number(const char* key, double* out, double min, double max) {
  const nlohmann::json* v = Raw(key);
  if (!v) return;
  if (!v->is_number()) return Fail(key, "must be a number");
  const double x = v->get<double>();
  if (!std::isfinite(x) || x < min || x > max) {
    return Fail(key, "must be in [" + nlohmann::json(min).dump() + ", " + nlohmann::json(max).dump() +
                         "], got " + v->dump());
  }
  *out = x;
}

void FieldReader::Integer(const char* key, long long* out, long long min, long long max) {
  const nlohmann::json* v = Raw(key);
  if (!v) return;
  if (!v->is_number_integer()) return Fail(key, "must be an integer");
  if (v->is_number_unsigned() && v->get<unsigned long long>() > static_cast<unsigned long long>(max)) {
    return Fail(key, "must be in [" + std::to_string(min) + ", " + std::to_string(max) + "]");
  }
  const long long x = v->get<long long>();
  if (x < min || x > max) {
    return Fail(key,
                "must be in [" + std::to_string(min) + ", " + std::to_string(max) + "], got " + v->dump());
  }
  *out = x;
}

void FieldReader::Bool(const char* key, bool* out) {
  const nlohmann::json* v = Raw(key);
  if (!v) return;
  if (!v->is_boolean()) return Fail(key, "must be true or false");
  *out = v->get<bool>();
}

std::optional<Error> FieldReader::Finish() {
  if (!error_) {
    for (const auto& [key, value] : object_.items()) {
      if (!known_.count(key)) {
        error_ = InvalidField(Path(key), "unknown field");
        break;
      }
    }
  }
  return error_;
}

}  // namespace sim::internal
