#pragma once
/// \file Body-orientation, joint-regularisation, joint-safety and soft-landing / termination
/// terms (WM-LOCO Appendix B). Forms from legged_gym and unitree_rl_gym.

#include <algorithm>
#include <cmath>
#include <string_view>
#include <vector>

#include <wmloco/core/check.hpp>
#include <wmloco/core/eigen.hpp>
#include <wmloco/rewards/inputs.hpp>

namespace wmloco::rewards {

/// Joint-subset deviation: Σ_{j ∈ subset} (q_j − q₀_j)² (rad²). The table penalises two
/// subsets this way (hips, upper body); `Subset` gives each instance its name and default joints.
template <Scalar S, class Subset>
struct JointDeviation {
  static constexpr std::string_view name = Subset::name;
  std::vector<Index> joints = Subset::default_joints();  ///< the subset's joint indices
  /// Validates the joint indices against J.
  void check(const StepInputs<S>& in) const {
    for (const Index k : joints)
      WMLOCO_REQUIRE(k >= 0 && k < in.joint_pos.rows(), "reward term ", name, ": joint index ",
                     k, " out of range for ", in.joint_pos.rows(), " joints");
  }
  void evaluate(const StepInputs<S>& in, Eigen::Ref<RowVecX<S>> out) const {
    for (Index j = 0; j < out.size(); ++j) {
      S r = 0;
      for (const Index k : joints) {
        const S e = in.joint_pos(k, j) - in.default_joint_pos[k];
        r += e * e;
      }
      out[j] = r;
    }
  }
};

/// Hip-joint deviation (unitree_rl_gym `hip_pos`) over the hip roll and yaw joints.
/// unitree_rl_gym squares q itself; q₀ = 0 on these joints for the G1, so the two agree there.
struct HipJoints {
  static constexpr std::string_view name = "hip_deviation";
  /// the 12-DoF G1 order (left hip pitch, roll, yaw, knee, ankle pitch, roll, then the right leg)
  static std::vector<Index> default_joints() { return {1, 2, 7, 8}; }
};
template <Scalar S>
using HipDeviation = JointDeviation<S, HipJoints>;

/// Upper-body freeze over the waist and arm joints. The 12-DoF G1 has none, so the default list
/// is empty and the term is identically 0 (kept so the schedule's row exists and a 23/29-DoF
/// model only has to list its waist and arm joints).
struct UpperBodyJoints {
  static constexpr std::string_view name = "upper_body_freeze";
  static std::vector<Index> default_joints() { return {}; }
};
template <Scalar S>
using UpperBodyFreeze = JointDeviation<S, UpperBodyJoints>;

/// Angular velocity xy L2: ω_x² + ω_y² (rad²/s², base frame).
template <Scalar S>
struct AngVelXyL2 {
  static constexpr std::string_view name = "ang_vel_xy_l2";
  void evaluate(const StepInputs<S>& in, Eigen::Ref<RowVecX<S>> out) const {
    out = in.base_ang_vel.row(0).cwiseAbs2() + in.base_ang_vel.row(1).cwiseAbs2();
  }
};

/// Flat orientation L2 of the torso: g_x² + g_y² of the torso's projected gravity (unitless).
template <Scalar S>
struct FlatOrientationL2 {
  static constexpr std::string_view name = "flat_orientation_l2";
  void evaluate(const StepInputs<S>& in, Eigen::Ref<RowVecX<S>> out) const {
    out = in.torso_projected_gravity.row(0).cwiseAbs2() +
          in.torso_projected_gravity.row(1).cwiseAbs2();
  }
};

/// Pelvis orientation L2: g_x² + g_y² of the pelvis (base) projected gravity (unitless). For the
/// 12-DoF G1 the torso is welded to the pelvis, so this equals the flat-orientation term.
template <Scalar S>
struct PelvisOrientationL2 {
  static constexpr std::string_view name = "pelvis_orientation_l2";
  void evaluate(const StepInputs<S>& in, Eigen::Ref<RowVecX<S>> out) const {
    out = in.projected_gravity.row(0).cwiseAbs2() + in.projected_gravity.row(1).cwiseAbs2();
  }
};

/// Vertical velocity L2: v_z² (m²/s², base frame).
template <Scalar S>
struct LinVelZL2 {
  static constexpr std::string_view name = "lin_vel_z_l2";
  void evaluate(const StepInputs<S>& in, Eigen::Ref<RowVecX<S>> out) const {
    out = in.base_lin_vel.row(2).cwiseAbs2();
  }
};

/// Base height L2 (legged_gym `base_height`): (h − h*)², h the base origin above the terrain
/// under it (m²).
template <Scalar S>
struct BaseHeightL2 {
  static constexpr std::string_view name = "base_height_l2";
  S target = S(0.78);  ///< h* (m), unitree_rl_gym G1 `base_height_target`
  void evaluate(const StepInputs<S>& in, Eigen::Ref<RowVecX<S>> out) const {
    out = (in.base_height.row(0).array() - target).square().matrix();
  }
};

/// Joint torque L2: Σ_j τ_j² (N²·m²).
template <Scalar S>
struct JointTorqueL2 {
  static constexpr std::string_view name = "joint_torque_l2";
  void evaluate(const StepInputs<S>& in, Eigen::Ref<RowVecX<S>> out) const {
    out = in.joint_torque.colwise().squaredNorm();
  }
};

/// Joint acceleration L2: Σ_j ((q̇_j − q̇_prev,j) / Δt)² (rad²/s⁴).
template <Scalar S>
struct JointAccL2 {
  static constexpr std::string_view name = "joint_acc_l2";
  void evaluate(const StepInputs<S>& in, Eigen::Ref<RowVecX<S>> out) const {
    out = (in.joint_vel - in.joint_vel_prev).colwise().squaredNorm() / (in.dt * in.dt);
  }
};

/// Joint velocity L2: Σ_j q̇_j² (rad²/s²).
template <Scalar S>
struct JointVelL2 {
  static constexpr std::string_view name = "joint_vel_l2";
  void evaluate(const StepInputs<S>& in, Eigen::Ref<RowVecX<S>> out) const {
    out = in.joint_vel.colwise().squaredNorm();
  }
};

/// Mechanical energy: Σ_j |τ_j · q̇_j| (W).
template <Scalar S>
struct MechanicalEnergy {
  static constexpr std::string_view name = "mechanical_energy";
  void evaluate(const StepInputs<S>& in, Eigen::Ref<RowVecX<S>> out) const {
    out = in.joint_torque.cwiseProduct(in.joint_vel).cwiseAbs().colwise().sum();
  }
};

/// Joint-position soft limit (legged_gym `dof_pos_limits`): the soft range is the hard range
/// shrunk about its midpoint by `soft_factor`; r = Σ_j max(0, lo_j − q_j) + max(0, q_j − hi_j)
/// (rad).
template <Scalar S>
struct JointPosLimits {
  static constexpr std::string_view name = "joint_pos_limits";
  S soft_factor = S(0.9);  ///< legged_gym `soft_dof_pos_limit`
  void evaluate(const StepInputs<S>& in, Eigen::Ref<RowVecX<S>> out) const {
    out.setZero();
    // joint-major, so the soft bounds are computed once per joint
    for (Index k = 0; k < in.joint_pos.rows(); ++k) {
      const S mid = (in.joint_pos_lower[k] + in.joint_pos_upper[k]) / 2;
      const S half = (in.joint_pos_upper[k] - in.joint_pos_lower[k]) / 2 * soft_factor;
      const S lo = mid - half, hi = mid + half;
      for (Index j = 0; j < out.size(); ++j) {
        const S q = in.joint_pos(k, j);
        out[j] += std::max(S(0), lo - q) + std::max(S(0), q - hi);
      }
    }
  }
};

/// Joint-velocity soft limit (legged_gym `dof_vel_limits`): Σ_j clip(|q̇_j| − f·q̇max_j, 0, 1)
/// (rad/s, each joint's excess capped at 1 rad/s as legged_gym does).
template <Scalar S>
struct JointVelLimits {
  static constexpr std::string_view name = "joint_vel_limits";
  S soft_factor = S(1);  ///< legged_gym `soft_dof_vel_limit`
  void evaluate(const StepInputs<S>& in, Eigen::Ref<RowVecX<S>> out) const {
    const Index nj = in.joint_vel.rows();
    for (Index j = 0; j < out.size(); ++j) {
      S r = 0;
      for (Index k = 0; k < nj; ++k)
        r += std::clamp(std::abs(in.joint_vel(k, j)) - soft_factor * in.joint_vel_limit[k], S(0),
                        S(1));
      out[j] = r;
    }
  }
};

/// Torque soft limit (legged_gym `torque_limits`): Σ_j max(0, |τ_j| − f·τmax_j) (N·m).
template <Scalar S>
struct TorqueLimits {
  static constexpr std::string_view name = "torque_limits";
  S soft_factor = S(1);  ///< legged_gym `soft_torque_limit`
  void evaluate(const StepInputs<S>& in, Eigen::Ref<RowVecX<S>> out) const {
    const Index nj = in.joint_torque.rows();
    for (Index j = 0; j < out.size(); ++j) {
      S r = 0;
      for (Index k = 0; k < nj; ++k)
        r += std::max(S(0), std::abs(in.joint_torque(k, j)) - soft_factor * in.torque_limit[k]);
      out[j] = r;
    }
  }
};

/// Undesired contacts: the count of non-foot bodies with contact force > 1 N (input).
template <Scalar S>
struct UndesiredContacts {
  static constexpr std::string_view name = "undesired_contacts";
  void evaluate(const StepInputs<S>& in, Eigen::Ref<RowVecX<S>> out) const {
    out = in.undesired_contacts.row(0);
  }
};

/// Body-force soft cap (legged_gym `feet_contact_forces`): Σ_f max(0, ‖F_f‖ − F_cap) (N). The
/// cap is ≈ 1.6 × the 12-DoF G1's weight (315 N), so normal walking is free and only hard
/// landings pay.
template <Scalar S>
struct BodyForceSoftCap {
  static constexpr std::string_view name = "body_force_soft_cap";
  S force_cap = S(500);  ///< F_cap (N)
  void evaluate(const StepInputs<S>& in, Eigen::Ref<RowVecX<S>> out) const {
    for (Index j = 0; j < out.size(); ++j)
      out[j] = std::max(S(0), in.foot_force(0, j) - force_cap) +
               std::max(S(0), in.foot_force(1, j) - force_cap);
  }
};

/// Termination: [terminated ∧ ¬timed out] — a time-limit truncation is not penalised.
template <Scalar S>
struct Termination {
  static constexpr std::string_view name = "termination";
  void evaluate(const StepInputs<S>& in, Eigen::Ref<RowVecX<S>> out) const {
    for (Index j = 0; j < out.size(); ++j)
      out[j] = (in.terminated(0, j) > S(0.5) && !(in.timed_out(0, j) > S(0.5))) ? S(1) : S(0);
  }
};

}  // namespace wmloco::rewards
