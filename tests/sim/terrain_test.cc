// The terrain's height function and its layout (sim/terrain.h): determinism per seed, the closed-form
// properties of a sum of plane waves of one wavelength, the grid the physics samples, the declared fields.
#include "sim/terrain.h"

#include <gtest/gtest.h>

#include <cmath>
#include <numbers>

#include "sim/condition.h"
#include "sim/terrain_grid.h"

namespace sim {
namespace {

constexpr double kDuration_s = 60.0;
constexpr double kRodLength_m = 10.0;

TerrainLayout Layout(const Terrain& terrain, uint64_t seed) {
  return LayTerrain(terrain, kRodLength_m, kDuration_s, seed);
}

// Heights at a few hundred scattered points.
std::vector<double> Probe(const TerrainLayout& layout) {
  std::vector<double> heights;
  for (int i = 0; i < 400; ++i) heights.push_back(TerrainHeight_m(layout, 0.37 * i - 70.0, 0.61 * i - 120.0));
  return heights;
}

TEST(TerrainTest, TheSameSeedGivesTheSameHeightsAndAnotherSeedOthers) {
  const Terrain terrain;
  EXPECT_EQ(Probe(Layout(terrain, 1)), Probe(Layout(terrain, 1)));
  EXPECT_NE(Probe(Layout(terrain, 1)), Probe(Layout(terrain, 2)));
  // A layout_seed fixes the terrain whatever the evaluation's seed.
  Terrain fixed;
  fixed.layout_seed = 9;
  EXPECT_EQ(Probe(Layout(fixed, 1)), Probe(Layout(fixed, 2)));
  EXPECT_NE(Probe(Layout(fixed, 1)), Probe(Layout(terrain, 1)));
}

// Each wave has wavelength_m: |k_j| = 2 pi / wavelength, so that h solves the Helmholtz equation
// laplacian(h) = -k^2 h exactly. Checked by central differences of step d, whose error is
// d^2 / 12 |h''''| <= d^2 / 12 k^4 peak K (about 3e-6 m^-1 here): tolerance 1e-4 per metre of peak.
TEST(TerrainTest, EveryWaveHasTheDeclaredWavelength) {
  Terrain terrain;
  terrain.wavelength_m = 5.0;
  const TerrainLayout layout = Layout(terrain, 3);
  const double k = 2 * std::numbers::pi / terrain.wavelength_m;
  for (const TerrainWave& w : layout.waves) EXPECT_NEAR(std::hypot(w.kx_rad_per_m, w.ky_rad_per_m), k, 1e-12);
  const double d = 0.01;
  for (int i = 0; i < 50; ++i) {
    const double x = 3.1 * i - 40, y = 1.7 * i + 5;
    const auto h = [&](double dx, double dy) { return TerrainHeight_m(layout, x + dx, y + dy); };
    const double laplacian = (h(d, 0) + h(-d, 0) + h(0, d) + h(0, -d) - 4 * h(0, 0)) / (d * d);
    EXPECT_NEAR(laplacian, -k * k * h(0, 0), 1e-4 * layout.peak_m * kTerrainWaves) << x << ", " << y;
  }
}

// Over an area large against the wavelength the mean square of a sum of K waves of peak p with distinct
// directions is K p^2 / 2 = amplitude^2 (cross terms average out) and the mean is 0. Over an 800 m square
// (100 wavelengths) the cross term of two waves whose directions are d apart averages to at most about
// 1 / (k d L / 2): for the closest of 16 random directions (d ~ 2 pi / 16^2) a few percent of a^2:
// tolerance 5 % of the RMS, 5 % of the amplitude for the mean.
TEST(TerrainTest, TheRmsHeightIsTheAmplitude) {
  for (const uint64_t seed : {1, 2, 3}) {
    Terrain terrain;
    terrain.amplitude_m = 0.3;
    const TerrainLayout layout = Layout(terrain, seed);
    double sum = 0, sum2 = 0;
    long n = 0;
    for (double x = -400; x < 400; x += 1.7) {
      for (double y = -400; y < 400; y += 1.7) {
        const double h = TerrainHeight_m(layout, x, y);
        sum += h;
        sum2 += h * h;
        ++n;
      }
    }
    EXPECT_NEAR(std::sqrt(sum2 / n), terrain.amplitude_m, 0.05 * terrain.amplitude_m) << seed;
    EXPECT_NEAR(sum / n, 0.0, 0.05 * terrain.amplitude_m) << seed;
  }
}

// Rice's formula: a stationary Gaussian-like field crosses zero along a line of direction u at the rate
// sqrt(E[h'^2] / E[h^2]) / pi per metre, with E[h'^2] / E[h^2] = k^2 mean_j (u . k_j / k)^2 for waves of
// one wavenumber k. Counted over 20 km of line: within 10 % (the count's spread is a few percent).
TEST(TerrainTest, ZeroCrossingsFollowTheWavelength) {
  Terrain terrain;
  const TerrainLayout layout = Layout(terrain, 4);
  const double k = 2 * std::numbers::pi / terrain.wavelength_m;
  for (const double angle_rad : {0.0, 1.0, 2.5}) {
    const double ux = std::cos(angle_rad), uy = std::sin(angle_rad);
    double mean_cos2 = 0;
    for (const TerrainWave& w : layout.waves) {
      const double c = (ux * w.kx_rad_per_m + uy * w.ky_rad_per_m) / k;
      mean_cos2 += c * c / kTerrainWaves;
    }
    const double length_m = 20000, step_m = 0.05;
    int crossings = 0;
    double last = TerrainHeight_m(layout, 0, 0);
    for (double s = step_m; s <= length_m; s += step_m) {
      const double h = TerrainHeight_m(layout, s * ux, s * uy);
      crossings += (h > 0) != (last > 0);
      last = h;
    }
    const double expected = length_m * k * std::sqrt(mean_cos2) / std::numbers::pi;
    EXPECT_NEAR(crossings, expected, 0.1 * expected) << angle_rad;
  }
}

// The physics samples TerrainHeight_m: the grid equals it at every sample within rounding (the separable
// form sums 2 K products of terms of at most 1, each rounded to 1 ulp: 1e-13 m of slack per metre of
// peak is ample).
TEST(TerrainTest, TheGridSamplesTheHeightFunction) {
  Terrain terrain;
  terrain.extent_m = 30;
  const TerrainLayout layout = Layout(terrain, 5);
  const int n = layout.samples_per_side;
  ASSERT_EQ(n, TerrainSamplesPerSide(terrain, 30));
  const std::vector<double> heights = internal::SampleTerrain(layout);
  ASSERT_EQ(heights.size(), static_cast<size_t>(n) * n);
  for (int j = 0; j < n; ++j) {
    for (int i = 0; i < n; ++i) {
      const double x = internal::TerrainSampleCoordinate_m(layout, i);
      const double y = internal::TerrainSampleCoordinate_m(layout, j);
      ASSERT_NEAR(heights[static_cast<size_t>(j) * n + i], TerrainHeight_m(layout, x, y),
                  1e-13 * kTerrainWaves);
    }
  }
  // Centred on the origin, cell_m apart, covering the extent.
  EXPECT_DOUBLE_EQ(internal::TerrainSampleCoordinate_m(layout, 0), -layout.extent_m);
  EXPECT_DOUBLE_EQ(internal::TerrainSampleCoordinate_m(layout, n - 1), layout.extent_m);
  EXPECT_GE(layout.extent_m, 30.0);
  EXPECT_DOUBLE_EQ(layout.cell_m, terrain.wavelength_m / kTerrainCellsPerWavelength);
}

// The derived extent is the reach radius (5 m/s x 60 s + one rod + one wavelength = 318 m), shrunk for a
// short wavelength so that the grid holds at most kMaxTerrainSamples; an explicit extent that needs more
// is refused, naming the field.
TEST(TerrainTest, TheGridCoversTheReachWithinItsSampleLimit) {
  const Terrain terrain;
  EXPECT_DOUBLE_EQ(TerrainExtent_m(terrain, kRodLength_m, kDuration_s),
                   kReachSpeed_m_s * kDuration_s + kRodLength_m + terrain.wavelength_m);
  Terrain fine;
  fine.wavelength_m = 1.0;
  const double extent_m = TerrainExtent_m(fine, kRodLength_m, kDuration_s);
  EXPECT_LT(extent_m, kReachSpeed_m_s * kDuration_s);
  const long n = TerrainSamplesPerSide(fine, extent_m);
  EXPECT_LE(n * n, kMaxTerrainSamples);
  EXPECT_GT((n + 4) * (n + 4), kMaxTerrainSamples);  // not shrunk more than needed

  auto refused = ConditionFromJson({{"terrain", {{"wavelength_m", 1.0}, {"extent_m", 1000.0}}}});
  ASSERT_FALSE(refused.has_value());
  EXPECT_EQ(refused.error().field, "condition.terrain.extent_m") << refused.error().message;
  EXPECT_TRUE(ConditionFromJson({{"terrain", {{"wavelength_m", 1.0}, {"extent_m", 80.0}}}}).has_value());
}

TEST(TerrainTest, TheConditionReadsTheBlockItsShorthandsAndBadValues) {
  for (const nlohmann::json& j : {nlohmann::json("terrain"), nlohmann::json{{"terrain", "default"}},
                                  nlohmann::json{{"terrain", nlohmann::json::object()}}}) {
    const auto c = ConditionFromJson(j);
    ASSERT_TRUE(c.has_value()) << j.dump();
    ASSERT_TRUE(c->terrain.has_value()) << j.dump();
    EXPECT_EQ(c->terrain->amplitude_m, Terrain{}.amplitude_m);
    EXPECT_FALSE(c->terrain->layout_seed.has_value());
  }
  EXPECT_FALSE(ConditionFromJson(nlohmann::json::object())->terrain.has_value());
  // A round trip keeps every field.
  Condition c;
  c.terrain = Terrain{0.4, 6.0, 50.0, 12};
  const auto back = ConditionFromJson(ToJson(c));
  ASSERT_TRUE(back.has_value());
  ASSERT_TRUE(back->terrain.has_value());
  EXPECT_EQ(back->terrain->amplitude_m, 0.4);
  EXPECT_EQ(back->terrain->wavelength_m, 6.0);
  EXPECT_EQ(back->terrain->extent_m, 50.0);
  EXPECT_EQ(back->terrain->layout_seed, 12u);
  // Out of range: the error names the field.
  for (const auto& [key, value] :
       {std::pair{"amplitude_m", nlohmann::json(-0.1)}, std::pair{"wavelength_m", nlohmann::json(0.5)},
        std::pair{"layout_seed", nlohmann::json("x")}}) {
    const auto bad = ConditionFromJson({{"terrain", {{key, value}}}});
    ASSERT_FALSE(bad.has_value()) << key;
    EXPECT_EQ(bad.error().field, std::string("condition.terrain.") + key) << bad.error().message;
  }
  EXPECT_FALSE(ConditionFromJson({{"terrain", "rough"}}).has_value());
}

}  // namespace
}  // namespace sim
