// Collision of a robot body with the terrain's height field (sim internal; docs/model.md, "Terrain").
//
// Bullet's convex-against-concave algorithm tests every triangle of the height field inside a body's
// bounding box, each through its own GJK; a rod's box spans metres of terrain while only the cells near
// its caps can touch. TerrainCollisionAlgorithm is that algorithm with one filter in front of the
// triangle test: a triangle whose bounding box, grown by the body's radius and every contact threshold,
// misses the body's core segment is skipped. Such a triangle yields no contact in Bullet's test either,
// so contacts, manifolds and their order are Bullet's, bit for bit.
#pragma once

#include <btBulletCollisionCommon.h>

namespace sim::internal {

// Makes `dispatcher` collide height fields with capsules and spheres (either way round) through
// TerrainCollisionAlgorithm. The create functions live as long as the program.
void UseTerrainCollision(btCollisionDispatcher& dispatcher);

}  // namespace sim::internal
