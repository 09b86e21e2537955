#pragma once
/// \file One terrain tile built from exact axis-aligned boxes, and the four generators (flat,
/// stairs, gap, stepping stones). See docs/terrain.md for the layouts.
///
/// Tile frame: the tile covers [x0, x0 + size_x] × [y0, y0 + size_y] in world x, y; the robot
/// travels along +x; the flat ground's top is z = 0. Every solid is a closed box.

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <vector>

#include <wmloco/core/check.hpp>
#include <wmloco/core/geometry.hpp>
#include <wmloco/core/rng.hpp>
#include <wmloco/terrain/flat_patch.hpp>
#include <wmloco/terrain/index.hpp>
#include <wmloco/terrain/levels.hpp>
#include <wmloco/terrain/zones.hpp>

namespace wmloco::terrain {

/// The line a robot must cross to succeed: world x = `x`, for y in [y_lo, y_hi].
template <Scalar S>
struct GoalLine {
  S x = 0;
  S y_lo = 0;
  S y_hi = 0;
  /// Whether a point (e.g. the centre of mass) is on or beyond the line.
  bool crossed(S px) const { return px >= x; }
};

/// Layout constants of the generators; the defaults are ours (the paper gives only the tier
/// dimensions), chosen for a G1 on 8 m × 8 m IsaacLab-sized tiles.
template <Scalar S>
struct TileConfig {
  S size_x = 8;                     ///< tile length along the direction of travel (m)
  S size_y = 8;                     ///< tile width (m)
  S base_depth = S(0.2);            ///< thickness of solid below each walkable top (m)
  S pit_depth = S(2.0);             ///< gap / stone pit floor below the ground (m): a fall
  S landing = S(1.0);               ///< stairs: landing length between the flights (m)
  S boundary_strip = S(0.5);        ///< stairs: x-width of each Z_bdry strip (m)
  S riser_clearance = S(0.04);      ///< top of each riser excluded from Z_riser (paper: 4 cm)
  S riser_zone_depth = S(0.05);     ///< how far a riser cuboid reaches into the step (m)
  int stones_per_lane = 5;          ///< stones in each of the two lanes
  S lane_clearance = S(0.05);       ///< lateral gap between the two lanes' stones (m)
  S plateau_fraction = S(0.5);      ///< centre plateau edge / stone edge
  S goal_offset = S(1.0);           ///< goal line distance beyond the obstacle's far edge (m)
  S spawn_margin = S(0.5);          ///< spawn region keeps this far from tile edges and obstacle
  FlatPatchConfig<S> spawn_patch{};  ///< flatness the spawn point must satisfy
};

template <Scalar S>
void validate(const TileConfig<S>& c) {
  WMLOCO_REQUIRE(c.size_x > 0 && c.size_y > 0, "TileConfig.size_x/size_y must be > 0, got ",
                 c.size_x, " x ", c.size_y);
  WMLOCO_REQUIRE(c.base_depth > 0, "TileConfig.base_depth must be > 0, got ", c.base_depth);
  WMLOCO_REQUIRE(c.pit_depth > 0, "TileConfig.pit_depth must be > 0, got ", c.pit_depth);
  WMLOCO_REQUIRE(c.landing > 0, "TileConfig.landing must be > 0, got ", c.landing);
  WMLOCO_REQUIRE(c.boundary_strip >= 0, "TileConfig.boundary_strip must be >= 0, got ",
                 c.boundary_strip);
  WMLOCO_REQUIRE(c.riser_clearance >= 0, "TileConfig.riser_clearance must be >= 0, got ",
                 c.riser_clearance);
  WMLOCO_REQUIRE(c.riser_zone_depth > 0, "TileConfig.riser_zone_depth must be > 0, got ",
                 c.riser_zone_depth);
  WMLOCO_REQUIRE(c.stones_per_lane >= 1, "TileConfig.stones_per_lane must be >= 1, got ",
                 c.stones_per_lane);
  WMLOCO_REQUIRE(c.lane_clearance >= 0, "TileConfig.lane_clearance must be >= 0, got ",
                 c.lane_clearance);
  WMLOCO_REQUIRE(c.plateau_fraction > 0 && c.plateau_fraction <= 1,
                 "TileConfig.plateau_fraction must be in (0, 1], got ", c.plateau_fraction);
  WMLOCO_REQUIRE(c.goal_offset >= 0, "TileConfig.goal_offset must be >= 0, got ", c.goal_offset);
  WMLOCO_REQUIRE(c.spawn_margin >= 0, "TileConfig.spawn_margin must be >= 0, got ",
                 c.spawn_margin);
}

/// One tile: its boxes, reward zones, spawn point and goal line, all in world coordinates.
template <Scalar S>
struct Tile {
  TerrainClass terrain_class = TerrainClass::flat;
  int row = 0;                    ///< grid row (difficulty level); −1 for the real course
  int col = 0;                    ///< grid column
  std::uint64_t seed = 0;         ///< instance seed it was generated from (see instance_seed)
  TileParams<S> params{};         ///< the dimensions it was built with
  Vec2<S> origin = Vec2<S>::Zero();  ///< world (x, y) of the tile's low corner
  Vec2<S> size = Vec2<S>::Zero();    ///< (size_x, size_y) (m)
  std::vector<core::Aabb<S>> boxes;  ///< the solids
  Zones<S> zones;                    ///< reward zones (WM-LOCO §2.2)
  core::Rect<S> obstacle{};          ///< x-range of the obstacle footprint × the tile's y-range
  Vec3<S> spawn = Vec3<S>::Zero();   ///< a flat-patch spawn point on the start platform
  GoalLine<S> goal{};                ///< the success line beyond the obstacle

