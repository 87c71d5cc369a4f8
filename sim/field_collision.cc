#include "sim/field_collision.h"

#include <BulletCollision/BroadphaseCollision/btDbvt.h>
#include <BulletCollision/CollisionDispatch/btCollisionObjectWrapper.h>
#include <BulletCollision/CollisionDispatch/btCompoundCollisionAlgorithm.h>
#include <LinearMath/btAabbUtil2.h>

#include <algorithm>
#include <new>
#include <vector>

#include "sim/collision_create.h"

namespace sim::internal {
namespace {

// Bullet's compound-against-convex collision, walking only the children that have an algorithm. The
// base class owns the per-child algorithm slots (m_childCollisionAlgorithms, one per child, null for a
// child away from the body); `active_` lists the non-null slots in index order.
class FieldCollisionAlgorithm final : public btCompoundCollisionAlgorithm {
 public:
  FieldCollisionAlgorithm(const btCollisionAlgorithmConstructionInfo& ci,
                          const btCollisionObjectWrapper* body0, const btCollisionObjectWrapper* body1,
                          bool swapped)
      : btCompoundCollisionAlgorithm(ci, body0, body1, swapped) {
    CollectActive();
  }

  void processCollision(const btCollisionObjectWrapper* body0, const btCollisionObjectWrapper* body1,
                        const btDispatcherInfo& info, btManifoldResult* result) override {
    const btCollisionObjectWrapper* field = m_isSwapped ? body1 : body0;
    const btCollisionObjectWrapper* other = m_isSwapped ? body0 : body1;
    const auto* compound = static_cast<const btCompoundShape*>(field->getCollisionShape());
    if (compound->getUpdateRevision() != m_compoundShapeRevision) {  // the shape changed: start over
      removeChildAlgorithms();
      preallocateChildAlgorithms(body0, body1);
      m_compoundShapeRevision = compound->getUpdateRevision();
      CollectActive();
    }
    if (m_childCollisionAlgorithms.size() == 0) return;

    // 1. Refresh the contact points of every child manifold that has contacts, in child order.
    for (const int i : active_) {
      manifolds_.resize(0);
      m_childCollisionAlgorithms[i]->getAllContactManifolds(manifolds_);
      for (int k = 0; k < manifolds_.size(); ++k) {
        if (manifolds_[k]->getNumContacts() == 0) continue;
        result->setPersistentManifold(manifolds_[k]);
        result->refreshContactPoints();
        result->setPersistentManifold(nullptr);
      }
    }
    manifolds_.resize(0);

    // 2. Collide the children whose boxes overlap the body's: found through the compound's tree, in
    // the tree's order, else all of them in child order.
    if (const btDbvt* tree = compound->getDynamicAabbTree()) {
      const btTransform other_in_field = field->getWorldTransform().inverse() * other->getWorldTransform();
      btVector3 lo, hi;
      other->getCollisionShape()->getAabb(other_in_field, lo, hi);
      const btScalar t = result->m_closestPointDistanceThreshold;
      lo -= btVector3(t, t, t);
      hi += btVector3(t, t, t);
      const ATTRIBUTE_ALIGNED16(btDbvtVolume) bounds = btDbvtVolume::FromMM(lo, hi);
      Leaves leaves(this, field, other, &info, result);
      tree->collideTVNoStackAlloc(tree->m_root, bounds, stack_, leaves);
    } else {
      for (int i = 0; i < m_childCollisionAlgorithms.size(); ++i) CollideChild(i, field, other, info, result);
    }

    // 3. Drop the algorithms of the children whose boxes no longer overlap the body's, in child order.
    btVector3 lo1, hi1;
    other->getCollisionShape()->getAabb(other->getWorldTransform(), lo1, hi1);
    const auto dropped = std::remove_if(active_.begin(), active_.end(), [&](int i) {
      btVector3 lo0, hi0;
      compound->getChildShape(i)->getAabb(field->getWorldTransform() * compound->getChildTransform(i), lo0,
                                          hi0);
      if (TestAabbAgainstAabb2(lo0, hi0, lo1, hi1)) return false;
      m_childCollisionAlgorithms[i]->~btCollisionAlgorithm();
      m_dispatcher->freeCollisionAlgorithm(m_childCollisionAlgorithms[i]);
      m_childCollisionAlgorithms[i] = nullptr;
      return true;
    });
    active_.erase(dropped, active_.end());
  }

  void getAllContactManifolds(btManifoldArray& out) override {
    for (const int i : active_) m_childCollisionAlgorithms[i]->getAllContactManifolds(out);
  }

