#pragma once
/// \file The FCL bridge: the terrain's boxes as FCL collision objects in a broad-phase manager,
/// for simulators that want FCL contacts. The only header of wmloco that names FCL types (it
/// includes FCL's narrow headers, never fcl/fcl.h); include it only where FCL is needed.

#include <fcl/broadphase/broadphase_dynamic_AABB_tree.h>
#include <fcl/broadphase/default_broadphase_callbacks.h>
#include <fcl/geometry/shape/box.h>
#include <fcl/geometry/shape/sphere.h>
#include <fcl/narrowphase/collision.h>
#include <fcl/narrowphase/collision_object.h>
#include <fcl/narrowphase/distance.h>

#include <memory>
#include <vector>

#include <wmloco/core/check.hpp>
#include <wmloco/core/geometry.hpp>

namespace wmloco::terrain::fcl_bridge {

/// The terrain's boxes as FCL objects (one `fcl::Box` per box, translated to its centre) and a
/// dynamic-AABB-tree manager over them. Not copyable: the manager points at the objects.
template <Scalar S>
class FclTerrain {
 public:
  explicit FclTerrain(const std::vector<core::Aabb<S>>& boxes)
      : manager_(std::make_unique<fcl::DynamicAABBTreeCollisionManager<S>>()) {
    objects_.reserve(boxes.size());
    for (std::size_t i = 0; i < boxes.size(); ++i) {
      const auto& b = boxes[i];
      WMLOCO_REQUIRE(!b.is_empty() && b.lo.allFinite() && b.hi.allFinite(), "box ", i,
                     " must be finite with lo <= hi, got lo [", b.lo.transpose(), "] hi [",
                     b.hi.transpose(), "]");
      const Vec3<S> size = b.size();
      auto shape = std::make_shared<fcl::Box<S>>(size.x(), size.y(), size.z());
      fcl::Transform3<S> tf = fcl::Transform3<S>::Identity();
      tf.translation() = b.center();
      objects_.push_back(std::make_unique<fcl::CollisionObject<S>>(shape, tf));
      objects_.back()->computeAABB();
      manager_->registerObject(objects_.back().get());
    }
    manager_->setup();
  }
  FclTerrain(const FclTerrain&) = delete;
  FclTerrain& operator=(const FclTerrain&) = delete;
  FclTerrain(FclTerrain&&) = default;
  FclTerrain& operator=(FclTerrain&&) = default;

  /// One FCL object per terrain box, in the order of the boxes.
  const std::vector<std::unique_ptr<fcl::CollisionObject<S>>>& objects() const {
    return objects_;
  }
  /// The broad-phase manager over `objects()`, for the caller's own collide/distance queries.
  fcl::DynamicAABBTreeCollisionManager<S>& manager() const { return *manager_; }

  /// The smallest FCL distance between `query` and any terrain box (≤ 0 when touching).
  S distance(fcl::CollisionObject<S>& query) const {
    fcl::DefaultDistanceData<S> data;
    manager_->distance(&query, &data, fcl::DefaultDistanceFunction<S>);
    return data.result.min_distance;
  }
  /// Whether `query` touches or penetrates any terrain box.
  bool collides(fcl::CollisionObject<S>& query) const {
    fcl::DefaultCollisionData<S> data;
    manager_->collide(&query, &data, fcl::DefaultCollisionFunction<S>);
    return data.result.isCollision();
  }
  /// Distance from a point to the terrain through FCL, as a sphere of radius `probe` (> 0) at p:
  /// the sphere distance plus `probe`; comparable to the analytic signed distance outside.
  S point_distance(const Vec3<S>& p, S probe = S(1e-3)) const {
    WMLOCO_REQUIRE(probe > 0, "probe radius must be > 0, got ", probe);
    fcl::Transform3<S> tf = fcl::Transform3<S>::Identity();
    tf.translation() = p;
    fcl::CollisionObject<S> q(std::make_shared<fcl::Sphere<S>>(probe), tf);
    q.computeAABB();
    return distance(q) + probe;
  }

 private:
  std::vector<std::unique_ptr<fcl::CollisionObject<S>>> objects_;
  std::unique_ptr<fcl::DynamicAABBTreeCollisionManager<S>> manager_;
};

}  // namespace wmloco::terrain::fcl_bridge
