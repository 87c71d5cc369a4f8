// The reduced genome of the paper's hand-coded controller (DESIGN.md §8), declared once for sim, which maps
// it to a policy (sim::HandcodedGenomeToPolicy), and optim, whose `handcoded` algorithm asks the genome of
// its hand-set omega and wave direction: gene 0 is omega / kOmegaMax_rad_s, gene 1 the wave direction /
// 2 pi, both in [0, 1].
#pragma once

#include <array>

namespace base {

// The largest cable frequency of a policy (the per-cable genome's omega bound too).
inline constexpr double kOmegaMax_rad_s = 4.0 * 3.14159265358979323846;
inline constexpr double kTwoPi = 2.0 * 3.14159265358979323846;
// Genes of the reduced genome.
inline constexpr int kReducedGenomeSize = 2;

// The reduced genome of a controller with frequency omega_rad_s in [0, kOmegaMax_rad_s] and wave direction
// direction_rad in [0, 2 pi].
inline std::array<double, kReducedGenomeSize> ReducedGenome(double omega_rad_s, double direction_rad) {
  return {omega_rad_s / kOmegaMax_rad_s, direction_rad / kTwoPi};
}

}  // namespace base
