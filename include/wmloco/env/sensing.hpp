#pragma once
/// \file After the physics: the sim's read-backs checked, the quantities derived from them
/// (projected gravity, yaw, foot and torso poses, the AMP state), and the feet sensed against
/// the terrain (sole points in world, zone counts, support ratio, points above a pit).

#include <utility>

#include <wmloco/core/check.hpp>
#include <wmloco/core/eigen.hpp>
#include <wmloco/core/geometry.hpp>
#include <wmloco/env/concepts.hpp>
#include <wmloco/env/task_data.hpp>

namespace wmloco::env {

/// A `RobotSim` flags a blown-up env and keeps its last good read-back (`env::RobotSim`): a
/// non-finite read-back would poison the sensors, rewards and observations of its env, so it
/// stops the run naming the field and the env.
template <RobotSim Sim>
void require_finite_readbacks(const Sim& sim) {
  const std::pair<const char*, ConstMatRef<double>> fields[] = {
      {"base_position", sim.base_position()},   {"base_orientation", sim.base_orientation()},
      {"base_lin_vel_base", sim.base_lin_vel_base()},
      {"base_ang_vel_base", sim.base_ang_vel_base()},
      {"joint_pos", sim.joint_pos()},           {"joint_vel", sim.joint_vel()},
      {"joint_torque", sim.joint_torque()},     {"body_positions", sim.body_positions()},
      {"contact_forces", sim.contact_forces()}};
  for (const auto& [name, m] : fields) {
    if (m.allFinite()) continue;
    for (Index e = 0; e < m.cols(); ++e)
      WMLOCO_REQUIRE(m.col(e).allFinite(), "LocomotionTask::step: the simulator's read-back ",
                     name, " of env ", e, " is not finite; a RobotSim flags a blown-up env "
                     "(blown_up()) and keeps its last good read-back");
  }
}

/// Envs [begin, end): projected gravity and yaw of the base, the torso (camera mount) pose, foot
/// positions and orientations (state) and poses (workspace).
template <RobotSim Sim>
void derive_readbacks(const TaskModel& m, TaskState& s, TaskWorkspace& ws, const Sim& sim,
                      Index begin, Index end) {
  const ConstMatRef<double> quat = sim.base_orientation();
  const ConstMatRef<double> pos = sim.base_position();
  const ConstMatRef<double> bp = sim.body_positions();
  const ConstMatRef<double> bq = sim.body_orientations();
  for (Index e = begin; e < end; ++e) {
    const Quat<double> q =
        Quat<double>(quat(0, e), quat(1, e), quat(2, e), quat(3, e)).normalized();
    s.gravity.col(e) = core::projected_gravity(q);
    s.yaw(0, e) = core::yaw_of(q);
    ws.torso_pose[static_cast<std::size_t>(e)] = {pos.col(e) + q * m.config.robot.torso_offset,
                                                  q};
    for (int f = 0; f < 2; ++f) {
      const Index b = m.feet[static_cast<std::size_t>(f)];
      const Quat<double> fq = Quat<double>(bq(4 * b, e), bq(4 * b + 1, e), bq(4 * b + 2, e),
                                           bq(4 * b + 3, e)).normalized();
      s.foot_pos.col(e).segment<3>(3 * f) = bp.col(e).segment<3>(3 * b);
      s.foot_quat.col(e).segment<4>(4 * f) << fq.w(), fq.x(), fq.y(), fq.z();
      ws.foot_pose[static_cast<std::size_t>(2 * e + f)] = {bp.col(e).segment<3>(3 * b), fq};
    }
  }
}

/// Env e's AMP state into `amp_now`: q, base-frame v, base-frame ω, q̇ (2J + 6).
template <RobotSim Sim>
void record_amp_state(const TaskModel& m, TaskState& s, const Sim& sim, Index e) {
  auto out = s.amp_now.col(e);
  out.head(m.joints) = sim.joint_pos().col(e);
  out.segment(m.joints, 3) = sim.base_lin_vel_base().col(e);
  out.segment(m.joints + 3, 3) = sim.base_ang_vel_base().col(e);
  out.tail(m.joints) = sim.joint_vel().col(e);
}

/// Envs [begin, end) on pool thread `thread`: each foot's sole points in world, their zone
/// counts, the support ratio (points within the contact band of the surface under them) and
/// the points above a pit (surface below −pit_depth).
inline void sense_feet(const TaskModel& m, TaskWorkspace& ws, Index begin, Index end,
                       int thread) {
  const Index p = m.foot_grid.points_per_foot();
  const auto mask = ws.zones.mask(thread);
  VecX<double>& ground = ws.heights[static_cast<std::size_t>(thread)].sole;
  const double lo = m.config.zones.contact_lo, hi = m.config.zones.contact_hi;
  for (Index e = begin; e < end; ++e)
    for (int f = 0; f < 2; ++f) {
      const Index foot = 2 * e + f;
      auto points = ws.points.middleCols(foot * p, p);
      m.foot_grid.to_world(ws.foot_pose[static_cast<std::size_t>(foot)], points);
      m.zone_index.count_foot(points, ws.counts[static_cast<std::size_t>(foot)], mask);
      m.world.heights_at(points, ground.data());
      int supported = 0, pit = 0;
      for (Index i = 0; i < p; ++i) {
        const double h = ground[i];
        const double dz = points(2, i) - h;
        supported += dz >= lo && dz <= hi;
        pit += h < -m.config.pit_depth;
      }
      ws.support(f, e) = double(supported) / double(p);
      ws.pit_points(f, e) = pit;
    }
}

}  // namespace wmloco::env
