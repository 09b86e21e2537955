#pragma once
/// \file A uniform xy grid over a set of axis-aligned boxes, and the analytic queries on it:
/// ray cast (2-D DDA over the cells the ray crosses, slab tests, early-out by t, cells culled by
/// their z-range), height, point-in-solid and signed distance. Cost per query depends on the
/// boxes near the query, not on how many boxes the world holds.
///
/// The `brute_*` functions answer the same queries by looping over every box: the independent
/// reference of the tests and the baseline of the benchmark. The 8-wide box groups use the
/// GCC / Clang vector extensions (plain SSE without -march, AVX with it).

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <limits>
#include <type_traits>
#include <vector>

#include <wmloco/core/check.hpp>
#include <wmloco/core/geometry.hpp>

namespace wmloco::terrain {

namespace detail {

// the slab test in the form the hot loop wants: NaN from 0·∞ keeps the running bound
template <Scalar S>
inline bool slab_hit(const S* lo, const S* hi, const S* o, const S* inv, S t_lo, S t_hi, S& t_hit) {
  for (int a = 0; a < 3; ++a) {
    S t0 = (lo[a] - o[a]) * inv[a];
    S t1 = (hi[a] - o[a]) * inv[a];
    if (t0 > t1) std::swap(t0, t1);
    t_lo = t0 > t_lo ? t0 : t_lo;
    t_hi = t1 < t_hi ? t1 : t_hi;
  }
  t_hit = t_lo;
  return t_lo <= t_hi;
}

}  // namespace detail

/// The first t ∈ [0, t_max] at which the ray meets any box (t = 0 when it starts inside one), or
/// +∞. Loops over every box.
template <Scalar S>
S brute_raycast(const std::vector<core::Aabb<S>>& boxes, const core::Ray<S>& ray, S t_max) {
  const Vec3<S> inv = ray.direction.cwiseInverse();
  S best = std::numeric_limits<S>::infinity();
  for (const auto& b : boxes) {
    S t = 0;
    if (detail::slab_hit(b.lo.data(), b.hi.data(), ray.origin.data(), inv.data(), S(0),
                         std::min(t_max, best), t))
      best = t;
  }
  return best;
}

/// The highest box top over (x, y) (closed boxes), or −∞. Loops over every box.
template <Scalar S>
S brute_height_at(const std::vector<core::Aabb<S>>& boxes, S x, S y) {
  S h = -std::numeric_limits<S>::infinity();
  for (const auto& b : boxes) {
    if (x >= b.lo.x() && x <= b.hi.x() && y >= b.lo.y() && y <= b.hi.y()) h = std::max(h, b.hi.z());
  }
  return h;
}

/// Whether p lies in any (closed) box. Loops over every box.
template <Scalar S>
bool brute_inside(const std::vector<core::Aabb<S>>& boxes, const Vec3<S>& p) {
  for (const auto& b : boxes) {
    if (b.contains(p)) return true;
  }
  return false;
}

/// min over boxes of the box signed distance: the exact distance to the solid outside it; inside,
/// minus the depth in the deepest single box (≤ the true depth where boxes touch). Loops over
/// every box; +∞ for no boxes.
template <Scalar S>
S brute_signed_distance(const std::vector<core::Aabb<S>>& boxes, const Vec3<S>& p) {
  S d = std::numeric_limits<S>::infinity();
  for (const auto& b : boxes) d = std::min(d, b.signed_distance(p));
  return d;
}

/// Boxes binned into a uniform grid of square xy cells; each cell keeps a packed copy of the
/// boxes overlapping it (closed extents) and the z-range they span.
template <Scalar S>
class BoxIndex {
 public:
  /// A box as the hot loop reads it: 6 scalars, contiguous per cell.
  struct Packed {
    S lo[3];
    S hi[3];
  };

  /// Eight boxes side by side (structure of arrays) for the ray cast's 8-wide slab test: v[a]
  /// holds lo along axis a, v[3 + a] hi. Unused lanes hold an empty box (lo = +∞, hi = −∞).
  static constexpr int lanes = 8;  // the min tree below assumes 8
  typedef S Lanes __attribute__((vector_size(lanes * sizeof(S))));
  struct alignas(lanes * sizeof(S)) Group {
    Lanes v[6];
  };

