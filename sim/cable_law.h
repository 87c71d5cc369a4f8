// The cable law: the one force law of every cable in the model, actuated and payload (docs/model.md,
// "The cable law"). Tension-only linear springs with linear damping, written once for the World, its
// energy and the bare-Bullet benchmark baseline.
#pragma once

namespace sim {

// Tension of one cable, N: a tension-only spring with damping,
//   T = max(0, k (l - l0) + c dl/dt)   when l > l0,   T = 0 when slack (l <= l0),
// for stretch_m = l - l0 (m; l the cable's length between its ends, l0 its rest length), length_rate_m_s =
// dl/dt (m/s; the rate of l, not of l0), stiffness k in N/m and damping c in N s/m. A taut cable that
// shortens fast enough for the damping to outweigh the spring carries 0: a cable cannot push. The
// operations are k (l - l0), then c dl/dt, then their sum (fixed: results are bit-identical across the
// sites that use it). A NaN stretch or rate gives NaN, so that a caller's finiteness check sees a
// diverged simulation.
inline double CableTension_N(double stretch_m, double length_rate_m_s, double stiffness_N_per_m,
                             double damping_N_s_per_m) {
  if (stretch_m <= 0) return 0.0;
  const double tension_N = stiffness_N_per_m * stretch_m + damping_N_s_per_m * length_rate_m_s;
  return tension_N < 0 ? 0.0 : tension_N;
}

// Elastic energy stored in one cable, J: E = 1/2 k (l - l0)^2 when l > l0, 0 when slack, for stretch_m =
// l - l0 (m) and stiffness k (N/m); the integral over the stretch of CableTension_N's spring part (the
// damping stores nothing). Computed as ((0.5 k) s) s. A NaN stretch gives NaN.
inline double CableEnergy_J(double stretch_m, double stiffness_N_per_m) {
  if (stretch_m <= 0) return 0.0;
  return 0.5 * stiffness_N_per_m * stretch_m * stretch_m;
}

}  // namespace sim
