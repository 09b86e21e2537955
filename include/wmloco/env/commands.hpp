#pragma once
/// \file Velocity commands: sampling (legged_gym's), resampling every `resampling_time`, and the
/// heading command's yaw rate. A command is (vx, vy, yaw rate) in the base frame, unscaled.

#include <algorithm>
#include <cmath>

#include <wmloco/core/eigen.hpp>
#include <wmloco/core/geometry.hpp>
#include <wmloco/core/rng.hpp>
#include <wmloco/env/config.hpp>
#include <wmloco/env/task_data.hpp>

namespace wmloco::env {

/// One sampled command: (vx, vy, yaw rate) and whether it is a standing (zero) command.
struct Command {
  Vec3<double> value = Vec3<double>::Zero();
  bool standing = false;
};

/// Draws a command: standing with probability `standing_share` (all zero), otherwise vx, vy and
/// yaw rate uniform in their ranges, with ‖(vx, vy)‖ < min_speed zeroed (legged_gym).
inline Command sample_command(const CommandConfig& c, core::Rng& rng) {
  Command out;
  const double u = rng.uniform<double>();
  const double vx = rng.uniform(c.vx_lo, c.vx_hi);
  const double vy = rng.uniform(c.vy_lo, c.vy_hi);
  const double yaw = rng.uniform(c.yaw_lo, c.yaw_hi);
  if (u < c.standing_share) {
    out.standing = true;
    return out;
  }
  out.value = {vx, vy, yaw};
  if (std::hypot(vx, vy) < c.min_speed) out.value.head<2>().setZero();
  return out;
}

/// The heading the heading command steers to: the goal line is x = const on every tile, so the
/// heading across it is +x.
constexpr double target_heading() { return 0.0; }

/// Env e's new command, from its own stream.
inline void draw_command(const TaskModel& m, TaskState& s, Index e) {
  const Command c = sample_command(m.config.command, s.rng(e));
  s.command.col(e) = c.value;
  s.standing[static_cast<std::size_t>(e)] = c.standing ? 1 : 0;
}

/// Envs [begin, end): a new command every `resample_steps`; with the heading command, the yaw
/// rate heading_gain·wrap(target − yaw), clamped to the yaw range (standing commands keep 0).
inline void update_commands(const TaskModel& m, TaskState& s, Index begin, Index end) {
  const CommandConfig& c = m.config.command;
  for (Index e = begin; e < end; ++e) {
    const auto ue = static_cast<std::size_t>(e);
    if (s.steps[ue] % m.resample_steps == 0) draw_command(m, s, e);
    if (c.heading_command && !s.standing[ue]) {
      const double err = core::wrap_angle(target_heading() - s.yaw(0, e));
      s.command(2, e) = std::clamp(c.heading_gain * err, c.yaw_lo, c.yaw_hi);
    }
  }
}

}  // namespace wmloco::env
