#pragma once
/// \file Pictures of what the sensors see, for humans: a depth image as a PNG-ready image and a
/// top-down terrain view colour-coded from `height_at`, with helpers to overlay zones and
/// points on it.

#include <algorithm>
#include <cmath>
#include <type_traits>
#include <utility>

#include <wmloco/core/check.hpp>
#include <wmloco/core/eigen.hpp>
#include <wmloco/core/geometry.hpp>
#include <wmloco/core/image.hpp>
#include <wmloco/terrain/concepts.hpp>

namespace wmloco::sensors {

/// One depth image (a column of `render`'s output: width·height values, row-major) as an RGB
/// image through the colormap: value lo → dark, hi → bright (for normalised depth lo = 0,
/// hi = 1: near is dark, far and no return are bright).
template <Scalar S>
core::Image depth_image(const std::type_identity_t<ConstVecRef<S>>& values, int width, int height,
                        S lo = 0, S hi = 1) {
  WMLOCO_REQUIRE(width > 0 && height > 0 && values.size() == Index(width) * height,
                 "depth_image: ", values.size(), " values for a ", width, " × ", height, " image");
  WMLOCO_REQUIRE(hi > lo, "depth_image: hi must be > lo, got lo = ", lo, ", hi = ", hi);
  core::Image im = core::Image::blank(width, height, 3);
  for (int v = 0; v < height; ++v)
    for (int u = 0; u < width; ++u)
      im.set(u, v, core::colormap(double((values[Index(v) * width + u] - lo) / (hi - lo))));
  return im;
}

/// The pixel grid of a top-down view: image column ↔ world x (increasing right), image row ↔
/// world y (increasing **up**, so the robot's left is up when it faces +x), `resolution`
/// metres per pixel over `region`.
template <Scalar S>
struct TopViewMap {
  core::Rect<S> region;
  S resolution = S(0.02);

  int width() const { return std::max(1, int(std::ceil(region.size().x() / resolution))); }
  int height() const { return std::max(1, int(std::ceil(region.size().y() / resolution))); }
  /// World xy of the centre of pixel (px, py).
  Vec2<S> world(int px, int py) const {
    return {region.lo.x() + (S(px) + S(0.5)) * resolution,
            region.hi.y() - (S(py) + S(0.5)) * resolution};
  }
  /// The pixel containing world (x, y) (may lie outside the image).
  std::pair<int, int> pixel(S x, S y) const {
    return {int(std::floor((x - region.lo.x()) / resolution)),
            int(std::floor((region.hi.y() - y) / resolution))};
  }
};

/// A top-down view of `world` over `map`: each pixel shows height_at at its centre through the
/// colormap, z_lo → dark, z_hi → bright (clamped).
template <Scalar S, class World>
requires terrain::HeightQueryable<World, S> core::Image top_view(const World& world,
                                                                 const TopViewMap<S>& map, S z_lo,
                                                                 S z_hi) {
  WMLOCO_REQUIRE(map.resolution > 0, "top_view: resolution must be > 0, got ", map.resolution);
  WMLOCO_REQUIRE(map.region.size().x() > 0 && map.region.size().y() > 0,
                 "top_view: region must be non-empty, got size (", map.region.size().x(), ", ",
                 map.region.size().y(), ")");
  WMLOCO_REQUIRE(z_hi > z_lo, "top_view: z_hi must be > z_lo, got z_lo = ", z_lo,
                 ", z_hi = ", z_hi);
  core::Image im = core::Image::blank(map.width(), map.height(), 3);
  for (int py = 0; py < im.height; ++py)
    for (int px = 0; px < im.width; ++px) {
      const Vec2<S> p = map.world(px, py);
      const S z = static_cast<S>(world.height_at(p.x(), p.y()));
      im.set(px, py, core::colormap(std::isfinite(z) ? double((z - z_lo) / (z_hi - z_lo)) : 0.0));
    }
  return im;
}

/// Outlines a world rectangle on a top view.
template <Scalar S>
void draw_world_rect(core::Image& image, const TopViewMap<S>& map, const core::Rect<S>& rect,
                     core::Rgb colour) {
  const auto [x0, y0] = map.pixel(rect.lo.x(), rect.hi.y());
  const auto [x1, y1] = map.pixel(rect.hi.x(), rect.lo.y());
  core::draw_rect(image, x0, y0, x1, y1, colour);
}

/// Marks world points (3 × K, only x and y used) on a top view as dots of `radius` pixels.
template <Scalar S>
void draw_world_points(core::Image& image, const TopViewMap<S>& map,
                       const std::type_identity_t<ConstMatRef<S>>& points, int radius,
                       core::Rgb colour) {
  for (Index i = 0; i < points.cols(); ++i) {
    const auto [px, py] = map.pixel(points(0, i), points(1, i));
    core::draw_dot(image, px, py, radius, colour);
  }
}

}  // namespace wmloco::sensors
