#pragma once
/// \file Foot volume points against the terrain's reward zones (WM-LOCO §2.2): per-foot counts
/// |V_foot ∩ Z| for each zone type, and sole-contact ratios on tread and stone regions.
///
/// Every zone becomes a 3-D axis-aligned box, so one point test serves all types:
/// - boundary rectangle (Z_bdry): its rectangle × z ∈ ground_z + [boundary_lo, boundary_hi]
///   (by default 2 cm below to 3 cm above the ground: a foot on or just over the ground beside
///   the stairs, not one swinging high above it);
/// - riser cuboid (Z_riser): the cuboid itself (the terrain already excludes the top 4 cm);
/// - tread region and stone top: the rectangle × z ∈ top_z + [contact_lo, contact_hi], the
///   sole-contact band (by default 2 cm below to 2 cm above the surface: the sole points of a
///   foot resting flat sit 2.5 and 7.5 mm above it).
///
/// A point inside two zones of one type counts once for that type (counts are of the union).
/// The sole-contact ratio of a foot on a region is the fraction of its P points inside the
/// region's box.
///
/// Cost. `ZoneIndex` bins the boxes into a uniform xy grid (cell ≈ a foot length); a foot
/// visits only the cells under its points' bounding box and tests only the boxes there, so the
/// cost per foot does not grow with the number of zones per tile. `count_zones_brute_force`
/// loops over every zone: the reference in tests and the anchor of the benchmark.

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <limits>
#include <span>
#include <type_traits>
#include <vector>

#include <wmloco/core/check.hpp>
#include <wmloco/core/eigen.hpp>
#include <wmloco/core/geometry.hpp>
#include <wmloco/core/thread_pool.hpp>
#include <wmloco/terrain/zones.hpp>

namespace wmloco::sensors {

/// Height bands of the zone tests and the index resolution.
template <Scalar S>
struct ZoneQueryConfig {
  S boundary_lo = S(-0.02);  ///< boundary band bottom relative to ground_z (m)
  S boundary_hi = S(0.03);   ///< boundary band top relative to ground_z (m)
  S contact_lo = S(-0.02);   ///< sole-contact band bottom relative to a tread / stone top (m)
  S contact_hi = S(0.02);    ///< sole-contact band top relative to a tread / stone top (m)
  S cell_size = S(0.2);      ///< index cell edge (m); grown if the grid would exceed 2²² cells
};

/// What the zone queries report for one foot.
struct FootZoneCounts {
  int boundary = 0;           ///< points in Z_bdry (union of the boundary boxes)
  int riser = 0;              ///< points inside Z_riser (union of the riser cuboids)
  int tread = 0;              ///< points in the contact band of any tread region
  int stone = 0;              ///< points in the contact band of any stone top
  int best_tread = -1;        ///< index into Zones::treads with the most points (−1: none)
  int best_tread_points = 0;  ///< points of this foot on best_tread (ratio = points / P)
  int best_stone = -1;        ///< index into Zones::stones with the most points (−1: none)
  int best_stone_points = 0;  ///< points of this foot on best_stone
  bool operator==(const FootZoneCounts&) const = default;
};

/// The kind of a zone box.
enum class ZoneKind : std::uint8_t { boundary = 0, riser = 1, tread = 2, stone = 3 };

/// The box of the contact band over a rectangle at height top_z.
template <Scalar S>
core::Aabb<S> band_box(const core::Rect<S>& rect, S top_z, S lo, S hi) {
  return {Vec3<S>(rect.lo.x(), rect.lo.y(), top_z + lo),
          Vec3<S>(rect.hi.x(), rect.hi.y(), top_z + hi)};
}

/// Sole-contact ratio of one foot (its P world points, 3 × P) on a region: the fraction of
/// points whose xy lies in `rect` and whose z is within [contact_lo, contact_hi] of `top_z`.
template <Scalar S>
S sole_contact_ratio(const ZoneQueryConfig<S>& config,
                     const std::type_identity_t<ConstMatRef<S>>& points, const core::Rect<S>& rect,
                     S top_z) {
  WMLOCO_REQUIRE(points.rows() == 3 && points.cols() > 0,
                 "sole_contact_ratio: points must be 3 × P with P > 0, got ", points.rows(), " × ",
                 points.cols());
  const auto box = band_box(rect, top_z, config.contact_lo, config.contact_hi);
  Index inside = 0;
  for (Index i = 0; i < points.cols(); ++i) inside += box.contains(points.col(i));
  return S(inside) / S(points.cols());
}

/// The reward zones of a world as boxes binned into a uniform xy grid. Built once per terrain.
template <Scalar S>
class ZoneIndex {
 public:
  struct Entry {
    core::Aabb<S> box;
    ZoneKind kind;
    int id;  ///< index into the Zones vector of that kind
  };

