#pragma once
/// \file The read-back half of `env::RobotSim` as one base class: the matrices every binding
/// fills after a reset or step, with the concept's accessors (shapes and units in
/// env/concepts.hpp). A binding inherits it, sizes it once and writes an env's columns.

#include <cstdint>
#include <span>
#include <vector>

#include <wmloco/core/eigen.hpp>

namespace wmloco::env {

class SimReadback {
 public:
  const MatX<double>& base_position() const { return base_pos_; }
  const MatX<double>& base_orientation() const { return base_quat_; }
  const MatX<double>& base_lin_vel_world() const { return lin_world_; }
  const MatX<double>& base_ang_vel_world() const { return ang_world_; }
  const MatX<double>& base_lin_vel_base() const { return lin_base_; }
  const MatX<double>& base_ang_vel_base() const { return ang_base_; }
  const MatX<double>& joint_pos() const { return joint_pos_; }
  const MatX<double>& joint_vel() const { return joint_vel_; }
  const MatX<double>& joint_torque() const { return joint_torque_; }
  const MatX<double>& body_positions() const { return body_pos_; }
  const MatX<double>& body_orientations() const { return body_quat_; }
  const MatX<double>& contact_forces() const { return contact_; }
  const VecX<double>& time() const { return time_; }
  std::span<const std::uint8_t> blown_up() const { return blown_; }

 protected:
  /// Every read-back zero (and no env blown up) for `envs` envs, `joints` joints and `bodies`
  /// bodies.
  void resize_readback(Index envs, Index joints, Index bodies) {
    base_pos_ = MatX<double>::Zero(3, envs);
    base_quat_ = MatX<double>::Zero(4, envs);
    lin_world_ = ang_world_ = lin_base_ = ang_base_ = MatX<double>::Zero(3, envs);
    joint_pos_ = joint_vel_ = joint_torque_ = MatX<double>::Zero(joints, envs);
    body_pos_ = MatX<double>::Zero(3 * bodies, envs);
    body_quat_ = MatX<double>::Zero(4 * bodies, envs);
    contact_ = MatX<double>::Zero(3 * bodies, envs);
    time_ = VecX<double>::Zero(envs);
    blown_.assign(static_cast<std::size_t>(envs), 0);
  }

  /// The read-backs as named state fields (core/state_file.hpp), for a binding's
  /// `state_fields`: a blown-up env keeps its last good read-back, which its state cannot give.
  template <class Archive>
  void readback_fields(Archive& a) {
    a.field("sim/blown", blown_);
    a.field("sim/base_pos", base_pos_);
    a.field("sim/base_quat", base_quat_);
    a.field("sim/lin_world", lin_world_);
    a.field("sim/ang_world", ang_world_);
    a.field("sim/lin_base", lin_base_);
    a.field("sim/ang_base", ang_base_);
    a.field("sim/joint_pos", joint_pos_);
    a.field("sim/joint_vel", joint_vel_);
    a.field("sim/joint_torque", joint_torque_);
    a.field("sim/body_pos", body_pos_);
    a.field("sim/body_quat", body_quat_);
    a.field("sim/contact", contact_);
    a.field("sim/time", time_);
  }

  MatX<double> base_pos_, base_quat_, lin_world_, ang_world_, lin_base_, ang_base_;
  MatX<double> joint_pos_, joint_vel_, joint_torque_, body_pos_, body_quat_, contact_;
  VecX<double> time_;
  std::vector<std::uint8_t> blown_;
};

}  // namespace wmloco::env
