#include "sim/terrain_collision.h"

#include <BulletCollision/CollisionDispatch/btCollisionObjectWrapper.h>
#include <BulletCollision/CollisionDispatch/btConvexConcaveCollisionAlgorithm.h>
#include <BulletCollision/CollisionShapes/btHeightfieldTerrainShape.h>

#include <algorithm>
#include <new>

#include "sim/collision_create.h"

namespace sim::internal {
namespace {

// Forwards to Bullet's triangle callback only the triangles that can come within `reach` of the segment
// from a to b (both in the height field's frame): those whose bounding box, grown by `reach`, the segment
// crosses (a slab test). The grown box holds every point within `reach` of the triangle.
class NearSegment final : public btTriangleCallback {
 public:
  NearSegment(btTriangleCallback* inner, const btVector3& a, const btVector3& b, btScalar reach)
      : inner_(inner), a_(a), d_(b - a), reach_(reach) {}

  void processTriangle(btVector3* triangle, int part, int index) override {
    btScalar t0 = 0, t1 = 1;
    for (int k = 0; k < 3; ++k) {
      const btScalar lo = std::min({triangle[0][k], triangle[1][k], triangle[2][k]}) - reach_;
      const btScalar hi = std::max({triangle[0][k], triangle[1][k], triangle[2][k]}) + reach_;
      if (d_[k] == 0) {
        if (a_[k] < lo || a_[k] > hi) return;
        continue;
      }
      btScalar enter = (lo - a_[k]) / d_[k], leave = (hi - a_[k]) / d_[k];
      if (enter > leave) std::swap(enter, leave);
      t0 = std::max(t0, enter);
      t1 = std::min(t1, leave);
      if (t0 > t1) return;
    }
    inner_->processTriangle(triangle, part, index);
  }

 private:
  btTriangleCallback* inner_;
  btVector3 a_, d_;
  btScalar reach_;
};

// The box of field cells worth visiting for the segment from a to b (in the field's frame): around the
// part of the segment within `reach` of the field's height range (no triangle is nearer any other part),
// grown by `reach`, within the box Bullet's triangle callback tests against (`lo`, `hi` on entry). False
// when that is empty. Every triangle NearSegment passes lies in it, so visiting only these cells, in
// Bullet's order, drops no triangle that Bullet's test could give a contact.
bool NearBox(const btConcaveShape& field, const btVector3& a, const btVector3& b, btScalar reach,
             btVector3& lo, btVector3& hi) {
  btVector3 field_lo, field_hi;
  field.getAabb(btTransform::getIdentity(), field_lo, field_hi);
  const btScalar z_lo = field_lo.z() - reach, z_hi = field_hi.z() + reach;
  btScalar t0 = 0, t1 = 1;
  const btScalar dz = b.z() - a.z();
  if (dz == 0) {
    if (a.z() < z_lo || a.z() > z_hi) return false;
  } else {
    btScalar enter = (z_lo - a.z()) / dz, leave = (z_hi - a.z()) / dz;
    if (enter > leave) std::swap(enter, leave);
    t0 = std::max(t0, enter);
    t1 = std::min(t1, leave);
    if (t0 > t1) return false;
  }
  const btVector3 p0 = a + (b - a) * t0, p1 = a + (b - a) * t1;
  for (int k = 0; k < 3; ++k) {
    lo[k] = std::max(lo[k], std::min(p0[k], p1[k]) - reach);
    hi[k] = std::min(hi[k], std::max(p0[k], p1[k]) + reach);
    if (lo[k] > hi[k]) return false;
  }
  return true;
}

// Bullet's btConvexConcaveCollisionAlgorithm::processCollision for a capsule or sphere against a height
// field, with NearSegment in front of its triangle callback, over the cells of NearBox only.
class TerrainCollisionAlgorithm final : public btActivatingCollisionAlgorithm {
 public:
  TerrainCollisionAlgorithm(const btCollisionAlgorithmConstructionInfo& ci,
                            const btCollisionObjectWrapper* body0, const btCollisionObjectWrapper* body1,
                            bool swapped)
      : btActivatingCollisionAlgorithm(ci, body0, body1),
        callback_(ci.m_dispatcher1, body0, body1, swapped),
        swapped_(swapped) {}

