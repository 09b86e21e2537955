#pragma once
/// \file Task-tracking, standing-anchor and action-rate terms (WM-LOCO Appendix B, groups
/// "Task tracking", "Standing anchor", "Action-rate / smoothness"). The paper names them without
/// formulas; each follows legged_gym / IsaacLab / unitree_rl_gym and says so.

#include <algorithm>
#include <cmath>
#include <string_view>
#include <vector>

#include <wmloco/core/check.hpp>
#include <wmloco/core/eigen.hpp>
#include <wmloco/core/geometry.hpp>
#include <wmloco/rewards/inputs.hpp>

namespace wmloco::rewards {

/// Linear-velocity tracking: exp(−‖c_xy − v_xy‖² / σ²), v in the base frame (legged_gym
/// `tracking_lin_vel`). Also the curriculum's score r_xy_exp. Unitless, ∈ (0, 1].
template <Scalar S>
struct TrackingLinVel {
  static constexpr std::string_view name = "tracking_lin_vel";
  S sigma_sq = S(0.25);  ///< σ² (m²/s²), legged_gym `tracking_sigma`
  void evaluate(const StepInputs<S>& in, Eigen::Ref<RowVecX<S>> out) const {
    for (Index j = 0; j < out.size(); ++j) {
      const S ex = in.command(0, j) - in.base_lin_vel(0, j);
      const S ey = in.command(1, j) - in.base_lin_vel(1, j);
      out[j] = std::exp(-(ex * ex + ey * ey) / sigma_sq);
    }
  }
};

/// Angular-velocity tracking: exp(−(c_yaw − ω_z)² / σ²) (legged_gym `tracking_ang_vel`); the
/// curriculum's score r_yaw_exp. Unitless, ∈ (0, 1].
template <Scalar S>
struct TrackingAngVel {
  static constexpr std::string_view name = "tracking_ang_vel";
  S sigma_sq = S(0.25);  ///< σ² (rad²/s²)
  void evaluate(const StepInputs<S>& in, Eigen::Ref<RowVecX<S>> out) const {
    for (Index j = 0; j < out.size(); ++j) {
      const S e = in.command(2, j) - in.base_ang_vel(2, j);
      out[j] = std::exp(-e * e / sigma_sq);
    }
  }
};

/// Heading error: |wrap(ψ_target − ψ)| (rad), ψ the base yaw, ψ_target the heading to the goal.
template <Scalar S>
struct HeadingError {
  static constexpr std::string_view name = "heading_error";
  void evaluate(const StepInputs<S>& in, Eigen::Ref<RowVecX<S>> out) const {
    for (Index j = 0; j < out.size(); ++j)
      out[j] = std::abs(core::wrap_angle(in.target_heading(0, j) - in.base_yaw(0, j)));
  }
};

/// No-progress: 1 when motion is commanded (‖c_xy‖ > `min_command`) and the low-pass-filtered
/// progress speed p̄ along the command direction is below `ratio`·‖c_xy‖, else 0.
/// p = v_xy·ĉ_xy (base frame); p̄ ← p̄ + α(p − p̄), α = Δt / (T + Δt), T = `filter_time`.
/// On the first step after a reset p̄ starts at ‖c_xy‖ (benefit of the doubt), so a robot that
/// does not move is flagged after ≈ T·ln(1/ratio) ≈ 1.6 s. Stateful.
template <Scalar S>
struct NoProgress {
  static constexpr std::string_view name = "no_progress";
  S min_command = S(0.1);  ///< ‖c_xy‖ below this is no motion command (m/s)
  S ratio = S(0.2);        ///< fraction of the commanded speed that counts as progress
  S filter_time = S(1);    ///< T, low-pass time constant (s)
  std::vector<S> filtered;  ///< [N] p̄ (m/s)
  std::vector<char> fresh;  ///< [N] 1 until the first step after a reset

