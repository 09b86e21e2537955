#pragma once
/// \file The locomotion task's configuration: observation scales, actions, commands,
/// terminations, domain randomisation, terrain and curriculum, rewards. Every default is the
/// paper's or unitree_rl_gym's G1 value (named on each field); `validate` checks every field
/// with `WMLOCO_REQUIRE` naming it; `evaluation_config` sets the paper's evaluation protocol.

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <string>
#include <utility>
#include <vector>

#include <wmloco/core/check.hpp>
#include <wmloco/sensors/depth_camera.hpp>
#include <wmloco/sensors/foot_points.hpp>
#include <wmloco/sensors/foot_zones.hpp>
#include <wmloco/terrain/curriculum.hpp>
#include <wmloco/terrain/levels.hpp>
#include <wmloco/terrain/world.hpp>

namespace wmloco::env {

/// The robot as the task sees it (the G1 12-DoF by default, joints in the sim's order: left hip
/// pitch, roll, yaw, knee, ankle pitch, roll, then the right leg).
struct RobotConfig {
  /// q₀ [rad] (unitree_rl_gym G1 `default_joint_angles`)
  std::vector<double> default_pose{-0.1, 0, 0, 0.3, -0.2, 0, -0.1, 0, 0, 0.3, -0.2, 0};
  /// hard lower position limits [rad] (g1_12dof.xml `range`)
  std::vector<double> pos_lower{-2.5307, -0.5236, -2.7576, -0.087267, -0.87267, -0.2618,
                                -2.5307, -2.9671, -2.7576, -0.087267, -0.87267, -0.2618};
  /// hard upper position limits [rad] (g1_12dof.xml `range`)
  std::vector<double> pos_upper{2.8798, 2.9671, 2.7576, 2.8798, 0.5236, 0.2618,
                                2.8798, 0.5236, 2.7576, 2.8798, 0.5236, 0.2618};
  /// velocity limits [rad/s] (G1 URDF `velocity`: hip pitch/yaw 32, hip roll/knee 20, ankle 37)
  std::vector<double> vel_limit{32, 20, 32, 20, 37, 37, 32, 20, 32, 20, 37, 37};
  /// torque limits [N·m] (g1_12dof.xml `actuatorfrcrange`)
  std::vector<double> torque_limit{88, 139, 88, 139, 50, 50, 88, 139, 88, 139, 50, 50};
  std::string pelvis = "pelvis";                  ///< base body name
  std::string left_foot = "left_ankle_roll_link";   ///< left foot body (sole frame)
  std::string right_foot = "right_ankle_roll_link"; ///< right foot body
  double mass = 35.0;              ///< total robot mass [kg] (G1 12-DoF ≈ 35 kg), for energy
  double spawn_height = 0.80;      ///< base height above the spawn surface [m] (unitree 0.8)
  /// reset joint positions q₀·U(lo, hi) per joint (legged_gym `reset_dofs`: 0.5–1.5); 1–1
  /// resets exactly to q₀, the default
  double init_pose_scale_lo = 1.0, init_pose_scale_hi = 1.0;
  /// torso frame in the pelvis frame [m]: the 12-DoF G1's torso is welded to the pelvis, so the
  /// camera mount (given on the torso) is applied to the pelvis pose shifted by this
  Vec3<double> torso_offset = Vec3<double>::Zero();
};

/// Observation scales (unitree_rl_gym `normalization.obs_scales`) and noise.
struct ObservationConfig {
  double ang_vel = 0.25;     ///< base angular velocity scale
  double dof_pos = 1.0;      ///< (q − q₀) scale
  double dof_vel = 0.05;     ///< q̇ scale
  double lin_vel = 2.0;      ///< base linear velocity scale (privileged observation)
  double height = 5.0;       ///< height-sample scale (privileged observation)
  /// command scales (vx, vy, yaw rate): unitree `commands_scale` = (lin_vel, lin_vel, ang_vel)
  Vec3<double> command = Vec3<double>(2.0, 2.0, 0.25);
  int history = 5;           ///< frames in the proprio history (the paper: 5)
  /// append (sin 2πφ, cos 2πφ) of the gait clock's left-leg phase φ to each proprio frame
  /// (unitree_rl_gym's G1 observation), so the clock-driven reward terms are observable
  bool gait_phase = false;
  bool privileged = true;    ///< build the critic's privileged observation
  /// privileged height samples: a grid of x offsets × y offsets around the base, base-yaw
  /// aligned (legged_gym `measured_points_x/y`, 17 × 11)
  double height_x_lo = -0.8, height_x_hi = 0.8, height_y_lo = -0.5, height_y_hi = 0.5;
  int height_nx = 17, height_ny = 11;
  /// noise (unitree_rl_gym `noise`): uniform ±level·scale per entry before scaling; 0 = off
  double noise_level = 1.0;
  double noise_dof_pos = 0.01, noise_dof_vel = 1.5, noise_ang_vel = 0.2, noise_gravity = 0.05;
};

/// Actions: q_target = q₀ + action_scale · clip(a, −clip, clip).
struct ActionConfig {
  double scale = 0.25;  ///< unitree_rl_gym `action_scale`
  double clip = 100.0;  ///< rsl_rl / unitree `clip_actions`
  double noise_std = 0; ///< actuator noise: Gaussian std added to the clipped action (training)
};

/// Velocity commands, sampled per episode and resampled on a period.
struct CommandConfig {
  double vx_lo = 0.0, vx_hi = 1.0;        ///< forward velocity range [m/s] (toward the goal)
  double vy_lo = -0.3, vy_hi = 0.3;       ///< lateral velocity range [m/s]
  double yaw_lo = -0.5, yaw_hi = 0.5;     ///< yaw-rate range [rad/s] when not heading-driven
  /// yaw rate = heading_gain · wrap(ψ_goal − ψ), clipped to [yaw_lo, yaw_hi] (IsaacLab
  /// `heading_command`, stiffness 0.5); ψ_goal points along +x, across the goal line
  bool heading_command = true;
  double heading_gain = 0.5;
  double standing_share = 0.1;      ///< share of zero-command (standing) episodes/resamples
  double resampling_time = 10.0;    ///< s between resamples (legged_gym 10 s)
  double min_speed = 0.1;           ///< a sampled ‖(vx, vy)‖ below this is zeroed (legged_gym)
};

/// When an episode ends.
struct TerminationConfig {
  double episode_length = 20.0;  ///< time limit [s] (training 20 s; evaluation 45 s)
  double max_tilt = 1.0;         ///< fall: angle between base z and world z above this [rad]
  double min_height = 0.3;       ///< fall: base height above the terrain under it below [m]
  double contact_force = 1.0;    ///< fall: pelvis contact force above this [N]
  bool goal_line = true;         ///< end the episode when the base crosses the tile's goal line
  bool stuck = false;            ///< end on no progress (moving commands only)
  double stuck_window = 5.0;     ///< s over which progress is measured
  double stuck_progress = 0.2;   ///< m of +x progress required per window
};

/// Domain randomisation and pushes (training; unitree_rl_gym `domain_rand`).
struct RandomizationConfig {
  bool friction = true;                          ///< per-episode Coulomb μ
  double friction_lo = 0.1, friction_hi = 1.25;  ///< μ range
  bool added_mass = true;                        ///< per-episode added base mass
  double mass_lo = -1.0, mass_hi = 3.0;          ///< kg
  bool push = true;                              ///< periodic pushes
  double push_interval = 5.0;                    ///< s between pushes
  double push_vel = 1.5;                         ///< max |Δv| per xy axis [m/s]
  /// a randomisation the sim does not declare in `SimCapabilities`: skipped with one warning
  /// on stderr at construction (false), or a construction error (true)
  bool strict = false;
};

/// Terrain and curriculum.
struct TerrainSetup {
  terrain::WorldConfig<double> world{};             ///< generator grid (training)
  terrain::CurriculumConfig<double> curriculum{};   ///< per-env levels (training)
  terrain::Split split = terrain::Split::train;     ///< train or held-out eval seeds
  std::uint64_t seed = 0;                           ///< terrain experiment seed
  bool grid = true;        ///< grid world with curriculum; false: one tile (evaluation)
  terrain::TerrainClass eval_class = terrain::TerrainClass::stairs;  ///< single-tile class
  terrain::Tier eval_tier = terrain::Tier::medium;                   ///< single-tile tier
  double friction = 1.0;   ///< terrain μ loaded into the sim (DR overrides it per env)
  double spawn_jitter = 0.5;   ///< spawn drawn within this of the tile's spawn [m] (flat patch)
  double spawn_yaw = 0.3;      ///< spawn yaw uniform in ±this [rad]
};

/// The task.
struct Config {
  Index num_envs = 1;            ///< N; must equal the sim's
  int threads = 1;               ///< task worker threads (sensors, rewards, observations)
  std::uint64_t seed = 1;        ///< root of the per-env Rng streams (`Rng::split(env)`)
  /// A shard of a larger batch (data-parallel ranks): this task's env e is env `first_env + e`
  /// of `total_envs` (0: `num_envs`), with that env's random stream and initial curriculum
  /// level, so K shards step exactly as the one batch they split.
  Index first_env = 0;
  Index total_envs = 0;
  bool evaluation = false;       ///< switches DR, pushes, noise and curriculum off
  RobotConfig robot{};
  ObservationConfig obs{};
  ActionConfig action{};
  CommandConfig command{};
  TerminationConfig termination{};
  RandomizationConfig randomization{};
  TerrainSetup terrain{};
  sensors::DepthCameraConfig<double> camera{};    ///< the paper's D435 defaults
  sensors::FootPointsConfig<double> foot_points{};
  sensors::ZoneQueryConfig<double> zones{};
  double contact_threshold = 1.0;  ///< foot / body contact when ‖F‖ above this [N]
  double pit_depth = 0.1;          ///< a foot point over terrain this far below 0 is in a pit [m]
  /// no depth camera: nothing is rendered and the depth observation is 0 × 0 (blind policies)
  bool blind = false;
  std::string schedule = "stairs";  ///< built-in reward schedule: stairs, stones or flat
  /// clip each step's reward total at zero before the termination term (legged_gym's
  /// only_positive_rewards); off in the paper's schedules
  bool only_positive_rewards = false;
  std::vector<std::string> reward_overrides;  ///< `rewards.<term>=<w|none>` lines
  bool profile = false;                       ///< accumulate per-stage wall time in `Stats`
};

/// Validates every field; throws `wmloco::Error` naming the first bad one.
inline void validate(const Config& c) {
  WMLOCO_REQUIRE(c.num_envs >= 1, "Config.num_envs must be >= 1, got ", c.num_envs);
  WMLOCO_REQUIRE(c.threads >= 1, "Config.threads must be >= 1, got ", c.threads);
  const auto nj = c.robot.default_pose.size();
  WMLOCO_REQUIRE(nj >= 1, "Config.robot.default_pose must not be empty");
  WMLOCO_REQUIRE(c.robot.pos_lower.size() == nj && c.robot.pos_upper.size() == nj &&
                     c.robot.vel_limit.size() == nj && c.robot.torque_limit.size() == nj,
                 "Config.robot limits need ", nj, " entries (default_pose), got pos_lower ",
                 c.robot.pos_lower.size(), ", pos_upper ", c.robot.pos_upper.size(),
                 ", vel_limit ", c.robot.vel_limit.size(), ", torque_limit ",
                 c.robot.torque_limit.size());
  for (std::size_t j = 0; j < nj; ++j) {
    WMLOCO_REQUIRE(c.robot.vel_limit[j] > 0, "Config.robot.vel_limit[", j, "] must be > 0, got ",
                   c.robot.vel_limit[j]);
    WMLOCO_REQUIRE(c.robot.torque_limit[j] > 0, "Config.robot.torque_limit[", j,
                   "] must be > 0, got ", c.robot.torque_limit[j]);
    WMLOCO_REQUIRE(c.robot.pos_lower[j] < c.robot.pos_upper[j], "Config.robot.pos_lower[", j,
                   "] must be < pos_upper, got ", c.robot.pos_lower[j], " >= ",
                   c.robot.pos_upper[j]);
  }
  WMLOCO_REQUIRE(c.robot.mass > 0, "Config.robot.mass must be > 0, got ", c.robot.mass);
  WMLOCO_REQUIRE(c.robot.spawn_height > 0, "Config.robot.spawn_height must be > 0, got ",
                 c.robot.spawn_height);
  WMLOCO_REQUIRE(c.robot.init_pose_scale_lo > 0 &&
                     c.robot.init_pose_scale_lo <= c.robot.init_pose_scale_hi,
                 "Config.robot.init_pose_scale_lo/hi must satisfy 0 < lo <= hi, got ",
                 c.robot.init_pose_scale_lo, ", ", c.robot.init_pose_scale_hi);
  WMLOCO_REQUIRE(c.obs.history >= 1, "Config.obs.history must be >= 1, got ", c.obs.history);
  WMLOCO_REQUIRE(c.obs.height_nx >= 1 && c.obs.height_ny >= 1,
                 "Config.obs.height_nx/height_ny must be >= 1, got ", c.obs.height_nx, " x ",
                 c.obs.height_ny);
  WMLOCO_REQUIRE(c.obs.noise_level >= 0, "Config.obs.noise_level must be >= 0, got ",
                 c.obs.noise_level);
  WMLOCO_REQUIRE(c.action.scale > 0, "Config.action.scale must be > 0, got ", c.action.scale);
  WMLOCO_REQUIRE(c.action.clip > 0, "Config.action.clip must be > 0, got ", c.action.clip);
  WMLOCO_REQUIRE(c.action.noise_std >= 0, "Config.action.noise_std must be >= 0, got ",
                 c.action.noise_std);
  const CommandConfig& k = c.command;
  WMLOCO_REQUIRE(k.vx_lo <= k.vx_hi, "Config.command.vx_lo must be <= vx_hi, got ", k.vx_lo,
                 " > ", k.vx_hi);
  WMLOCO_REQUIRE(k.vy_lo <= k.vy_hi, "Config.command.vy_lo must be <= vy_hi, got ", k.vy_lo,
                 " > ", k.vy_hi);
  WMLOCO_REQUIRE(k.yaw_lo <= k.yaw_hi, "Config.command.yaw_lo must be <= yaw_hi, got ",
                 k.yaw_lo, " > ", k.yaw_hi);
  WMLOCO_REQUIRE(k.standing_share >= 0 && k.standing_share <= 1,
                 "Config.command.standing_share must be in [0, 1], got ", k.standing_share);
  WMLOCO_REQUIRE(k.resampling_time > 0, "Config.command.resampling_time must be > 0, got ",
                 k.resampling_time);
  WMLOCO_REQUIRE(k.heading_gain >= 0, "Config.command.heading_gain must be >= 0, got ",
                 k.heading_gain);
  const TerminationConfig& t = c.termination;
  WMLOCO_REQUIRE(t.episode_length > 0, "Config.termination.episode_length must be > 0, got ",
                 t.episode_length);
  WMLOCO_REQUIRE(t.max_tilt > 0, "Config.termination.max_tilt must be > 0, got ", t.max_tilt);
  WMLOCO_REQUIRE(t.stuck_window > 0, "Config.termination.stuck_window must be > 0, got ",
                 t.stuck_window);
  const RandomizationConfig& r = c.randomization;
  WMLOCO_REQUIRE(r.friction_lo >= 0 && r.friction_lo <= r.friction_hi,
                 "Config.randomization.friction_lo/hi must satisfy 0 <= lo <= hi, got ",
                 r.friction_lo, ", ", r.friction_hi);
  WMLOCO_REQUIRE(r.mass_lo <= r.mass_hi, "Config.randomization.mass_lo must be <= mass_hi, got ",
                 r.mass_lo, " > ", r.mass_hi);
  WMLOCO_REQUIRE(r.push_interval > 0, "Config.randomization.push_interval must be > 0, got ",
                 r.push_interval);
  WMLOCO_REQUIRE(r.push_vel >= 0, "Config.randomization.push_vel must be >= 0, got ",
                 r.push_vel);
  WMLOCO_REQUIRE(c.terrain.friction >= 0, "Config.terrain.friction must be >= 0, got ",
                 c.terrain.friction);
  WMLOCO_REQUIRE(c.terrain.spawn_jitter >= 0, "Config.terrain.spawn_jitter must be >= 0, got ",
                 c.terrain.spawn_jitter);
  WMLOCO_REQUIRE(!c.terrain.grid ||
                     c.terrain.curriculum.num_levels == c.terrain.world.levels.num_rows,
                 "Config.terrain.curriculum.num_levels (", c.terrain.curriculum.num_levels,
                 ") must equal terrain.world.levels.num_rows (",
                 c.terrain.world.levels.num_rows, ")");
  WMLOCO_REQUIRE(c.first_env >= 0 && (c.total_envs == 0 ? c.first_env == 0
                                                        : c.first_env + c.num_envs <= c.total_envs),
                 "Config.first_env (", c.first_env, ") + num_envs (", c.num_envs,
                 ") must fit in total_envs (", c.total_envs, ")");
  WMLOCO_REQUIRE(c.contact_threshold >= 0, "Config.contact_threshold must be >= 0, got ",
                 c.contact_threshold);
  WMLOCO_REQUIRE(c.schedule == "stairs" || c.schedule == "stones" || c.schedule == "flat",
                 "Config.schedule must be 'stairs', 'stones' or 'flat', got '", c.schedule, "'");
}

/// The paper's evaluation protocol on one held-out tile of `cls` at `tier`: 45 s episodes, no
/// pushes, no DR, no observation or actuator noise, no curriculum, spawn without yaw jitter,
/// terrain from the eval split with experiment seed `seed`, the schedule matching the class.
/// The tiers are rows of the paper's grid, so the difficulty laws are the paper's whatever the
/// training grid used (`base`'s rows, riser law, …).
inline Config evaluation_config(terrain::Tier tier, terrain::TerrainClass cls, Config base = {},
                                std::uint64_t seed = 0) {
  base.terrain.world.levels = terrain::LevelConfig<double>{};
  base.terrain.curriculum.num_levels = base.terrain.world.levels.num_rows;
  base.terrain.curriculum.max_init_level =
      std::min(base.terrain.curriculum.max_init_level, base.terrain.curriculum.num_levels - 1);
  base.evaluation = true;
  base.termination.episode_length = 45.0;
  base.randomization.friction = false;
  base.randomization.added_mass = false;
  base.randomization.push = false;
  base.obs.noise_level = 0;
  base.action.noise_std = 0;
  base.terrain.grid = false;
  base.terrain.eval_class = cls;
  base.terrain.eval_tier = tier;
  base.terrain.split = terrain::Split::eval;
  base.terrain.seed = seed;
  base.terrain.spawn_yaw = 0;
  base.terrain.spawn_jitter = 0;
  base.schedule = cls == terrain::TerrainClass::stones ? "stones" : "stairs";
  return base;
}

/// The flat-ground protocol's env: `evaluation_config` on one flat tile with 20 s episodes and
/// legged_gym-style commands — forward 0.3–1.0 m/s, lateral ±0.3 m/s, yaw rate ±0.5 rad/s drawn
/// (not heading-driven), resampled every 10 s, never standing — and the flat schedule.
inline Config flat_evaluation_config(Config base, std::uint64_t seed = 0) {
  base = evaluation_config(terrain::Tier::easy, terrain::TerrainClass::flat, std::move(base),
                           seed);
  base.termination.episode_length = 20.0;
  base.termination.goal_line = false;
  base.schedule = "flat";
  CommandConfig& k = base.command;
  k.vx_lo = 0.3;
  k.vx_hi = 1.0;
  k.vy_lo = -0.3;
  k.vy_hi = 0.3;
  k.yaw_lo = -0.5;
  k.yaw_hi = 0.5;
  k.heading_command = false;
  k.standing_share = 0;
  k.resampling_time = 10.0;
  return base;
}

}  // namespace wmloco::env
