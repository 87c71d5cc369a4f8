#include "optim/json_util.h"

#include <algorithm>
#include <cmath>
#include <cstring>
#include <limits>
#include <string>

namespace optim::internal {

nlohmann::json ScoreToJson(double score) {
  if (std::isfinite(score)) return score;
  if (std::isnan(score)) return "nan";
  return score > 0 ? "inf" : "-inf";
}

Result<double> ScoreFromJson(const nlohmann::json& j, const std::string& field) {
  if (j.is_number()) return j.get<double>();
  if (j.is_string()) {
    const auto& s = j.get_ref<const std::string&>();
    if (s == "inf") return std::numeric_limits<double>::infinity();
    if (s == "-inf") return -std::numeric_limits<double>::infinity();
    if (s == "nan") return std::numeric_limits<double>::quiet_NaN();
  }
  return InvalidState(field, "a score must be a number or \"inf\", \"-inf\", \"nan\"");
}

nlohmann::json ScoreForDisplay(double score) {
  if (std::isfinite(score)) return score;
  return nullptr;
}

Result<std::vector<double>> GenesFromJson(const nlohmann::json& j, size_t size, const std::string& field) {
  if (!j.is_array() || j.size() != size) {
    return InvalidState(field, "must be an array of " + std::to_string(size) + " genes");
  }
  std::vector<double> genes;
  genes.reserve(size);
  // The offending gene's path is built only for the error: a checkpoint holds thousands of genes.
  const auto gene_field = [&](size_t i) { return field + "[" + std::to_string(i) + "]"; };
  for (size_t i = 0; i < size; ++i) {
    const nlohmann::json& value = j[i];
    if (!value.is_number()) return InvalidState(gene_field(i), "genes must be numbers");
    const double gene = value.get<double>();
    if (!(gene >= 0.0 && gene <= 1.0)) return InvalidState(gene_field(i), "genes must lie in [0, 1]");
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
