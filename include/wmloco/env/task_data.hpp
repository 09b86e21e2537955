#pragma once
/// \file The locomotion task's data, split the way `sim::Model` / `sim::Data` are:
/// - `TaskModel`: what is fixed once the task is built — the configuration in force, sizes,
///   body indices, step counts, the camera, the foot grid, the world and its zone index, the
///   reward schedule;
/// - `TaskState`: what one step hands to the next — exactly the task's part of a checkpoint
///   (`TaskState::state_fields`), so a resumed task continues bit-exactly;
/// - `TaskWorkspace`: per-step scratch, sized once, recomputed every step (never saved).
/// The stages (`commands.hpp`, `actions.hpp`, `sensing.hpp`, `episodes.hpp`,
/// `reward_inputs.hpp`, `measure.hpp`, `observation.hpp`) are free functions over these three;
/// `task.hpp` orchestrates them.
///
/// Every per-env quantity is one column (or one entry) per env, double precision.

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>
#include <iostream>
#include <string>
#include <vector>

#include <wmloco/core/check.hpp>
#include <wmloco/core/eigen.hpp>
#include <wmloco/core/geometry.hpp>
#include <wmloco/core/rng.hpp>
#include <wmloco/env/concepts.hpp>
#include <wmloco/env/config.hpp>
#include <wmloco/env/interface.hpp>
#include <wmloco/rewards/inputs.hpp>
#include <wmloco/rewards/manager.hpp>
#include <wmloco/rewards/schedule.hpp>
#include <wmloco/sensors/depth_camera.hpp>
#include <wmloco/sensors/foot_points.hpp>
#include <wmloco/sensors/foot_zones.hpp>
#include <wmloco/sensors/history.hpp>
#include <wmloco/terrain/curriculum.hpp>
#include <wmloco/terrain/world.hpp>

namespace wmloco::env {

/// The configuration a task runs with: `config` validated, and for evaluation with domain
/// randomisation, pushes and noise switched off.
inline Config config_in_force(Config config) {
  validate(config);
  if (config.evaluation) {
    config.randomization.friction = config.randomization.added_mass = false;
    config.randomization.push = false;
    config.obs.noise_level = 0;
    config.action.noise_std = 0;
  }
  return config;
}

/// Rows of one proprio frame: q − q₀, q̇, ω, gravity, last action (3J + 6), + 2 with the gait
/// phase.
inline Index proprio_frame_size(const ObservationConfig& o, Index joints) {
  return 3 * joints + 6 + (o.gait_phase ? 2 : 0);
}

/// Rows of the privileged observation: base velocity (3), height scan (nx·ny), foot contacts (2).
inline Index privileged_size(const ObservationConfig& o) {
  return 3 + Index(o.height_nx) * o.height_ny + 2;
}

/// Rows of an AMP state: q, base-frame v, base-frame ω, q̇ (2J + 6).
inline Index amp_state_size(Index joints) { return 2 * joints + 6; }

/// What is fixed after construction (see the file comment).
struct TaskModel {
  using World = terrain::World<double>;

  Config config;  ///< in force (`config_in_force`)
  Index num_envs = 0, joints = 0, bodies = 0;
  Index pelvis = 0;
  std::array<Index, 2> feet{};  ///< left, right foot bodies
  double dt = 0.02;             ///< control period: physics dt × decimation [s]
  /// control steps of the time limit, command resampling, push interval and stuck window
  long max_steps = 0, resample_steps = 0, push_steps = 0, stuck_steps = 0;
  /// the randomisations wanted and supported by the sim (`SimCapabilities`)
  bool randomize_friction = false, randomize_mass = false, push = false;
  VecX<double> default_pose;                 ///< q₀ [J]
  rewards::GaitClock<double> gait_clock{};   ///< the phase terms' clock (phase observation)
  sensors::DepthCamera<double> camera;
  sensors::FootPoints<double> foot_grid;
  World world;
  sensors::ZoneIndex<double> zone_index;
  std::vector<int> tread_offset, stone_offset;  ///< per tile, into `world.zones()`
  Index max_treads = 0, max_stones = 0;         ///< most treads / stones on one tile
  rewards::Schedule schedule;                   ///< with `Config::reward_overrides` applied

