#include <catch2/catch.hpp>
#include <cmath>
#include <cstring>
#include <limits>
#include <string>
#include <vector>

#include <wmloco/core/file.hpp>
#include <wmloco/terrain/fcl/collision.hpp>
#include <wmloco/terrain/fcl/mesh.hpp>
#include <wmloco/terrain/world.hpp>

using namespace wmloco;
using namespace wmloco::terrain;
using S = double;

TEST_CASE("FCL bridge agrees with the analytic point and box queries", "[terrain][fcl]") {
  const World<S> w = make_grid_world(WorldConfig<S>{}, Split::train, 4);
  // one row of the grid keeps the FCL scene small
  std::vector<core::Aabb<S>> boxes;
  for (int c = 0; c < w.cols(); ++c)
    boxes.insert(boxes.end(), w.tile(9, c).boxes.begin(), w.tile(9, c).boxes.end());
  const BoxIndex<S> idx(boxes, 0.25);
  const fcl_bridge::FclTerrain<S> fcl(boxes);
  REQUIRE(fcl.objects().size() == boxes.size());
  core::Rng rng(9);
  int outside = 0, inside = 0;
  for (int i = 0; i < 600; ++i) {
    const Vec3<S> p(rng.uniform<S>(72, 80), rng.uniform<S>(0, 32), rng.uniform<S>(-2.5, 1.5));
    const S sd = idx.signed_distance(p);
    if (sd > 2e-3) {
      ++outside;
      CHECK(fcl.point_distance(p) == Approx(sd).margin(1e-6));
    }
    // a small sphere collides exactly when it reaches the solid
    fcl::Transform3<S> tf = fcl::Transform3<S>::Identity();
    tf.translation() = p;
    fcl::CollisionObject<S> ball(std::make_shared<fcl::Sphere<S>>(0.05), tf);
    ball.computeAABB();
    if (std::abs(sd - 0.05) > 1e-6) CHECK(fcl.collides(ball) == (sd < 0.05));
    inside += idx.inside(p);
  }
  CHECK(outside > 200);
  CHECK(inside > 50);
  // each FCL object is its box: same centre and extents
  for (std::size_t i = 0; i < boxes.size(); ++i) {
    const auto& aabb = fcl.objects()[i]->getAABB();
    CHECK((aabb.min_ - boxes[i].lo).norm() < 1e-9);
    CHECK((aabb.max_ - boxes[i].hi).norm() < 1e-9);
  }
}

namespace {

// a binary STL of `corners` (9 floats per triangle)
std::string binary_stl(const std::vector<float>& corners) {
  const auto count = std::uint32_t(corners.size() / 9);
  std::string bytes(84 + 50 * std::size_t(count), '\0');
  std::memcpy(bytes.data() + 80, &count, 4);
  for (std::uint32_t t = 0; t < count; ++t)
    std::memcpy(bytes.data() + 84 + 50 * std::size_t(t) + 12, corners.data() + 9 * t, 36);
  return bytes;
}

fcl_bridge::TriangleMesh<S> knee_mesh() {
  return fcl_bridge::read_binary_stl<S>(
      core::data_file("models/unitree_g1/meshes/left_knee_link.STL"));
}

}  // namespace

TEST_CASE("binary STL: corners in order, bad files named", "[terrain][fcl]") {
  const std::vector<float> two = {0, 0, 0, 1, 0, 0, 0, 1, 0, 0, 0, 0, 0, 0, 1, 1, 2, 3};
  const auto mesh = fcl_bridge::parse_binary_stl<S>(binary_stl(two), "two.stl");
  REQUIRE(mesh.triangles() == 2);
  CHECK(mesh.vertices.col(1) == Vec3<S>(1, 0, 0));
  CHECK(mesh.vertices.col(5) == Vec3<S>(1, 2, 3));
  std::string bytes = binary_stl(two);
  CHECK_THROWS_WITH(fcl_bridge::parse_binary_stl<S>(bytes.substr(0, 100), "cut.stl"),
                    Catch::Contains("cut.stl") && Catch::Contains("counts 2 triangles"));
  CHECK_THROWS_WITH(fcl_bridge::parse_binary_stl<S>("solid x\nfacet normal 0 0 1\n", "a.stl"),
                    Catch::Contains("a.stl"));
  CHECK_THROWS_WITH(fcl_bridge::parse_binary_stl<S>(binary_stl({}), "empty.stl"),
                    Catch::Contains("no triangle"));
  const float nan = std::numeric_limits<float>::quiet_NaN();
  std::memcpy(bytes.data() + 84 + 50 + 12 + 4, &nan, 4);
  CHECK_THROWS_WITH(fcl_bridge::parse_binary_stl<S>(bytes, "nan.stl"),
                    Catch::Contains("triangle 1") && Catch::Contains("non-finite"));
  CHECK_THROWS_WITH(fcl_bridge::read_binary_stl<S>("no/such/file.stl"),
                    Catch::Contains("no/such/file.stl"));
}

