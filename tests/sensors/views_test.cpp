#include <catch2/catch.hpp>

#include "box_world.hpp"
#include <wmloco/sensors/views.hpp>

using namespace wmloco;
using core::Rgb;

TEST_CASE("top view maps world x right and y up, colouring height", "[sensors][views]") {
  // ground at 0 over [0, 2] × [0, 1]; a 0.5 m block over x ∈ [1.5, 2], y ∈ [0.5, 1]
  const test::BoxWorld<double> world{
      {core::Aabb<double>{{0, 0, -1}, {2, 1, 0}}, core::Aabb<double>{{1.5, 0.5, 0}, {2, 1, 0.5}}}};
  const sensors::TopViewMap<double> map{core::Rect<double>{{0, 0}, {2, 1}}, 0.1};
  const core::Image im = sensors::top_view(world, map, 0.0, 0.5);
  REQUIRE(im.width == 20);
  REQUIRE(im.height == 10);
  // the block is at high x (right) and high y (top rows)
  CHECK(im.get(19, 0) == core::colormap(1.0));
  CHECK(im.get(15, 4) == core::colormap(1.0));
  CHECK(im.get(14, 4) == core::colormap(0.0));
  CHECK(im.get(19, 5) == core::colormap(0.0));
  CHECK(im.get(0, 9) == core::colormap(0.0));
  const auto [px, py] = map.pixel(1.75, 0.75);
  CHECK(px == 17);
  CHECK(py == 2);
  CHECK(map.world(17, 2).isApprox(Vec2<double>(1.75, 0.75)));
  CHECK_THROWS_AS(sensors::top_view(world, map, 1.0, 0.0), Error);
}

TEST_CASE("depth image lays values out row-major through the colormap", "[sensors][views]") {
  VecX<float> d(6);
  d << 0, 0.2f, 0.4f, 0.6f, 0.8f, 1;
  const core::Image im = sensors::depth_image<float>(d, 3, 2);
  CHECK(im.width == 3);
  CHECK(im.height == 2);
  CHECK(im.get(0, 0) == core::colormap(0.0));
  CHECK(im.get(2, 1) == core::colormap(1.0));
  CHECK(im.get(0, 1) == core::colormap(0.6f));
  CHECK_THROWS_AS(sensors::depth_image<float>(d, 4, 2), Error);
}
