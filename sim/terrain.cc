#include "sim/terrain.h"

#include <algorithm>
#include <cmath>
#include <numbers>

#include "sim/condition.h"
#include "sim/rng.h"
#include "sim/terrain_grid.h"

namespace sim {

namespace {

// Stream of the evaluation seed for terrain layouts (distinct from the noise, jitter and obstacle
// streams).
constexpr uint64_t kTerrainStream = 0xa54ff53a5f1d36f1ULL;

}  // namespace

double TerrainHeight_m(const TerrainLayout& layout, double x_m, double y_m) {
  double sum = 0.0;
  for (const TerrainWave& w : layout.waves)
    sum += std::cos(w.kx_rad_per_m * x_m + w.ky_rad_per_m * y_m + w.phase_rad);
  return layout.peak_m * sum;
}

double TerrainCell_m(const Terrain& terrain) { return terrain.wavelength_m / kTerrainCellsPerWavelength; }

long TerrainSamplesPerSide(const Terrain& terrain, double extent_m) {
  return static_cast<long>(std::ceil(2.0 * extent_m / TerrainCell_m(terrain))) + 1;
}

double TerrainExtent_m(const Terrain& terrain, double rod_length_m, double duration_s) {
  if (terrain.extent_m) return *terrain.extent_m;
  const double reach_m = kReachSpeed_m_s * duration_s + rod_length_m + terrain.wavelength_m;
  // The half side whose square holds kMaxTerrainSamples (one sample per side spare for the rounding up).
  const double largest_m =
      (std::floor(std::sqrt(static_cast<double>(kMaxTerrainSamples))) - 2.0) * TerrainCell_m(terrain) / 2.0;
  return std::min(reach_m, largest_m);
}

TerrainLayout LayTerrain(const Terrain& terrain, double rod_length_m, double duration_s,
                         uint64_t evaluation_seed) {
  TerrainLayout layout;
  layout.peak_m = terrain.amplitude_m * std::sqrt(2.0 / kTerrainWaves);
  layout.cell_m = TerrainCell_m(terrain);
  const double extent_m = TerrainExtent_m(terrain, rod_length_m, duration_s);
  layout.samples_per_side = static_cast<int>(TerrainSamplesPerSide(terrain, extent_m));
  layout.extent_m = (layout.samples_per_side - 1) * layout.cell_m / 2.0;
  // Each wave: a direction uniform on the circle, then a phase uniform in [0, 2 pi).
  internal::Rng rng(terrain.layout_seed ? *terrain.layout_seed : evaluation_seed ^ kTerrainStream);
  const double k_rad_per_m = 2.0 * std::numbers::pi / terrain.wavelength_m;
  for (TerrainWave& w : layout.waves) {
    const double direction_rad = rng.Uniform(0.0, 2.0 * std::numbers::pi);
    w.kx_rad_per_m = k_rad_per_m * std::cos(direction_rad);
    w.ky_rad_per_m = k_rad_per_m * std::sin(direction_rad);
    w.phase_rad = rng.Uniform(0.0, 2.0 * std::numbers::pi);
  }
  return layout;
}

namespace internal {

double TerrainSampleCoordinate_m(const TerrainLayout& layout, int i) {
  return layout.cell_m * (i - (layout.samples_per_side - 1) / 2.0);
}

std::vector<double> SampleTerrain(const TerrainLayout& layout) {
  const int n = layout.samples_per_side;
  std::vector<double> heights(static_cast<size_t>(n) * n, 0.0);
  std::vector<double> cos_x(n), sin_x(n), cos_y(n), sin_y(n);
  // Per wave: cos(kx x) and sin(kx x) per column, cos(ky y + phase) and sin(ky y + phase) per row; then
  // cos(kx x + ky y + phase) = cos_x cos_y - sin_x sin_y at every sample.
  for (const TerrainWave& w : layout.waves) {
    for (int i = 0; i < n; ++i) {
      const double c = TerrainSampleCoordinate_m(layout, i);
      cos_x[i] = std::cos(w.kx_rad_per_m * c);
      sin_x[i] = std::sin(w.kx_rad_per_m * c);
      cos_y[i] = std::cos(w.ky_rad_per_m * c + w.phase_rad);
      sin_y[i] = std::sin(w.ky_rad_per_m * c + w.phase_rad);
    }
    for (int j = 0; j < n; ++j) {
      double* row = heights.data() + static_cast<size_t>(j) * n;
      const double cy = cos_y[j], sy = sin_y[j];
      for (int i = 0; i < n; ++i) row[i] += cos_x[i] * cy - sin_x[i] * sy;
    }
  }
  for (double& h : heights) h *= layout.peak_m;
  return heights;
}

}  // namespace internal

}  // namespace sim
