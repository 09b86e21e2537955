#pragma once
/// \file The plain data every reward term reads, batched over N envs (one env per column), and
/// the command gates the terms share. The locomotion task (`env/`) fills one `StepInputs` per
/// control step from the simulator, the foot volume-point sensor and the terrain zones; the
/// rewards module knows nothing about any of them.

#include <cmath>

#include <Eigen/Core>

#include <wmloco/core/eigen.hpp>

namespace wmloco::rewards {

/// Which envs a `reset` applies to: entry j is true for env j. [N]
using EnvMask = Eigen::Array<bool, Eigen::Dynamic, 1>;

/// Everything the reward terms read at one control step, for N envs (column j = env j).
/// Feet are ordered (left, right); per-foot 3-vectors are stacked as rows 3f..3f+2.
/// Counts and flags are stored as scalars (0, 1, 2, …) so every member is a plain matrix.
/// Per-joint model constants are vectors [J] shared by all envs.
/// \invariant every `[· × N]` member has the same N; `joint_*` members have J rows.
template <Scalar S>
struct StepInputs {
  // --- base (pelvis) state ---
  MatX<S> base_lin_vel;             ///< [3 × N] base-frame linear velocity (m/s)
  MatX<S> base_ang_vel;             ///< [3 × N] base-frame angular velocity (rad/s)
  MatX<S> projected_gravity;        ///< [3 × N] unit gravity in the pelvis (base) frame
  MatX<S> torso_projected_gravity;  ///< [3 × N] unit gravity in the torso frame (= pelvis
                                    ///< for the 12-DoF G1, whose torso is welded to the pelvis)
  MatX<S> base_yaw;                 ///< [1 × N] world heading of the base (rad)
  MatX<S> target_heading;           ///< [1 × N] world heading towards the goal (rad)

  // --- command ---
  MatX<S> command;  ///< [3 × N] base-frame (vx m/s, vy m/s, yaw rate rad/s)

  // --- joints ---
  MatX<S> joint_pos;       ///< [J × N] joint positions q (rad)
  MatX<S> joint_vel;       ///< [J × N] joint velocities q̇ (rad/s)
  MatX<S> joint_vel_prev;  ///< [J × N] joint velocities of the previous control step (rad/s)
  MatX<S> joint_torque;    ///< [J × N] applied joint torques τ (N·m)
  VecX<S> default_joint_pos;  ///< [J] nominal pose q₀ (rad)
  VecX<S> joint_pos_lower;    ///< [J] hard lower position limit (rad)
  VecX<S> joint_pos_upper;    ///< [J] hard upper position limit (rad)
  VecX<S> joint_vel_limit;    ///< [J] velocity limit (rad/s, > 0)
  VecX<S> torque_limit;       ///< [J] torque limit (N·m, > 0)

  // --- actions ---
  MatX<S> action;       ///< [A × N] policy action of this step
  MatX<S> prev_action;  ///< [A × N] policy action of the previous step

  // --- feet (left, right) ---
  MatX<S> foot_contact;            ///< [2 × N] 1 when the foot touches the ground, else 0
  MatX<S> foot_force;              ///< [2 × N] contact force magnitude ‖F_f‖ (N)
  MatX<S> foot_vel;                ///< [6 × N] world-frame foot velocities (m/s)
  MatX<S> foot_projected_gravity;  ///< [6 × N] unit gravity in each foot (sole) frame
  MatX<S> foot_support_ratio;      ///< [2 × N] fraction of sole points supported by a surface
  MatX<S> foot_pos;                ///< [6 × N] world-frame foot positions (m)

  // --- terrain zones, from the foot volume points V_foot (WM-LOCO §2.2) ---
  MatX<S> boundary_points;  ///< [1 × N] |V_foot ∩ Z_bdry| (count)
  MatX<S> riser_points;     ///< [1 × N] |V_foot ∩ Z_riser|, top 4 cm of risers excluded (count)
  MatX<S> tread_ratio;      ///< [2R × N] row 2k+f: sole-contact ratio of foot f on R_k, ∈ [0, 1]
  MatX<S> tread_depth;      ///< [R × N] ℓ_k (m); the sequence ends at the first ℓ_k ≤ 0 (padding)
  MatX<S> stone_ratio;      ///< [2M × N] row 2m+f: sole-contact ratio of foot f on stone m
  MatX<S> stone_plateau_ratio;  ///< [2M × N] row 2m+f: ratio of foot f's sole on m's plateau
  MatX<S> stone_lane;       ///< [M × N] 0 left lane, 1 right lane, −1 untagged, −2 padding
  MatX<S> pillar_contacts;  ///< [1 × N] count of robot bodies touching a stone's pillar side

  // --- safety and episode ---
  MatX<S> undesired_contacts;  ///< [1 × N] count of non-foot bodies with contact force > 1 N
  MatX<S> terminated;          ///< [1 × N] 1 when the episode ends this step (any reason)
  MatX<S> timed_out;           ///< [1 × N] 1 when the end is the time limit (truncation)
  MatX<S> episode_time;        ///< [1 × N] time since the episode's reset (s), for the gait clock

  S dt = S(0.02);  ///< control period Δt (s); 50 Hz in the paper
};

/// Number of envs of a step (the columns of the command).
template <Scalar S>
Index num_envs(const StepInputs<S>& in) {
  return in.command.cols();
}

/// Threshold below which a command component counts as zero (legged_gym's 0.1).
template <Scalar S>
inline constexpr S zero_command_threshold = S(0.1);

/// True when env j is commanded to stand: ‖c_xy‖ < thr and |c_yaw| < thr. Unlike legged_gym's
/// xy-only gate, a turn in place counts as motion here, so the standing anchors do not fight it.
template <Scalar S>
bool is_standing(const StepInputs<S>& in, Index j, S thr = zero_command_threshold<S>) {
  const S vx = in.command(0, j), vy = in.command(1, j);
  return std::sqrt(vx * vx + vy * vy) < thr && std::abs(in.command(2, j)) < thr;
}

/// ‖c_xy‖ of env j (m/s).
template <Scalar S>
S command_speed(const StepInputs<S>& in, Index j) {
  const S vx = in.command(0, j), vy = in.command(1, j);
  return std::sqrt(vx * vx + vy * vy);
}

}  // namespace wmloco::rewards
