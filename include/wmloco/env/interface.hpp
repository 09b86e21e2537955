#pragma once
/// \file What learners and evaluators consume: the observation groups, one step's result, and
/// the `env::Env` and `env::Policy` concepts (rsl_rl's VecEnv shape, batched over N envs, one
/// env per column). Includes core only.

#include <concepts>
#include <cstdint>
#include <string>
#include <vector>

#include <wmloco/core/eigen.hpp>

namespace wmloco::env {

/// Sizes of the observation groups and of the action.
struct ObservationSpec {
  Index proprio = 0;        ///< the flattened proprioception history (frames × frame size)
  Index proprio_frame = 0;  ///< one frame: what the world model's proprio decoder reconstructs
  Index history = 5;        ///< frames in the history (the paper: 5)
  Index depth = 0;          ///< pixels of the cropped, normalised depth image (32 × 18 = 576)
  Index depth_height = 18, depth_width = 32;
  Index command = 3;     ///< (vx, vy, yaw rate)
  Index privileged = 0;  ///< the critic's privileged observation (0 = none)
  Index amp_state = 0;   ///< the AMP state of the robot after the step (G1 12-DoF: 30)
  Index action = 12;
  double control_dt = 0.02;  ///< s per step (50 Hz)
  double robot_mass = 0;     ///< kg, for normalised energy
};

/// Observations of N envs, one column each. `depth` is row-major 18 × 32 per column in [0, 1].
template <Scalar S>
struct Observations {
  MatX<S> proprio;        ///< [spec.proprio × N], newest frame first
  MatX<S> proprio_frame;  ///< [spec.proprio_frame × N], the newest frame alone
  MatX<S> depth;          ///< [spec.depth × N]
  MatX<S> command;        ///< [3 × N]
  MatX<S> privileged;     ///< [spec.privileged × N] (empty when spec.privileged = 0)
  MatX<S> amp_state;      ///< [spec.amp_state × N]

  static Observations zeros(const ObservationSpec& s, Index n) {
    return {MatX<S>::Zero(s.proprio, n),    MatX<S>::Zero(s.proprio_frame, n),
            MatX<S>::Zero(s.depth, n),      MatX<S>::Zero(s.command, n),
            MatX<S>::Zero(s.privileged, n), MatX<S>::Zero(s.amp_state, n)};
  }
};

/// Why an episode ended.
enum class Termination : std::uint8_t {
  none = 0,          ///< still running
  time_out,          ///< the time limit (20 s training, 45 s evaluation): truncated, not terminated
  goal_reached,      ///< the centre of mass crossed the goal line: success
  fall,              ///< pelvis/torso contact, orientation or height limit
  stuck,             ///< no progress toward the goal within the task's window
  illegal_foothold,  ///< a foot in a riser, off a stone top or in a gap (when the task ends on it)
  blow_up,           ///< the simulator flagged the env's state as unusable
};

inline const char* name_of(Termination t) {
  switch (t) {
    case Termination::none:
      return "none";
    case Termination::time_out:
      return "time_out";
    case Termination::goal_reached:
      return "goal_reached";
    case Termination::fall:
      return "fall";
    case Termination::stuck:
      return "stuck";
    case Termination::illegal_foothold:
      return "illegal_foothold";
    case Termination::blow_up:
      return "blow_up";
  }
  return "unknown";
}

/// The result of one step of N envs. An env whose episode ended is reset inside `step`, so the
/// observation returned with it is the first of the next episode (rsl_rl's convention); the
/// measurements below describe the step that just happened, before that reset.
template <Scalar S>
struct StepInfo {
  RowVecX<S> reward;                     ///< [1 × N] total weighted reward of the step
  std::vector<std::uint8_t> terminated;  ///< N: ended by failure or success (no bootstrap)
  std::vector<std::uint8_t> truncated;   ///< N: ended by the time limit (bootstrap the value)
  std::vector<Termination> reason;       ///< N

  // measurements for evaluation and logging (every step, before any reset)
  MatX<S> base_position;           ///< [3 × N] world [m]
  RowVecX<S> goal_distance;        ///< [1 × N] signed distance of the CoM past the goal line [m]
  RowVecX<S> episode_time;         ///< [1 × N] time since the episode's start [s]
  MatX<S> foot_contact;            ///< [2 × N] 0/1 (left, right)
  MatX<S> foot_position;           ///< [6 × N] world (left xyz, right xyz) [m]
  RowVecX<S> mechanical_power;     ///< [1 × N] Σ_j |τ_j·q̇_j| [W]
  RowVecX<S> pelvis_acceleration;  ///< [1 × N] ‖a_pelvis‖ [m/s²]
  RowVecX<S> action_rate;          ///< [1 × N] ‖a_t − a_{t−1}‖
  RowVecX<S> torque_ratio;         ///< [1 × N] mean_j |τ_j| / τ_max,j
  RowVecX<S> velocity_error;       ///< [1 × N] ‖c_xy − v_xy‖, base frame [m/s] (may be empty)
  MatX<S> illegal_foot_points;  ///< [2 × N] per foot (left, right): points in risers, or in
                                ///< contact over a gap / off stone tops
  MatX<S> amp_transition;          ///< [2·amp_state × N] (s_t, s_{t+1}) for the discriminator

  // per-episode extras, meaningful for envs that ended this step (IsaacLab's reward logs)
  std::vector<std::string> term_names;  ///< reward terms of the schedule, in order
  MatX<S> episode_term_sums;            ///< [terms × N] Σ over the ended episode of w·r·dt
  RowVecX<S> episode_xy_tracking;       ///< [1 × N] r_xy_exp score of the ended episode
  RowVecX<S> episode_yaw_tracking;      ///< [1 × N] r_yaw_exp score of the ended episode
  RowVecX<S> terrain_level;             ///< [1 × N] curriculum level after the step
};

/// A batched environment. `spec()` gives the sizes; `reset_all` fills the observations of every
/// env; `step(actions [action × N], observations, info)` advances every env one control step.
template <class E>
concept Env = requires(E& e, const E& ce, const MatX<typename E::Scalar>& actions,
                       Observations<typename E::Scalar>& obs, StepInfo<typename E::Scalar>& info) {
  typename E::Scalar;
  { ce.num_envs() } -> std::convertible_to<Index>;
  { ce.spec() } -> std::convertible_to<ObservationSpec>;
  e.reset_all(obs);
  e.step(actions, obs, info);
};

/// What evaluation and deployment run: observations in, actions [action × N] out. `reset(envs)`
/// clears recurrent state of the listed envs (their episodes restarted).
template <class P, class S>
concept Policy = requires(P& p, const Observations<S>& obs, MatX<S>& actions,
                          const std::vector<Index>& envs) {
  p.act(obs, actions);
  p.reset(envs);
};

}  // namespace wmloco::env
