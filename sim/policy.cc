#include "sim/policy.h"

#include <algorithm>
#include <cmath>
#include <optional>

#include "sim/placement.h"

namespace sim {
namespace {

constexpr double kTwoPi = 2.0 * 3.14159265358979323846;
// Relative tolerance for "cables and genome agree" and "inside the bounds": a few ulps of the mapping's
// round trip, far below any physical significance.
constexpr double kAgreementTol = 1e-9;

double Clip01(double x) { return std::clamp(x, 0.0, 1.0); }

}  // namespace

Policy GenomeToPolicy(std::span<const double> genome, const RobotSpec& robot) {
  SIM_DEMAND(genome.size() == static_cast<size_t>(kGenomeSize));
  const double l_g = robot.cable_length_m();
  Policy policy;
  for (int i = 0; i < kNumCables; ++i) {
    const double* g = &genome[kGenesPerCable * i];
    CableSignal& c = policy.cables[i];
    c.C_m = l_g * (kCMinRatio + (kCMaxRatio - kCMinRatio) * g[0]);
    c.A_m = l_g * kAMaxRatio * g[1];
    c.omega_rad_s = kOmegaMax_rad_s * g[2];
    c.phi_rad = kTwoPi * g[3];
  }
  return policy;
}

std::vector<double> PolicyToGenome(const Policy& policy, const RobotSpec& robot) {
  const double l_g = robot.cable_length_m();
  std::vector<double> genome(kGenomeSize);
  for (int i = 0; i < kNumCables; ++i) {
    const CableSignal& c = policy.cables[i];
    double* g = &genome[kGenesPerCable * i];
    g[0] = Clip01((c.C_m / l_g - kCMinRatio) / (kCMaxRatio - kCMinRatio));
    g[1] = Clip01(c.A_m / (l_g * kAMaxRatio));
    g[2] = Clip01(c.omega_rad_s / kOmegaMax_rad_s);
    const double phi = std::fmod(std::fmod(c.phi_rad, kTwoPi) + kTwoPi, kTwoPi);
    g[3] = Clip01(phi / kTwoPi);
  }
  return genome;
}

nlohmann::json ToJson(const Policy& policy, const RobotSpec& robot) {
  nlohmann::json cables = nlohmann::json::array();
  for (const CableSignal& c : policy.cables) {
    cables.push_back(
        {{"C_m", c.C_m}, {"A_m", c.A_m}, {"omega_rad_s", c.omega_rad_s}, {"phi_rad", c.phi_rad}});
  }
  return {{"cables", cables}, {"genome", PolicyToGenome(policy, robot)}};
}

namespace {

bool Near(double a, double b, double scale) { return std::abs(a - b) <= kAgreementTol * scale; }

Result<Policy> CablesFromJson(const nlohmann::json& cables, const RobotSpec& robot) {
  if (!cables.is_array() || cables.size() != static_cast<size_t>(kNumCables)) {
    return InvalidField("cables", "must be an array of 24 cable signals");
  }
  const double l_g = robot.cable_length_m();
  Policy policy;
  for (int i = 0; i < kNumCables; ++i) {
    const std::string field = "cables[" + std::to_string(i) + "]";
    const nlohmann::json& c = cables[i];
    if (!c.is_object()) return InvalidField(field, "must be an object {C_m, A_m, omega_rad_s, phi_rad}");
    for (const auto& [key, value] : c.items()) {
      if (key != "C_m" && key != "A_m" && key != "omega_rad_s" && key != "phi_rad") {
        return InvalidField(field + "." + key, "unknown field");
      }
    }
    double values[4];
    const char* keys[4] = {"C_m", "A_m", "omega_rad_s", "phi_rad"};
    for (int k = 0; k < 4; ++k) {
      if (!c.contains(keys[k]) || !c[keys[k]].is_number() || !std::isfinite(c[keys[k]].get<double>())) {
        return InvalidField(field + "." + keys[k], "must be a finite number");
      }
      values[k] = c[keys[k]].get<double>();
    }
    const double c_lo = kCMinRatio * l_g, c_hi = kCMaxRatio * l_g, a_hi = kAMaxRatio * l_g;
    if (values[0] < c_lo * (1 - kAgreementTol) || values[0] > c_hi * (1 + kAgreementTol)) {
      return InvalidField(field + ".C_m",
                          "must be in [" + std::to_string(c_lo) + ", " + std::to_string(c_hi) + "]");
    }
    if (values[1] < 0 || values[1] > a_hi * (1 + kAgreementTol)) {
      return InvalidField(field + ".A_m", "must be in [0, " + std::to_string(a_hi) + "]");
    }
    if (values[2] < 0 || values[2] > kOmegaMax_rad_s * (1 + kAgreementTol)) {
      return InvalidField(field + ".omega_rad_s", "must be in [0, 4 pi]");
    }
    policy.cables[i] = {values[0], values[1], values[2], values[3]};
  }
  return policy;
}

}  // namespace

Result<Policy> PolicyFromJson(const nlohmann::json& j, const RobotSpec& robot) {
  if (!j.is_object()) return InvalidField("policy", "must be a JSON object with \"cables\" or \"genome\"");
  const bool has_cables = j.contains("cables") && !j["cables"].is_null();
  const bool has_genome = j.contains("genome") && !j["genome"].is_null();
  if (!has_cables && !has_genome) return InvalidField("cables", "a policy needs \"cables\" or \"genome\"");
  std::optional<Policy> from_genome;
  if (has_genome) {
    const nlohmann::json& g = j["genome"];
    if (!g.is_array() || g.size() != static_cast<size_t>(kGenomeSize)) {
      return InvalidField("genome", "must be an array of 96 numbers in [0, 1]");
    }
    std::vector<double> genome(kGenomeSize);
    for (int i = 0; i < kGenomeSize; ++i) {
      if (!g[i].is_number() || !(g[i].get<double>() >= 0.0 && g[i].get<double>() <= 1.0)) {
        return InvalidField("genome[" + std::to_string(i) + "]", "must be a number in [0, 1]");
      }
      genome[i] = g[i].get<double>();
    }
    from_genome = GenomeToPolicy(genome, robot);
  }
  if (!has_cables) return *from_genome;
  Result<Policy> from_cables = CablesFromJson(j["cables"], robot);
  if (!from_cables || !from_genome) return from_cables;
  // Both given: they must describe the same signals (phases compared modulo 2 pi).
  const double l_g = robot.cable_length_m();
  for (int i = 0; i < kNumCables; ++i) {
    const CableSignal& a = from_cables->cables[i];
    const CableSignal& b = from_genome->cables[i];
    const double dphi = std::remainder(a.phi_rad - b.phi_rad, kTwoPi);
    if (!Near(a.C_m, b.C_m, l_g) || !Near(a.A_m, b.A_m, l_g) ||
        !Near(a.omega_rad_s, b.omega_rad_s, kOmegaMax_rad_s) || !Near(dphi, 0.0, kTwoPi)) {
      return InvalidField("cables[" + std::to_string(i) + "]", "disagrees with \"genome\"");
    }
  }
  // The genome is the optimiser's exact value; prefer it so that stored policies re-evaluate bit for bit.
  return *from_genome;
}

Policy HandcodedPolicy(const RobotSpec& robot, double omega_rad_s, double direction_rad) {
  // Hand-set amplitudes: every triangle's cables swing between 0.6 and 1.0 l_g around 0.8 l_g (inside the
  // genome bounds, so the policy is representable as a genome).
  constexpr double kCRatio = 0.8, kARatio = 0.2;
  const double l_g = robot.cable_length_m();
  // Travelling wave: the phase of a triangle is its angular position around the rolling axis (horizontal,
  // perpendicular to the heading) in the placed robot, so that contraction sweeps over the faces in turn.
  const auto nodes = PlacedNodePositions(robot);
  const double hx = std::cos(direction_rad), hy = std::sin(direction_rad);
  double com[3] = {0, 0, 0};
  for (const auto& p : nodes) {
    for (int k = 0; k < 3; ++k) com[k] += p[k] / kNumNodes;
  }
  Policy policy;
  for (const auto& triangle : kTriangles) {
    double centroid[3] = {0, 0, 0};
    for (int cable : triangle) {
      for (int end : kCables[cable]) {
        for (int k = 0; k < 3; ++k) centroid[k] += (nodes[end][k] - com[k]) / 6.0;
      }
    }
    const double along = centroid[0] * hx + centroid[1] * hy;
    const double angle = std::atan2(centroid[2], along);
    const double phi = std::fmod(std::fmod(-angle, kTwoPi) + kTwoPi, kTwoPi);
    for (int cable : triangle) policy.cables[cable] = {kCRatio * l_g, kARatio * l_g, omega_rad_s, phi};
  }
  return policy;
}

Policy HandcodedGenomeToPolicy(std::span<const double> reduced_genome, const RobotSpec& robot) {
  SIM_DEMAND(reduced_genome.size() == static_cast<size_t>(kHandcodedGenomeSize));
  return HandcodedPolicy(robot, kOmegaMax_rad_s * reduced_genome[0], kTwoPi * reduced_genome[1]);
}

}  // namespace sim
