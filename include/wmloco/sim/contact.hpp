#pragma once
/// \file Narrow-phase collision between robot primitives and terrain boxes (axis-aligned,
/// exact): sphere–box and capsule–box analytically, robot boxes by their 8 corners (an
/// approximation: edge–edge contacts of a robot box are missed). All in world coordinates.

#include <algorithm>
#include <cmath>
#include <vector>

#include <wmloco/core/check.hpp>
#include <wmloco/core/geometry.hpp>
#include <wmloco/sim/dynamics.hpp>
#include <wmloco/sim/model.hpp>
#include <wmloco/terrain/index.hpp>

namespace wmloco::sim {

/// The terrain the stepper collides with: exact axis-aligned boxes and one friction
/// coefficient (Coulomb, cone). The boxes are binned in a uniform xy grid so that a geom meets
/// only the boxes near it: a training world holds hundreds of boxes, a foot touches one or two.
class BoxTerrain {
 public:
  /// Grid cell edge [m]: about a stair tread, several stones.
  static constexpr double cell_size = 0.5;

  BoxTerrain() = default;
  /// \param boxes solid boxes, world [m] \param friction Coulomb coefficient μ ≥ 0
  explicit BoxTerrain(std::vector<core::Aabb<double>> boxes, double friction = 1.0)
      : boxes_(std::move(boxes)), friction_(friction) {
    WMLOCO_REQUIRE(friction >= 0 && std::isfinite(friction),
                   "BoxTerrain: friction must be finite and >= 0, got ", friction);
    index_.build(boxes_, cell_size);
  }

  const std::vector<core::Aabb<double>>& boxes() const { return boxes_; }
  double friction() const { return friction_; }

  /// Writes to `out` the indices (ascending, each once) of the boxes that may overlap the xy
  /// rectangle [x0, x1] × [y0, y1]. `out` is the caller's scratch.
  void candidates(double x0, double x1, double y0, double y1, std::vector<int>& out) const {
    out.clear();
    index_.visit_rect_ids(x0, x1, y0, y1, [&out](int id, const auto&) { out.push_back(id); });
    std::sort(out.begin(), out.end());
    out.erase(std::unique(out.begin(), out.end()), out.end());
  }

