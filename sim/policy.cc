#include "sim/policy.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <optional>

#include "base/demand.h"
#include "sim/controller.h"
#include "sim/placement.h"

namespace sim {
namespace {

using base::kTwoPi;
// Relative tolerance for "cables and genome agree" and "inside the bounds": a few ulps of the mapping's
// round trip, far below any physical significance.
constexpr double kAgreementTol = 1e-9;

constexpr const char* kNeedsSignals = "a policy needs \"cables\" or \"genome\"";

}  // namespace

const std::string& PolicyKindName(PolicyKind kind) { return FamilyOf(kind).name; }

std::optional<PolicyKind> PolicyKindNamed(const std::string& name) {
  for (const PolicyFamily& family : PolicyFamilies()) {
    if (family.name == name) return family.kind;
  }
  return std::nullopt;
}

namespace {

// The parameters block of a family other than the sinusoid, in physical units: its key and its JSON.
const char* ParametersKey(PolicyKind kind) { return kind == PolicyKind::kCpg ? "oscillators" : "gains"; }

nlohmann::json ParametersJson(const Policy& policy) {
  if (policy.kind == PolicyKind::kCpg) {
    nlohmann::json oscillators = nlohmann::json::array();
    for (int i = 0; i < kNumCables; ++i) {
      nlohmann::json o = CableSignalFields().Write(policy.cables[i]);
      o["coupling_per_s"] = policy.oscillators[i].coupling_per_s;
      o["reset_phase_rad"] = policy.oscillators[i].reset_phase_rad;
      o["reset_gain"] = policy.oscillators[i].reset_gain;
      oscillators.push_back(std::move(o));
    }
    return oscillators;
  }
  const FeedbackGains& k = policy.feedback;
  return {{"C_m", k.C_m},           {"A_m", k.A_m},         {"bias", k.bias},
          {"along", k.along},       {"height", k.height},   {"along_height", k.along_height},
          {"lateral2", k.lateral2}, {"contact", k.contact}, {"roll_rate", k.roll_rate}};
}

// Whether a given parameters block says what the derived one does: the same shape, numbers within the
// agreement tolerance of the larger magnitude (at least 1). Arrays and objects nest two deep at most.
bool SameParameters(const nlohmann::json& given, const nlohmann::json& derived, int depth = 0) {
  if (derived.is_number()) {
    if (!given.is_number()) return false;
    const double a = given.get<double>(), b = derived.get<double>();
    return std::abs(a - b) <= kAgreementTol * std::max({1.0, std::abs(a), std::abs(b)});
  }
  if (depth > 2 || given.type() != derived.type() || given.size() != derived.size()) return false;
  if (derived.is_array()) {
    for (size_t i = 0; i < derived.size(); ++i) {
      if (!SameParameters(given[i], derived[i], depth + 1)) return false;
    }
    return true;
  }
  for (const auto& [key, value] : derived.items()) {
    if (!given.contains(key) || !SameParameters(given.at(key), value, depth + 1)) return false;
  }
  return true;
}

}  // namespace

nlohmann::json ToJson(const Policy& policy, const RobotSpec& robot) {
  if (policy.kind != PolicyKind::kSinusoid) {
    return {{"kind", PolicyKindName(policy.kind)},
            {ParametersKey(policy.kind), ParametersJson(policy)},
            {"genome", PolicyToGenome(policy, robot)}};
  }
  nlohmann::json cables = nlohmann::json::array();
  for (const CableSignal& c : policy.cables) cables.push_back(CableSignalFields().Write(c));
  return {{"cables", cables}, {"genome", PolicyToGenome(policy, robot)}};
}

nlohmann::json ExactPolicyJson(const Policy& policy, const nlohmann::json& given, const RobotSpec& robot) {
  if (policy.kind != PolicyKind::kSinusoid) {
    return {{"kind", PolicyKindName(policy.kind)}, {"genome", given.at("genome")}};
  }
  nlohmann::json exact = {{"cables", ToJson(policy, robot).at("cables")}};
  if (given.is_object() && given.contains("genome")) exact["genome"] = given.at("genome");
  return exact;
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
  static const auto* fields = [] {
    size_t largest = 0;
    std::vector<std::pair<std::string, PolicyKind>> kinds;
    for (const PolicyFamily& family : PolicyFamilies()) {
      largest = std::max(largest, static_cast<size_t>(family.genome_size));
      kinds.emplace_back(family.name, family.kind);
    }
    // A parameters block as given; PolicyFromSignals compares it with the genome's.
    const auto parameters = [](const char* key, const char* type, const char* doc) {
      return std::tuple(
          key, type, doc,
          [](const nlohmann::json& v, const std::string&, PolicySignals& out, base::FieldErrors&) {
            out.parameters = v;
          },
          [](const PolicySignals& p) { return p.parameters; });
    };
    auto* f = new base::Fields<PolicySignals>(
        "A policy (DESIGN.md §5, docs/model.md \"Controllers\"): its kind; a sinusoid's \"cables\", "
        "\"genome\" or both (then they must agree); another family's \"genome\".");
    f->Enum("kind", &PolicySignals::kind, kinds, "the controller family (absent: sinusoid)")
        .ObjectArray("cables", &PolicySignals::cables, CableSignalFields(), kNumCables, kNumCables,
                     "a sinusoid's 24 cable signals")
        .Nullable()
        .NumberArray(
            "genome", &PolicySignals::genome, 0.0, 1.0, 1, largest, "",
            "the normalised genome of the family's layout: a sinusoid's C, A, omega, phi of cable i in "
            "genes 4i..4i+3 (96); cpg 7 genes a cable (168); feedback 9")
        .Nullable();
    for (const auto& [key, type, doc, read, write] :
         {parameters("oscillators", "array",
                     "a cpg policy's 24 oscillators in physical units (derived from the "
                     "genome; when given it must agree)"),
          parameters("gains", "object",
                     "a feedback policy's gains in physical units (derived from the genome; "
                     "when given it must agree)")}) {
      f->Custom(key, type, "", {{"type", {type, "null"}}}, read, write, "", doc);
    }
    f->Check([](const PolicySignals& p, const std::string& prefix, base::FieldErrors& errors) {
      if (p.cables.empty() && p.genome.empty()) errors.Add(base::FieldPath(prefix, "cables"), kNeedsSignals);
    });
    return f;
  }();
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

namespace {

// A policy of a family other than the sinusoid: its genome of the family's size, and its parameters
// block, when given, agreeing with it.
std::optional<Policy> FamilyPolicy(const PolicySignals& signals, const RobotSpec& robot,
                                   const std::string& prefix, base::FieldErrors& errors) {
  const PolicyFamily& family = FamilyOf(signals.kind);
  if (!signals.cables.empty()) {
    errors.Add(base::FieldPath(prefix, "cables"),
               "a " + family.name + " policy has no cables; give its genome");
    return std::nullopt;
  }
  if (signals.genome.size() != static_cast<size_t>(family.genome_size)) {
    errors.Add(base::FieldPath(prefix, "genome"), "a " + family.name + " policy needs a genome of " +
                                                      std::to_string(family.genome_size) + " genes, got " +
                                                      std::to_string(signals.genome.size()));
    return std::nullopt;
  }
  Policy policy = GenomeToPolicy(signals.kind, signals.genome, robot);
  const char* key = ParametersKey(signals.kind);
  if (!signals.parameters.is_null() && !SameParameters(signals.parameters, ParametersJson(policy))) {
    errors.Add(base::FieldPath(prefix, key), "disagrees with the genome (it is derived from the genome)");
    return std::nullopt;
  }
  return policy;
}

}  // namespace

std::optional<Policy> PolicyFromSignals(const PolicySignals& signals, const RobotSpec& robot,
                                        const std::string& prefix, base::FieldErrors& errors) {
  const size_t before = errors.size();
  if (signals.kind != PolicyKind::kSinusoid) return FamilyPolicy(signals, robot, prefix, errors);
  if (signals.genome.size() != 0 && signals.genome.size() != static_cast<size_t>(kGenomeSize)) {
    errors.Add(base::FieldPath(prefix, "genome"), "a sinusoid policy's genome has " +
                                                      std::to_string(kGenomeSize) + " genes, got " +
                                                      std::to_string(signals.genome.size()));
    return std::nullopt;
  }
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
  nlohmann::json given = nlohmann::json::object();
  for (const char* key : {"kind", "cables", "genome", "oscillators", "gains"}) {
    if (j.contains(key)) given[key] = j.at(key);
  }
  base::FieldErrors errors;
  const PolicySignals read = PolicySignalsFields().Read(given, "", errors);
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