  ZoneIndex(const ZoneQueryConfig<S>& config, const terrain::Zones<S>& zones) : config_(config) {
    validate(config);
    for (std::size_t i = 0; i < zones.boundary.size(); ++i) {
      const auto& z = zones.boundary[i];
      add(band_box(z.rect, z.ground_z, config.boundary_lo, config.boundary_hi), ZoneKind::boundary,
          i);
    }
    for (std::size_t i = 0; i < zones.risers.size(); ++i) add(zones.risers[i], ZoneKind::riser, i);
    for (std::size_t i = 0; i < zones.treads.size(); ++i) {
      const auto& z = zones.treads[i];
      add(band_box(z.rect, z.top_z, config.contact_lo, config.contact_hi), ZoneKind::tread, i);
    }
    for (std::size_t i = 0; i < zones.stones.size(); ++i) {
      const auto& z = zones.stones[i];
      add(band_box(z.rect, z.top_z, config.contact_lo, config.contact_hi), ZoneKind::stone, i);
    }
    build_grid();
  }

  const ZoneQueryConfig<S>& config() const { return config_; }
  const std::vector<Entry>& entries() const { return entries_; }
  Index cells_x() const { return nx_; }
  Index cells_y() const { return ny_; }
  S cell_size() const { return cell_; }

  /// Counts one foot's points (3 × P world points) into `out`. `mask` is P bytes of scratch.
  void count_foot(const ConstMatRef<S>& points, FootZoneCounts& out,
                  std::span<std::uint8_t> mask) const {
    out = {};
    const Index p = points.cols();
    WMLOCO_CHECK_SIZE(static_cast<Index>(mask.size()), p, "zone mask");
    if (entries_.empty() || p == 0) return;
    Vec3<S> lo = points.col(0), hi = points.col(0);
    for (Index i = 1; i < p; ++i) {
      lo = lo.cwiseMin(points.col(i));
      hi = hi.cwiseMax(points.col(i));
    }
    const core::Aabb<S> foot{lo, hi};
    const Index cx0 = cell_x(lo.x()), cx1 = cell_x(hi.x());
    const Index cy0 = cell_y(lo.y()), cy1 = cell_y(hi.y());
    bool touched = false;  // most feet touch no zone: skip the mask for them
    for (Index cy = cy0; cy <= cy1; ++cy)
      for (Index cx = cx0; cx <= cx1; ++cx) {
        const Index cell = cy * nx_ + cx;
        for (auto k = cell_start_[cell]; k < cell_start_[cell + 1]; ++k) {
          const Entry& e = entries_[cell_items_[k]];
          if (!e.box.overlaps(foot)) continue;
          // an entry listed in several visited cells is handled in the cell holding the
          // lower corner of its overlap with the foot box
          const S rx = std::max(e.box.lo.x(), lo.x()), ry = std::max(e.box.lo.y(), lo.y());
          if (cell_x(rx) != cx || cell_y(ry) != cy) continue;
          if (!touched) std::fill(mask.begin(), mask.end(), std::uint8_t(0));
          touched = true;
          count_entry(e, points, out, mask);
        }
      }
    if (touched) finish(out, mask);
  }

  /// Reference: the same counts by testing the foot against every zone, without the grid.
  void count_foot_brute_force(const ConstMatRef<S>& points, FootZoneCounts& out,
                              std::span<std::uint8_t> mask) const {
    out = {};
    WMLOCO_CHECK_SIZE(static_cast<Index>(mask.size()), points.cols(), "zone mask");
    std::fill(mask.begin(), mask.end(), std::uint8_t(0));
    for (const Entry& e : entries_) count_entry(e, points, out, mask);
    finish(out, mask);
  }

