#pragma once
/// \file The plain data every reward term reads, batched over N envs (one env per column), and
/// the command gates the terms share. The locomotion task (`env/`) fills one `StepInputs` per
/// control step from the simulator, the foot volume-point sensor and the terrain zones; the
/// rewards module knows nothing about any of them.

#include <cmath>

#include <Eigen/Core>

#include <wmloco/core/check.hpp>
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
  MatX<S> foot_height;  ///< [2 × N] foot body origin above the terrain under it (m)
  MatX<S> base_height;  ///< [1 × N] base (pelvis) origin above the terrain under it (m)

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

/// The dimensions of a batch of step inputs.
struct InputSizes {
  Index envs = 1;      ///< N
  Index joints = 12;   ///< J (the 12-DoF G1)
  Index actions = 12;  ///< A
  Index regions = 0;   ///< R, tread regions per env (padding: depth 0)
  Index stones = 0;    ///< M, stone tops per env (padding: lane −2)
};

/// Step inputs with every per-step member sized and zero (upright: projected gravities
/// (0, 0, −1); no contact; lanes −2 i.e. padding; Δt = 0.02 s). The per-joint model constants
/// (`default_joint_pos`, limits) are left empty on purpose: the task must fill them, and
/// `require_inputs` names any it forgot. Allocates; call once and refill in place.
template <Scalar S>
StepInputs<S> make_step_inputs(const InputSizes& sz) {
  WMLOCO_REQUIRE(sz.envs > 0, "InputSizes.envs must be > 0, got ", sz.envs);
  WMLOCO_REQUIRE(sz.joints >= 0 && sz.actions >= 0 && sz.regions >= 0 && sz.stones >= 0,
                 "InputSizes: negative size (joints ", sz.joints, ", actions ", sz.actions,
                 ", regions ", sz.regions, ", stones ", sz.stones, ")");
  const Index n = sz.envs;
  const auto zero = [n](Index rows) { return MatX<S>::Zero(rows, n); };
  StepInputs<S> in;
  in.base_lin_vel = zero(3);
  in.base_ang_vel = zero(3);
  in.projected_gravity = zero(3);
  in.projected_gravity.row(2).setConstant(S(-1));
  in.torso_projected_gravity = in.projected_gravity;
  in.base_yaw = zero(1);
  in.target_heading = zero(1);
  in.command = zero(3);
  in.joint_pos = zero(sz.joints);
  in.joint_vel = zero(sz.joints);
  in.joint_vel_prev = zero(sz.joints);
  in.joint_torque = zero(sz.joints);
  in.action = zero(sz.actions);
  in.prev_action = zero(sz.actions);
  in.foot_contact = zero(2);
  in.foot_force = zero(2);
  in.foot_vel = zero(6);
  in.foot_projected_gravity = zero(6);
  in.foot_projected_gravity.row(2).setConstant(S(-1));
  in.foot_projected_gravity.row(5).setConstant(S(-1));
  in.foot_support_ratio = zero(2);
  in.foot_pos = zero(6);
  in.foot_height = zero(2);
  in.base_height = zero(1);
  in.boundary_points = zero(1);
  in.riser_points = zero(1);
  in.tread_ratio = zero(2 * sz.regions);
  in.tread_depth = zero(sz.regions);
  in.stone_ratio = zero(2 * sz.stones);
  in.stone_plateau_ratio = zero(2 * sz.stones);
  in.stone_lane = MatX<S>::Constant(sz.stones, n, S(-2));
  in.pillar_contacts = zero(1);
  in.undesired_contacts = zero(1);
  in.terminated = zero(1);
  in.timed_out = zero(1);
  in.episode_time = zero(1);
  in.dt = S(0.02);
  return in;
}

/// Number of envs of a step (the columns of the command).
template <Scalar S>
Index num_envs(const StepInputs<S>& in) {
  return in.command.cols();
}

namespace detail {
template <class M>
void require_shape(const M& m, Index rows, Index cols, const char* field) {
  WMLOCO_REQUIRE(m.rows() == rows && m.cols() == cols, "reward input ", field, ": expected ",
                 rows, " x ", cols, ", got ", m.rows(), " x ", m.cols());
}
}  // namespace detail

/// Validates the members every schedule reads: N = command.cols() > 0, J = joint_pos.rows(),
/// A = action.rows(), each member with its documented shape, Δt > 0 and finite. The zone members
/// of the tread and stone terms are checked by those terms (`check`), so a stairs task need not
/// fill the stone inputs. Throws `wmloco::Error` naming the member and both shapes.
template <Scalar S>
void require_inputs(const StepInputs<S>& in) {
  const Index n = in.command.cols();
  const Index j = in.joint_pos.rows();
  const Index a = in.action.rows();
  WMLOCO_REQUIRE(n > 0, "reward input command: expected 3 x N with N > 0, got ",
                 in.command.rows(), " x ", n);
  WMLOCO_REQUIRE(std::isfinite(in.dt) && in.dt > S(0), "reward input dt must be > 0, got ",
                 in.dt);
  using detail::require_shape;
  require_shape(in.command, 3, n, "command");
  require_shape(in.base_lin_vel, 3, n, "base_lin_vel");
  require_shape(in.base_ang_vel, 3, n, "base_ang_vel");
  require_shape(in.projected_gravity, 3, n, "projected_gravity");
  require_shape(in.torso_projected_gravity, 3, n, "torso_projected_gravity");
  require_shape(in.base_yaw, 1, n, "base_yaw");
  require_shape(in.target_heading, 1, n, "target_heading");
  require_shape(in.joint_pos, j, n, "joint_pos");
  require_shape(in.joint_vel, j, n, "joint_vel");
  require_shape(in.joint_vel_prev, j, n, "joint_vel_prev");
  require_shape(in.joint_torque, j, n, "joint_torque");
  require_shape(in.default_joint_pos, j, 1, "default_joint_pos");
  require_shape(in.joint_pos_lower, j, 1, "joint_pos_lower");
  require_shape(in.joint_pos_upper, j, 1, "joint_pos_upper");
  require_shape(in.joint_vel_limit, j, 1, "joint_vel_limit");
  require_shape(in.torque_limit, j, 1, "torque_limit");
  require_shape(in.action, a, n, "action");
  require_shape(in.prev_action, a, n, "prev_action");
  require_shape(in.foot_contact, 2, n, "foot_contact");
  require_shape(in.foot_force, 2, n, "foot_force");
  require_shape(in.foot_vel, 6, n, "foot_vel");
  require_shape(in.foot_projected_gravity, 6, n, "foot_projected_gravity");
  require_shape(in.foot_support_ratio, 2, n, "foot_support_ratio");
  require_shape(in.foot_pos, 6, n, "foot_pos");
  require_shape(in.foot_height, 2, n, "foot_height");
  require_shape(in.base_height, 1, n, "base_height");
  require_shape(in.boundary_points, 1, n, "boundary_points");
  require_shape(in.riser_points, 1, n, "riser_points");
  require_shape(in.pillar_contacts, 1, n, "pillar_contacts");
  require_shape(in.undesired_contacts, 1, n, "undesired_contacts");
  require_shape(in.terminated, 1, n, "terminated");
  require_shape(in.timed_out, 1, n, "timed_out");
  require_shape(in.episode_time, 1, n, "episode_time");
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
