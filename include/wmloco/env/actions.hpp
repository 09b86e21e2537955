#pragma once
/// \file The start of a step: what the previous step leaves for this one's differences, and the
/// policy's actions turned into joint targets q₀ + scale·clip(a) (+ actuator noise).

#include <cmath>

#include <wmloco/core/check.hpp>
#include <wmloco/core/eigen.hpp>
#include <wmloco/env/concepts.hpp>
#include <wmloco/env/task_data.hpp>

namespace wmloco::env {

/// A non-finite action comes from the policy (its weights or inputs are poisoned): stops, naming
/// the env and the joint, before it reaches the simulator.
template <RobotSim Sim, Scalar S>
void require_finite_actions(const Sim& sim, const MatX<S>& actions) {
  for (Index e = 0; e < actions.cols(); ++e)
    for (Index j = 0; j < actions.rows(); ++j)
      WMLOCO_REQUIRE(std::isfinite(actions(j, e)), "LocomotionTask::step: the action of env ",
                     e, " for joint ", j, " (", sim.joint_names()[std::size_t(j)], ") is ",
                     actions(j, e), ": the policy's output is not finite");
}

/// Keeps the previous step's action, AMP state, base and joint velocities and foot positions:
/// the action rate, AMP transition, joint acceleration, pelvis acceleration and foot velocity
/// of this step are differences against them.
template <RobotSim Sim>
void remember_previous_step(TaskState& s, TaskWorkspace& ws, const Sim& sim) {
  s.prev_action = s.action;
  ws.amp_prev = s.amp_now;
  ws.base_vel_prev = sim.base_lin_vel_world();
  ws.joint_vel_prev = sim.joint_vel();
  ws.foot_pos_prev = s.foot_pos;
}

/// a = clip(actions, ±clip) (+ N(0, noise_std²) per entry, from each env's stream), and the
/// joint targets q₀ + scale·a.
/// \param actions [J × N] policy outputs (finite)
template <Scalar S>
void apply_actions(const TaskModel& m, TaskState& s, TaskWorkspace& ws, const MatX<S>& actions) {
  const ActionConfig& c = m.config.action;
  s.action = actions.template cast<double>().cwiseMax(-c.clip).cwiseMin(c.clip);
  if (c.noise_std > 0) {
    for (Index e = 0; e < m.num_envs; ++e)
      for (Index j = 0; j < m.joints; ++j)
        s.action(j, e) += c.noise_std * s.rng(e).template normal<double>();
  }
  ws.targets = (c.scale * s.action).colwise() + m.default_pose;
}

}  // namespace wmloco::env