  /// Checks `config` against `sim` (envs, joints, bodies, capabilities) and builds the world.
  template <RobotSim Sim>
  TaskModel(const Config& cfg, const Sim& sim)
      : config(config_in_force(cfg)), camera(config.camera), foot_grid(config.foot_points),
        world(build_world(config.terrain)), zone_index(config.zones, world.zones()) {
    num_envs = config.num_envs;
    WMLOCO_REQUIRE(sim.num_envs() == num_envs, "LocomotionTask: Config.num_envs = ", num_envs,
                   " but the sim has ", sim.num_envs(), " envs");
    joints = static_cast<Index>(config.robot.default_pose.size());
    WMLOCO_REQUIRE(sim.num_joints() == joints, "LocomotionTask: Config.robot.default_pose has ",
                   joints, " joints but the sim has ", sim.num_joints());
    dt = sim.physics_dt() * sim.decimation();
    WMLOCO_REQUIRE(dt > 0, "LocomotionTask: control dt must be > 0, got ", dt);
    pelvis = require_body(sim, config.robot.pelvis, "pelvis");
    feet[0] = require_body(sim, config.robot.left_foot, "left_foot");
    feet[1] = require_body(sim, config.robot.right_foot, "right_foot");
    bodies = static_cast<Index>(sim.body_names().size());
    decide_randomization(Sim::capabilities);
    index_tile_zones();
    schedule = rewards::builtin_schedule(config.schedule);
    for (const auto& line : config.reward_overrides) rewards::apply_override(schedule, line);
    auto steps_of = [&](double seconds) { return std::max<long>(1, std::lround(seconds / dt)); };
    max_steps = steps_of(config.termination.episode_length);
    resample_steps = steps_of(config.command.resampling_time);
    push_steps = steps_of(config.randomization.push_interval);
    stuck_steps = steps_of(config.termination.stuck_window);
    default_pose = Eigen::Map<const VecX<double>>(config.robot.default_pose.data(), joints);
  }

  /// Terrain height at (x, y); a pit's floor where there is no surface.
  double surface_at(double x, double y) const {
    const double h = world.height_at(x, y);
    return std::isfinite(h) ? h : -config.terrain.world.tile.pit_depth;
  }

 private:
  static World build_world(const TerrainSetup& t) {
    if (t.grid) return terrain::make_grid_world(t.world, t.split, t.seed);
    return terrain::make_single_tile_world(
        terrain::make_tier_tile(t.world, t.eval_class, t.eval_tier, t.split, t.seed),
        t.world.cell_size);
  }

  template <RobotSim Sim>
  static Index require_body(const Sim& sim, const std::string& name, const char* field) {
    const Index b = body_index(sim, name);
    WMLOCO_REQUIRE(b >= 0, "Config.robot.", field, ": body '", name, "' is not in the sim");
    return b;
  }

  void decide_randomization(const SimCapabilities& caps) {
    const auto& r = config.randomization;
    auto decide = [&](bool wanted, bool supported, const char* what) {
      if (!wanted || supported) return wanted;
      WMLOCO_REQUIRE(!r.strict, "Config.randomization.", what,
                     " is on but the sim does not support it (randomization.strict)");
      std::cerr << "wmloco::env: the sim does not support randomization." << what
                << "; skipped\n";
      return false;
    };
    randomize_friction = decide(r.friction, caps.friction, "friction");
    randomize_mass = decide(r.added_mass, caps.added_base_mass, "added_mass");
    push = decide(r.push, caps.push, "push");
  }