 private:
  struct Leaves : btDbvt::ICollide {
    Leaves(FieldCollisionAlgorithm* self, const btCollisionObjectWrapper* field,
           const btCollisionObjectWrapper* other, const btDispatcherInfo* info, btManifoldResult* result)
        : self(self), field(field), other(other), info(info), result(result) {}
    FieldCollisionAlgorithm* self;
    const btCollisionObjectWrapper* field;
    const btCollisionObjectWrapper* other;
    const btDispatcherInfo* info;
    btManifoldResult* result;
    void Process(const btDbvtNode* leaf) override {
      self->CollideChild(leaf->dataAsInt, field, other, *info, result);
    }
  };

  void CollectActive() {
    active_.clear();
    for (int i = 0; i < m_childCollisionAlgorithms.size(); ++i) {
      if (m_childCollisionAlgorithms[i]) active_.push_back(i);
    }
  }

  // Child `index` against the body, when their boxes (the child's grown by the closest-point distance)
  // overlap: the child's algorithm (made on first overlap) adds its contacts to `result`, which names
  // the child as the field's shape part.
  void CollideChild(int index, const btCollisionObjectWrapper* field, const btCollisionObjectWrapper* other,
                    const btDispatcherInfo& info, btManifoldResult* result) {
    const auto* compound = static_cast<const btCompoundShape*>(field->getCollisionShape());
    const btCollisionShape* child = compound->getChildShape(index);
    if (gCompoundChildShapePairCallback &&
        !gCompoundChildShapePairCallback(other->getCollisionShape(), child)) {
      return;
    }
    const btTransform& X_FC = compound->getChildTransform(index);
    const btTransform X_WC = field->getWorldTransform() * X_FC;
    btVector3 lo0, hi0, lo1, hi1;
    child->getAabb(X_WC, lo0, hi0);
    const btScalar t = result->m_closestPointDistanceThreshold;
    lo0 -= btVector3(t, t, t);
    hi0 += btVector3(t, t, t);
    other->getCollisionShape()->getAabb(other->getWorldTransform(), lo1, hi1);
    if (!TestAabbAgainstAabb2(lo0, hi0, lo1, hi1)) return;

    btTransform pre = X_FC;
    if (field->m_preTransform) pre = pre * *field->m_preTransform;
    btCollisionObjectWrapper child_wrap(field, child, field->getCollisionObject(), X_WC, pre, -1, index);
    btCollisionAlgorithm* algorithm = nullptr;
    const bool temporary = t > 0;  // a closest-points query: an algorithm for this call only
    if (temporary) {
      algorithm = m_dispatcher->findAlgorithm(&child_wrap, other, nullptr, BT_CLOSEST_POINT_ALGORITHMS);
    } else {
      if (!m_childCollisionAlgorithms[index]) {
        m_childCollisionAlgorithms[index] =
            m_dispatcher->findAlgorithm(&child_wrap, other, m_sharedManifold, BT_CONTACT_POINT_ALGORITHMS);
        active_.insert(std::lower_bound(active_.begin(), active_.end(), index), index);
      }
      algorithm = m_childCollisionAlgorithms[index];
    }

    const btCollisionObjectWrapper* saved = nullptr;
    if (result->getBody0Internal() == field->getCollisionObject()) {
      saved = result->getBody0Wrap();
      result->setBody0Wrap(&child_wrap);
      result->setShapeIdentifiersA(-1, index);
    } else {
      saved = result->getBody1Wrap();
      result->setBody1Wrap(&child_wrap);
      result->setShapeIdentifiersB(-1, index);
    }
    algorithm->processCollision(&child_wrap, other, info, result);
    if (result->getBody0Internal() == field->getCollisionObject()) {
      result->setBody0Wrap(saved);
    } else {
      result->setBody1Wrap(saved);
    }
    if (temporary) {
      algorithm->~btCollisionAlgorithm();
      m_dispatcher->freeCollisionAlgorithm(algorithm);
    }
  }

  std::vector<int> active_;
  btManifoldArray manifolds_;
  btNodeStack stack_;
};

}  // namespace

void UseFieldCollision(btCollisionDispatcher& dispatcher) {
  static OwnCreateFunc<FieldCollisionAlgorithm> field_first(false), field_second(true);
  for (const int convex : {CAPSULE_SHAPE_PROXYTYPE, SPHERE_SHAPE_PROXYTYPE}) {
    dispatcher.registerCollisionCreateFunc(COMPOUND_SHAPE_PROXYTYPE, convex, &field_first);
    dispatcher.registerCollisionCreateFunc(convex, COMPOUND_SHAPE_PROXYTYPE, &field_second);
  }
}

}  // namespace sim::internal
