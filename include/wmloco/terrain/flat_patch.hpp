#pragma once
/// \file Flat-patch sampling (IsaacLab `flat_patch_sampling`, used by "Hiking in the Wild" for
/// spawn points and goals): rejection sampling of points whose neighbourhood of a given radius is
/// flat within a tolerance, checked on rings of points around each candidate.

#include <algorithm>
#include <cmath>
#include <numbers>
#include <vector>

#include <wmloco/core/check.hpp>
#include <wmloco/core/geometry.hpp>
#include <wmloco/core/rng.hpp>
#include <wmloco/terrain/concepts.hpp>

namespace wmloco::terrain {

/// How flat a patch must be and how hard to look for one.
template <Scalar S>
struct FlatPatchConfig {
  S radius = S(0.3);            ///< neighbourhood radius that must be flat (m)
  int rings = 3;                ///< rings at radius·i/rings, i = 1..rings (plus the centre)
  int points_per_ring = 10;     ///< points per ring (IsaacLab: 10)
  S max_height_diff = S(0.01);  ///< max − min height over the checked points (m)
  int max_attempts = 2000;      ///< candidates drawn before giving up
};

template <Scalar S>
void validate(const FlatPatchConfig<S>& cfg) {
  WMLOCO_REQUIRE(cfg.radius >= 0, "FlatPatchConfig.radius must be >= 0, got ", cfg.radius);
  WMLOCO_REQUIRE(cfg.rings >= 1, "FlatPatchConfig.rings must be >= 1, got ", cfg.rings);
  WMLOCO_REQUIRE(cfg.points_per_ring >= 3, "FlatPatchConfig.points_per_ring must be >= 3, got ",
                 cfg.points_per_ring);
  WMLOCO_REQUIRE(cfg.max_height_diff >= 0, "FlatPatchConfig.max_height_diff must be >= 0, got ",
                 cfg.max_height_diff);
  WMLOCO_REQUIRE(cfg.max_attempts >= 1, "FlatPatchConfig.max_attempts must be >= 1, got ",
                 cfg.max_attempts);
}

/// Whether the patch of `cfg.radius` around (x, y) is flat: the heights at the centre and at
/// every ring point differ by at most `cfg.max_height_diff` and none is missing (−∞). For a
/// world with a box index (`world.index()`), also no box meeting the disc has its top outside
/// that band (conservative: a low box hidden under a high one rejects the patch) and the disc
/// lies within the terrain's xy bounds, which makes the test exact on gap-free box terrain.
template <Scalar S, class W>
  requires HeightQueryable<W, S>
bool is_flat_patch(const FlatPatchConfig<S>& cfg, const W& world, S x, S y, S* height = nullptr) {
  const S h0 = world.height_at(x, y);
  if (!std::isfinite(h0)) return false;
  S lo = h0, hi = h0;
  for (int r = 1; r <= cfg.rings; ++r) {
    const S rad = cfg.radius * S(r) / S(cfg.rings);
    for (int k = 0; k < cfg.points_per_ring; ++k) {
      const S a = S(2 * std::numbers::pi) * S(k) / S(cfg.points_per_ring);
      const S h = world.height_at(x + rad * std::cos(a), y + rad * std::sin(a));
      if (!std::isfinite(h)) return false;
      lo = std::min(lo, h);
      hi = std::max(hi, h);
      if (hi - lo > cfg.max_height_diff) return false;
    }
  }
  // for a box world the rings are not enough (a small box can poke in between ring points):
  // reject any box meeting the disc whose top leaves the band, and discs leaving the terrain
  if constexpr (requires { world.index().bounds(); }) {
    const auto& idx = world.index();
    const auto& bb = idx.bounds();
    const S r = cfg.radius;
    if (x - r < bb.lo.x() || x + r > bb.hi.x() || y - r < bb.lo.y() || y + r > bb.hi.y())
      return false;
    bool flat = true;
    idx.visit_rect(x - r, x + r, y - r, y + r, [&](const auto& b) {
      const S dx = std::max({b.lo[0] - x, S(0), x - b.hi[0]});
      const S dy = std::max({b.lo[1] - y, S(0), y - b.hi[1]});
      if (dx * dx + dy * dy <= r * r && std::abs(b.hi[2] - h0) > cfg.max_height_diff)
        flat = false;
    });
    if (!flat) return false;
  }
  if (height) *height = h0;
  return true;
}

/// Appends `count` flat-patch centres (x, y, surface height) drawn uniformly in `region` by
/// rejection. Throws `Error` naming the region when fewer than `count` are found within
/// `cfg.max_attempts` candidates per point.
template <Scalar S, class W>
  requires HeightQueryable<W, S>
void sample_flat_patches(const FlatPatchConfig<S>& cfg, const W& world,
                         const core::Rect<S>& region, int count, std::vector<Vec3<S>>& out,
                         core::Rng& rng) {
  validate(cfg);
  WMLOCO_REQUIRE(region.lo.x() <= region.hi.x() && region.lo.y() <= region.hi.y(),
                 "flat-patch region is inverted: [", region.lo.transpose(), "] to [",
                 region.hi.transpose(), "]");
  WMLOCO_REQUIRE(count >= 0, "flat-patch count must be >= 0, got ", count);
  for (int i = 0; i < count; ++i) {
    bool found = false;
    for (int a = 0; a < cfg.max_attempts && !found; ++a) {
      const S x = rng.uniform(region.lo.x(), region.hi.x());
      const S y = rng.uniform(region.lo.y(), region.hi.y());
      S h = 0;
      if (is_flat_patch(cfg, world, x, y, &h)) {
        out.emplace_back(x, y, h);
        found = true;
      }
    }
    WMLOCO_REQUIRE(found, "no flat patch of radius ", cfg.radius, " m within ",
                   cfg.max_height_diff, " m found in region x [", region.lo.x(), ", ",
                   region.hi.x(), "], y [", region.lo.y(), ", ", region.hi.y(), "] after ",
                   cfg.max_attempts, " attempts");
  }
}

}  // namespace wmloco::terrain
