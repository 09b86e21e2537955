#pragma once
// Step inputs for N envs with every member sized and zero (standing still, upright, no
// contact), so a test sets only what its term reads.
#include <wmloco/rewards/inputs.hpp>

namespace wmloco::test {

inline rewards::StepInputs<double> make_inputs(Index n, Index joints = 12, Index regions = 3,
                                               Index stones = 4) {
  rewards::StepInputs<double> in;
  const auto z = [n](Index rows) { return MatX<double>::Zero(rows, n); };
  in.base_lin_vel = z(3);
  in.base_ang_vel = z(3);
  in.projected_gravity = z(3);
  in.projected_gravity.row(2).setConstant(-1);
  in.torso_projected_gravity = in.projected_gravity;
  in.base_yaw = z(1);
  in.target_heading = z(1);
  in.command = z(3);
  in.joint_pos = z(joints);
  in.joint_vel = z(joints);
  in.joint_vel_prev = z(joints);
  in.joint_torque = z(joints);
  in.default_joint_pos = VecX<double>::Zero(joints);
  in.joint_pos_lower = VecX<double>::Constant(joints, -1);
  in.joint_pos_upper = VecX<double>::Constant(joints, 1);
  in.joint_vel_limit = VecX<double>::Constant(joints, 10);
  in.torque_limit = VecX<double>::Constant(joints, 100);
  in.action = z(joints);
  in.prev_action = z(joints);
  in.foot_contact = z(2);
  in.foot_force = z(2);
  in.foot_vel = z(6);
  in.foot_projected_gravity = z(6);
  in.foot_projected_gravity.row(2).setConstant(-1);
  in.foot_projected_gravity.row(5).setConstant(-1);
  in.foot_support_ratio = z(2);
  in.foot_pos = z(6);
  in.foot_pos.row(1).setConstant(0.1);
  in.foot_pos.row(4).setConstant(-0.1);
  in.boundary_points = z(1);
  in.riser_points = z(1);
  in.tread_ratio = z(2 * regions);
  in.tread_depth = MatX<double>::Constant(regions, n, 0.3);
  in.stone_ratio = z(2 * stones);
  in.stone_plateau_ratio = z(2 * stones);
  in.stone_lane = MatX<double>::Constant(stones, n, -1);
  in.pillar_contacts = z(1);
  in.undesired_contacts = z(1);
  in.terminated = z(1);
  in.timed_out = z(1);
  in.episode_time = z(1);
  in.dt = 0.02;
  return in;
}

/// One term's output for all envs of `in`.
template <class Term>
RowVecX<double> eval(Term& term, const rewards::StepInputs<double>& in) {
  RowVecX<double> out(in.command.cols());
  term.evaluate(in, out);
  return out;
}

}  // namespace wmloco::test
