#include "sim/policy.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <optional>

#include "base/demand.h"
#include "sim/placement.h"

namespace sim {
namespace {

using base::kTwoPi;
// Relative tolerance for "cables and genome agree" and "inside the bounds": a few ulps of the mapping's
// round trip, far below any physical significance.
constexpr double kAgreementTol = 1e-9;

constexpr const char* kNeedsSignals = "a policy needs \"cables\" or \"genome\"";

double Clip01(double x) { return std::clamp(x, 0.0, 1.0); }

}  // namespace

Policy GenomeToPolicy(std::span<const double> genome, const RobotSpec& robot) {
  BASE_DEMAND(genome.size() == static_cast<size_t>(kGenomeSize));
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
  for (const CableSignal& c : policy.cables) cables.push_back(CableSignalFields().Write(c));
  return {{"cables", cables}, {"genome", PolicyToGenome(policy, robot)}};
}

const base::Fields<CableSignal>& CableSignalFields() {
  constexpr double kAny = std::numeric_limits<double>::max();
  static const auto* fields =
      &(*new base::Fields<CableSignal>(
            "One cable's target rest length y(t) = C + A sin(omega t + phi), t from the start of control."))
           .Number("C_m", &CableSignal::C_m, 0.0, kAny, "m", "mean C, in [0.5, 1] x l_g = sqrt(6)/4 L")
           .Required()
           .Number("A_m", &CableSignal::A_m, 0.0, kAny, "m", "amplitude A, in [0, 0.3] x l_g")
           .Required()
           .Number("omega_rad_s", &CableSignal::omega_rad_s, 0.0, kAny, "rad/s",
                   "angular frequency omega, in [0, 4 pi]")
           .Required()
           .Number("phi_rad", &CableSignal::phi_rad, -kAny, kAny, "rad", "phase phi")
           .Required();
  return *fields;
}

const base::Fields<PolicySignals>& PolicySignalsFields() {
  static const auto* fields =
      &(*new base::Fields<PolicySignals>(
            "An open-loop policy (DESIGN.md §5): \"cables\", \"genome\" or both (then they must agree)."))
           .ObjectArray("cables", &PolicySignals::cables, CableSignalFields(), kNumCables, kNumCables,
                        "the 24 cable signals")
           .Nullable()
           .NumberArray("genome", &PolicySignals::genome, 0.0, 1.0, kGenomeSize, kGenomeSize, "",
                        "the normalised genome: C, A, omega, phi of cable i in genes 4i..4i+3")
           .Nullable()
           .Check([](const PolicySignals& p, const std::string& prefix, base::FieldErrors& errors) {
             if (p.cables.empty() && p.genome.empty()) {
               errors.Add(base::FieldPath(prefix, "cables"), kNeedsSignals);
             }
           });
  return *fields;
}

namespace {

bool Near(double a, double b, double scale) { return std::abs(a - b) <= kAgreementTol * scale; }

// The robot-dependent bounds of one signal's key, with the agreement tolerance.
void CheckBound(double value, double lo, double hi, const std::string& path, base::FieldErrors& errors) {
  if (value < lo * (1 - kAgreementTol) || value > hi * (1 + kAgreementTol)) {
    errors.Add(path, "must be in [" + base::ShortestNumber(lo) + ", " + base::ShortestNumber(hi) + "], got " +
                         base::ShortestNumber(value));
  }
}

}  // namespace

std::optional<Policy> PolicyFromSignals(const PolicySignals& signals, const RobotSpec& robot,
                                        const std::string& prefix, base::FieldErrors& errors) {
  const size_t before = errors.size();
  if (signals.cables.empty() && signals.genome.empty()) {
    errors.Add(base::FieldPath(prefix, "cables"), kNeedsSignals);
    return std::nullopt;
  }
  std::optional<Policy> from_genome;
  if (!signals.genome.empty()) from_genome = GenomeToPolicy(signals.genome, robot);
  if (signals.cables.empty()) return from_genome;
  const double l_g = robot.cable_length_m();
  Policy from_cables;
  for (int i = 0; i < kNumCables; ++i) {
    const std::string field = base::FieldPath(prefix, "cables[" + std::to_string(i) + "]");
    const CableSignal& c = signals.cables[i];
    CheckBound(c.C_m, kCMinRatio * l_g, kCMaxRatio * l_g, field + ".C_m", errors);
    CheckBound(c.A_m, 0, kAMaxRatio * l_g, field + ".A_m", errors);
    CheckBound(c.omega_rad_s, 0, kOmegaMax_rad_s, field + ".omega_rad_s", errors);
    from_cables.cables[i] = c;
  }
  if (errors.size() != before) return std::nullopt;
  if (!from_genome) return from_cables;
  // Both given: they must describe the same signals (phases compared modulo 2 pi).
  for (int i = 0; i < kNumCables; ++i) {
    const CableSignal& a = from_cables.cables[i];
    const CableSignal& b = from_genome->cables[i];
    const double dphi = std::remainder(a.phi_rad - b.phi_rad, kTwoPi);
    if (!Near(a.C_m, b.C_m, l_g) || !Near(a.A_m, b.A_m, l_g) ||
        !Near(a.omega_rad_s, b.omega_rad_s, kOmegaMax_rad_s) || !Near(dphi, 0.0, kTwoPi)) {
      errors.Add(base::FieldPath(prefix, "cables[" + std::to_string(i) + "]"), "disagrees with \"genome\"");
      return std::nullopt;
    }
  }
  // The genome is the optimiser's exact value; prefer it so that stored policies re-evaluate bit for bit.
  return from_genome;
}

Result<Policy> PolicyFromJson(const nlohmann::json& j, const RobotSpec& robot) {
  if (!j.is_object()) return InvalidField("policy", "must be an object with \"cables\" or \"genome\"");
  nlohmann::json signals = nlohmann::json::object();
  for (const char* key : {"cables", "genome"}) {
    if (j.contains(key)) signals[key] = j.at(key);
  }
  base::FieldErrors errors;
  const PolicySignals read = PolicySignalsFields().Read(signals, "", errors);
  std::optional<Policy> policy;
  if (errors.empty()) policy = PolicyFromSignals(read, robot, "", errors);
  if (!errors.empty()) return InvalidField(errors.front().field, errors.front().message);
  return *policy;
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
  BASE_DEMAND(reduced_genome.size() == static_cast<size_t>(kHandcodedGenomeSize));
  return HandcodedPolicy(robot, kOmegaMax_rad_s * reduced_genome[0], kTwoPi * reduced_genome[1]);
}

}  // namespace sim
