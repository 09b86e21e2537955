#include <catch2/catch.hpp>
#include <cmath>

#include <wmloco/terrain/fcl/collision.hpp>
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
