#pragma once
/// \file Exact link geometry against the terrain through FCL: binary STL meshes (the G1's link
/// meshes, `models/unitree_g1/meshes/`) as FCL bounding-volume hierarchies (OBBRSS), placed at a
/// link's world pose and queried against an `FclTerrain`. The stepper collides capsules (fast,
/// analytic); this answers where the real shell of a knee or shin is — e.g. whether a knee cap
/// strikes a stair nose that the shin capsule misses. Includes FCL's narrow headers only.

#include <fcl/geometry/bvh/BVH_model.h>
#include <fcl/math/bv/OBBRSS.h>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <memory>
#include <string>
#include <string_view>

#include <wmloco/core/check.hpp>
#include <wmloco/core/file.hpp>
#include <wmloco/core/geometry.hpp>
#include <wmloco/terrain/fcl/collision.hpp>

namespace wmloco::terrain::fcl_bridge {

/// A triangle soup: triangle t has corners vertices.col(3t), col(3t + 1), col(3t + 2) [m].
template <Scalar S>
struct TriangleMesh {
  Eigen::Matrix<S, 3, Eigen::Dynamic> vertices;

  Index triangles() const { return vertices.cols() / 3; }
};

/// Parses a binary STL (80-byte header, uint32 count, 50 bytes per triangle: normal, 3 corners,
/// attribute); `name` labels the errors. ASCII STL, a size that disagrees with the count, no
/// triangle or a non-finite corner is refused naming `name` (and the triangle).
template <Scalar S>
TriangleMesh<S> parse_binary_stl(std::string_view bytes, const std::string& name) {
  WMLOCO_REQUIRE(bytes.size() >= 84, "STL '", name, "': ", bytes.size(),
                 " bytes, shorter than the 84-byte binary header");
  std::uint32_t count = 0;
  std::memcpy(&count, bytes.data() + 80, 4);
  const std::uint64_t expected = 84 + 50 * std::uint64_t(count);
  WMLOCO_REQUIRE(bytes.size() == expected, "STL '", name, "': ", bytes.size(),
                 " bytes, but its header counts ", count, " triangles (", expected, " bytes)",
                 bytes.substr(0, 5) == "solid" ? "; ASCII STL is not supported, save it binary"
                                               : "");
  WMLOCO_REQUIRE(count >= 1, "STL '", name, "' has no triangle");
  TriangleMesh<S> mesh;
  mesh.vertices.resize(3, 3 * Index(count));
  for (std::uint32_t t = 0; t < count; ++t) {
    float corners[9];
    std::memcpy(corners, bytes.data() + 84 + 50 * std::size_t(t) + 12, sizeof corners);
    for (int k = 0; k < 9; ++k) {
      WMLOCO_REQUIRE(std::isfinite(corners[k]), "STL '", name, "': triangle ", t,
                     " has a non-finite corner coordinate");
      mesh.vertices(k % 3, 3 * Index(t) + k / 3) = S(corners[k]);
    }
  }
  return mesh;
}

/// `parse_binary_stl` of the file at `path`.
template <Scalar S>
TriangleMesh<S> read_binary_stl(const std::string& path) {
  return parse_binary_stl<S>(core::read_file(path, "STL mesh"), path);
}

/// A link's mesh as an FCL hierarchy in the link's own frame, and the one collision object that
/// places it: a query moves the object to the link's pose (FCL recomputes a new object's local
/// bounds over every vertex, 0.5 ms for a 17 k-triangle knee, so the object is built once). Not
/// shared between threads: one `LinkMesh` per thread and link.
template <Scalar S>
class LinkMesh {
 public:
  explicit LinkMesh(const TriangleMesh<S>& mesh) : object_(build(mesh)) {}

  Index triangles() const {
    return Index(static_cast<const fcl::BVHModel<fcl::OBBRSS<S>>&>(*object_.collisionGeometry())
                     .num_tris);
  }

  /// Whether the mesh at `pose` (link frame → world) touches or penetrates a terrain box.
  bool collides(const FclTerrain<S>& terrain, const core::Pose<S>& pose) {
    place(pose);
    return terrain.collides(object_);
  }

 private:
  static std::shared_ptr<fcl::BVHModel<fcl::OBBRSS<S>>> build(const TriangleMesh<S>& mesh) {
    auto bvh = std::make_shared<fcl::BVHModel<fcl::OBBRSS<S>>>();
    bvh->beginModel(int(mesh.triangles()), int(mesh.vertices.cols()));
    for (Index t = 0; t < mesh.triangles(); ++t)
      bvh->addTriangle(mesh.vertices.col(3 * t), mesh.vertices.col(3 * t + 1),
                       mesh.vertices.col(3 * t + 2));
    bvh->endModel();
    return bvh;
  }
  void place(const core::Pose<S>& pose) {
    object_.setTransform(pose.rotation.toRotationMatrix(), pose.position);
    object_.computeAABB();
  }

  fcl::CollisionObject<S> object_;
};

}  // namespace wmloco::terrain::fcl_bridge
