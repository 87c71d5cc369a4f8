// Internal: the JSON encodings of scores (which may be +-infinity) and genes shared by the algorithms'
// saved states.
#pragma once

#include <cmath>
#include <cstdint>
#include <nlohmann/json.hpp>
#include <optional>
#include <span>
#include <string>
#include <vector>

#include "optim/error.h"

namespace optim::internal {

// A score as JSON: the number when finite, else the string "inf", "-inf" or "nan" (JSON has no
// non-finite numbers). Pure.
nlohmann::json ScoreToJson(double score);
// The inverse of ScoreToJson; anything else is an invalid_state Error on `field` (the dotted path of `j`
// in the saved state, "state.fitness[2]").
Result<double> ScoreFromJson(const nlohmann::json& j, const std::string& field);
// A score as shown to people (population views, statistics): the number when finite, else null.
nlohmann::json ScoreForDisplay(double score);

// A score with NaN replaced by -infinity, so that scores are totally ordered (NaN ranks worst).
inline double SanitizeScore(double score) { return score != score ? -HUGE_VAL : score; }

// Reads an array of `size` genes, each a finite number in [0, 1]; otherwise an invalid_state Error on
// `field` (the dotted path of `j`, "state.members[3]"), or on the offending gene ("state.members[3][5]").
Result<std::vector<double>> GenesFromJson(const nlohmann::json& j, size_t size, const std::string& field);

// Whether two gene vectors are equal bit for bit (so -0.0 != 0.0 and NaN == NaN of the same payload).
bool BitEqual(std::span<const double> a, std::span<const double> b);

// Clips every gene to [0, 1].
std::vector<double> ClipToBox(std::span<const double> genes);

// x mod 1, in [0, 1): a periodic gene (a phase) moved past either end of the box comes back at the
// other. Non-finite x is returned as 0.
double WrapUnit(double x);

}  // namespace optim::internal