  void index_tile_zones() {
    int tr = 0, st = 0;
    for (const auto& tile : world.tiles()) {
      tread_offset.push_back(tr);
      stone_offset.push_back(st);
      tr += static_cast<int>(tile.zones.treads.size());
      st += static_cast<int>(tile.zones.stones.size());
      max_treads = std::max<Index>(max_treads, Index(tile.zones.treads.size()));
      max_stones = std::max<Index>(max_stones, Index(tile.zones.stones.size()));
    }
  }
};

/// What one step hands to the next: exactly the task's part of a checkpoint (`state_fields`;
/// the sim's state and the pending observations are saved beside it by the task).
struct TaskState {
  std::vector<core::Rng> rngs;  ///< env e's stream `Rng(seed).split(first_env + e)`
  terrain::CurriculumState curriculum;
  std::vector<int> tile;                  ///< index into `world.tiles()` per env
  std::vector<long> steps;                ///< control steps since the env's reset
  std::vector<std::uint8_t> standing;     ///< the current command is a standing command
  std::vector<std::uint8_t> reset_flag;   ///< reset at the last step (history restarts)
  std::vector<double> friction, added_mass;  ///< drawn at the last reset (NaN: not randomised)
  std::vector<double> stuck_x;            ///< base x at the start of the stuck window [m]
  std::vector<double> score_xy, score_yaw;   ///< curriculum scores, Σ exp(·)·Δt so far
  long pushes = 0;                        ///< pushes applied (all envs)
  MatX<double> command;      ///< [3 × N] (vx, vy, yaw rate), base frame, unscaled
  MatX<double> action;       ///< [J × N] the clipped (and noised) action in force
  MatX<double> prev_action;  ///< [J × N] the action of the step before
  MatX<double> gravity;      ///< [3 × N] projected gravity of the base
  MatX<double> yaw;          ///< [1 × N] base yaw [rad]
  MatX<double> foot_pos;     ///< [6 × N] left, right foot positions (world) [m]
  MatX<double> foot_quat;    ///< [8 × N] left, right foot orientations (w, x, y, z)
  MatX<double> amp_now;      ///< [(2J + 6) × N] the AMP state after the last step
  MatX<double> frame;        ///< [frame × N] the last proprio frame (scaled, noised)
  MatX<double> depth;        ///< [pixels × N] the last depth images (0 rows when blind)
  sensors::FrameHistory<double> history;  ///< the proprio history
  rewards::RewardManager<double> rewards; ///< its per-term state and episode sums are state

  explicit TaskState(const TaskModel& m)
      : history(proprio_frame_size(m.config.obs, m.joints), m.config.obs.history, m.num_envs),
        rewards(reward_manager_config(m.config), m.schedule, m.num_envs) {
    const Index n = m.num_envs, j = m.joints;
    const auto un = static_cast<std::size_t>(n);
    rngs.reserve(un);
    const core::Rng root(m.config.seed);
    const Index first = m.config.first_env;
    const Index total = m.config.total_envs > 0 ? m.config.total_envs : n;
    for (Index e = 0; e < n; ++e)
      rngs.push_back(root.split(static_cast<std::uint64_t>(first + e)));
    core::Rng curriculum_rng = root.split(static_cast<std::uint64_t>(total));
    if (m.config.terrain.grid) {
      // the whole batch's initial levels, of which this shard keeps its own
      terrain::CurriculumState all = terrain::init_curriculum(
          m.config.terrain.curriculum, static_cast<int>(total), m.world.cols(), curriculum_rng);
      curriculum.level.assign(all.level.begin() + first, all.level.begin() + first + n);
      curriculum.column.assign(all.column.begin() + first, all.column.begin() + first + n);
    } else {
      curriculum.level.assign(un, 0);
      curriculum.column.assign(un, 0);
    }
    tile.assign(un, 0);
    steps.assign(un, 0);
    standing.assign(un, 0);
    reset_flag.assign(un, 0);
    friction.assign(un, std::nan(""));
    added_mass.assign(un, std::nan(""));
    stuck_x.assign(un, 0);
    score_xy.assign(un, 0);
    score_yaw.assign(un, 0);
    command = MatX<double>::Zero(3, n);
    action = MatX<double>::Zero(j, n);
    prev_action = action;
    gravity = MatX<double>::Zero(3, n);
    yaw = MatX<double>::Zero(1, n);
    foot_pos = MatX<double>::Zero(6, n);
    foot_quat = MatX<double>::Zero(8, n);
    amp_now = MatX<double>::Zero(amp_state_size(j), n);
    frame = MatX<double>::Zero(proprio_frame_size(m.config.obs, j), n);
    depth = MatX<double>::Zero(m.config.blind ? 0 : m.camera.crop_pixels(), n);
  }

