// Internal: the create function of a collision algorithm of our own (FieldCollisionAlgorithm,
// TerrainCollisionAlgorithm), shared by both.
#pragma once

#include <btBulletCollisionCommon.h>

#include <new>

namespace sim::internal {

// Creates an `Algorithm(ci, body0, body1, swapped)`, allocated outside the dispatcher's pool, whose
// blocks are sized for Bullet's own algorithms (a larger request would overrun one); the dispatcher frees
// what is not from its pool with btAlignedFree.
template <class Algorithm>
class OwnCreateFunc final : public btCollisionAlgorithmCreateFunc {
 public:
  explicit OwnCreateFunc(bool swapped) : swapped_(swapped) {}
  btCollisionAlgorithm* CreateCollisionAlgorithm(btCollisionAlgorithmConstructionInfo& ci,
                                                 const btCollisionObjectWrapper* body0,
                                                 const btCollisionObjectWrapper* body1) override {
    void* memory = btAlignedAlloc(sizeof(Algorithm), 16);
    return new (memory) Algorithm(ci, body0, body1, swapped_);
  }

 private:
  bool swapped_;
};

}  // namespace sim::internal
