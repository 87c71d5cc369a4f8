// Policies of every controller family (DESIGN.md §5, §12; docs/model.md "Controllers") and the genome <->
// physical mapping. A family's genome layout, bounds and controller are its row in sim/controller.h.
#pragma once

#include <array>
#include <nlohmann/json.hpp>
#include <optional>
#include <span>
#include <string>
#include <vector>

#include "base/fields.h"
#include "base/reduced_genome.h"
#include "sim/error.h"
#include "sim/robot.h"

namespace sim {

inline constexpr int kGenesPerCable = 4;
inline constexpr int kGenomeSize = kNumCables * kGenesPerCable;  // 96

// Target rest length of one cable: y(t) = C + A sin(omega t + phi), t from the start of control.
struct CableSignal {
  double C_m = 0.0;
  double A_m = 0.0;
  double omega_rad_s = 0.0;
  double phi_rad = 0.0;
};

// The controller families (sim/controller.h has one row per family).
enum class PolicyKind {
  kSinusoid,  // open loop: y_i(t) = C_i + A_i sin(omega_i t + phi_i), the paper's
  kCpg,       // coupled oscillators with contact-triggered phase reset
  kFeedback,  // a map from the sensed state and the goal to every cable's target, shared by all cables
};

// One cable's oscillator of a cpg policy besides its signal (the CableSignal: C, A, omega and the start
// phase phi): its phase theta_i follows
//   d theta_i / dt = omega_i + coupling_i sum_{j in i's triangle} sin(theta_j - theta_i - (phi_j - phi_i)),
// and when a rod end of the cable starts touching the ground theta_i moves reset_gain x the way (the
// shorter way round) to reset_phase; y_i = C_i + A_i sin(theta_i).
struct CpgOscillator {
  double coupling_per_s = 0.0;  // [0, kCpgCouplingMax_per_s]
  double reset_phase_rad = 0.0;
  double reset_gain = 0.0;  // [0, 1]
};

// A feedback policy: every cable's target is y_i = C + A tanh(s_i), with the same gains for every cable,
//   s_i = bias + along a_i + height z_i + along_height a_i z_i + lateral2 l_i^2 + contact c_i
//         + roll_rate rho a_i,
// where u_i is the unit direction from the centre to cable i's midpoint (the rest geometry turned by the
// sensed orientation), a_i = u_i . g (g the goal direction, horizontal), z_i = u_i . up, l_i = u_i . (up x
// g), c_i the fraction of the cable's two rod ends sensed touching, and rho = w . (up x g) the sensed roll
// rate toward the goal (rad/s). The map is the same from every base face and toward every heading: one
// policy acts from any face and steers toward any goal.
struct FeedbackGains {
  double C_m = 0.0;
  double A_m = 0.0;
  double bias = 0.0, along = 0.0, height = 0.0, along_height = 0.0, lateral2 = 0.0, contact = 0.0,
         roll_rate = 0.0;  // each in [-kFeedbackGainMax, kFeedbackGainMax]
};

struct Policy {
  PolicyKind kind = PolicyKind::kSinusoid;
  std::array<CableSignal, kNumCables> cables{};  // sinusoid; cpg: each oscillator's C, A, omega, start phase
  std::array<CpgOscillator, kNumCables> oscillators{};  // cpg only
  FeedbackGains feedback{};                             // feedback only
};

inline constexpr double kCpgCouplingMax_per_s = 2.0;
inline constexpr double kFeedbackGainMax = 3.0;

// Bounds of the physical parameters, as fractions of l_g (DESIGN.md §5).
inline constexpr double kCMinRatio = 0.5, kCMaxRatio = 1.0, kAMaxRatio = 0.3;
inline constexpr double kOmegaMax_rad_s = base::kOmegaMax_rad_s;
inline constexpr double kTargetMin_m = 0.1, kTargetMaxRatio = 1.2;

// Maps a normalised genome in [0,1]^96 (agent i owns genes 4i..4i+3: C, A, omega, phi) to a sinusoid
// policy. Precondition: genome.size() == kGenomeSize, every gene in [0,1].
Policy GenomeToPolicy(std::span<const double> genome, const RobotSpec& robot);
// The policy of `kind` of a genome of its family's layout (sim/controller.h, FamilyOf(kind).genome_size).
Policy GenomeToPolicy(PolicyKind kind, std::span<const double> genome, const RobotSpec& robot);
// The inverse mapping (of the policy's kind); values outside the bounds are clipped to [0,1].
std::vector<double> PolicyToGenome(const Policy& policy, const RobotSpec& robot);

// A policy as given in JSON: its "kind" (absent: sinusoid), a sinusoid's "cables" (24 signals) and/or
// "genome"; another family's "genome" and, optionally, its parameters block ("oscillators" for cpg,
// "gains" for feedback) as given. An empty vector or null is an absent (or null) key.
struct PolicySignals {
  PolicyKind kind = PolicyKind::kSinusoid;
  std::vector<CableSignal> cables;
  std::vector<double> genome;
  nlohmann::json parameters;  // the "oscillators" or "gains" given
};

// The declared fields of one cable signal and of a policy as given (DESIGN.md §5): the one declaration
// behind the policy parser, its JSON Schema and its reference table. The bounds of C_m, A_m and
// omega_rad_s depend on the robot (fractions of l_g) and the genome's size on the kind: PolicyFromSignals
// checks them.
const base::Fields<CableSignal>& CableSignalFields();
const base::Fields<PolicySignals>& PolicySignalsFields();

// The policy of read `signals` on `robot`: a sinusoid's cables checked against the robot-dependent bounds
// and, when both are given, against the genome; another family's genome of its size, and its parameters
// block against it; reports at paths below `prefix` ("" for "cables[2].C_m"). The genome is preferred when
// given (it is the optimiser's exact value).
std::optional<Policy> PolicyFromSignals(const PolicySignals& signals, const RobotSpec& robot,
                                        const std::string& prefix, base::FieldErrors& errors);

// JSON of a policy. A sinusoid: {"cables": [...24], "genome": [...96]} (no "kind": the default). Another
// family: {"kind", its parameters in physical units ("oscillators": [...24] for cpg, "gains" for
// feedback; derived from the genome, for reading), "genome"}. PolicyFromJson reads "kind" (absent:
// sinusoid); for a sinusoid the "cables" and "genome" keys of an object, only one of them (the other is
// derived) or both (then they must agree); for another family "genome" (required), and its parameters
// block when given must agree with it. Other keys are ignored (stored policies carry informational ones).
// The first error, naming the field.
nlohmann::json ToJson(const Policy& policy, const RobotSpec& robot);
Result<Policy> PolicyFromJson(const nlohmann::json& j, const RobotSpec& robot);

// The policy JSON that re-evaluates `policy` (read from `given`) bit for bit wherever it travels: a
// sinusoid's cables, and the genome exactly as given when `given` has one (a genome re-derived from the
// cables may be an ulp off, and PolicyFromJson prefers a genome); another family's kind and genome as
// given.
nlohmann::json ExactPolicyJson(const Policy& policy, const nlohmann::json& given, const RobotSpec& robot);

// The family names ("sinusoid", "cpg", "feedback") and back.
const std::string& PolicyKindName(PolicyKind kind);
std::optional<PolicyKind> PolicyKindNamed(const std::string& name);

// The hand-coded controller of DESIGN.md §8: the 8 triangles share one signal per triangle, amplitudes
// fixed by hand, one omega, phases a travelling wave over the triangles around a rolling axis that is
// horizontal and perpendicular to the heading `direction_rad` (in the placed robot's frame).
Policy HandcodedPolicy(const RobotSpec& robot, double omega_rad_s, double direction_rad);
// The reduced genome of the hand-coded controller (base/reduced_genome.h): [omega / omega_max, direction /
// 2 pi] in [0,1]^2.
inline constexpr int kHandcodedGenomeSize = base::kReducedGenomeSize;
Policy HandcodedGenomeToPolicy(std::span<const double> reduced_genome, const RobotSpec& robot);

}  // namespace sim