TEST_CASE("link mesh: FCL's collision test agrees with the corners' exact distances",
          "[terrain][fcl]") {
  // the distance to the terrain is 1-Lipschitz, so over triangle t it lies within t's diameter
  // D_t of its nearest corner's: a corner inside a box is a contact, and a mesh whose every
  // triangle has min corner distance − D_t > 0 touches nothing
  const auto mesh = knee_mesh();
  fcl_bridge::LinkMesh<S> link(mesh);
  CHECK(link.triangles() == mesh.triangles());
  VecX<S> diameter(mesh.triangles());
  for (Index t = 0; t < mesh.triangles(); ++t) {
    diameter[t] = 0;
    for (int k = 0; k < 3; ++k)
      diameter[t] = std::max(diameter[t], (mesh.vertices.col(3 * t + k) -
                                           mesh.vertices.col(3 * t + (k + 1) % 3)).norm());
  }
  const std::vector<core::Aabb<S>> boxes = {{{0, 0, -1}, {4, 2, 0}}, {{1, 0, 0}, {4, 2, 0.1}}};
  const fcl_bridge::FclTerrain<S> terrain(boxes);
  const BoxIndex<S> index(boxes, 0.5);
  core::Rng rng(5);
  int touching = 0, apart = 0;
  for (int i = 0; i < 300; ++i) {
    const core::Pose<S> pose{
        Vec3<S>(rng.uniform<S>(0.7, 1.3), rng.uniform<S>(0.5, 1.5), rng.uniform<S>(0.2, 0.5)),
        core::quat_from_rpy(rng.uniform<S>(-0.5, 0.5), rng.uniform<S>(-1, 1),
                            rng.uniform<S>(-3, 3))};
    S upper = std::numeric_limits<S>::infinity(), lower = upper;
    for (Index t = 0; t < mesh.triangles(); ++t) {
      S nearest = std::numeric_limits<S>::infinity();
      for (int k = 0; k < 3; ++k)
        nearest = std::min(nearest,
                           index.signed_distance(pose.transform(mesh.vertices.col(3 * t + k))));
      upper = std::min(upper, nearest);
      lower = std::min(lower, nearest - diameter[t]);
    }
    const bool hit = link.collides(terrain, pose);
    if (upper < 0) CHECK(hit);  // a corner inside a box
    if (lower > 0) CHECK_FALSE(hit);
    (hit ? touching : apart) += 1;
  }
  CHECK(touching > 30);
  CHECK(apart > 30);
}

TEST_CASE("link mesh: the knee mesh encloses the stepper's shin capsule axis, and reaches "
          "further forward",
          "[terrain][fcl]") {
  // sim/g1.hpp's shin capsule: r 0.04 m from (0, 0, −0.05) to (0, 0, −0.26) in the knee frame
  const auto mesh = knee_mesh();
  const Vec3<S> lo = mesh.vertices.rowwise().minCoeff(), hi = mesh.vertices.rowwise().maxCoeff();
  for (const S z : {-0.05, -0.26}) CHECK(core::Aabb<S>{lo, hi}.contains(Vec3<S>(0, 0, z)));
  CHECK(hi.x() > 0.04 + 0.02);  // the knee cap: 2 cm in front of the capsule's surface
  CHECK(hi.z() > -0.05 + 0.04);  // above the capsule's top
  CHECK(lo.z() < -0.26 - 0.04);  // and below its bottom
}