  void resize(Index n) {
    filtered.assign(static_cast<std::size_t>(n), S(0));
    fresh.assign(static_cast<std::size_t>(n), 1);
  }
  template <class Archive>
  void state_fields(Archive& a) {
    a.field("filtered", filtered);
    a.field("fresh", fresh);
  }
  void reset(const EnvMask& mask) {
    for (Index j = 0; j < mask.size(); ++j)
      if (mask[j]) fresh[static_cast<std::size_t>(j)] = 1;
  }
  void evaluate(const StepInputs<S>& in, Eigen::Ref<RowVecX<S>> out) {
    WMLOCO_CHECK_SIZE(static_cast<Index>(filtered.size()), out.size(), "no_progress state");
    const S alpha = in.dt / (filter_time + in.dt);
    for (Index j = 0; j < out.size(); ++j) {
      const auto u = static_cast<std::size_t>(j);
      const S c = command_speed(in, j);
      const S p = c > S(0) ? (in.base_lin_vel(0, j) * in.command(0, j) +
                              in.base_lin_vel(1, j) * in.command(1, j)) / c
                           : S(0);
      if (fresh[u]) {
        filtered[u] = c;
        fresh[u] = 0;
      }
      filtered[u] += alpha * (p - filtered[u]);
      out[j] = (c > min_command && filtered[u] < ratio * c) ? S(1) : S(0);
    }
  }
};

/// Alive bonus: 1 every step.
template <Scalar S>
struct Alive {
  static constexpr std::string_view name = "alive";
  void evaluate(const StepInputs<S>&, Eigen::Ref<RowVecX<S>> out) const { out.setOnes(); }
};

/// Legacy stand-still (legged_gym `stand_still`): Σ_j |q_j − q₀_j| · [‖c_xy‖ < 0.1] (rad).
/// Keeps legged_gym's xy-only gate.
template <Scalar S>
struct StandStillLegacy {
  static constexpr std::string_view name = "stand_still_legacy";
  S threshold = zero_command_threshold<S>;  ///< ‖c_xy‖ gate (m/s)
  void evaluate(const StepInputs<S>& in, Eigen::Ref<RowVecX<S>> out) const {
    for (Index j = 0; j < out.size(); ++j)
      out[j] = command_speed(in, j) < threshold
                   ? (in.joint_pos.col(j) - in.default_joint_pos).cwiseAbs().sum()
                   : S(0);
  }
};

/// Pose-anchored stand-still: exp(−‖q − q₀‖² / σ²) · [standing]. Unitless, ∈ [0, 1].
template <Scalar S>
struct StandStillPoseExp {
  static constexpr std::string_view name = "stand_still_pose_exp";
  S sigma_sq = S(0.25);  ///< σ² (rad²)
  void evaluate(const StepInputs<S>& in, Eigen::Ref<RowVecX<S>> out) const {
    for (Index j = 0; j < out.size(); ++j)
      out[j] = is_standing(in, j)
                   ? std::exp(-(in.joint_pos.col(j) - in.default_joint_pos).squaredNorm() /
                              sigma_sq)
                   : S(0);
  }
};

/// Stand-still pose L2: ‖q − q₀‖² · [standing] (rad²).
template <Scalar S>
struct StandStillPoseL2 {
  static constexpr std::string_view name = "stand_still_pose_l2";
  void evaluate(const StepInputs<S>& in, Eigen::Ref<RowVecX<S>> out) const {
    for (Index j = 0; j < out.size(); ++j)
      out[j] = is_standing(in, j)
                   ? (in.joint_pos.col(j) - in.default_joint_pos).squaredNorm()
                   : S(0);
  }
};

/// Feet-contact-without-command: [both feet in contact] · [standing].
template <Scalar S>
struct FeetContactWithoutCommand {
  static constexpr std::string_view name = "feet_contact_without_command";
  void evaluate(const StepInputs<S>& in, Eigen::Ref<RowVecX<S>> out) const {
    for (Index j = 0; j < out.size(); ++j)
      out[j] = (is_standing(in, j) && in.foot_contact(0, j) > S(0.5) &&
                in.foot_contact(1, j) > S(0.5))
                   ? S(1)
                   : S(0);
  }
};

/// Standing-pose-gated action rate (exp form): (1 − exp(−‖a − a_prev‖² / σ²)) · [standing].
/// The paper's weight is negative, so the term must grow with the action change: the complement
/// of the exponential kernel is 0 for a still action and saturates at 1. Unitless, ∈ [0, 1).
template <Scalar S>
struct ActionRateStandingExp {
  static constexpr std::string_view name = "action_rate_standing_exp";
  S sigma_sq = S(0.25);  ///< σ² (action units²)
  void evaluate(const StepInputs<S>& in, Eigen::Ref<RowVecX<S>> out) const {
    for (Index j = 0; j < out.size(); ++j)
      out[j] = is_standing(in, j)
                   ? S(1) - std::exp(-(in.action.col(j) - in.prev_action.col(j)).squaredNorm() /
                                     sigma_sq)
                   : S(0);
  }
};

/// Walking-gated action rate L2: ‖a − a_prev‖² · [not standing] (action units²).
template <Scalar S>
struct ActionRateWalkingL2 {
  static constexpr std::string_view name = "action_rate_walking_l2";
  void evaluate(const StepInputs<S>& in, Eigen::Ref<RowVecX<S>> out) const {
    for (Index j = 0; j < out.size(); ++j)
      out[j] = is_standing(in, j) ? S(0)
                                  : (in.action.col(j) - in.prev_action.col(j)).squaredNorm();
  }
};

}  // namespace wmloco::rewards