  BoxIndex() = default;

  /// \param boxes     the solids (copied; the index does not refer back to them)
  /// \param cell_size edge of a grid cell (m), > 0
  BoxIndex(const std::vector<core::Aabb<S>>& boxes, S cell_size) { build(boxes, cell_size); }

  void build(const std::vector<core::Aabb<S>>& boxes, S cell_size) {
    WMLOCO_REQUIRE(cell_size > 0 && std::isfinite(cell_size), "index cell_size must be > 0, got ",
                   cell_size);
    bounds_ = core::Aabb<S>::empty();
    for (std::size_t i = 0; i < boxes.size(); ++i) {
      const auto& b = boxes[i];
      WMLOCO_REQUIRE(b.lo.allFinite() && b.hi.allFinite() && !b.is_empty(), "box ", i,
                     " must be finite with lo <= hi, got lo [", b.lo.transpose(), "] hi [",
                     b.hi.transpose(), "]");
      bounds_.merge(b);
    }
    for (int a = 0; a < 3; ++a) {
      bnd_[a] = bounds_.lo[a];
      bnd_[3 + a] = bounds_.hi[a];
    }
    cell_ = cell_size;
    inv_cell_ = S(1) / cell_size;
    num_boxes_ = boxes.size();
    if (boxes.empty()) {
      nx_ = ny_ = 0;
      start_.assign(1, 0);
      packed_.clear();
      ids_.clear();
      return;
    }
    origin_ = bounds_.lo.template head<2>();
    const Vec2<S> ext = bounds_.hi.template head<2>() - origin_;
    // the cell counts in floating point first: a huge extent must not overflow the cast to int
    const double gx = std::floor(double(ext.x() * inv_cell_)) + 1,
                 gy = std::floor(double(ext.y() * inv_cell_)) + 1;
    WMLOCO_REQUIRE(std::isfinite(gx) && std::isfinite(gy) && gx * gy < 5.0e7, "index grid of ",
                   gx, " x ", gy, " cells is too fine; raise cell_size (", cell_size, ")");
    nx_ = std::max(1, static_cast<int>(gx));
    ny_ = std::max(1, static_cast<int>(gy));
    const std::size_t ncell = static_cast<std::size_t>(nx_) * static_cast<std::size_t>(ny_);
    std::vector<int> count(ncell + 1, 0);
    for_cells(boxes, [&](std::size_t, std::size_t c) { ++count[c + 1]; });
    for (std::size_t c = 0; c < ncell; ++c) count[c + 1] += count[c];
    start_ = count;
    packed_.resize(static_cast<std::size_t>(start_.back()));
    ids_.resize(packed_.size());
    std::vector<int> fill(start_.begin(), start_.end() - 1);
    for_cells(boxes, [&](std::size_t i, std::size_t c) {
      const auto& b = boxes[i];
      const auto k = static_cast<std::size_t>(fill[c]++);
      packed_[k] = {{b.lo.x(), b.lo.y(), b.lo.z()}, {b.hi.x(), b.hi.y(), b.hi.z()}};
      ids_[k] = static_cast<int>(i);
    });
    // the 8-wide groups: cell c owns groups [gstart_[c], gstart_[c + 1])
    gstart_.assign(ncell + 1, 0);
    for (std::size_t c = 0; c < ncell; ++c)
      gstart_[c + 1] = gstart_[c] + (start_[c + 1] - start_[c] + lanes - 1) / lanes;
    groups_.assign(static_cast<std::size_t>(gstart_.back()), Group{});
    for (auto& g : groups_) {
      for (int a = 0; a < 3; ++a) {
        for (int l = 0; l < lanes; ++l) {
          g.v[a][l] = std::numeric_limits<S>::infinity();
          g.v[3 + a][l] = -std::numeric_limits<S>::infinity();
        }
      }
    }
    for (std::size_t c = 0; c < ncell; ++c) {
      for (int k = start_[c]; k < start_[c + 1]; ++k) {
        const int j = k - start_[c];
        Group& g = groups_[static_cast<std::size_t>(gstart_[c] + j / lanes)];
        const Packed& b = packed_[static_cast<std::size_t>(k)];
        for (int a = 0; a < 3; ++a) {
          g.v[a][j % lanes] = b.lo[a];
          g.v[3 + a][j % lanes] = b.hi[a];
        }
      }
    }
    zlo_.assign(ncell, std::numeric_limits<S>::infinity());
    zhi_.assign(ncell, -std::numeric_limits<S>::infinity());
    for (std::size_t c = 0; c < ncell; ++c) {
      for (int k = start_[c]; k < start_[c + 1]; ++k) {
        zlo_[c] = std::min(zlo_[c], packed_[static_cast<std::size_t>(k)].lo[2]);
        zhi_[c] = std::max(zhi_[c], packed_[static_cast<std::size_t>(k)].hi[2]);
      }
    }
  }