  core::Rng& rng(Index e) { return rngs[static_cast<std::size_t>(e)]; }

  /// Saves or loads every field, in the order of the checkpoint file.
  template <class Archive>
  void state_fields(Archive& a) {
    static_assert(core::StateValue<core::Rng>);
    a.field("task/rngs", rngs);
    a.field("task/curriculum_level", curriculum.level);
    a.field("task/curriculum_column", curriculum.column);
    a.field("task/tile", tile);
    a.field("task/steps", steps);
    a.field("task/standing", standing);
    a.field("task/reset_flag", reset_flag);
    a.field("task/friction", friction);
    a.field("task/added_mass", added_mass);
    a.field("task/stuck_x", stuck_x);
    a.field("task/score_xy", score_xy);
    a.field("task/score_yaw", score_yaw);
    a.field("task/pushes", pushes);
    a.field("task/command", command);
    a.field("task/action", action);
    a.field("task/prev_action", prev_action);
    a.field("task/gravity", gravity);
    a.field("task/yaw", yaw);
    a.field("task/foot_pos", foot_pos);
    a.field("task/foot_quat", foot_quat);
    a.field("task/amp_now", amp_now);
    a.field("task/frame", frame);
    a.field("task/depth", depth);
    history.state_fields(a);
    rewards.state_fields(a);
  }

 private:
  static rewards::ManagerConfig reward_manager_config(const Config& c) {
    rewards::ManagerConfig mc;
    mc.only_positive = c.only_positive_rewards;
    mc.quarantine = true;  // a non-finite term ends its env as a blow-up (compute_rewards)
    return mc;
  }
};

/// The tile env `e` is on (its curriculum cell, or the evaluation's one tile).
inline const terrain::Tile<double>& env_tile(const TaskModel& m, const TaskState& s, Index e) {
  return m.world.tiles()[static_cast<std::size_t>(s.tile[static_cast<std::size_t>(e)])];
}

/// Per-step scratch, sized once from the model (no allocation in a step), never saved.
struct TaskWorkspace {
  // the previous step's values, taken at the start of a step (`remember_previous_step`)
  MatX<double> base_vel_prev;   ///< [3 × N] world-frame base velocity
  MatX<double> joint_vel_prev;  ///< [J × N]
  MatX<double> foot_pos_prev;   ///< [6 × N]
  MatX<double> amp_prev;        ///< [(2J + 6) × N]
  MatX<double> targets;         ///< [J × N] joint targets q₀ + scale·a
  // derived read-backs of this step
  std::vector<core::Pose<double>> foot_pose;   ///< 2 per env (left, right)
  std::vector<core::Pose<double>> torso_pose;  ///< the camera's mount
  // foot sensing
  MatX<double> points;  ///< [3 × 2NP] sole points of every foot (world)
  std::vector<sensors::FootZoneCounts> counts;  ///< 2 per env
  sensors::ZoneWorkspace zones;
  MatX<double> support;     ///< [2 × N] sole points within the contact band of the surface
  MatX<double> pit_points;  ///< [2 × N] sole points above a pit
  /// per pool thread: terrain heights under one foot's sole points, and the privileged height
  /// scan's points and heights
  struct Heights {
    VecX<double> sole;
    MatX<double> scan_points;
    VecX<double> scan;
  };
  std::vector<Heights> heights;
  // rewards and episodes
  std::vector<Termination> reason;   ///< this step's termination per env
  rewards::StepInputs<double> inputs;
  RowVecX<double> reward;            ///< [1 × N]
  std::vector<Index> ended;          ///< envs whose episode ended this step
  rewards::EnvMask ended_mask;
  MatX<double> reset_pose, reset_joints;  ///< [7 × N], [J × N]: the first k columns used

