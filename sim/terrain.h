// Rough terrain (DESIGN.md §7, docs/model.md "Terrain"): a smooth random height field that replaces the
// ground plane, its one height function, and the layout it is drawn from.
#pragma once

#include <array>
#include <cstdint>
#include <optional>

namespace sim {

// The terrain condition: a height field of RMS height `amplitude_m` whose every component has wavelength
// `wavelength_m`, covering the square of half side `extent_m` around the start (by default the reach
// radius, TerrainExtent_m). Each evaluation draws the field afresh from its own seed unless `layout_seed`
// fixes one. Heights are measured from the ground plane z = 0 of the incline's frame (on a slope the
// terrain tilts with the ground).
struct Terrain {
  double amplitude_m = 0.2;             // RMS height over a large area
  double wavelength_m = 8.0;            // of every plane wave
  std::optional<double> extent_m;       // half side of the square the field covers; default: reach radius
  std::optional<uint64_t> layout_seed;  // one fixed field; default: each evaluation's seed
};

// The number of plane waves in the sum (TerrainHeight_m).
inline constexpr int kTerrainWaves = 16;

// Grid samples per wavelength of the physics height field: the piecewise-linear surface of samples
// s = wavelength / 8 apart is within (k s)^2 / 8 = (pi / 4)^2 / 8 = 7.7 % of a wave's peak of the smooth
// function (|h''| s^2 / 8 for one wave of peak p, |h''| = p k^2).
inline constexpr int kTerrainCellsPerWavelength = 8;

// The most samples one height field holds (8 bytes each; 16 MB). An explicit extent_m that would need
// more is refused; a derived reach that would need more is shrunk to the square that holds this many.
inline constexpr long kMaxTerrainSamples = 1L << 21;

// One plane wave of the field: height contribution peak_m cos(kx x + ky y + phase).
struct TerrainWave {
  double kx_rad_per_m, ky_rad_per_m;  // wave vector, |k| = 2 pi / wavelength_m
  double phase_rad;
};

// One evaluation's terrain: the drawn waves, their common peak a sqrt(2 / K), and the grid the physics
// samples them on (samples cell_m apart over [-extent_m, extent_m]^2, `samples_per_side` per side).
struct TerrainLayout {
  double peak_m = 0.0;  // each wave's peak height: amplitude_m sqrt(2 / kTerrainWaves)
  std::array<TerrainWave, kTerrainWaves> waves{};
  double cell_m = 1.0;
  double extent_m = 0.0;  // half side of the sampled square, (samples_per_side - 1) / 2 cells
  int samples_per_side = 0;
};

// The height of the terrain above the ground plane at (x_m, y_m) of the incline's frame [m]:
// h = peak_m sum_j cos(kx_j x + ky_j y + phase_j), the one definition that the physics samples and that
// the drop, the touch measurements, the obstacle centres and the replay use. Smooth; RMS amplitude_m over
// an area large against the wavelength.
double TerrainHeight_m(const TerrainLayout& layout, double x_m, double y_m);

// The half side of the square the terrain covers: `extent_m` if set, else the reach radius
// kReachSpeed_m_s x duration_s plus one rod length plus one wavelength, shrunk if need be so that the
// grid holds at most kMaxTerrainSamples. duration_s is the episode's controlled time.
double TerrainExtent_m(const Terrain& terrain, double rod_length_m, double duration_s);

// The grid spacing, wavelength_m / kTerrainCellsPerWavelength, and the samples per side of the square of
// half side extent_m (ceil(2 extent / cell) + 1).
double TerrainCell_m(const Terrain& terrain);
long TerrainSamplesPerSide(const Terrain& terrain, double extent_m);

// The terrain of one evaluation: directions (uniform on the circle) and phases (uniform in [0, 2 pi))
// deterministic in `layout_seed` if set, else in `evaluation_seed` (a stream of its own, independent of the
// noise, jitter and obstacle draws).
TerrainLayout LayTerrain(const Terrain& terrain, double rod_length_m, double duration_s,
                         uint64_t evaluation_seed);

}  // namespace sim