  std::size_t num_boxes() const { return num_boxes_; }
  int cells_x() const { return nx_; }
  int cells_y() const { return ny_; }
  S cell_size() const { return cell_; }
  /// The box that bounds every solid (empty for no boxes).
  const core::Aabb<S>& bounds() const { return bounds_; }

  /// The first t ∈ [0, t_max] at which the ray meets a solid (t = 0 when it starts inside one),
  /// or +∞. Equals `brute_raycast` over the same boxes.
  S raycast(const core::Ray<S>& ray, S t_max) const {
    constexpr S inf = std::numeric_limits<S>::infinity();
    if (num_boxes_ == 0) return inf;
    const S o[3] = {ray.origin.x(), ray.origin.y(), ray.origin.z()};
    const S d[3] = {ray.direction.x(), ray.direction.y(), ray.direction.z()};
    const S inv[3] = {S(1) / d[0], S(1) / d[1], S(1) / d[2]};
    // the slab planes a ray meets first and last along each axis (as indices into Group::v)
    const int near[3] = {inv[0] < 0 ? 3 : 0, inv[1] < 0 ? 4 : 1, inv[2] < 0 ? 5 : 2};
    const int far[3] = {near[0] < 3 ? 3 : 0, near[1] < 3 ? 4 : 1, near[2] < 3 ? 5 : 2};
    // clip to the world's bounds
    S t_enter = 0, t_exit = t_max;
    for (int a = 0; a < 3; ++a) {
      const S tn = (bnd_[near[a]] - o[a]) * inv[a];
      const S tf = (bnd_[far[a]] - o[a]) * inv[a];
      t_enter = tn > t_enter ? tn : t_enter;
      t_exit = tf < t_exit ? tf : t_exit;
    }
    if (!(t_enter <= t_exit)) return inf;
    // the cell holding the entry point, then a 2-D DDA
    const S ex = o[0] + t_enter * d[0], ey = o[1] + t_enter * d[1];
    int ix = clamp_cell(std::floor((ex - origin_.x()) * inv_cell_), nx_);
    int iy = clamp_cell(std::floor((ey - origin_.y()) * inv_cell_), ny_);
    const int step_x = d[0] > 0 ? 1 : -1;
    const int step_y = d[1] > 0 ? 1 : -1;
    const long step_cy = d[1] > 0 ? long(nx_) : -long(nx_);
    const S dtx = d[0] != 0 ? std::abs(cell_ * inv[0]) : inf;
    const S dty = d[1] != 0 ? std::abs(cell_ * inv[1]) : inf;
    S next_x = d[0] != 0 ? (origin_.x() + S(ix + (d[0] > 0)) * cell_ - o[0]) * inv[0] : inf;
    S next_y = d[1] != 0 ? (origin_.y() + S(iy + (d[1] > 0)) * cell_ - o[1]) * inv[1] : inf;
    S best = inf;
    long c = long(iy) * nx_ + ix;
    S za = o[2] + t_enter * d[2];
    while (true) {
      const S t_out = std::min({next_x, next_y, t_exit});
      // skip the cell when the ray's z over it misses the cell's z-range
      const S zb = o[2] + t_out * d[2];
      const S zmin = za < zb ? za : zb, zmax = za < zb ? zb : za;
      za = zb;
      if (zmax >= zlo_[std::size_t(c)] && zmin <= zhi_[std::size_t(c)]) {
        for (int k = gstart_[std::size_t(c)], e = gstart_[std::size_t(c) + 1]; k < e; ++k) {
          const Group& g = groups_[static_cast<std::size_t>(k)];
          // near and far planes picked once per ray by the direction's signs: no swaps
          const Lanes tnx = (g.v[near[0]] - o[0]) * inv[0];
          const Lanes tny = (g.v[near[1]] - o[1]) * inv[1];
          const Lanes tnz = (g.v[near[2]] - o[2]) * inv[2];
          const Lanes tfx = (g.v[far[0]] - o[0]) * inv[0];
          const Lanes tfy = (g.v[far[1]] - o[1]) * inv[1];
          const Lanes tfz = (g.v[far[2]] - o[2]) * inv[2];
          // NaN (0·∞ on a slab plane) loses every comparison, so it keeps the running bound
          const Lanes zero = Lanes{} + S(0);
          const Lanes t_hi = zero + (best < t_max ? best : t_max);
          Lanes tn = tnx > zero ? tnx : zero;
          tn = tny > tn ? tny : tn;
          tn = tnz > tn ? tnz : tn;
          Lanes tf = tfx < t_hi ? tfx : t_hi;
          tf = tfy < tf ? tfy : tf;
          tf = tfz < tf ? tfz : tf;
          const Lanes cand = tn <= tf ? tn : zero + inf;
          // a min tree over the lanes (the compiler turns it into shuffles)
          const S m01 = std::min(cand[0], cand[1]), m23 = std::min(cand[2], cand[3]);
          const S m45 = std::min(cand[4], cand[5]), m67 = std::min(cand[6], cand[7]);
          best = std::min(best, std::min(std::min(m01, m23), std::min(m45, m67)));
        }
      }
      if (best <= t_out || t_out >= t_exit) break;
      if (next_x < next_y) {
        ix += step_x;
        c += step_x;
        next_x += dtx;
        if (ix < 0 || ix >= nx_) break;
      } else {
        iy += step_y;
        c += step_cy;
        next_y += dty;
        if (iy < 0 || iy >= ny_) break;
      }
    }
    return best <= t_max ? best : inf;
  }