 private:
  static void validate(const ZoneQueryConfig<S>& c) {
    WMLOCO_REQUIRE(c.boundary_lo <= c.boundary_hi,
                   "ZoneQueryConfig boundary band inverted: ", "boundary_lo = ", c.boundary_lo,
                   ", boundary_hi = ", c.boundary_hi);
    WMLOCO_REQUIRE(c.contact_lo <= c.contact_hi,
                   "ZoneQueryConfig contact band inverted: ", "contact_lo = ", c.contact_lo,
                   ", contact_hi = ", c.contact_hi);
    WMLOCO_REQUIRE(c.cell_size > 0, "ZoneQueryConfig.cell_size must be > 0, got ", c.cell_size);
  }

  void add(const core::Aabb<S>& box, ZoneKind kind, std::size_t id) {
    WMLOCO_REQUIRE(!box.is_empty() && box.lo.allFinite() && box.hi.allFinite(), "ZoneIndex: zone ",
                   id, " of kind ", int(kind), " is empty or not finite: (", box.lo.transpose(),
                   ") – (", box.hi.transpose(), ")");
    entries_.push_back({box, kind, static_cast<int>(id)});
  }

  void build_grid() {
    core::Aabb<S> all = core::Aabb<S>::empty();
    for (const auto& e : entries_) all.merge(e.box);
    if (entries_.empty()) all = {Vec3<S>::Zero(), Vec3<S>::Zero()};
    origin_ = all.lo.template head<2>();
    const Vec2<S> extent = (all.hi - all.lo).template head<2>();
    cell_ = config_.cell_size;
    constexpr double max_cells = double(1 << 22);
    while (double(std::floor(extent.x() / cell_) + 1) * double(std::floor(extent.y() / cell_) + 1) >
           max_cells)
      cell_ *= 2;
    nx_ = static_cast<Index>(std::floor(extent.x() / cell_)) + 1;
    ny_ = static_cast<Index>(std::floor(extent.y() / cell_)) + 1;
    // counting sort of (cell, entry) pairs into compressed rows
    cell_start_.assign(static_cast<std::size_t>(nx_ * ny_ + 1), 0);
    auto for_cells = [&](const Entry& e, auto&& fn) {
      for (Index cy = cell_y(e.box.lo.y()); cy <= cell_y(e.box.hi.y()); ++cy)
        for (Index cx = cell_x(e.box.lo.x()); cx <= cell_x(e.box.hi.x()); ++cx) fn(cy * nx_ + cx);
    };
    for (const auto& e : entries_) for_cells(e, [&](Index c) { ++cell_start_[c + 1]; });
    for (std::size_t c = 1; c < cell_start_.size(); ++c) cell_start_[c] += cell_start_[c - 1];
    cell_items_.resize(cell_start_.back());
    std::vector<std::uint32_t> fill(cell_start_.begin(), cell_start_.end() - 1);
    for (std::size_t i = 0; i < entries_.size(); ++i)
      for_cells(entries_[i], [&](Index c) { cell_items_[fill[c]++] = std::uint32_t(i); });
  }

  Index cell_x(S x) const {
    return std::clamp<Index>(static_cast<Index>(std::floor((x - origin_.x()) / cell_)), 0, nx_ - 1);
  }
  Index cell_y(S y) const {
    return std::clamp<Index>(static_cast<Index>(std::floor((y - origin_.y()) / cell_)), 0, ny_ - 1);
  }

  static void count_entry(const Entry& e, const ConstMatRef<S>& points, FootZoneCounts& out,
                          std::span<std::uint8_t> mask) {
    const std::uint8_t bit = std::uint8_t(1u << static_cast<unsigned>(e.kind));
    const S x0 = e.box.lo.x(), y0 = e.box.lo.y(), z0 = e.box.lo.z();
    const S x1 = e.box.hi.x(), y1 = e.box.hi.y(), z1 = e.box.hi.z();
    int inside = 0;
    for (Index i = 0; i < points.cols(); ++i) {
      const S* q = points.col(i).data();
      // branch-free closed-box test: the loop vectorises
      const bool in = (q[0] >= x0) & (q[0] <= x1) & (q[1] >= y0) & (q[1] <= y1) & (q[2] >= z0) &
                      (q[2] <= z1);
      inside += in;
      mask[static_cast<std::size_t>(i)] |= std::uint8_t(in ? bit : 0);
    }
    // ties go to the lower id, so the result does not depend on the visiting order
    auto better = [&](int best, int best_points) {
      return inside > best_points || (inside == best_points && inside > 0 && e.id < best);
    };
    if (e.kind == ZoneKind::tread && better(out.best_tread, out.best_tread_points)) {
      out.best_tread = e.id;
      out.best_tread_points = inside;
    } else if (e.kind == ZoneKind::stone && better(out.best_stone, out.best_stone_points)) {
      out.best_stone = e.id;
      out.best_stone_points = inside;
    }
  }

