#pragma once
/// \file Rewards: the `rewards::StepInputs` of each env filled from the read-backs, the sensed
/// feet and the terminations, then the reward manager over all envs. A term that comes out
/// non-finite in an env counts 0 and ends that env's episode as a blow-up (the run goes on).

#include <cmath>
#include <iostream>

#include <wmloco/core/eigen.hpp>
#include <wmloco/core/geometry.hpp>
#include <wmloco/env/commands.hpp>
#include <wmloco/env/concepts.hpp>
#include <wmloco/env/interface.hpp>
#include <wmloco/env/task_data.hpp>
#include <wmloco/rewards/inputs.hpp>
#include <wmloco/sensors/foot_zones.hpp>

namespace wmloco::env {

/// Envs [begin, end): every per-env column of `ws.inputs` (base, command, feet, foot zones on
/// the env's tile, contacts, termination flags). The joint and action matrices are copied for
/// all envs at once by `compute_rewards`.
template <RobotSim Sim>
void fill_reward_inputs(const TaskModel& m, const TaskState& s, TaskWorkspace& ws,
                        const Sim& sim, Index begin, Index end) {
  rewards::StepInputs<double>& in = ws.inputs;
  const ConstMatRef<double> base_pos = sim.base_position();
  const ConstMatRef<double> force = sim.contact_forces();
  const double thr = m.config.contact_threshold;
  const Index pp = m.foot_grid.points_per_foot();
  const double p = double(pp);
  const auto& zones = m.world.zones();
  for (Index e = begin; e < end; ++e) {
    const auto ue = static_cast<std::size_t>(e);
    in.projected_gravity.col(e) = s.gravity.col(e);
    in.torso_projected_gravity.col(e) = s.gravity.col(e);
    in.base_yaw(0, e) = s.yaw(0, e);
    in.target_heading(0, e) = target_heading();
    in.command.col(e) = s.command.col(e);
    in.base_height(0, e) = base_pos(2, e) - m.surface_at(base_pos(0, e), base_pos(1, e));
    int boundary = 0, riser = 0;
    in.tread_ratio.col(e).setZero();
    in.stone_ratio.col(e).setZero();
    in.stone_plateau_ratio.col(e).setZero();
    const auto& t = env_tile(m, s, e);
    const int tile_index = s.tile[ue];
    const int tr0 = m.tread_offset[static_cast<std::size_t>(tile_index)];
    const int st0 = m.stone_offset[static_cast<std::size_t>(tile_index)];
    for (Index k = 0; k < m.max_treads; ++k)
      in.tread_depth(k, e) =
          k < Index(t.zones.treads.size()) ? t.zones.treads[std::size_t(k)].depth : 0.0;
    for (Index k = 0; k < m.max_stones; ++k)
      in.stone_lane(k, e) =
          k < Index(t.zones.stones.size()) ? t.zones.stones[std::size_t(k)].lane : -2.0;
    for (int f = 0; f < 2; ++f) {
      const Index b = m.feet[static_cast<std::size_t>(f)];
      const double fn = force.col(e).segment<3>(3 * b).norm();
      in.foot_contact(f, e) = fn > thr ? 1.0 : 0.0;
      in.foot_force(f, e) = fn;
      in.foot_pos.col(e).segment<3>(3 * f) = s.foot_pos.col(e).segment<3>(3 * f);
      in.foot_height(f, e) = s.foot_pos(3 * f + 2, e) -
                             m.surface_at(s.foot_pos(3 * f, e), s.foot_pos(3 * f + 1, e));
      in.foot_vel.col(e).segment<3>(3 * f) =
          (s.foot_pos.col(e).segment<3>(3 * f) - ws.foot_pos_prev.col(e).segment<3>(3 * f)) /
          m.dt;
      const Vec4<double> fq = s.foot_quat.col(e).segment<4>(4 * f);
      in.foot_projected_gravity.col(e).segment<3>(3 * f) =
          core::projected_gravity(Quat<double>(fq[0], fq[1], fq[2], fq[3]));
      in.foot_support_ratio(f, e) = ws.support(f, e);
      const auto& c = ws.counts[2 * ue + static_cast<std::size_t>(f)];
      boundary += c.boundary;
      riser += c.riser;
      const int k = c.best_tread - tr0;
      if (c.best_tread >= 0 && k >= 0 && k < Index(t.zones.treads.size()))
        in.tread_ratio(2 * k + f, e) = double(c.best_tread_points) / p;
      const int st = c.best_stone - st0;
      if (c.best_stone >= 0 && st >= 0 && st < Index(t.zones.stones.size())) {
        in.stone_ratio(2 * st + f, e) = double(c.best_stone_points) / p;
        const auto& stone = zones.stones[static_cast<std::size_t>(c.best_stone)];
        in.stone_plateau_ratio(2 * st + f, e) = sensors::sole_contact_ratio(
            m.config.zones, ws.points.middleCols((2 * e + f) * pp, pp), stone.plateau,
            stone.top_z);
      }
    }
    in.boundary_points(0, e) = boundary;
    in.riser_points(0, e) = riser;
    int undesired = 0, pillar = 0;
    const bool stones = t.terrain_class == terrain::TerrainClass::stones;
    for (Index b = 0; b < m.bodies; ++b) {
      if (b == m.feet[0] || b == m.feet[1]) continue;
      const Vec3<double> fb = force.col(e).segment<3>(3 * b);
      if (fb.norm() <= thr) continue;
      ++undesired;
      // a stone's side pushes sideways: horizontal force dominating on a stones tile
      if (stones && fb.head<2>().norm() > std::abs(fb.z())) ++pillar;
    }
    for (int f = 0; f < 2 && stones; ++f) {
      const Vec3<double> ff = force.col(e).segment<3>(3 * m.feet[static_cast<std::size_t>(f)]);
      if (ff.norm() > thr && ff.head<2>().norm() > std::abs(ff.z())) ++pillar;
    }
    in.undesired_contacts(0, e) = undesired;
    in.pillar_contacts(0, e) = pillar;
    const Termination r = ws.reason[ue];
    in.terminated(0, e) = r != Termination::none ? 1.0 : 0.0;
    in.timed_out(0, e) =
        r == Termination::time_out || r == Termination::goal_reached ? 1.0 : 0.0;
    in.episode_time(0, e) = double(s.steps[ue]) * m.dt;
  }
}

/// The joint and action inputs of all envs, then the reward manager: `info.reward` [1 × N]. An
/// env with a non-finite term is logged and marked `blow_up` in `ws.reason`, so it is reset.
template <RobotSim Sim, Scalar S>
void compute_rewards(TaskState& s, TaskWorkspace& ws, const Sim& sim, StepInfo<S>& info) {
  rewards::StepInputs<double>& in = ws.inputs;
  in.joint_pos = sim.joint_pos();
  in.joint_vel = sim.joint_vel();
  in.joint_vel_prev = ws.joint_vel_prev;
  in.joint_torque = sim.joint_torque();
  in.base_lin_vel = sim.base_lin_vel_base();
  in.base_ang_vel = sim.base_ang_vel_base();
  in.action = s.action;
  in.prev_action = s.prev_action;
  s.rewards.compute(in, ws.reward);
  // a poisoned env is reset, never the run: its bad term counted 0, its episode ends here
  for (const auto& f : s.rewards.faults()) {
    std::cerr << "wmloco: env " << f.env << ", step " << s.steps[static_cast<std::size_t>(f.env)]
              << " of its episode: reward term '" << f.term << "' is " << f.value
              << "; counted as 0, the env ends as blow_up and is reset\n";
    ws.reason[static_cast<std::size_t>(f.env)] = Termination::blow_up;
  }
  info.reward = ws.reward.template cast<S>();
}

}  // namespace wmloco::env
