#pragma once
/// \file Foot volume points V_foot (WM-LOCO §2.2, after Hiking in the Wild): a regular grid of
/// points filling each foot's sole box in the foot (ankle-roll) frame, moved to the world every
/// control step for a batch of envs, with optional point velocities.
///
/// Default sole box, from the G1's four contact spheres (r = 5 mm, centres (−0.05, ±0.025,
/// −0.03) and (0.12, ±0.03, −0.03) m in the ankle-roll frame): the box that bounds the spheres
/// in x and y, x ∈ [−0.055, 0.125], y ∈ [−0.035, 0.035] (18 × 7 cm), and spans their vertical
/// extent z ∈ [−0.035, −0.025] (the sole bottom is at z = −0.035: a foot resting flat has its
/// ankle 3.5 cm above the ground).
///
/// Grid: nx × ny × nz cells of the box (10 × 5 × 2 = 100 by default), one point at each cell
/// centre, so local point p = ix + nx·(iy + ny·iz) sits at lo + (i + ½)·(hi − lo)/n per axis.
/// Cell centres make fractions exact: a plane through the middle of the sole in x has exactly
/// half the points on each side when nx is even.
///
/// Layout: feet are indexed 2·env + side (side 0 left, 1 right); world points of foot k are
/// columns [k·P, (k+1)·P) of a 3 × (2N·P) matrix, P = points per foot.

#include <span>
#include <type_traits>

#include <wmloco/core/check.hpp>
#include <wmloco/core/eigen.hpp>
#include <wmloco/core/geometry.hpp>
#include <wmloco/core/thread_pool.hpp>

namespace wmloco::sensors {

/// The foot point grid (see the file comment for the derivation of the defaults).
template <Scalar S>
struct FootPointsConfig {
  int nx = 10;  ///< points along the foot (x, heel to toe)
  int ny = 5;   ///< points across the foot (y)
  int nz = 2;   ///< layers through the sole (z)
  Vec3<S> sole_lo = Vec3<S>(S(-0.055), S(-0.035), S(-0.035));  ///< sole box min corner (m)
  Vec3<S> sole_hi = Vec3<S>(S(0.125), S(0.035), S(-0.025));    ///< sole box max corner (m)
};

/// The validated grid of one foot's points in the foot frame.
template <Scalar S>
class FootPoints {
 public:
  using Config = FootPointsConfig<S>;

  explicit FootPoints(const Config& config = {}) : config_(config) {
    const Config& c = config_;
    WMLOCO_REQUIRE(c.nx > 0, "FootPointsConfig.nx must be > 0, got ", c.nx);
    WMLOCO_REQUIRE(c.ny > 0, "FootPointsConfig.ny must be > 0, got ", c.ny);
    WMLOCO_REQUIRE(c.nz > 0, "FootPointsConfig.nz must be > 0, got ", c.nz);
    WMLOCO_REQUIRE((c.sole_lo.array() <= c.sole_hi.array()).all(),
                   "FootPointsConfig: sole_lo must be <= sole_hi, got sole_lo = (",
                   c.sole_lo.transpose(), "), sole_hi = (", c.sole_hi.transpose(), ")");
    local_.resize(3, Index(c.nx) * c.ny * c.nz);
    const Vec3<S> step = (c.sole_hi - c.sole_lo).cwiseQuotient(Vec3<S>(S(c.nx), S(c.ny), S(c.nz)));
    for (int iz = 0; iz < c.nz; ++iz)
      for (int iy = 0; iy < c.ny; ++iy)
        for (int ix = 0; ix < c.nx; ++ix)
          local_.col(ix + c.nx * (iy + c.ny * iz)) =
              c.sole_lo + Vec3<S>(ix + S(0.5), iy + S(0.5), iz + S(0.5)).cwiseProduct(step);
  }

  const Config& config() const { return config_; }
  /// P, points per foot.
  Index points_per_foot() const { return local_.cols(); }
  /// 3 × P, the points in the foot frame (m).
  const MatX<S>& local() const { return local_; }

  /// One foot's points in the world: `out` (3 × P) = R·local + position.
  void to_world(const core::Pose<S>& pose, MatRef<S> out) const {
    const Mat3<S> r = pose.rotation.toRotationMatrix();
    // point by point at fixed size: a 3 × 3 by 3 × P product goes through Eigen's GEMM
    for (Index i = 0; i < local_.cols(); ++i)
      out.template block<3, 1>(0, i) = r * local_.template block<3, 1>(0, i) + pose.position;
  }

 private:
  Config config_;
  MatX<S> local_;
};

/// World positions of every foot's points: `feet` holds 2N foot poses (index 2·env + side),
/// `out` is 3 × (2N·P). Independent of the pool's thread count.
template <Scalar S>
void foot_points_world(const FootPoints<S>& grid, std::span<const core::Pose<S>> feet,
                       std::type_identity_t<MatRef<S>> out, core::ThreadPool& pool) {
  const Index p = grid.points_per_foot(), k = static_cast<Index>(feet.size());
  WMLOCO_REQUIRE(out.rows() == 3 && out.cols() == k * p, "foot_points_world: out must be 3 × ",
                 k * p, ", got ", out.rows(), " × ", out.cols());
  pool.parallel_for(k, [&](Index begin, Index end, int) {
    for (Index f = begin; f < end; ++f)
      grid.to_world(feet[static_cast<std::size_t>(f)], out.middleCols(f * p, p));
  });
}

/// World positions and velocities of every foot's points: `linear` and `angular` are the 2N
/// feet's linear velocity (of the foot frame origin) and angular velocity, world frame; point
/// velocity v = linear + angular × (R·p_local). `pos` and `vel` are 3 × (2N·P).
template <Scalar S>
void foot_points_world(const FootPoints<S>& grid, std::span<const core::Pose<S>> feet,
                       std::span<const Vec3<S>> linear, std::span<const Vec3<S>> angular,
                       std::type_identity_t<MatRef<S>> pos, std::type_identity_t<MatRef<S>> vel,
                       core::ThreadPool& pool) {
  const Index p = grid.points_per_foot(), k = static_cast<Index>(feet.size());
  WMLOCO_REQUIRE(linear.size() == feet.size() && angular.size() == feet.size(),
                 "foot_points_world: ", feet.size(), " feet need as many velocities, got ",
                 linear.size(), " linear and ", angular.size(), " angular");
  WMLOCO_REQUIRE(pos.rows() == 3 && pos.cols() == k * p && vel.rows() == 3 && vel.cols() == k * p,
                 "foot_points_world: pos and vel must be 3 × ", k * p, ", got ", pos.rows(), " × ",
                 pos.cols(), " and ", vel.rows(), " × ", vel.cols());
  pool.parallel_for(k, [&](Index begin, Index end, int) {
    for (Index f = begin; f < end; ++f) {
      const auto i = static_cast<std::size_t>(f);
      const Mat3<S> r = feet[i].rotation.toRotationMatrix();
      // ω × (R p) = [ω]ₓ R p
      Mat3<S> wx;
      wx << 0, -angular[i].z(), angular[i].y(), angular[i].z(), 0, -angular[i].x(), -angular[i].y(),
          angular[i].x(), 0;
      for (Index k = 0; k < p; ++k) {  // point by point, as above
        const Vec3<S> arm = r * grid.local().template block<3, 1>(0, k);
        pos.template block<3, 1>(0, f * p + k) = arm + feet[i].position;
        vel.template block<3, 1>(0, f * p + k) = wx * arm + linear[i];
      }
    }
  });
}

}  // namespace wmloco::sensors