  /// The highest box top over (x, y), or −∞. Equals `brute_height_at`.
  S height_at(S x, S y) const {
    S h = -std::numeric_limits<S>::infinity();
    const long c = cell_of(x, y);
    if (c < 0) return h;
    for (int k = start_[static_cast<std::size_t>(c)]; k < start_[static_cast<std::size_t>(c) + 1];
         ++k) {
      const Packed& b = packed_[static_cast<std::size_t>(k)];
      if (x >= b.lo[0] && x <= b.hi[0] && y >= b.lo[1] && y <= b.hi[1]) h = std::max(h, b.hi[2]);
    }
    return h;
  }

  /// `height_at` of every column of `points` (rows 0 and 1: x and y; further rows are ignored)
  /// into `out` (points.cols() values). For clustered points (a sole's grid, a height scan): the
  /// boxes over their bounding rectangle are visited once, each tested against eight points at
  /// a time without branches, instead of a cell lookup and a loop over the cell's boxes per
  /// point. Equals `brute_height_at` per point (NaN coordinates read −∞).
  void heights_at(std::type_identity_t<Eigen::Ref<const MatX<S>>> points, S* out) const {
    WMLOCO_REQUIRE(points.rows() >= 2, "heights_at: points need rows x and y, got ",
                   points.rows(), " rows");
    constexpr S inf = std::numeric_limits<S>::infinity();
    const Index n = points.cols(), groups = (n + lanes - 1) / lanes;
    // eight points side by side with their running height; padding lanes hold NaN, which no
    // box covers
    struct alignas(lanes * sizeof(S)) Points {
      Lanes x, y, top;
    };
    thread_local std::vector<Points> scratch;
    const Lanes nan = Lanes{} + std::numeric_limits<S>::quiet_NaN();
    scratch.assign(static_cast<std::size_t>(groups), Points{nan, nan, Lanes{} - inf});
    S x0 = inf, x1 = -inf, y0 = inf, y1 = -inf;
    for (Index i = 0; i < n; ++i) {
      const S x = points(0, i), y = points(1, i);
      Points& g = scratch[static_cast<std::size_t>(i / lanes)];
      g.x[i % lanes] = x;
      g.y[i % lanes] = y;
      x0 = std::min(x0, x), x1 = std::max(x1, x), y0 = std::min(y0, y), y1 = std::max(y1, y);
    }
    visit_rect_unique(x0, x1, y0, y1, [&](int, const Packed& b) {
      for (Points& g : scratch) {
        const auto covers = (g.x >= b.lo[0]) & (g.x <= b.hi[0]) & (g.y >= b.lo[1]) & (g.y <= b.hi[1]);
        g.top = (covers & (b.hi[2] > g.top)) ? b.hi[2] : g.top;
      }
    });
    for (Index i = 0; i < n; ++i) out[i] = scratch[static_cast<std::size_t>(i / lanes)].top[i % lanes];
  }

