#pragma once
/// \file Small geometry shared by terrain, sensors, rewards and the stepper: axis-aligned boxes,
/// 2-D rectangles, rays and rigid poses. World frame: x forward, y left, z up; metres.

#include <algorithm>
#include <cmath>
#include <limits>
#include <optional>

#include <wmloco/core/eigen.hpp>

namespace wmloco::core {

/// A ray `origin + t·direction`, t ≥ 0. `direction` need not be unit; t is then in its units.
template <Scalar S>
struct Ray {
  Vec3<S> origin = Vec3<S>::Zero();
  Vec3<S> direction = Vec3<S>::UnitX();
  Vec3<S> at(S t) const { return origin + t * direction; }
};

/// Axis-aligned box [lo, hi] (closed).
/// \invariant lo ≤ hi component-wise for a non-empty box.
template <Scalar S>
struct Aabb {
  Vec3<S> lo = Vec3<S>::Zero();
  Vec3<S> hi = Vec3<S>::Zero();

  static Aabb from_center_size(const Vec3<S>& center, const Vec3<S>& size) {
    return {center - size / 2, center + size / 2};
  }
  /// The empty box: merging anything into it gives that thing.
  static Aabb empty() {
    const S inf = std::numeric_limits<S>::infinity();
    return {Vec3<S>::Constant(inf), Vec3<S>::Constant(-inf)};
  }
  Vec3<S> center() const { return (lo + hi) / 2; }
  Vec3<S> size() const { return hi - lo; }
  bool is_empty() const { return (lo.array() > hi.array()).any(); }
  bool contains(const Vec3<S>& p) const {
    return (p.array() >= lo.array()).all() && (p.array() <= hi.array()).all();
  }
  void merge(const Aabb& o) {
    lo = lo.cwiseMin(o.lo);
    hi = hi.cwiseMax(o.hi);
  }
  bool overlaps(const Aabb& o) const {
    return (lo.array() <= o.hi.array()).all() && (o.lo.array() <= hi.array()).all();
  }
  /// Signed distance from p to the box surface: negative inside.
  S signed_distance(const Vec3<S>& p) const {
    const Vec3<S> q = (p - center()).cwiseAbs() - size() / 2;
    const S outside = q.cwiseMax(S(0)).norm();
    const S inside = std::min(q.maxCoeff(), S(0));
    return outside + inside;
  }
  /// Slab test: the entry parameter t ∈ [t_min, t_max] of the ray, or nothing. A ray starting
  /// inside returns t_min. `inv_dir` = 1 / direction (infinities allowed for zero components).
  std::optional<S> intersect(const Ray<S>& ray, const Vec3<S>& inv_dir, S t_min, S t_max) const {
    for (int a = 0; a < 3; ++a) {
      S t0 = (lo[a] - ray.origin[a]) * inv_dir[a];
      S t1 = (hi[a] - ray.origin[a]) * inv_dir[a];
      if (t0 > t1) std::swap(t0, t1);
      // NaN (0·inf on a slab face) keeps the previous bound, as a ray grazing the face
      t_min = t0 > t_min ? t0 : t_min;
      t_max = t1 < t_max ? t1 : t_max;
      if (t_min > t_max) return std::nullopt;
    }
    return t_min;
  }
  std::optional<S> intersect(const Ray<S>& ray, S t_min = 0,
                             S t_max = std::numeric_limits<S>::infinity()) const {
    return intersect(ray, ray.direction.cwiseInverse(), t_min, t_max);
  }
};

/// Axis-aligned rectangle [lo, hi] in the horizontal (x, y) plane (closed).
template <Scalar S>
struct Rect {
  Vec2<S> lo = Vec2<S>::Zero();
  Vec2<S> hi = Vec2<S>::Zero();
  Vec2<S> center() const { return (lo + hi) / 2; }
  Vec2<S> size() const { return hi - lo; }
  S area() const { return std::max(S(0), size().x()) * std::max(S(0), size().y()); }
  bool contains(const Vec2<S>& p) const {
    return p.x() >= lo.x() && p.x() <= hi.x() && p.y() >= lo.y() && p.y() <= hi.y();
  }
  bool contains(S x, S y) const { return contains(Vec2<S>(x, y)); }
};

/// A rigid transform: a point p in the local frame is `position + rotation·p` in the parent.
template <Scalar S>
struct Pose {
  Vec3<S> position = Vec3<S>::Zero();
  Quat<S> rotation = Quat<S>::Identity();

  Vec3<S> transform(const Vec3<S>& p) const { return position + rotation * p; }
  Vec3<S> inverse_transform(const Vec3<S>& p) const {
    return rotation.conjugate() * (p - position);
  }
  Vec3<S> rotate(const Vec3<S>& v) const { return rotation * v; }
  Vec3<S> inverse_rotate(const Vec3<S>& v) const { return rotation.conjugate() * v; }
  /// this ∘ child: the child's local frame expressed in this pose's parent.
  Pose operator*(const Pose& child) const {
    return {transform(child.position), (rotation * child.rotation).normalized()};
  }
  Pose inverse() const {
    const Quat<S> inv = rotation.conjugate();
    return {-(inv * position), inv};
  }
};

/// Quaternion from roll, pitch, yaw (rad), applied as R = Rz(yaw)·Ry(pitch)·Rx(roll).
template <Scalar S>
Quat<S> quat_from_rpy(S roll, S pitch, S yaw) {
  using AA = Eigen::AngleAxis<S>;
  return Quat<S>(AA(yaw, Vec3<S>::UnitZ()) * AA(pitch, Vec3<S>::UnitY()) *
                 AA(roll, Vec3<S>::UnitX()));
}

/// Heading (rad, in (−π, π]) of the body x axis projected on the ground plane.
template <Scalar S>
S yaw_of(const Quat<S>& q) {
  const Vec3<S> x = q * Vec3<S>::UnitX();
  return std::atan2(x.y(), x.x());
}

/// Gravity direction (0, 0, −1) seen in the body frame, the IMU's "projected gravity".
template <Scalar S>
Vec3<S> projected_gravity(const Quat<S>& q) {
  return q.conjugate() * Vec3<S>(0, 0, -1);
}

/// Wraps an angle to (−π, π].
template <Scalar S>
S wrap_angle(S a) {
  const S two_pi = S(2 * 3.14159265358979323846);
  a = std::fmod(a + S(3.14159265358979323846), two_pi);
  if (a < 0) a += two_pi;
  return a - S(3.14159265358979323846);
}

}  // namespace wmloco::core
