#include <catch2/catch.hpp>

#include <cmath>

#include <wmloco/core/geometry.hpp>
#include <wmloco/core/rng.hpp>

using namespace wmloco;
using core::Aabb;
using core::Ray;

TEST_CASE("a ray hits a box face at the analytic distance", "[core][geometry]") {
  const Aabb<double> box{{1, -1, -1}, {2, 1, 1}};
  const Ray<double> ray{{0, 0, 0}, {1, 0, 0}};
  REQUIRE(box.intersect(ray).has_value());
  CHECK(*box.intersect(ray) == Approx(1.0));
  // oblique ray through the top face: z = 1 at t where 0.5·t = 1 → t = 2, x = 2·0.75 = 1.5
  const Ray<double> down{{0, 0, 2}, {0.75, 0, -0.5}};
  REQUIRE(box.intersect(down).has_value());
  CHECK(*box.intersect(down) == Approx(2.0));
  // a miss, and a hit beyond t_max
  CHECK_FALSE(box.intersect(Ray<double>{{0, 0, 0}, {0, 1, 0}}).has_value());
  CHECK_FALSE(box.intersect(ray, 0.0, 0.5).has_value());
  // a ray travelling along a face plane (zero direction components)
  CHECK(box.intersect(Ray<double>{{0, 1, 0}, {1, 0, 0}}).has_value());
}

TEST_CASE("signed distance to a box is negative inside and exact outside", "[core][geometry]") {
  const auto box = Aabb<double>::from_center_size({0, 0, 0}, {2, 2, 2});
  CHECK(box.signed_distance({0, 0, 0}) == Approx(-1.0));
  CHECK(box.signed_distance({3, 0, 0}) == Approx(2.0));
  CHECK(box.signed_distance({2, 2, 0}) == Approx(std::sqrt(2.0)));
  CHECK(box.contains({1, 1, 1}));
  CHECK_FALSE(box.contains({1.0001, 0, 0}));
  auto e = Aabb<double>::empty();
  CHECK(e.is_empty());
  e.merge(box);
  CHECK(e.lo == box.lo);
  CHECK(e.hi == box.hi);
}

TEST_CASE("pose composition and inversion round-trip", "[core][geometry]") {
  core::Rng rng(11);
  for (int i = 0; i < 20; ++i) {
    core::Pose<double> a{{rng.normal(), rng.normal(), rng.normal()},
                         core::quat_from_rpy(rng.normal(), rng.normal(), rng.normal())};
    core::Pose<double> b{{rng.normal(), rng.normal(), rng.normal()},
                         core::quat_from_rpy(rng.normal(), rng.normal(), rng.normal())};
    const Vec3<double> p(rng.normal(), rng.normal(), rng.normal());
    CHECK(((a * b).transform(p) - a.transform(b.transform(p))).norm() < 1e-12);
    CHECK((a.inverse().transform(a.transform(p)) - p).norm() < 1e-12);
    CHECK((a.inverse_transform(a.transform(p)) - p).norm() < 1e-12);
  }
}

TEST_CASE("yaw, projected gravity and angle wrapping", "[core][geometry]") {
  const auto q = core::quat_from_rpy(0.0, 0.0, 2.0);
  CHECK(core::yaw_of(q) == Approx(2.0));
  CHECK((core::projected_gravity(q) - Vec3<double>(0, 0, -1)).norm() < 1e-12);
  // pitched nose-down by 90°: gravity points along body +x... body x is world −z
  const auto pitched = core::quat_from_rpy(0.0, 3.14159265358979323846 / 2, 0.0);
  CHECK((core::projected_gravity(pitched) - Vec3<double>(1, 0, 0)).norm() < 1e-12);
  CHECK(core::wrap_angle(3.5) == Approx(3.5 - 2 * 3.14159265358979323846));
  CHECK(core::wrap_angle(-0.25) == Approx(-0.25));
}