  /// Whether p lies in a solid (closed boxes). Equals `brute_inside`.
  bool inside(const Vec3<S>& p) const {
    const long c = cell_of(p.x(), p.y());
    if (c < 0) return false;
    for (int k = start_[static_cast<std::size_t>(c)]; k < start_[static_cast<std::size_t>(c) + 1];
         ++k) {
      const Packed& b = packed_[static_cast<std::size_t>(k)];
      if (p.x() >= b.lo[0] && p.x() <= b.hi[0] && p.y() >= b.lo[1] && p.y() <= b.hi[1] &&
          p.z() >= b.lo[2] && p.z() <= b.hi[2])
        return true;
    }
    return false;
  }

  /// The signed distance of `brute_signed_distance`, searching squares of growing radius around
  /// p until the best distance found lies within the square (so no unvisited box can be nearer).
  /// NaN for a non-finite p.
  S signed_distance(const Vec3<S>& p) const {
    S best = std::numeric_limits<S>::infinity();
    if (num_boxes_ == 0) return best;
    if (!p.allFinite()) return std::numeric_limits<S>::quiet_NaN();
    const S reach = (bounds_.size().template head<2>()).norm() +
                    (p.template head<2>() - bounds_.center().template head<2>()).norm();
    for (S r = cell_;; r *= 2) {
      best = std::numeric_limits<S>::infinity();
      visit_rect(p.x() - r, p.x() + r, p.y() - r, p.y() + r, [&](const Packed& b) {
        core::Aabb<S> a{Vec3<S>(b.lo[0], b.lo[1], b.lo[2]), Vec3<S>(b.hi[0], b.hi[1], b.hi[2])};
        best = std::min(best, a.signed_distance(p));
      });
      if (best <= r || r > reach) return best;
    }
  }

  /// Calls fn(packed box) for each box listed in a cell overlapping [x0, x1] × [y0, y1]; a box
  /// spanning several cells is visited once per cell.
  template <class Fn>
  void visit_rect(S x0, S x1, S y0, S y1, Fn&& fn) const {
    visit_rect_ids(x0, x1, y0, y1, [&](int, const Packed& b) { fn(b); });
  }

  /// As `visit_rect`, with fn(id, packed box): id is the box's position in the list given to
  /// `build`.
  template <class Fn>
  void visit_rect_ids(S x0, S x1, S y0, S y1, Fn&& fn) const {
    visit_rect_cells(x0, x1, y0, y1, [&](int, int, int k) {
      fn(ids_[static_cast<std::size_t>(k)], packed_[static_cast<std::size_t>(k)]);
    });
  }

  /// As `visit_rect_ids`, each box once: a box listed in several of the cells is visited from
  /// the first of them (lowest x, then lowest y) inside the rectangle.
  template <class Fn>
  void visit_rect_unique(S x0, S x1, S y0, S y1, Fn&& fn) const {
    const int ix0 = cell_index(x0, origin_.x()), iy0 = cell_index(y0, origin_.y());
    visit_rect_cells(x0, x1, y0, y1, [&](int ix, int iy, int k) {
      const Packed& b = packed_[static_cast<std::size_t>(k)];
      if (ix == std::max(ix0, first_cell_x(b.lo[0])) && iy == std::max(iy0, first_cell_y(b.lo[1])))
        fn(ids_[static_cast<std::size_t>(k)], b);
    });
  }

