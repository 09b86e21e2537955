#pragma once
/// \file The ten-level generator grid's difficulty laws (WM-LOCO Appendix A, Table tier-dims).
///
/// IsaacLab convention: row r of R rows has difficulty d = (r + u) / R, u ~ U[0, 1), and every
/// continuous parameter is linear in d. With R = 10 the paper's tiers are rows 1 / 4 / 9, so
/// d ∈ [0.1, 0.2) / [0.4, 0.5) / [0.9, 1.0) and the laws below reproduce the table exactly:
///   riser  = 0.08 + 0.12·d  → 9.2–10.4 / 12.8–14.0 / 18.8–20.0 cm
///   tread  = 0.25 + 0.05·d  → 25.5–26.0 / 27.0–27.5 / 29.5–30.0 cm
///   edge   = 0.35 − 0.10·d  → 34–33 / 31–30 / 26–25 cm
///   gap    = 0.05 + 0.20·d  → 7–9 / 13–15 / 23–25 cm (same-lane stone gap)
/// Gap width and steps per flight are per row, not per d (the paper gives single values):
///   gap width = 0.20 + 0.20·row m → 0.40 / 1.00 / 2.00 m at rows 1 / 4 / 9 (0.2 m at row 0)
///   steps per flight: rows 0–2 → 3, rows 3–6 → 4, rows 7–9 → 5 (the tier values, held
///   between tiers and switching half-way).

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>
#include <string>
#include <string_view>

#include <wmloco/core/check.hpp>
#include <wmloco/core/rng.hpp>

