// Internal: checked reading of JSON objects with errors naming the field, and the JSON encodings of
// scores (which may be +-infinity) shared by the algorithms' saved states.
#pragma once

#include <cmath>
#include <cstdint>
#include <nlohmann/json.hpp>
#include <optional>
#include <set>
#include <span>
#include <string>
#include <vector>

#include "optim/error.h"

namespace optim::internal {

// Reads keys of one JSON object, remembering which were read so that unknown keys can be rejected.
// The first problem found is kept; later reads become no-ops. Thread safety: none.
class FieldReader {
 public:
  // Reads `object`, whose dotted path is `prefix` ("algorithm"). A non-object is reported at once.
  FieldReader(const nlohmann::json& object, std::string prefix);

  // Reads an integer (a JSON integer, not a float) in [min, max] into *out if the key is present.
  void Integer(const char* key, int64_t* out, int64_t min, int64_t max);
  // The same for an int destination.
  void Int(const char* key, int* out, int min, int max);
  // Reads a finite number in [min, max] into *out if the key is present.
  void Number(const char* key, double* out, double min, double max);
  // Reads a boolean into *out if the key is present.
  void Bool(const char* key, bool* out);
  // Reads a string into *out if the key is present.
  void String(const char* key, std::string* out);
  // The JSON value of a key for custom parsing, or nullptr when absent; marks the key as known.
  const nlohmann::json* Raw(const char* key);
  // Records a problem at the dotted path `field` (used by custom parsers) unless one is already kept.
  void Fail(const std::string& field, const std::string& message);
  // Rejects keys that no read asked for, naming `allowed_hint` in the message. Returns the first
  // problem, if any.
  std::optional<Error> Finish(const std::string& allowed_hint = "");

  // The dotted path of `key` below this object.
  std::string Path(const std::string& key) const { return prefix_.empty() ? key : prefix_ + "." + key; }
  // Whether a problem was found.
  bool failed() const { return error_.has_value(); }

 private:
  const nlohmann::json* Find(const char* key);

  const nlohmann::json& object_;
  std::string prefix_;
  std::set<std::string> known_;
  std::optional<Error> error_;
};

// A score as JSON: the number when finite, else the string "inf", "-inf" or "nan" (JSON has no
// non-finite numbers). Pure.
nlohmann::json ScoreToJson(double score);
// The inverse of ScoreToJson. Throws std::invalid_argument on anything else.
double ScoreFromJson(const nlohmann::json& j);
// A score as shown to people (population views, statistics): the number when finite, else null.
nlohmann::json ScoreForDisplay(double score);

// A score with NaN replaced by -infinity, so that scores are totally ordered (NaN ranks worst).
inline double SanitizeScore(double score) { return score != score ? -HUGE_VAL : score; }

// Reads an array of `size` genes, each a finite number in [0, 1]. Throws std::invalid_argument naming
// the problem otherwise.
std::vector<double> GenesFromJson(const nlohmann::json& j, size_t size);

// Whether two gene vectors are equal bit for bit (so -0.0 != 0.0 and NaN == NaN of the same payload).
bool BitEqual(std::span<const double> a, std::span<const double> b);

// Clips every gene to [0, 1].
std::vector<double> ClipToBox(std::span<const double> genes);

// x mod 1, in [0, 1): a periodic gene (a phase) moved past either end of the box comes back at the
// other. Non-finite x is returned as 0.
double WrapUnit(double x);

}  // namespace optim::internal