  core::Rect<S> rect() const { return {origin, origin + size}; }

  /// Height (m) of the highest box top over (x, y), or −∞ where there is no solid. Brute force
  /// over this tile's boxes; the world's spatial index is the fast path.
  S height_at(S x, S y) const { return brute_height_at(boxes, x, y); }
};

namespace detail {

template <Scalar S>
core::Aabb<S> box(S x0, S x1, S y0, S y1, S z0, S z1) {
  return {Vec3<S>(x0, y0, z0), Vec3<S>(x1, y1, z1)};
}

template <Scalar S>
core::Rect<S> rect(S x0, S x1, S y0, S y1) {
  return {Vec2<S>(x0, y0), Vec2<S>(x1, y1)};
}

template <Scalar S>
void require_positive(const TileParams<S>& p, TerrainClass c) {
  if (c == TerrainClass::stairs) {
    WMLOCO_REQUIRE(p.riser > 0, "stairs riser must be > 0, got ", p.riser);
    WMLOCO_REQUIRE(p.tread > 0, "stairs tread must be > 0, got ", p.tread);
    WMLOCO_REQUIRE(p.steps >= 1, "stairs steps must be >= 1, got ", p.steps);
  } else if (c == TerrainClass::gap) {
    WMLOCO_REQUIRE(p.gap_width > 0, "gap width must be > 0, got ", p.gap_width);
  } else if (c == TerrainClass::stones) {
    WMLOCO_REQUIRE(p.stone_edge > 0, "stone edge must be > 0, got ", p.stone_edge);
    WMLOCO_REQUIRE(p.stone_gap >= 0, "stone gap must be >= 0, got ", p.stone_gap);
  }
}

// stairs: ground, n risers up (n − 1 treads), a landing, n risers down (n − 1 treads), ground
template <Scalar S>
void build_stairs(const TileConfig<S>& c, Tile<S>& t) {
  const TileParams<S>& p = t.params;
  const int n = p.steps;
  WMLOCO_REQUIRE(c.riser_zone_depth <= p.tread,
                 "TileConfig.riser_zone_depth must not exceed the tread, got ",
                 c.riser_zone_depth, " > ", p.tread);
  const S x0 = t.origin.x(), y0 = t.origin.y(), y1 = y0 + c.size_y, zb = -c.base_depth;
  const S flight = S(n - 1) * p.tread;
  const S foot = 2 * flight + c.landing;
  const S xs = x0 + (c.size_x - foot) / 2;
  t.boxes.push_back(box(x0, xs, y0, y1, zb, S(0)));
  int order = 0;
  auto add_step = [&](S a, S b, S top) {
    t.boxes.push_back(box(a, b, y0, y1, zb, top));
    t.zones.treads.push_back({rect(a, b, y0, y1), top, b - a, order++});
  };
  for (int k = 1; k < n; ++k) {
    add_step(xs + S(k - 1) * p.tread, xs + S(k) * p.tread, S(k) * p.riser);
  }
  const S xl = xs + flight;
  add_step(xl, xl + c.landing, S(n) * p.riser);
  const S xd = xl + c.landing;
  for (int j = 1; j < n; ++j) {
    add_step(xd + S(j - 1) * p.tread, xd + S(j) * p.tread, S(n - j) * p.riser);
  }
  // the far end exactly where the last tread ends (no rounding gap between boxes)
  const S xe = xd + S(n - 1) * p.tread;
  t.boxes.push_back(box(xe, x0 + c.size_x, y0, y1, zb, S(0)));
  // riser cuboids: behind each face, inside the upper step, the top clearance excluded
  for (int k = 1; k <= n; ++k) {
    const S face = xs + S(k - 1) * p.tread;
    const S lo = S(k - 1) * p.riser, hi = S(k) * p.riser - c.riser_clearance;
    if (hi > lo) t.zones.risers.push_back(box(face, face + c.riser_zone_depth, y0, y1, lo, hi));
  }
  for (int j = 1; j <= n; ++j) {
    const S face = xd + S(j - 1) * p.tread;
    const S lo = S(n - j) * p.riser, hi = S(n - j + 1) * p.riser - c.riser_clearance;
    if (hi > lo) t.zones.risers.push_back(box(face - c.riser_zone_depth, face, y0, y1, lo, hi));
  }
  WMLOCO_REQUIRE(xs - c.boundary_strip >= x0 && xe + c.boundary_strip <= x0 + c.size_x,
                 "stairs footprint ", foot, " m plus boundary strips does not fit the tile of ",
                 c.size_x, " m");
  t.zones.boundary.push_back({rect(xs - c.boundary_strip, xs, y0, y1), S(0)});
  t.zones.boundary.push_back({rect(xe, xe + c.boundary_strip, y0, y1), S(0)});
  t.obstacle = rect(xs, xe, y0, y1);
}

// gap: start platform, a pit of the gap width with its floor pit_depth below, end platform
template <Scalar S>
void build_gap(const TileConfig<S>& c, Tile<S>& t) {
  const S w = t.params.gap_width;
  WMLOCO_REQUIRE(w < c.size_x - 2, "gap width must leave 1 m platforms on the ", c.size_x,
                 " m tile, got ", w);
  const S x0 = t.origin.x(), y0 = t.origin.y(), y1 = y0 + c.size_y;
  const S zf = -c.pit_depth, zb = zf - c.base_depth;
  const S xa = x0 + (c.size_x - w) / 2, xb = xa + w;
  t.boxes.push_back(box(x0, xa, y0, y1, zb, S(0)));
  t.boxes.push_back(box(xa, xb, y0, y1, zb, zf));
  t.boxes.push_back(box(xb, x0 + c.size_x, y0, y1, zb, S(0)));
  t.obstacle = rect(xa, xb, y0, y1);
}

// stones: square pillars in two lanes (0 = left, +y; 1 = right, −y), alternating along x and
// staggered by half a pitch, so consecutive stones of one lane are `stone_gap` apart
template <Scalar S>
void build_stones(const TileConfig<S>& c, Tile<S>& t) {
  const S e = t.params.stone_edge, g = t.params.stone_gap;
  const int m = c.stones_per_lane;
  const S pitch = e + g;
  const S span = g + S(2 * m - 1) * pitch / 2 + e + g;
  WMLOCO_REQUIRE(span < c.size_x - 2, "stepping-stone pit of ", span,
                 " m must leave 1 m platforms on the ", c.size_x, " m tile");
  const S x0 = t.origin.x(), y0 = t.origin.y(), y1 = y0 + c.size_y;
  const S yc = y0 + c.size_y / 2;
  const S zf = -c.pit_depth, zb = zf - c.base_depth;
  const S xa = x0 + (c.size_x - span) / 2, xb = xa + span;
  t.boxes.push_back(box(x0, xa, y0, y1, zb, S(0)));
  t.boxes.push_back(box(xa, xb, y0, y1, zb, zf));
  t.boxes.push_back(box(xb, x0 + c.size_x, y0, y1, zb, S(0)));
  const S lane_offset = (e + c.lane_clearance) / 2;
  const S inset = e * (1 - c.plateau_fraction) / 2;
  for (int i = 0; i < 2 * m; ++i) {
    const int lane = i % 2;
    const S xn = xa + g + S(i) * pitch / 2;
    const S cy = lane == 0 ? yc + lane_offset : yc - lane_offset;
    t.boxes.push_back(box(xn, xn + e, cy - e / 2, cy + e / 2, zf, S(0)));
    const core::Rect<S> top = rect(xn, xn + e, cy - e / 2, cy + e / 2);
    const core::Rect<S> plateau = rect(xn + inset, xn + e - inset, cy - e / 2 + inset,
                                       cy + e / 2 - inset);
    t.zones.stones.push_back({top, plateau, S(0), lane});
  }
  t.obstacle = rect(xa, xb, y0, y1);
}

}  // namespace detail

/// Builds a tile of class `cls` with dimensions `params` whose low corner is `origin`; the
/// spawn point is a flat patch on the start platform drawn with `rng`.
template <Scalar S>
Tile<S> make_tile(const TileConfig<S>& cfg, TerrainClass cls, const TileParams<S>& params,
                  const Vec2<S>& origin, core::Rng& rng) {
  validate(cfg);
  detail::require_positive(params, cls);
  Tile<S> t;
  t.terrain_class = cls;
  t.params = params;
  t.origin = origin;
  t.size = Vec2<S>(cfg.size_x, cfg.size_y);
  const S x0 = origin.x(), y0 = origin.y();
  switch (cls) {
    case TerrainClass::flat: {
      t.boxes.push_back(detail::box(x0, x0 + cfg.size_x, y0, y0 + cfg.size_y, -cfg.base_depth,
                                    S(0)));
      const S xm = x0 + cfg.size_x / 2;
      t.obstacle = detail::rect(xm, xm, y0, y0 + cfg.size_y);
      break;
    }
    case TerrainClass::stairs: detail::build_stairs(cfg, t); break;
    case TerrainClass::gap: detail::build_gap(cfg, t); break;
    case TerrainClass::stones: detail::build_stones(cfg, t); break;
  }
  const S gx = t.obstacle.hi.x() + cfg.goal_offset;
  WMLOCO_REQUIRE(gx <= x0 + cfg.size_x, "goal line at ", gx - x0,
                 " m lies beyond the tile's length ", cfg.size_x, " m");
  t.goal = {gx, y0, y0 + cfg.size_y};
  const S m = cfg.spawn_margin;
  const core::Rect<S> region =
      detail::rect(x0 + m, std::max(x0 + m, t.obstacle.lo.x() - m), y0 + m, y0 + cfg.size_y - m);
  std::vector<Vec3<S>> spawn;
  sample_flat_patches(cfg.spawn_patch, t, region, 1, spawn, rng);
  t.spawn = spawn.front();
  return t;
}

}  // namespace wmloco::terrain