  static void finish(FootZoneCounts& out, std::span<const std::uint8_t> mask) {
    for (const std::uint8_t m : mask) {
      out.boundary += (m >> 0) & 1;
      out.riser += (m >> 1) & 1;
      out.tread += (m >> 2) & 1;
      out.stone += (m >> 3) & 1;
    }
  }

  ZoneQueryConfig<S> config_;
  std::vector<Entry> entries_;
  Vec2<S> origin_ = Vec2<S>::Zero();
  S cell_ = 1;
  Index nx_ = 1, ny_ = 1;
  std::vector<std::uint32_t> cell_start_;  // (nx·ny + 1) offsets into cell_items_
  std::vector<std::uint32_t> cell_items_;  // entry indices, grouped by cell
};

/// Scratch of the batched zone query: one P-byte mask per pool thread. Sized once.
struct ZoneWorkspace {
  ZoneWorkspace(Index points_per_foot, int threads)
      : points(points_per_foot),
        masks(static_cast<std::size_t>(points_per_foot) * static_cast<std::size_t>(threads)) {
    WMLOCO_REQUIRE(points_per_foot > 0, "ZoneWorkspace: points_per_foot must be > 0, got ",
                   points_per_foot);
    WMLOCO_REQUIRE(threads > 0, "ZoneWorkspace: threads must be > 0, got ", threads);
  }
  std::span<std::uint8_t> mask(int thread) {
    return {masks.data() + static_cast<std::size_t>(thread) * static_cast<std::size_t>(points),
            static_cast<std::size_t>(points)};
  }
  Index points;
  std::vector<std::uint8_t> masks;
};

namespace detail {

template <Scalar S, bool Indexed>
void count_zones_batch(const ZoneIndex<S>& index,
                       const std::type_identity_t<ConstMatRef<S>>& points, Index points_per_foot,
                       std::span<FootZoneCounts> out, ZoneWorkspace& ws, core::ThreadPool& pool) {
  const Index p = points_per_foot, feet = static_cast<Index>(out.size());
  WMLOCO_REQUIRE(p > 0 && points.rows() == 3 && points.cols() == feet * p,
                 "count_zones: points must be 3 × (feet · P) = 3 × ", feet * p, ", got ",
                 points.rows(), " × ", points.cols());
  WMLOCO_REQUIRE(ws.points == p && static_cast<Index>(ws.masks.size()) >= p * pool.size(),
                 "count_zones: workspace sized for P = ", ws.points, " and ",
                 ws.masks.size() / std::size_t(std::max<Index>(ws.points, 1)),
                 " threads, need P = ", p, " and ", pool.size());
  pool.parallel_for(feet, [&](Index begin, Index end, int thread) {
    const auto mask = ws.mask(thread);
    for (Index f = begin; f < end; ++f) {
      auto& o = out[static_cast<std::size_t>(f)];
      if constexpr (Indexed) {
        index.count_foot(points.middleCols(f * p, p), o, mask);
      } else {
        index.count_foot_brute_force(points.middleCols(f * p, p), o, mask);
      }
    }
  });
}

}  // namespace detail

/// Zone counts of every foot: `points` is 3 × (feet·P) as `foot_points_world` writes it,
/// `out` has one entry per foot. Independent of the pool's thread count.
template <Scalar S>
void count_zones(const ZoneIndex<S>& index, const std::type_identity_t<ConstMatRef<S>>& points,
                 Index points_per_foot, std::span<FootZoneCounts> out, ZoneWorkspace& ws,
                 core::ThreadPool& pool) {
  detail::count_zones_batch<S, true>(index, points, points_per_foot, out, ws, pool);
}

/// As `count_zones`, testing every foot against every zone (no grid): the reference.
template <Scalar S>
void count_zones_brute_force(const ZoneIndex<S>& index,
                             const std::type_identity_t<ConstMatRef<S>>& points,
                             Index points_per_foot, std::span<FootZoneCounts> out,
                             ZoneWorkspace& ws, core::ThreadPool& pool) {
  detail::count_zones_batch<S, false>(index, points, points_per_foot, out, ws, pool);
}

}  // namespace wmloco::sensors
