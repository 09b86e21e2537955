#pragma once
/// \file The step's measurements for logging and evaluation (`StepInfo`): base and feet, gait
/// metrics (power, pelvis acceleration, action rate, torque ratio, illegal foot points), the
/// velocity error and the curriculum score sums (episodes.hpp's file comment), and the AMP
/// transition (s, s′).

#include <cmath>
#include <string>
#include <vector>

#include <wmloco/core/eigen.hpp>
#include <wmloco/env/concepts.hpp>
#include <wmloco/env/interface.hpp>
#include <wmloco/env/sensing.hpp>
#include <wmloco/env/task_data.hpp>

namespace wmloco::env {

/// Sizes every matrix of `info` for N envs (kept when already sized) and clears the per-env
/// episode flags.
template <Scalar S>
void size_step_info(const TaskModel& m, const std::vector<std::string>& term_names,
                    StepInfo<S>& info) {
  const Index n = m.num_envs;
  auto rows = [&](auto& mat, Index r) {
    if (mat.rows() != r || mat.cols() != n) mat.setZero(r, n);
  };
  rows(info.reward, 1);
  rows(info.base_position, 3);
  rows(info.goal_distance, 1);
  rows(info.episode_time, 1);
  rows(info.foot_contact, 2);
  rows(info.foot_position, 6);
  rows(info.mechanical_power, 1);
  rows(info.pelvis_acceleration, 1);
  rows(info.action_rate, 1);
  rows(info.torque_ratio, 1);
  rows(info.velocity_error, 1);
  rows(info.illegal_foot_points, 2);
  rows(info.amp_transition, 2 * amp_state_size(m.joints));
  rows(info.episode_term_sums, static_cast<Index>(term_names.size()));
  rows(info.episode_xy_tracking, 1);
  rows(info.episode_yaw_tracking, 1);
  rows(info.terrain_level, 1);
  const auto un = static_cast<std::size_t>(n);
  info.terminated.assign(un, 0);
  info.truncated.assign(un, 0);
  info.reason.assign(un, Termination::none);
  if (info.term_names != term_names) info.term_names = term_names;
}

/// Envs [begin, end), after `fill_reward_inputs`: their measurements into `info`, the curriculum
/// scores' sums, and the AMP transition (previous state, this step's state, now `amp_now`).
template <RobotSim Sim, Scalar S>
void measure_step(const TaskModel& m, TaskState& s, const TaskWorkspace& ws, const Sim& sim,
                  StepInfo<S>& info, Index begin, Index end) {
  const ConstMatRef<double> pos = sim.base_position();
  const ConstMatRef<double> tau = sim.joint_torque();
  const ConstMatRef<double> qd = sim.joint_vel();
  const ConstMatRef<double> vel = sim.base_lin_vel_world();
  const ConstMatRef<double> lin = sim.base_lin_vel_base();
  const ConstMatRef<double> ang = sim.base_ang_vel_base();
  const rewards::StepInputs<double>& in = ws.inputs;
  const double dt = m.dt;
  for (Index e = begin; e < end; ++e) {
    const auto ue = static_cast<std::size_t>(e);
    info.base_position.col(e) = pos.col(e).template cast<S>();
    info.goal_distance(e) = S(pos(0, e) - env_tile(m, s, e).goal.x);
    info.episode_time(e) = S(double(s.steps[ue]) * dt);
    info.foot_contact.col(e) = in.foot_contact.col(e).template cast<S>();
    info.foot_position.col(e) = s.foot_pos.col(e).template cast<S>();
    info.mechanical_power(e) = S((tau.col(e).array() * qd.col(e).array()).abs().sum());
    info.pelvis_acceleration(e) = S((vel.col(e) - ws.base_vel_prev.col(e)).norm() / dt);
    info.action_rate(e) = S((s.action.col(e) - s.prev_action.col(e)).norm());
    info.torque_ratio(e) = S((tau.col(e).array().abs() / in.torque_limit.array()).mean());
    for (int f = 0; f < 2; ++f)
      info.illegal_foot_points(f, e) = S(ws.counts[2 * ue + std::size_t(f)].riser +
                                         in.foot_contact(f, e) * ws.pit_points(f, e));
    // scores of the curriculum (episodes.hpp's file comment)
    const double ex = s.command(0, e) - lin(0, e);
    const double ey = s.command(1, e) - lin(1, e);
    const double ez = s.command(2, e) - ang(2, e);
    info.velocity_error(e) = S(std::hypot(ex, ey));
    s.score_xy[ue] += std::exp(-(ex * ex + ey * ey) / 0.25) * dt;
    s.score_yaw[ue] += std::exp(-ez * ez / 0.25) * dt;
    record_amp_state(m, s, sim, e);
    const Index a = s.amp_now.rows();
    info.amp_transition.col(e).head(a) = ws.amp_prev.col(e).template cast<S>();
    info.amp_transition.col(e).tail(a) = s.amp_now.col(e).template cast<S>();
  }
}

}  // namespace wmloco::env
