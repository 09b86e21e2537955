#include <cmath>

#include <catch2/catch.hpp>

#include "box_world.hpp"
#include <wmloco/sensors/scene_view.hpp>

using namespace wmloco;
using sensors::ScenePrimitive;
using sensors::SceneView;
using Box = core::Aabb<double>;

namespace {

SceneView small_view() {
  sensors::SceneViewConfig c;
  c.width = 160;
  c.height = 90;
  c.hfov_deg = 60;
  return SceneView(c);
}

ScenePrimitive ball(const Vec3<double>& at, double r, core::Rgb colour) {
  ScenePrimitive p;
  p.kind = ScenePrimitive::Kind::sphere;
  p.a = at;
  p.radius = r;
  p.colour = colour;
  return p;
}

}  // namespace

TEST_CASE("scene view: look_at points the optical axis at the target, level", "[sensors]") {
  const auto pose = sensors::look_at({-3, 1, 2}, {0, 1, 0.5});
  const Vec3<double> axis = pose.rotate(Vec3<double>::UnitX());
  CHECK(axis.isApprox(Vec3<double>(3, 0, -1.5).normalized(), 1e-12));
  CHECK(std::abs(pose.rotate(Vec3<double>::UnitY()).z()) < 1e-12);  // no roll
  CHECK(pose.rotate(Vec3<double>::UnitZ()).z() > 0);                // image up is world up
  CHECK_THROWS(sensors::look_at({0, 0, 1}, {0, 0, 0}));             // straight down
}

TEST_CASE("scene view: projection by the pinhole model (centre, left is left, up is up)",
          "[sensors]") {
  const SceneView view = small_view();
  const core::Pose<double> camera{{0, 0, 1}, Quat<double>::Identity()};  // looking along +x
  const double f = 80 / std::tan(30 * std::numbers::pi / 180);           // (W/2) / tan(hfov/2)
  const auto centre = view.project(camera, {5, 0, 1});
  REQUIRE(centre);
  CHECK(centre->x() == Approx(80));
  CHECK(centre->y() == Approx(45));
  CHECK(centre->z() == Approx(5));
  const auto left_up = view.project(camera, {4, 1, 1.5});
  REQUIRE(left_up);
  CHECK(left_up->x() == Approx(80 - f * 1 / 4));  // +y (left) is towards u = 0
  CHECK(left_up->y() < 45);                       // +z (up) is towards v = 0
  CHECK_FALSE(view.project(camera, {-1, 0, 1}));  // behind
}

TEST_CASE(
    "scene view: sky above the horizon, ground below, a ball where it projects, hidden "
    "behind a wall",
    "[sensors]") {
  const SceneView view = small_view();
  const test::BoxWorld<double> ground{{Box{{-50, -50, -1}, {50, 50, 0}}}};
  const auto camera = sensors::look_at({-4, 0, 1.5}, {0, 0, 0.5});
  const core::Rgb red{220, 30, 30};
  const Vec3<double> centre{0, 0, 0.6};
  const auto image = view.render(ground, camera, {ball(centre, 0.2, red)});
  const auto at = *view.project(camera, centre);
  CHECK(image.get(int(at.x()), int(at.y())) == red);
  // the ball's silhouette: 0.2 m at its depth in pixels; well outside it, no red
  const double radius_px = 80 / std::tan(30 * std::numbers::pi / 180) * 0.2 / at.z();
  CHECK(image.get(int(at.x() + 0.6 * radius_px), int(at.y())) == red);
  CHECK_FALSE(image.get(int(at.x() + 2 * radius_px), int(at.y())) == red);
  const core::Rgb sky = image.get(80, 0);  // the camera looks down 14°: row 0 is above it
  CHECK(int(sky.b) > int(sky.r));          // blue sky
  const core::Rgb near_ground = image.get(80, 89);
  CHECK(int(near_ground.r) >= int(near_ground.b));  // sand, not sky

  // a wall between camera and ball hides it (the depth test against the terrain)
  const test::BoxWorld<double> walled{
      {Box{{-50, -50, -1}, {50, 50, 0}}, Box{{-1.5, -2, 0}, {-1.4, 2, 3}}}};
  const auto hidden = view.render(walled, camera, {ball(centre, 0.2, red)});
  CHECK_FALSE(hidden.get(int(at.x()), int(at.y())) == red);
}