  void processCollision(const btCollisionObjectWrapper* body0, const btCollisionObjectWrapper* body1,
                        const btDispatcherInfo& info, btManifoldResult* result) override {
    const btCollisionObjectWrapper* convex = swapped_ ? body1 : body0;
    const btCollisionObjectWrapper* terrain = swapped_ ? body0 : body1;
    const auto* field = static_cast<const btConcaveShape*>(terrain->getCollisionShape());
    const btScalar triangle_margin = field->getMargin();
    result->setPersistentManifold(callback_.m_manifoldPtr);
    callback_.setTimeStepAndCounters(triangle_margin, info, convex, terrain, result);
    callback_.m_manifoldPtr->setBodies(convex->getCollisionObject(), terrain->getCollisionObject());

    // The body's core segment (a capsule's axis between its cap centres, a sphere's centre) in the
    // field's frame, and how far from it a contact can be: the radius plus every threshold Bullet's
    // triangle test allows.
    const btTransform X_TW = terrain->getWorldTransform().inverse();
    const btTransform& X_WB = convex->getWorldTransform();
    btVector3 a = X_WB.getOrigin(), b = a;
    btScalar radius = 0;
    if (convex->getCollisionShape()->getShapeType() == CAPSULE_SHAPE_PROXYTYPE) {
      const auto* capsule = static_cast<const btCapsuleShape*>(convex->getCollisionShape());
      btVector3 half(0, 0, 0);
      half[capsule->getUpAxis()] = capsule->getHalfHeight();
      a = X_WB * half;
      b = X_WB * -half;
      radius = capsule->getRadius();
    } else {
      radius = static_cast<const btSphereShape*>(convex->getCollisionShape())->getRadius();
    }
    const btScalar reach = radius + triangle_margin + callback_.m_manifoldPtr->getContactBreakingThreshold() +
                           result->m_closestPointDistanceThreshold + kSlack_m;
    const btVector3 a_T = X_TW * a, b_T = X_TW * b;
    btVector3 lo = callback_.getAabbMin(), hi = callback_.getAabbMax();
    if (NearBox(*field, a_T, b_T, reach, lo, hi)) {
      NearSegment near(&callback_, a_T, b_T, reach);
      field->processAllTriangles(&near, lo, hi);
    }
    result->refreshContactPoints();
    callback_.clearWrapperData();
  }

  btScalar calculateTimeOfImpact(btCollisionObject*, btCollisionObject*, const btDispatcherInfo&,
                                 btManifoldResult*) override {
    return 1;  // no continuous collision (the world steps without it)
  }

  void getAllContactManifolds(btManifoldArray& out) override {
    if (callback_.m_manifoldPtr) out.push_back(callback_.m_manifoldPtr);
  }

 private:
  // Added to the reach so that rounding in the filter never drops a triangle Bullet's test would keep.
  static constexpr btScalar kSlack_m = 0.01;

  btConvexTriangleCallback callback_;
  bool swapped_;
};

}  // namespace

void UseTerrainCollision(btCollisionDispatcher& dispatcher) {
  static OwnCreateFunc<TerrainCollisionAlgorithm> convex_first(false), terrain_first(true);
  for (const int convex : {CAPSULE_SHAPE_PROXYTYPE, SPHERE_SHAPE_PROXYTYPE}) {
    dispatcher.registerCollisionCreateFunc(convex, TERRAIN_SHAPE_PROXYTYPE, &convex_first);
    dispatcher.registerCollisionCreateFunc(TERRAIN_SHAPE_PROXYTYPE, convex, &terrain_first);
  }
}

}  // namespace sim::internal
