// Internal: the terrain's height samples, the grid the physics height field is built from.
#pragma once

#include <vector>

#include "sim/terrain.h"

namespace sim::internal {

// The x (or y) coordinate of grid column (or row) i of `layout`: cell_m (i - (n - 1) / 2), n =
// samples_per_side, so that the grid is centred on the origin as Bullet centres a height field on its
// body.
double TerrainSampleCoordinate_m(const TerrainLayout& layout, int i);

// The terrain's heights at the grid samples, row by row (x fastest): entry j n + i is the height at
// (coordinate i, coordinate j). Computed through the separable form cos(a + b) = cos a cos b - sin a sin b
// of each wave (two trigonometric calls per wave and row or column instead of one per wave and sample):
// equal to TerrainHeight_m at the sample within a few ulps of the peak.
std::vector<double> SampleTerrain(const TerrainLayout& layout);

}  // namespace sim::internal
