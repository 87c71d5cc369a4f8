// Open-loop sinusoid policies (DESIGN.md §5, §12) and the genome <-> physical mapping.
#pragma once

#include <array>
#include <nlohmann/json.hpp>
#include <span>
#include <vector>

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

struct Policy {
  std::array<CableSignal, kNumCables> cables{};
};

// Bounds of the physical parameters, as fractions of l_g (DESIGN.md §5).
inline constexpr double kCMinRatio = 0.5, kCMaxRatio = 1.0, kAMaxRatio = 0.3;
inline constexpr double kOmegaMax_rad_s = 4.0 * 3.14159265358979323846;
inline constexpr double kTargetMin_m = 0.1, kTargetMaxRatio = 1.2;

// Maps a normalised genome in [0,1]^96 (agent i owns genes 4i..4i+3: C, A, omega, phi) to a policy.
// Precondition: genome.size() == kGenomeSize, every gene in [0,1].
Policy GenomeToPolicy(std::span<const double> genome, const RobotSpec& robot);
// The inverse mapping; values outside the bounds are clipped to [0,1].
std::vector<double> PolicyToGenome(const Policy& policy, const RobotSpec& robot);

// JSON of a policy: {"cables": [...24], "genome": [...96]}. PolicyFromJson accepts an object with only
// "cables" or only "genome" (or both, then they must agree) and derives the other; errors name the field.
nlohmann::json ToJson(const Policy& policy, const RobotSpec& robot);
Result<Policy> PolicyFromJson(const nlohmann::json& j, const RobotSpec& robot);

// The hand-coded controller of DESIGN.md §8: the 8 triangles share one signal per triangle, amplitudes
// fixed by hand, one omega, phases a travelling wave over the triangles around a rolling axis that is
// horizontal and perpendicular to the heading `direction_rad` (in the placed robot's frame).
Policy HandcodedPolicy(const RobotSpec& robot, double omega_rad_s, double direction_rad);
// The reduced genome of the hand-coded controller: [omega / omega_max, direction / 2 pi] in [0,1]^2.
inline constexpr int kHandcodedGenomeSize = 2;
Policy HandcodedGenomeToPolicy(std::span<const double> reduced_genome, const RobotSpec& robot);

}  // namespace sim