 private:
  std::vector<core::Aabb<double>> boxes_;
  double friction_ = 1.0;
  terrain::BoxIndex<double> index_;
};

/// Signed distance from a sphere (centre c, radius r) to a box, with the unit normal pointing
/// from the box towards the sphere and the sphere point deepest in (or nearest to) the box.
/// \return gap [m], negative when penetrating
inline double sphere_box(const Vec3d& c, double r, const core::Aabb<double>& box, Vec3d& normal,
                         Vec3d& point) {
  const Vec3d q = c.cwiseMax(box.lo).cwiseMin(box.hi);
  const Vec3d d = c - q;
  const double dist = d.norm();
  if (dist > 1e-12) {
    normal = d / dist;
    point = c - r * normal;
    return dist - r;
  }
  // centre inside: leave through the nearest face
  double best = std::numeric_limits<double>::infinity();
  for (int a = 0; a < 3; ++a) {
    const double to_lo = c[a] - box.lo[a], to_hi = box.hi[a] - c[a];
    if (to_lo < best) {
      best = to_lo;
      normal = -Vec3d::Unit(a);
    }
    if (to_hi < best) {
      best = to_hi;
      normal = Vec3d::Unit(a);
    }
  }
  point = c - r * normal;
  return -best - r;
}

/// The parameter t ∈ [0, 1] of the point of segment a→b closest to the box. Distance to a
/// convex set is convex along a segment, so a golden-section search finds the minimum.
inline double segment_box_parameter(const Vec3d& a, const Vec3d& b,
                                    const core::Aabb<double>& box) {
  const auto f = [&](double t) {
    const Vec3d p = a + t * (b - a);
    const Vec3d q = p.cwiseMax(box.lo).cwiseMin(box.hi);
    // inside the box the clamped distance is flat; the signed distance keeps it convex
    return (p - q).squaredNorm() > 0 ? (p - q).norm() : box.signed_distance(p);
  };
  const double g = 0.6180339887498949;
  double lo = 0, hi = 1, x1 = hi - g * (hi - lo), x2 = lo + g * (hi - lo);
  double f1 = f(x1), f2 = f(x2);
  for (int it = 0; it < 40; ++it) {
    if (f1 <= f2) {
      hi = x2;
      x2 = x1;
      f2 = f1;
      x1 = hi - g * (hi - lo);
      f1 = f(x1);
    } else {
      lo = x1;
      x1 = x2;
      f1 = f2;
      x2 = lo + g * (hi - lo);
      f2 = f(x2);
    }
  }
  return 0.5 * (lo + hi);
}

namespace detail {

inline void push_contact(Data& data, int capacity, const Contact& c) {
  if (data.contact_count >= capacity) {
    data.contact_overflow = true;
    return;
  }
  data.contacts[static_cast<std::size_t>(data.contact_count++)] = c;
}

inline void sphere_contact(Data& data, int capacity, double margin, int geom, int box_index,
                           const core::Aabb<double>& box, const Vec3d& c, double r) {
  Contact k;
  k.distance = sphere_box(c, r, box, k.normal, k.point);
  if (k.distance >= margin) return;
  k.geom = geom;
  k.box = box_index;
  push_contact(data, capacity, k);
}

}  // namespace detail

/// Finds every robot-geom / terrain-box pair closer than `model.contact.margin` and writes them
/// to `data.contacts` (`data.contact_count` of them). Needs fresh kinematics.
inline void collide(const Model& model, Data& data, const BoxTerrain& terrain) {
  data.contact_count = 0;
  data.contact_overflow = false;
  const int capacity = model.contact.max_contacts;
  const double margin = model.contact.margin;
  for (int gi = 0; gi < static_cast<int>(model.geoms.size()); ++gi) {
    const Geom& g = model.geoms[static_cast<std::size_t>(gi)];
    if (!g.contact) continue;
    const auto ub = static_cast<std::size_t>(g.body);
    const Vec3d c = data.body_position[ub] + data.body_rotation[ub] * g.pos;
    const double bound = g.type == GeomType::sphere    ? g.radius
                         : g.type == GeomType::capsule ? g.radius + g.half_length
                                                       : g.half_size.norm();
    const double reach = bound + margin;
    terrain.candidates(c.x() - reach, c.x() + reach, c.y() - reach, c.y() + reach,
                       data.box_candidates);
    for (const int bi : data.box_candidates) {
      const auto& box = terrain.boxes()[static_cast<std::size_t>(bi)];
      // broad phase: bounding sphere against the box
      const Vec3d q = c.cwiseMax(box.lo).cwiseMin(box.hi);
      if ((c - q).squaredNorm() > reach * reach) continue;
      if (g.type == GeomType::sphere) {
        detail::sphere_contact(data, capacity, margin, gi, bi, box, c, g.radius);
      } else if (g.type == GeomType::capsule) {
        const Vec3d axis = data.body_rotation[ub] * (g.quat * Vec3d::UnitZ());
        const Vec3d a = c - g.half_length * axis, b = c + g.half_length * axis;
        Vec3d n, p;
        const bool end_a = sphere_box(a, g.radius, box, n, p) < margin;
        const bool end_b = sphere_box(b, g.radius, box, n, p) < margin;
        if (end_a && end_b) {
          // lying along a face: both ends carry it
          detail::sphere_contact(data, capacity, margin, gi, bi, box, a, g.radius);
          detail::sphere_contact(data, capacity, margin, gi, bi, box, b, g.radius);
        } else {
          const double t = segment_box_parameter(a, b, box);
          detail::sphere_contact(data, capacity, margin, gi, bi, box, a + t * (b - a),
                                 g.radius);
        }
      } else {
        const Mat3d r = data.body_rotation[ub] * g.quat.toRotationMatrix();
        for (int k = 0; k < 8; ++k) {
          const Vec3d corner(k & 1 ? 1 : -1, k & 2 ? 1 : -1, k & 4 ? 1 : -1);
          detail::sphere_contact(data, capacity, margin, gi, bi, box,
                                 c + r * corner.cwiseProduct(g.half_size), 0.0);
        }
      }
    }
  }
}

}  // namespace wmloco::sim
