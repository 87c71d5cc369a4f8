// Internal: checked reading of JSON objects into structs, with errors that name the field.
#pragma once

#include <nlohmann/json.hpp>
#include <set>
#include <string>

#include "sim/error.h"

namespace sim::internal {

// Reads keys of one JSON object, remembering which were used so that unknown keys can be rejected.
// The first problem found is kept; later reads become no-ops. Thread safety: none.
class FieldReader {
 public:
  FieldReader(const nlohmann::json& object, std::string prefix);

  // Reads a finite number in [min, max] into *out if the key is present.
  void Number(const char* key, double* out, double min, double max);
  // Reads an integer in [min, max] into *out if the key is present.
  void Integer(const char* key, long long* out, long long min, long long max);
  void Bool(const char* key, bool* out);
  // The JSON value of a key for custom parsing, or nullptr; marks the key as known.
  const nlohmann::json* Raw(const char* key);
  // Records a problem with `key` (used by custom parsers).
  void Fail(const std::string& key, const std::string& message);
  // Rejects keys that no read asked for. Returns the first problem, if any.
  std::optional<Error> Finish();

  std::string Path(const std::string& key) const { return prefix_.empty() ? key : prefix_ + "." + key; }
  bool failed() const { return error_.has_value(); }

 private:
  const nlohmann::json& object_;
  std::string prefix_;
  std::set<std::string> known_;
  std::optional<Error> error_;
};

}  // namespace sim::internal