  TaskWorkspace(const TaskModel& m, int threads)
      : zones(m.foot_grid.points_per_foot(), threads) {
    const Index n = m.num_envs, j = m.joints;
    const auto un = static_cast<std::size_t>(n);
    base_vel_prev = MatX<double>::Zero(3, n);
    joint_vel_prev = MatX<double>::Zero(j, n);
    foot_pos_prev = MatX<double>::Zero(6, n);
    amp_prev = MatX<double>::Zero(amp_state_size(j), n);
    targets = MatX<double>::Zero(j, n);
    foot_pose.resize(2 * un);
    torso_pose.resize(un);
    const Index p = m.foot_grid.points_per_foot();
    points = MatX<double>::Zero(3, 2 * n * p);
    counts.resize(2 * un);
    support = MatX<double>::Zero(2, n);
    pit_points = MatX<double>::Zero(2, n);
    const Index scan = Index(m.config.obs.height_nx) * m.config.obs.height_ny;
    heights.assign(static_cast<std::size_t>(threads),
                   {VecX<double>(p), MatX<double>(2, scan), VecX<double>(scan)});
    reason.assign(un, Termination::none);
    size_inputs(m);
    reward = RowVecX<double>::Zero(n);
    ended.reserve(un);
    ended_mask = rewards::EnvMask::Constant(n, false);
    reset_pose = MatX<double>::Zero(7, n);
    reset_joints = MatX<double>::Zero(j, n);
  }

 private:
  void size_inputs(const TaskModel& m) {
    rewards::StepInputs<double>& in = inputs;
    const Index j = m.joints;
    auto z = [&](Index rows) { return MatX<double>::Zero(rows, m.num_envs); };
    in.base_lin_vel = z(3);
    in.base_ang_vel = z(3);
    in.projected_gravity = z(3);
    in.torso_projected_gravity = z(3);
    in.base_yaw = z(1);
    in.target_heading = z(1);
    in.command = z(3);
    in.joint_pos = z(j);
    in.joint_vel = z(j);
    in.joint_vel_prev = z(j);
    in.joint_torque = z(j);
    auto vec = [&](const std::vector<double>& v) {
      return VecX<double>(Eigen::Map<const VecX<double>>(v.data(), j));
    };
    const RobotConfig& r = m.config.robot;
    in.default_joint_pos = vec(r.default_pose);
    in.joint_pos_lower = vec(r.pos_lower);
    in.joint_pos_upper = vec(r.pos_upper);
    in.joint_vel_limit = vec(r.vel_limit);
    in.torque_limit = vec(r.torque_limit);
    in.action = z(j);
    in.prev_action = z(j);
    in.foot_contact = z(2);
    in.foot_force = z(2);
    in.foot_vel = z(6);
    in.foot_projected_gravity = z(6);
    in.foot_support_ratio = z(2);
    in.foot_pos = z(6);
    in.foot_height = z(2);
    in.base_height = z(1);
    in.boundary_points = z(1);
    in.riser_points = z(1);
    in.tread_ratio = z(2 * m.max_treads);
    in.tread_depth = z(m.max_treads);
    in.stone_ratio = z(2 * m.max_stones);
    in.stone_plateau_ratio = z(2 * m.max_stones);
    in.stone_lane = z(m.max_stones);
    in.pillar_contacts = z(1);
    in.undesired_contacts = z(1);
    in.terminated = z(1);
    in.timed_out = z(1);
    in.episode_time = z(1);
    in.dt = m.dt;
  }
};

}  // namespace wmloco::env
