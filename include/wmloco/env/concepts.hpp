#pragma once
/// \file `env::RobotSim`: what any simulator binding provides to the locomotion task, batched
/// over N envs. Matrices are Eigen column-major with one env per column; units are SI (m, rad,
/// s, N, N·m); the world frame is x forward, y left, z up; quaternions are (w, x, y, z) and
/// rotate body-frame vectors into the world.
///
/// A binding owns its robot (the task does not see joints beyond their order and names), runs
/// PD at the physics rate for `decimation()` substeps per `step`, and flags an env whose state
/// blew up (NaN / Inf / runaway velocity) instead of letting it poison the others. Includes
/// core only, so both the reference stepper and user bindings can implement it.

#include <concepts>
#include <cstdint>
#include <span>
#include <string>
#include <string_view>

#include <wmloco/core/eigen.hpp>
#include <wmloco/core/geometry.hpp>
#include <wmloco/core/state_file.hpp>

namespace wmloco::env {

/// The domain randomisations a binding supports. A member that is false may throw when used.
struct SimCapabilities {
  bool friction = false;         ///< `set_friction(env, μ)`
  bool added_base_mass = false;  ///< `set_added_base_mass(env, kg)`
  bool push = false;             ///< `push(env, Δv)`
};

/// A batched robot simulator. With N = `num_envs()`, J = `num_joints()`, B = body count
/// (`body_names().size()`):
///
/// configuration and setup
/// - `T::capabilities`: `SimCapabilities`, static.
/// - `num_envs()`, `num_joints()`: N and J.
/// - `physics_dt()` [s] and `decimation()`: one `step` advances decimation × physics_dt.
/// - `joint_names()`: J names, the order of every joint row below.
/// - `body_names()`: B names, the order of every body block below; contains at least the
///   pelvis and both feet (ankle-roll links for the G1).
/// - `load_terrain(boxes, μ)`: replaces the world with solid axis-aligned boxes (world frame)
///   and a Coulomb friction coefficient.
/// - `reset(envs, base_pose, joint_pos)`: for the k-th listed env, base pose column k of a
///   7 × K matrix (x, y, z, qw, qx, qy, qz) and joint positions column k of a J × K matrix;
///   velocities zero, time 0, blow-up flag cleared.
/// - `step(targets)`: J × N joint position targets [rad]; PD with torque limits at the physics
///   rate. NaN / Inf targets throw `wmloco::Error` before any env moves.
/// - `set_friction(env, μ)`, `set_added_base_mass(env, kg)`, `push(env, Δv)` (world linear
///   velocity change of the base [m/s]), as declared in `capabilities`.
///
/// read-back (valid after `reset` or `step`)
/// - `base_position()` 3 × N [m]; `base_orientation()` 4 × N (w, x, y, z).
/// - `base_lin_vel_world()`, `base_ang_vel_world()`, `base_lin_vel_base()`,
///   `base_ang_vel_base()`: 3 × N [m/s], [rad/s], of the base origin, world or base frame.
/// - `joint_pos()`, `joint_vel()`, `joint_torque()` (applied, after limits): J × N.
/// - `body_positions()` 3B × N [m]; `body_orientations()` 4B × N; `contact_forces()` 3B × N:
///   terrain force on each body, world frame [N], averaged over the substeps of the last step.
/// - `time()`: N [s] since each env's reset.
/// - `blown_up()`: N flags (1 = the env's state is unusable until it is reset).
template <class T>
concept RobotSim = requires(T& sim, const T& csim, std::span<const core::Aabb<double>> boxes,
                            double value, std::span<const Index> envs,
                            const MatX<double>& matrix, Index env, const Vec3<double>& dv) {
  { T::capabilities } -> std::convertible_to<SimCapabilities>;
  { csim.num_envs() } -> std::convertible_to<Index>;
  { csim.num_joints() } -> std::convertible_to<Index>;
  { csim.physics_dt() } -> std::convertible_to<double>;
  { csim.decimation() } -> std::convertible_to<int>;
  { csim.joint_names() } -> std::convertible_to<std::span<const std::string>>;
  { csim.body_names() } -> std::convertible_to<std::span<const std::string>>;
  sim.load_terrain(boxes, value);
  sim.reset(envs, matrix, matrix);
  sim.step(matrix);
  sim.set_friction(env, value);
  sim.set_added_base_mass(env, value);
  sim.push(env, dv);
  { csim.base_position() } -> std::convertible_to<ConstMatRef<double>>;
  { csim.base_orientation() } -> std::convertible_to<ConstMatRef<double>>;
  { csim.base_lin_vel_world() } -> std::convertible_to<ConstMatRef<double>>;
  { csim.base_ang_vel_world() } -> std::convertible_to<ConstMatRef<double>>;
  { csim.base_lin_vel_base() } -> std::convertible_to<ConstMatRef<double>>;
  { csim.base_ang_vel_base() } -> std::convertible_to<ConstMatRef<double>>;
  { csim.joint_pos() } -> std::convertible_to<ConstMatRef<double>>;
  { csim.joint_vel() } -> std::convertible_to<ConstMatRef<double>>;
  { csim.joint_torque() } -> std::convertible_to<ConstMatRef<double>>;
  { csim.body_positions() } -> std::convertible_to<ConstMatRef<double>>;
  { csim.body_orientations() } -> std::convertible_to<ConstMatRef<double>>;
  { csim.contact_forces() } -> std::convertible_to<ConstMatRef<double>>;
  { csim.time() } -> std::convertible_to<ConstVecRef<double>>;
  { csim.blown_up() } -> std::convertible_to<std::span<const std::uint8_t>>;
};

/// A sim that lists its complete mutable state (`state_fields`, see core/state_file.hpp), so
/// a task over it can be checkpointed and resumed exactly.
template <class T>
concept ArchivableSim = RobotSim<T> && requires(T& sim, core::StateWriter& archive) {
  sim.state_fields(archive);
};

/// The row block index of body `name` in a sim's body read-backs, or −1.
template <RobotSim T>
Index body_index(const T& sim, std::string_view name) {
  const auto names = std::span<const std::string>(sim.body_names());
  for (std::size_t i = 0; i < names.size(); ++i)
    if (names[i] == name) return static_cast<Index>(i);
  return -1;
}

/// The world pose of body block `b` of env `e` from a sim's read-backs.
template <RobotSim T>
core::Pose<double> body_pose(const T& sim, Index e, Index b) {
  const auto q = sim.body_orientations().col(e).segment(4 * b, 4);
  return {sim.body_positions().col(e).segment(3 * b, 3),
          Quat<double>(q[0], q[1], q[2], q[3]).normalized()};
}

}  // namespace wmloco::env
