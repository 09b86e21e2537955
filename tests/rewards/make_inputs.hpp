#pragma once
// Step inputs for N envs as the library sizes them (standing still, upright, no contact), with
// the model constants filled, the feet 0.2 m apart, 0.3 m treads and untagged stones, so a test
// sets only what its term reads.
#include <wmloco/rewards/inputs.hpp>

namespace wmloco::test {

inline rewards::StepInputs<double> make_inputs(Index n, Index joints = 12, Index regions = 3,
                                               Index stones = 4) {
  auto in = rewards::make_step_inputs<double>(
      {.envs = n, .joints = joints, .actions = joints, .regions = regions, .stones = stones});
  in.default_joint_pos = VecX<double>::Zero(joints);
  in.joint_pos_lower = VecX<double>::Constant(joints, -1);
  in.joint_pos_upper = VecX<double>::Constant(joints, 1);
  in.joint_vel_limit = VecX<double>::Constant(joints, 10);
  in.torque_limit = VecX<double>::Constant(joints, 100);
  in.foot_pos.row(1).setConstant(0.1);
  in.foot_pos.row(4).setConstant(-0.1);
  in.tread_depth.setConstant(0.3);
  in.stone_lane.setConstant(-1);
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
