#pragma once
/// \file Spatial algebra for the stepper (Featherstone, "Rigid Body Dynamics Algorithms", ch. 2).
///
/// Spatial vectors are 6-vectors ordered [angular; linear]. The dynamics work in absolute (world)
/// coordinates referred to the world origin, so a body's spatial velocity [ω; v₀] gives the
/// velocity of any world point p as v₀ + ω × p, and forces [n; f] carry the moment about the
/// world origin. Rigid inertias are kept as (mass, centre of mass, inertia about the centre)
/// rather than 6×6 matrices, which makes products and sums cheap.

#include <wmloco/core/eigen.hpp>

namespace wmloco::sim {

using Vec3d = Vec3<double>;
using Mat3d = Mat3<double>;
using Quatd = Quat<double>;
using Vec6 = Eigen::Matrix<double, 6, 1>;
using Mat6 = Eigen::Matrix<double, 6, 6>;

/// The cross-product matrix: skew(a)·b = a × b.
inline Mat3d skew(const Vec3d& a) {
  Mat3d m;
  m << 0, -a.z(), a.y(), a.z(), 0, -a.x(), -a.y(), a.x(), 0;
  return m;
}

/// Motion cross product v ×ₘ m (the derivative of motion m moving with velocity v).
inline Vec6 cross_motion(const Vec6& v, const Vec6& m) {
  const Vec3d w = v.head<3>(), v0 = v.tail<3>();
  Vec6 out;
  out.head<3>() = w.cross(m.head<3>());
  out.tail<3>() = w.cross(m.tail<3>()) + v0.cross(m.head<3>());
  return out;
}

/// Force cross product v ×f f (the derivative of force f moving with velocity v).
inline Vec6 cross_force(const Vec6& v, const Vec6& f) {
  const Vec3d w = v.head<3>(), v0 = v.tail<3>();
  Vec6 out;
  out.head<3>() = w.cross(f.head<3>()) + v0.cross(f.tail<3>());
  out.tail<3>() = w.cross(f.tail<3>());
  return out;
}

/// A rigid body's inertia in some frame: mass [kg], centre of mass [m] and the rotational
/// inertia about the centre of mass [kg·m²], all expressed in that frame.
struct RigidInertia {
  double mass = 0;                        ///< [kg]
  Vec3d com = Vec3d::Zero();              ///< centre of mass [m]
  Mat3d inertia = Mat3d::Zero();          ///< about the centre of mass [kg·m²]

  /// The momentum [L about the origin; p] of the body moving with spatial velocity m.
  Vec6 apply(const Vec6& m) const {
    const Vec3d w = m.head<3>();
    const Vec3d p = mass * (m.tail<3>() + w.cross(com));
    Vec6 h;
    h.head<3>() = inertia * w + com.cross(p);
    h.tail<3>() = p;
    return h;
  }
  /// The 6×6 matrix form (Featherstone eq. 2.63, about the frame origin).
  Mat6 matrix() const {
    const Mat3d c = skew(com);
    Mat6 out;
    out.topLeftCorner<3, 3>() = inertia + mass * c * c.transpose();
    out.topRightCorner<3, 3>() = mass * c;
    out.bottomLeftCorner<3, 3>() = mass * c.transpose();
    out.bottomRightCorner<3, 3>() = mass * Mat3d::Identity();
    return out;
  }
  /// Adds another body's inertia (same frame): the composite rigid body.
  void add(const RigidInertia& o) {
    const double m = mass + o.mass;
    if (m <= 0) return;
    const Vec3d c = (mass * com + o.mass * o.com) / m;
    const Vec3d d1 = com - c, d2 = o.com - c;
    const Mat3d eye = Mat3d::Identity();
    inertia += o.inertia + mass * (d1.squaredNorm() * eye - d1 * d1.transpose()) +
               o.mass * (d2.squaredNorm() * eye - d2 * d2.transpose());
    mass = m;
    com = c;
  }
  /// This inertia expressed in a parent frame, where the frame of the inertia sits at `p`
  /// with orientation `r` (x_parent = r·x + p).
  RigidInertia transformed(const Mat3d& r, const Vec3d& p) const {
    return {mass, r * com + p, r * inertia * r.transpose()};
  }
};

}  // namespace wmloco::sim
