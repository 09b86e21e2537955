#pragma once
/// \file Observations of every env (see `docs/task.md` for the layout): the depth image from the
/// torso camera; the proprio frame (q − q₀, q̇, ω, projected gravity, last action, optionally the
/// gait phase) with unitree_rl_gym's noise, pushed into the 5-frame history; the scaled command;
/// the AMP state; the critic's privileged observation (base velocity, height scan, foot
/// contacts).

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <numbers>
#include <span>
#include <utility>

#include <wmloco/core/eigen.hpp>
#include <wmloco/core/geometry.hpp>
#include <wmloco/core/rng.hpp>
#include <wmloco/core/thread_pool.hpp>
#include <wmloco/env/concepts.hpp>
#include <wmloco/env/interface.hpp>
#include <wmloco/env/sensing.hpp>
#include <wmloco/env/task_data.hpp>
#include <wmloco/sensors/depth_camera.hpp>

namespace wmloco::env {

/// Sizes of every observation group of the task.
inline ObservationSpec observation_spec(const TaskModel& m) {
  const Config& c = m.config;
  ObservationSpec s;
  s.proprio_frame = proprio_frame_size(c.obs, m.joints);
  s.history = c.obs.history;
  s.proprio = s.proprio_frame * s.history;
  s.depth_height = c.blind ? 0 : c.camera.crop_height;
  s.depth_width = c.blind ? 0 : c.camera.crop_width;
  s.depth = s.depth_height * s.depth_width;
  s.command = 3;
  s.privileged = c.obs.privileged ? privileged_size(c.obs) : 0;
  s.amp_state = amp_state_size(m.joints);
  s.action = m.joints;
  s.control_dt = m.dt;
  s.robot_mass = c.robot.mass;
  return s;
}

/// Sizes every group of `obs` for N envs (kept when already sized).
template <Scalar S>
void size_observations(const ObservationSpec& spec, Index n, Observations<S>& obs) {
  auto fit = [&](MatX<S>& mat, Index r) {
    if (mat.rows() != r || mat.cols() != n) mat.setZero(r, n);
  };
  fit(obs.proprio, spec.proprio);
  fit(obs.proprio_frame, spec.proprio_frame);
  fit(obs.depth, spec.depth);
  fit(obs.command, 3);
  fit(obs.privileged, spec.privileged);
  fit(obs.amp_state, spec.amp_state);
}

/// Every env's depth image from its torso pose into `s.depth` (nothing when blind).
inline void render_depth(const TaskModel& m, TaskState& s, const TaskWorkspace& ws,
                         core::ThreadPool& pool) {
  if (m.config.blind) return;
  sensors::render(m.camera, m.world, std::span<const core::Pose<double>>(ws.torso_pose), s.depth,
                  pool);
}

/// unitree_rl_gym noise on env e's proprio frame: uniform ±level·scale·obs_scale per entry.
inline void add_observation_noise(const TaskModel& m, TaskState& s, Index e,
                                  Eigen::Ref<VecX<double>> frame) {
  const ObservationConfig& o = m.config.obs;
  const Index j = m.joints;
  core::Rng& r = s.rng(e);
  auto add = [&](Index row, Index count, double amp) {
    for (Index i = row; i < row + count; ++i) frame[i] += amp * (2 * r.uniform<double>() - 1);
  };
  add(0, j, o.noise_level * o.noise_dof_pos * o.dof_pos);
  add(j, j, o.noise_level * o.noise_dof_vel * o.dof_vel);
  add(2 * j, 3, o.noise_level * o.noise_ang_vel * o.ang_vel);
  add(2 * j + 3, 3, o.noise_level * o.noise_gravity);
}

/// Env e's proprio frame into `s.frame` (scaled, noised when noise_level > 0).
template <RobotSim Sim>
void write_proprio_frame(const TaskModel& m, TaskState& s, const Sim& sim, Index e) {
  const ObservationConfig& o = m.config.obs;
  const Index j = m.joints;
  auto f = s.frame.col(e);
  f.head(j) = (sim.joint_pos().col(e) - m.default_pose) * o.dof_pos;
  f.segment(j, j) = sim.joint_vel().col(e) * o.dof_vel;
  f.segment(2 * j, 3) = sim.base_ang_vel_base().col(e) * o.ang_vel;
  f.segment(2 * j + 3, 3) = s.gravity.col(e);
  f.segment(2 * j + 6, j) = s.action.col(e);
  if (o.gait_phase) {
    const double phi =
        m.gait_clock.phase(double(s.steps[static_cast<std::size_t>(e)]) * m.dt, 0);
    f(3 * j + 6) = std::sin(2 * std::numbers::pi * phi);
    f(3 * j + 7) = std::cos(2 * std::numbers::pi * phi);
  }
  if (o.noise_level > 0) add_observation_noise(m, s, e, f);
}

/// Env e's privileged critic observation, column e of `out`: base velocity, the height scan
/// (legged_gym's clip(z_base − 0.5 − h, ±1 m) at a base-yaw-aligned grid, h = −pit_depth where
/// there is no surface), foot contacts. `heights` is the calling thread's scratch.
template <RobotSim Sim, Scalar S>
void write_privileged(const TaskModel& m, const TaskState& s, const Sim& sim, Index e,
                      MatX<S>& out, TaskWorkspace::Heights& heights) {
  const ObservationConfig& o = m.config.obs;
  const ConstMatRef<double> v = sim.base_lin_vel_base();
  const ConstMatRef<double> pos = sim.base_position();
  const ConstMatRef<double> force = sim.contact_forces();
  MatX<double>& scan = heights.scan_points;
  VecX<double>& ground = heights.scan;
  auto grid = [](double lo, double hi, int i, int n) {
    return n == 1 ? 0.5 * (lo + hi) : lo + (hi - lo) * double(i) / double(n - 1);
  };
  auto p = out.col(e);
  p.head(3) = (v.col(e) * o.lin_vel).template cast<S>();
  const double c = std::cos(s.yaw(0, e)), sn = std::sin(s.yaw(0, e));
  Index k = 0;
  for (int ix = 0; ix < o.height_nx; ++ix)
    for (int iy = 0; iy < o.height_ny; ++iy, ++k) {
      const double dx = grid(o.height_x_lo, o.height_x_hi, ix, o.height_nx);
      const double dy = grid(o.height_y_lo, o.height_y_hi, iy, o.height_ny);
      scan.col(k) << pos(0, e) + c * dx - sn * dy, pos(1, e) + sn * dx + c * dy;
    }
  m.world.heights_at(scan, ground.data());
  Index row = 3;
  for (k = 0; k < scan.cols(); ++k) {
    const double h = std::isfinite(ground[k]) ? ground[k] : -m.config.terrain.world.tile.pit_depth;
    p(row++) = S(std::clamp(pos(2, e) - 0.5 - h, -1.0, 1.0) * o.height);
  }
  for (int ft = 0; ft < 2; ++ft) {
    const bool contact = force.col(e).segment<3>(3 * m.feet[std::size_t(ft)]).norm() >
                         m.config.contact_threshold;
    p(row++) = S(contact ? 1 : 0);
  }
}

/// Every observation group but depth's rendering (`render_depth` first), for all envs on the
/// pool: frames, history (restarted for the envs reset this step), command, depth, AMP state,
/// privileged.
template <RobotSim Sim, Scalar S>
void assemble_observations(const TaskModel& m, TaskState& s, TaskWorkspace& ws, const Sim& sim,
                           core::ThreadPool& pool, Observations<S>& obs) {
  const ObservationConfig& o = m.config.obs;
  pool.parallel_for(m.num_envs, [&](Index begin, Index end, int thread) {
    TaskWorkspace::Heights& heights = ws.heights[static_cast<std::size_t>(thread)];
    for (Index e = begin; e < end; ++e) {
      write_proprio_frame(m, s, sim, e);
      obs.command.col(e) = s.command.col(e).cwiseProduct(o.command).template cast<S>();
      obs.depth.col(e) = s.depth.col(e).template cast<S>();
      record_amp_state(m, s, sim, e);
      obs.amp_state.col(e) = s.amp_now.col(e).template cast<S>();
      if (o.privileged) write_privileged(m, s, sim, e, obs.privileged, heights);
    }
    // the history and its casts per env range too: done serially after the loop, they took
    // ≈ 20 µs of this stage's 60–70 a step (N 64, two threads)
    const Index count = end - begin;
    s.history.push(s.frame, std::span<const std::uint8_t>(s.reset_flag), begin, end);
    obs.proprio.middleCols(begin, count) =
        s.history.data().middleCols(begin, count).template cast<S>();
    obs.proprio_frame.middleCols(begin, count) =
        s.history.frame(0).middleCols(begin, count).template cast<S>();
  });
}

/// The observations are functions of the checked read-backs and the terrain, yet can still be
/// non-finite: a finite double read-back beyond float's range is infinite in float observations.
/// Such a value would reach the policy, so it stops the run naming the group, the env and the row.
template <Scalar S>
void require_finite_observations(const Observations<S>& obs) {
  const std::pair<const char*, const MatX<S>*> groups[] = {
      {"proprio", &obs.proprio},       {"depth", &obs.depth},
      {"command", &obs.command},       {"privileged", &obs.privileged},
      {"amp_state", &obs.amp_state}};  // proprio_frame is proprio's newest frame
  for (const auto& [name, m] : groups) {
    if (m->allFinite()) continue;
    for (Index e = 0; e < m->cols(); ++e)
      for (Index r = 0; r < m->rows(); ++r)
        WMLOCO_REQUIRE(std::isfinite((*m)(r, e)), "LocomotionTask: the observation ", name,
                       " of env ", e, " is not finite (row ", r, ": ", (*m)(r, e),
                       "), though the simulator's read-backs were: a quantity derived from "
                       "them is not, or does not fit the observation's scalar type");
  }
}

}  // namespace wmloco::env