 private:
  // clamp before the cast (far-away or infinite coordinates must not overflow int); NaN → 0
  static int clamp_cell(S f, int n) {
    return f >= 0 ? (f < S(n - 1) ? static_cast<int>(f) : n - 1) : 0;
  }
  // the cell coordinate of v, or −1 / max(nx, ny) beyond either end; NaN → −1
  int cell_index(S v, S o) const {
    const S f = std::floor((v - o) * inv_cell_);
    const int n = std::max(nx_, ny_);
    return f >= 0 ? (f < S(n) ? static_cast<int>(f) : n) : -1;
  }
  // fn(ix, iy, k) for each packed entry k of each cell (ix, iy) overlapping the rectangle
  template <class Fn>
  void visit_rect_cells(S x0, S x1, S y0, S y1, Fn&& fn) const {
    if (num_boxes_ == 0) return;
    const int ix0 = std::max(0, cell_index(x0, origin_.x()));
    const int ix1 = std::min(nx_ - 1, cell_index(x1, origin_.x()));
    const int iy0 = std::max(0, cell_index(y0, origin_.y()));
    const int iy1 = std::min(ny_ - 1, cell_index(y1, origin_.y()));
    for (int iy = iy0; iy <= iy1; ++iy) {
      for (int ix = ix0; ix <= ix1; ++ix) {
        const std::size_t c = static_cast<std::size_t>(iy) * static_cast<std::size_t>(nx_) +
                              static_cast<std::size_t>(ix);
        for (int k = start_[c]; k < start_[c + 1]; ++k) fn(ix, iy, k);
      }
    }
  }
  long cell_of(S x, S y) const {
    if (num_boxes_ == 0) return -1;
    const int ix = cell_index(x, origin_.x()), iy = cell_index(y, origin_.y());
    if (ix < 0 || ix >= nx_ || iy < 0 || iy >= ny_) return -1;
    return long(iy) * nx_ + ix;
  }
  // the first cell (x, then y) a box with these low xy corners is binned into; a little
  // padding: a DDA that rounds past a cell corner still meets the box
  int first_cell_x(S lo_x) const {
    return std::max(0, cell_index(lo_x - cell_ * S(1e-3), origin_.x()));
  }
  int first_cell_y(S lo_y) const {
    return std::max(0, cell_index(lo_y - cell_ * S(1e-3), origin_.y()));
  }
  template <class Fn>
  void for_cells(const std::vector<core::Aabb<S>>& boxes, Fn&& fn) const {
    for (std::size_t i = 0; i < boxes.size(); ++i) {
      const auto& b = boxes[i];
      const S pad = cell_ * S(1e-3);
      const int ix0 = first_cell_x(b.lo.x());
      const int ix1 = std::min(nx_ - 1, cell_index(b.hi.x() + pad, origin_.x()));
      const int iy0 = first_cell_y(b.lo.y());
      const int iy1 = std::min(ny_ - 1, cell_index(b.hi.y() + pad, origin_.y()));
      for (int iy = iy0; iy <= iy1; ++iy) {
        for (int ix = ix0; ix <= ix1; ++ix) {
          fn(i, static_cast<std::size_t>(iy) * static_cast<std::size_t>(nx_) +
                    static_cast<std::size_t>(ix));
        }
      }
    }
  }

  S cell_ = 1;
  S inv_cell_ = 1;
  Vec2<S> origin_ = Vec2<S>::Zero();
  int nx_ = 0;
  int ny_ = 0;
  std::size_t num_boxes_ = 0;
  core::Aabb<S> bounds_ = core::Aabb<S>::empty();
  S bnd_[6] = {};  // bounds_ as lo x, y, z, hi x, y, z: indexed like Group::v
  std::vector<int> start_{0};
  std::vector<Packed> packed_;
  std::vector<int> ids_;  // the build-list position of packed_[k]
  std::vector<int> gstart_{0};
  std::vector<Group> groups_;
  std::vector<S> zlo_;
  std::vector<S> zhi_;
};

}  // namespace wmloco::terrain
