#pragma once
/// \file Episodes: pushes (domain randomisation during an episode), terminations, the end of an
/// episode (its logs and curriculum update) and resets (tile, spawn, pose, friction and mass
/// randomisation, command, counters).
///
/// Curriculum score (what `terrain::update_curriculum` reads): for each episode,
///   r_xy_exp  = Σ_t exp(−‖c_xy − v_xy‖² / 0.25)·Δt / T_max,
///   r_yaw_exp = Σ_t exp(−(c_yaw − ω_z)² / 0.25)·Δt / T_max,
/// base-frame velocities, T_max the episode time limit (IsaacLab's `terrain_levels_vel` input),
/// so an episode that ends early scores low — except one that reaches its goal line, which is
/// scored over its own duration T instead of T_max (IsaacLab's tiles have no goal line; ours end
/// the episode there). The sums accumulate in `measure_step` (measure.hpp), independent of the
/// reward schedule.

#include <algorithm>
#include <cmath>
#include <span>
#include <vector>

#include <wmloco/core/eigen.hpp>
#include <wmloco/core/geometry.hpp>
#include <wmloco/core/rng.hpp>
#include <wmloco/env/commands.hpp>
#include <wmloco/env/concepts.hpp>
#include <wmloco/env/interface.hpp>
#include <wmloco/env/sensing.hpp>
#include <wmloco/env/task_data.hpp>
#include <wmloco/terrain/curriculum.hpp>
#include <wmloco/terrain/flat_patch.hpp>