namespace wmloco::terrain {

/// The terrain classes, one per grid column (or group of columns).
enum class TerrainClass { flat = 0, stairs = 1, gap = 2, stones = 3 };

inline constexpr std::array<TerrainClass, 4> all_classes = {
    TerrainClass::flat, TerrainClass::stairs, TerrainClass::gap, TerrainClass::stones};

inline const char* class_name(TerrainClass c) {
  constexpr const char* names[] = {"flat", "stairs", "gap", "stones"};
  return names[static_cast<int>(c)];
}
/// The class named `name` ("flat", "stairs", "gap", "stones"); throws naming `name` otherwise.
inline TerrainClass class_from_name(std::string_view name) {
  for (const TerrainClass c : all_classes) {
    if (name == class_name(c)) return c;
  }
  core::detail::fail<Error>(WMLOCO_WHERE,
                            "terrain class must be flat, stairs, gap or stones, got \"", name,
                            "\"");
}

/// The paper's evaluation tiers and the real course.
enum class Tier { easy = 0, medium = 1, hard = 2, real = 3 };

inline const char* tier_name(Tier t) {
  constexpr const char* names[] = {"easy", "medium", "hard", "real"};
  return names[static_cast<int>(t)];
}
inline Tier tier_from_name(std::string_view name) {
  for (const Tier t : {Tier::easy, Tier::medium, Tier::hard, Tier::real}) {
    if (name == tier_name(t)) return t;
  }
  core::detail::fail<Error>(WMLOCO_WHERE, "tier must be easy, medium, hard or real, got \"", name,
                            "\"");
}

/// A closed range [lo, hi] of a parameter.
template <Scalar S>
struct Range {
  S lo = 0;
  S hi = 0;
  bool contains(S x) const { return x >= lo && x <= hi; }
};

/// The linear laws and per-row tables of the grid. Defaults reproduce Table tier-dims.
template <Scalar S>
struct LevelConfig {
  int num_rows = 10;                ///< difficulty levels (IsaacLab `num_rows`)
  S riser_base = S(0.08);           ///< riser height at d = 0 (m)
  S riser_slope = S(0.12);          ///< riser height per unit d (m)
  S tread_base = S(0.25);           ///< tread depth at d = 0 (m)
  S tread_slope = S(0.05);          ///< tread depth per unit d (m)
  S stone_edge_base = S(0.35);      ///< stone edge length at d = 0 (m)
  S stone_edge_slope = S(-0.10);    ///< stone edge per unit d (m)
  S stone_gap_base = S(0.05);       ///< same-lane stone gap at d = 0 (m)
  S stone_gap_slope = S(0.20);      ///< same-lane stone gap per unit d (m)
  S gap_width_base = S(0.20);       ///< gap width at row 0 (m)
  S gap_width_per_row = S(0.20);    ///< gap width increase per row (m)
  std::array<int, 10> steps_per_row = {3, 3, 3, 4, 4, 4, 4, 5, 5, 5};  ///< steps per flight
};

template <Scalar S>
void validate(const LevelConfig<S>& cfg) {
  WMLOCO_REQUIRE(cfg.num_rows >= 1 && cfg.num_rows <= 10,
                 "LevelConfig.num_rows must be in [1, 10], got ", cfg.num_rows);
  WMLOCO_REQUIRE(cfg.riser_base > 0, "LevelConfig.riser_base must be > 0, got ", cfg.riser_base);
  WMLOCO_REQUIRE(cfg.riser_base + cfg.riser_slope > 0,
                 "LevelConfig.riser_slope must keep the riser at difficulty 1 > 0, got riser_base ",
                 cfg.riser_base, " + riser_slope ", cfg.riser_slope);
  for (int r = 0; r < cfg.num_rows; ++r) {
    WMLOCO_REQUIRE(cfg.steps_per_row[static_cast<std::size_t>(r)] >= 1,
                   "LevelConfig.steps_per_row[", r, "] must be >= 1, got ",
                   cfg.steps_per_row[static_cast<std::size_t>(r)]);
  }
}

/// The row of a tier (easy 1, medium 4, hard 9); the real course has no row.
inline int tier_row(Tier t) {
  WMLOCO_REQUIRE(t != Tier::real, "tier \"real\" is a fixed course, not a generator row");
  constexpr int rows[] = {1, 4, 9};
  const int i = static_cast<int>(t);
  WMLOCO_REQUIRE(i >= 0 && i < 3, "tier must be easy, medium or hard, got ", i);
  return rows[i];
}

/// Throws naming the row when it is outside [0, num_rows).
template <Scalar S>
void require_row(const LevelConfig<S>& cfg, int row) {
  WMLOCO_REQUIRE(row >= 0 && row < cfg.num_rows, "row must be in [0, ", cfg.num_rows, "), got ",
                 row);
}

/// IsaacLab difficulty d = (row + u) / num_rows for u ∈ [0, 1].
template <Scalar S>
S difficulty(const LevelConfig<S>& cfg, int row, S u) {
  require_row(cfg, row);
  WMLOCO_REQUIRE(u >= 0 && u <= 1, "difficulty offset u must be in [0, 1], got ", u);
  return (S(row) + u) / S(cfg.num_rows);
}

/// The range of d over a row: [row / R, (row + 1) / R].
template <Scalar S>
Range<S> difficulty_range(const LevelConfig<S>& cfg, int row) {
  return {difficulty(cfg, row, S(0)), difficulty(cfg, row, S(1))};
}

/// Sampled parameters of one tile; only the fields of its class are meaningful.
template <Scalar S>
struct TileParams {
  S difficulty = 0;       ///< d of the tile (0 for the real course)
  S riser = 0;            ///< stairs: riser height (m)
  S tread = 0;            ///< stairs: tread depth (m)
  int steps = 0;          ///< stairs: steps (risers) per flight
  S gap_width = 0;        ///< gap: pit width along x (m)
  S stone_edge = 0;       ///< stones: square pillar edge (m)
  S stone_gap = 0;        ///< stones: same-lane gap between consecutive pillars (m)
};

/// Parameters of row `row` at difficulty offset u ∈ [0, 1].
template <Scalar S>
TileParams<S> params_at(const LevelConfig<S>& cfg, int row, S u) {
  validate(cfg);
  const S d = difficulty(cfg, row, u);
  TileParams<S> p;
  p.difficulty = d;
  p.riser = cfg.riser_base + cfg.riser_slope * d;
  p.tread = cfg.tread_base + cfg.tread_slope * d;
  p.steps = cfg.steps_per_row[static_cast<std::size_t>(row)];
  p.gap_width = cfg.gap_width_base + cfg.gap_width_per_row * S(row);
  p.stone_edge = cfg.stone_edge_base + cfg.stone_edge_slope * d;
  p.stone_gap = cfg.stone_gap_base + cfg.stone_gap_slope * d;
  return p;
}

/// Parameters of row `row`, u drawn uniformly (one draw per tile, shared by all laws as in
/// IsaacLab).
template <Scalar S>
TileParams<S> sample_params(const LevelConfig<S>& cfg, int row, core::Rng& rng) {
  return params_at(cfg, row, rng.uniform<S>());
}

/// The real course of the paper: riser 15 cm, tread 25 cm, 4 steps, gap 0.8 m, stones 25 cm
/// with a 45 cm same-lane gap.
template <Scalar S>
TileParams<S> real_course_params() {
  TileParams<S> p;
  p.riser = S(0.15);
  p.tread = S(0.25);
  p.steps = 4;
  p.gap_width = S(0.8);
  p.stone_edge = S(0.25);
  p.stone_gap = S(0.45);
  return p;
}

/// Parameters of a tier: sampled in its row for easy / medium / hard, fixed for the real course.
template <Scalar S>
TileParams<S> tier_params(const LevelConfig<S>& cfg, Tier tier, core::Rng& rng) {
  if (tier == Tier::real) return real_course_params<S>();
  return sample_params(cfg, tier_row(tier), rng);
}

/// Parameter ranges of one tier (or of a custom tier): sampled uniformly and independently.
template <Scalar S>
struct TierRanges {
  Range<S> riser;       ///< m
  Range<S> tread;       ///< m
  int steps = 0;        ///< steps per flight
  Range<S> gap_width;   ///< m
  Range<S> stone_edge;  ///< m
  Range<S> stone_gap;   ///< m
};

/// The ranges row `row` spans under the laws (d over [row, row + 1) / R).
template <Scalar S>
TierRanges<S> row_ranges(const LevelConfig<S>& cfg, int row) {
  const TileParams<S> a = params_at(cfg, row, S(0));
  const TileParams<S> b = params_at(cfg, row, S(1));
  auto range = [](S x, S y) { return Range<S>{std::min(x, y), std::max(x, y)}; };
  return {range(a.riser, b.riser),         range(a.tread, b.tread),
          a.steps,                         range(a.gap_width, b.gap_width),
          range(a.stone_edge, b.stone_edge), range(a.stone_gap, b.stone_gap)};
}

/// Throws naming the field when a range is negative, inverted or not finite.
template <Scalar S>
void validate_range(const Range<S>& r, std::string_view field) {
  WMLOCO_REQUIRE(std::isfinite(r.lo) && std::isfinite(r.hi), field,
                 " must be finite, got [", r.lo, ", ", r.hi, "]");
  WMLOCO_REQUIRE(r.lo >= 0, field, " must not be negative, got [", r.lo, ", ", r.hi, "]");
  WMLOCO_REQUIRE(r.lo <= r.hi, field, " is inverted (lo > hi), got [", r.lo, ", ", r.hi, "]");
}

template <Scalar S>
void validate(const TierRanges<S>& t) {
  validate_range(t.riser, "TierRanges.riser");
  validate_range(t.tread, "TierRanges.tread");
  validate_range(t.gap_width, "TierRanges.gap_width");
  validate_range(t.stone_edge, "TierRanges.stone_edge");
  validate_range(t.stone_gap, "TierRanges.stone_gap");
  WMLOCO_REQUIRE(t.steps >= 1, "TierRanges.steps must be >= 1, got ", t.steps);
}

/// Parameters drawn uniformly and independently within custom ranges.
template <Scalar S>
TileParams<S> sample_in(const TierRanges<S>& t, core::Rng& rng) {
  validate(t);
  TileParams<S> p;
  p.riser = rng.uniform(t.riser.lo, t.riser.hi);
  p.tread = rng.uniform(t.tread.lo, t.tread.hi);
  p.steps = t.steps;
  p.gap_width = rng.uniform(t.gap_width.lo, t.gap_width.hi);
  p.stone_edge = rng.uniform(t.stone_edge.lo, t.stone_edge.hi);
  p.stone_gap = rng.uniform(t.stone_gap.lo, t.stone_gap.hi);
  return p;
}

/// Which instances a seed may produce: training tiles and held-out evaluation tiles come from
/// disjoint seed streams.
enum class Split { train = 0, eval = 1 };

/// The 64-bit instance seed of tile (row, col) of an experiment seed. The low bit is the split,
/// so a training seed never equals an evaluation seed; the rest mixes (seed, row, col).
inline std::uint64_t instance_seed(Split split, std::uint64_t seed, int row, int col) {
  // sequential, not symmetric, mixing: (seed 1, col 2) must differ from (seed 2, col 1)
  const std::uint64_t h = core::mix64(
      core::mix64(core::mix64(seed) + std::uint32_t(row)) + std::uint32_t(col));
  return (h << 1) | static_cast<std::uint64_t>(split);
}

/// The split an instance seed belongs to.
inline Split split_of(std::uint64_t instance) { return static_cast<Split>(instance & 1u); }

}  // namespace wmloco::terrain
