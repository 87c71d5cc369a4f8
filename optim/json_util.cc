#include "optim/json_util.h"

#include <algorithm>
#include <cmath>
#include <cstring>
#include <limits>
#include <stdexcept>

namespace optim::internal {

FieldReader::FieldReader(const nlohmann::json& object, std::string prefix)
    : object_(object), prefix_(std::move(prefix)) {
  if (!object_.is_object()) error_ = InvalidField(prefix_, "must be a JSON object");
}

const nlohmann::json* FieldReader::Find(const char* key) {
  if (error_) return nullptr;
  known_.insert(key);
  const auto it = object_.find(key);
  return it == object_.end() ? nullptr : &*it;
}

void FieldReader::Integer(const char* key, int64_t* out, int64_t min, int64_t max) {
  const nlohmann::json* value = Find(key);
  if (value == nullptr) return;
  if (!value->is_number_integer()) {
    Fail(Path(key), "must be an integer");
    return;
  }
  // Unsigned values above int64 range are out of range too.
  if (value->is_number_unsigned() && value->get<uint64_t>() > static_cast<uint64_t>(max)) {
    Fail(Path(key), "must be in [" + std::to_string(min) + ", " + std::to_string(max) + "]");
    return;
  }
  const int64_t v = value->get<int64_t>();
  if (v < min || v > max) {
    Fail(Path(key),
         "must be in [" + std::to_string(min) + ", " + std::to_string(max) + "], got " + std::to_string(v));
    return;
  }
  *out = v;
}

void FieldReader::Int(const char* key, int* out, int min, int max) {
  int64_t v = *out;
  Integer(key, &v, min, max);
  *out = static_cast<int>(v);
}

void FieldReader::Number(const char* key, double* out, double min, double max) {
  const nlohmann::json* value = Find(key);
  if (value == nullptr) return;
  if (!value->is_number()) {
    Fail(Path(key), "must be a number");
    return;
  }
  const double v = value->get<double>();
  if (!std::isfinite(v) || v < min || v > max) {
    Fail(Path(key), "must be a finite number in [" + nlohmann::json(min).dump() + ", " +
                        nlohmann::json(max).dump() + "], got " + nlohmann::json(v).dump());
    return;
  }
  *out = v;
}

void FieldReader::Bool(const char* key, bool* out) {
  const nlohmann::json* value = Find(key);
  if (value == nullptr) return;
  if (!value->is_boolean()) {
    Fail(Path(key), "must be true or false");
    return;
  }
  *out = value->get<bool>();
}

void FieldReader::String(const char* key, std::string* out) {
  const nlohmann::json* value = Find(key);
  if (value == nullptr) return;
  if (!value->is_string()) {
    Fail(Path(key), "must be a string");
    return;
  }
  *out = value->get<std::string>();
}

const nlohmann::json* FieldReader::Raw(const char* key) { return Find(key); }

void FieldReader::Fail(const std::string& field, const std::string& message) {
  if (!error_) error_ = InvalidField(field, message);
}

std::optional<Error> FieldReader::Finish(const std::string& allowed_hint) {
  if (error_) return error_;
  for (const auto& [key, value] : object_.items()) {
    if (known_.count(key) == 0) {
      std::string message = "unknown key";
      if (!allowed_hint.empty()) message += " (allowed: " + allowed_hint + ")";
      error_ = InvalidField(Path(key), message);
      return error_;
    }
  }
  return std::nullopt;
}

nlohmann::json ScoreToJson(double score) {
  if (std::isfinite(score)) return score;
  if (std::isnan(score)) return "nan";
  return score > 0 ? "inf" : "-inf";
}

double ScoreFromJson(const nlohmann::json& j) {
  if (j.is_number()) return j.get<double>();
  if (j.is_string()) {
    const auto& s = j.get_ref<const std::string&>();
    if (s == "inf") return std::numeric_limits<double>::infinity();
    if (s == "-inf") return -std::numeric_limits<double>::infinity();
    if (s == "nan") return std::numeric_limits<double>::quiet_NaN();
  }
  throw std::invalid_argument("a score must be a number or \"inf\", \"-inf\", \"nan\"");
}

nlohmann::json ScoreForDisplay(double score) {
  if (std::isfinite(score)) return score;
  return nullptr;
}

std::vector<double> GenesFromJson(const nlohmann::json& j, size_t size) {
  if (!j.is_array() || j.size() != size) {
    throw std::invalid_argument("must be an array of " + std::to_string(size) + " genes");
  }
  std::vector<double> genes;
  genes.reserve(size);
  for (const auto& value : j) {
    if (!value.is_number()) throw std::invalid_argument("genes must be numbers");
    const double gene = value.get<double>();
    if (!(gene >= 0.0 && gene <= 1.0)) throw std::invalid_argument("genes must lie in [0, 1]");
    genes.push_back(gene);
  }
  return genes;
}

bool BitEqual(std::span<const double> a, std::span<const double> b) {
  return a.size() == b.size() && (a.empty() || std::memcmp(a.data(), b.data(), a.size_bytes()) == 0);
}

std::vector<double> ClipToBox(std::span<const double> genes) {
  std::vector<double> out(genes.begin(), genes.end());
  for (double& gene : out) gene = std::clamp(gene, 0.0, 1.0);
  return out;
}

double WrapUnit(double x) {
  if (!std::isfinite(x)) return 0.0;
  const double wrapped = x - std::floor(x);
  // x - floor(x) rounds up to 1 for tiny negative x.
  return wrapped < 1.0 ? wrapped : 0.0;
}

}  // namespace optim::internal