namespace wmloco::env {

/// Every `push_steps` of an env's episode, a base velocity change U(±push_vel) in x and y.
template <RobotSim Sim>
void push_robots(const TaskModel& m, TaskState& s, Sim& sim) {
  if (!m.push) return;
  for (Index e = 0; e < m.num_envs; ++e) {
    const long k = s.steps[static_cast<std::size_t>(e)] + 1;
    if (k % m.push_steps != 0) continue;
    const double v = m.config.randomization.push_vel;
    Vec3<double> dv(s.rng(e).uniform(-v, v), s.rng(e).uniform(-v, v), 0.0);
    sim.push(e, dv);
    ++s.pushes;
  }
}

/// One control step more of every env's episode.
inline void advance_episode_clocks(TaskState& s) {
  for (auto& k : s.steps) ++k;
}

/// Envs [begin, end): why each episode ends this step, in priority order — blow-up, fall (tilt,
/// height above the ground, pelvis contact), goal line, stuck (too little progress over the
/// stuck window, unless standing), time limit — or `none`.
template <RobotSim Sim>
void decide_terminations(const TaskModel& m, TaskState& s, TaskWorkspace& ws, const Sim& sim,
                         Index begin, Index end) {
  const ConstMatRef<double> pos = sim.base_position();
  const ConstMatRef<double> force = sim.contact_forces();
  const auto blown = sim.blown_up();
  const TerminationConfig& t = m.config.termination;
  for (Index e = begin; e < end; ++e) {
    const auto ue = static_cast<std::size_t>(e);
    Termination r = Termination::none;
    const double tilt = std::acos(std::clamp(-s.gravity(2, e), -1.0, 1.0));
    const double ground = m.world.height_at(pos(0, e), pos(1, e));
    const bool low = pos(2, e) - ground < t.min_height || pos(2, e) < -t.min_height;
    const bool hit = force.col(e).segment<3>(3 * m.pelvis).norm() > t.contact_force;
    if (blown[ue]) {
      r = Termination::blow_up;
    } else if (tilt > t.max_tilt || low || hit) {
      r = Termination::fall;
    } else if (t.goal_line && env_tile(m, s, e).goal.crossed(pos(0, e))) {
      r = Termination::goal_reached;
    } else if (t.stuck && s.steps[ue] % m.stuck_steps == 0) {
      if (!s.standing[ue] && pos(0, e) - s.stuck_x[ue] < t.stuck_progress)
        r = Termination::stuck;
      s.stuck_x[ue] = pos(0, e);
    }
    if (r == Termination::none && s.steps[ue] >= m.max_steps) r = Termination::time_out;
    ws.reason[ue] = r;
  }
}

/// A flat patch near the tile's spawn point, on the start platform; the tile's own spawn point
/// when none is found in a few draws.
inline Vec3<double> spawn_point(const TaskModel& m, const terrain::Tile<double>& t,
                                core::Rng& r) {
  const double jit = m.config.terrain.spawn_jitter;
  if (jit <= 0) return t.spawn;
  const double margin = m.config.terrain.world.tile.spawn_margin;
  const core::Rect<double> region{
      Vec2<double>(t.origin.x() + margin, t.origin.y() + margin),
      Vec2<double>(std::max(t.origin.x() + margin, t.obstacle.lo.x() - margin),
                   t.origin.y() + t.size.y() - margin)};
  for (int a = 0; a < 16; ++a) {
    const double x = t.spawn.x() + r.uniform(-jit, jit);
    const double y = t.spawn.y() + r.uniform(-jit, jit);
    if (!region.contains(x, y)) continue;
    double h = 0;
    if (terrain::is_flat_patch(m.config.terrain.world.tile.spawn_patch, m.world, x, y, &h))
      return {x, y, h};
  }
  return t.spawn;
}

/// Starts a new episode in each listed env: its curriculum tile, a spawn point and yaw, the
/// joint pose (q₀, scaled when `init_pose_scale` is set), friction and added mass, a command
/// and zeroed counters, scores and actions; then the sim's reset and the derived read-backs.
template <RobotSim Sim>
void reset_envs(const TaskModel& m, TaskState& s, TaskWorkspace& ws, Sim& sim,
                const std::vector<Index>& envs) {
  const Config& c = m.config;
  const auto k = static_cast<Index>(envs.size());
  // views into buffers sized for N: no allocation when envs end
  auto pose = ws.reset_pose.leftCols(k);
  auto joints = ws.reset_joints.leftCols(k);
  for (Index i = 0; i < k; ++i) {
    const Index e = envs[static_cast<std::size_t>(i)];
    const auto ue = static_cast<std::size_t>(e);
    core::Rng& r = s.rng(e);
    s.tile[ue] = c.terrain.grid
                     ? s.curriculum.level[ue] * m.world.cols() + s.curriculum.column[ue]
                     : 0;
    const Vec3<double> spawn = spawn_point(m, env_tile(m, s, e), r);
    const double yaw =
        c.terrain.spawn_yaw > 0 ? r.uniform(-c.terrain.spawn_yaw, c.terrain.spawn_yaw) : 0.0;
    const Quat<double> q = core::quat_from_rpy(0.0, 0.0, yaw);
    pose.col(i) << spawn.x(), spawn.y(), spawn.z() + c.robot.spawn_height, q.w(), q.x(), q.y(),
        q.z();
    joints.col(i) = m.default_pose;
    const double lo = c.robot.init_pose_scale_lo, hi = c.robot.init_pose_scale_hi;
    if (lo != 1.0 || hi != 1.0) {
      for (Index j = 0; j < m.joints; ++j) {
        const double qj = m.default_pose[j] * r.uniform(lo, hi);
        joints(j, i) = std::clamp(qj, c.robot.pos_lower[std::size_t(j)],
                                  c.robot.pos_upper[std::size_t(j)]);
      }
    }
    const auto& dr = c.randomization;
    if (m.randomize_friction) {
      s.friction[ue] = r.uniform(dr.friction_lo, dr.friction_hi);
      sim.set_friction(e, s.friction[ue]);
    }
    if (m.randomize_mass) {
      s.added_mass[ue] = r.uniform(dr.mass_lo, dr.mass_hi);
      sim.set_added_base_mass(e, s.added_mass[ue]);
    }
    draw_command(m, s, e);
    s.steps[ue] = 0;
    s.score_xy[ue] = s.score_yaw[ue] = 0;
    s.stuck_x[ue] = pose(0, i);
    s.action.col(e).setZero();
    s.prev_action.col(e).setZero();
  }
  sim.reset(std::span<const Index>(envs), ConstMatRef<double>(pose),
            ConstMatRef<double>(joints));
  for (const Index e : envs) derive_readbacks(m, s, ws, sim, e, e + 1);
}

/// The end of this step's episodes: each ended env's termination kind, reward term sums and
/// curriculum scores into `info`, its curriculum level updated (training on the grid), its
/// reward sums cleared and the env reset; `terrain_level` of every env.
template <RobotSim Sim, Scalar S>
void finish_episodes(const TaskModel& m, TaskState& s, TaskWorkspace& ws, Sim& sim,
                     StepInfo<S>& info) {
  const auto& sums = s.rewards.episode_sums();
  ws.ended.clear();
  ws.ended_mask.setConstant(false);
  std::fill(s.reset_flag.begin(), s.reset_flag.end(), std::uint8_t(0));
  const double t_max = double(m.max_steps) * m.dt;
  for (Index e = 0; e < m.num_envs; ++e) {
    const auto ue = static_cast<std::size_t>(e);
    const Termination r = ws.reason[ue];
    info.reason[ue] = r;
    if (r == Termination::none) continue;
    // reaching the goal is a success, not a death: its future value is bootstrapped like a
    // time-out's, so the agent is not taught to stop short of the line
    const bool cut = r == Termination::time_out || r == Termination::goal_reached;
    info.truncated[ue] = cut ? 1 : 0;
    info.terminated[ue] = cut ? 0 : 1;
    info.episode_term_sums.col(e) = sums.col(e).template cast<S>();
    // a tile ends at its goal line, so a crossing is scored over its own duration: over T_max
    // a fast crossing would score below the demotion threshold and walking would move envs down
    const double horizon =
        r == Termination::goal_reached ? double(std::max(s.steps[ue], 1L)) * m.dt : t_max;
    const double xy = s.score_xy[ue] / horizon, yaw = s.score_yaw[ue] / horizon;
    info.episode_xy_tracking(e) = S(xy);
    info.episode_yaw_tracking(e) = S(yaw);
    if (m.config.terrain.grid && !m.config.evaluation) {
      const int id = static_cast<int>(e);
      terrain::update_curriculum(m.config.terrain.curriculum, s.curriculum,
                                 std::span<const int>(&id, 1), std::span<const double>(&xy, 1),
                                 std::span<const double>(&yaw, 1), s.rng(e));
    }
    ws.ended.push_back(e);
    ws.ended_mask[e] = true;
    s.reset_flag[ue] = 1;
  }
  for (Index e = 0; e < m.num_envs; ++e)
    info.terrain_level(e) = S(s.curriculum.level[static_cast<std::size_t>(e)]);
  if (ws.ended.empty()) return;
  s.rewards.reset(ws.ended_mask);
  reset_envs(m, s, ws, sim, ws.ended);
}

}  // namespace wmloco::env
