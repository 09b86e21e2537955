#pragma once
/// \file `env::LocomotionTask<Sim>`: the WM-LOCO locomotion task over any `env::RobotSim`,
/// batched over N envs (one env per column), satisfying `env::Env`.
///
/// One `step` (50 Hz): clip the actions, targets q₀ + 0.25·a, pushes, `Sim::step` (decimation
/// physics substeps), read-backs, foot volume points against the terrain zones, command update,
/// terminations, rewards (`rewards::RewardManager` on a filled `rewards::StepInputs`), episode
/// logs, curriculum and resets of the ended envs, then observations of every env (the reset
/// envs' first observation, rsl_rl's convention).
///
/// Internals are double (the sims' type); observations and the step result are `S`.
/// Determinism: every random draw of env e comes from its own stream `Rng(seed).split(e)`, and
/// every batched stage writes per-env columns only, so results do not depend on `threads`.
///
/// Curriculum score (what `terrain::update_curriculum` reads): for each episode,
///   r_xy_exp  = Σ_t exp(−‖c_xy − v_xy‖² / 0.25)·Δt / T_max,
///   r_yaw_exp = Σ_t exp(−(c_yaw − ω_z)² / 0.25)·Δt / T_max,
/// base-frame velocities, T_max the episode time limit (IsaacLab's `terrain_levels_vel` input),
/// so an episode that ends early scores low — except one that reaches its goal line, which is
/// scored over its own duration T instead of T_max (IsaacLab's tiles have no goal line; ours end
/// the episode there). Computed by the task itself, independent of the reward schedule.

#include <algorithm>
#include <array>
#include <chrono>
#include <cmath>
#include <cstdint>
#include <iostream>
#include <numbers>
#include <span>
#include <string>
#include <vector>

#include <wmloco/core/check.hpp>
#include <wmloco/core/eigen.hpp>
#include <wmloco/core/geometry.hpp>
#include <wmloco/core/rng.hpp>
#include <wmloco/core/state_file.hpp>
#include <wmloco/core/thread_pool.hpp>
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
#include <wmloco/terrain/flat_patch.hpp>
#include <wmloco/terrain/world.hpp>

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

/// Wall time per stage, summed over steps (filled when `Config::profile`).
struct Stats {
  double physics = 0;       ///< actions, pushes and `Sim::step` [s]
  double sensing = 0;       ///< read-backs, foot points, zones, support, commands,
                            ///< terminations, reward inputs and gait metrics (one pass) [s]
  double rewards = 0;       ///< reward manager [s]
  double resets = 0;        ///< episode logs, curriculum, resets [s]
  double depth = 0;         ///< depth rendering [s]
  double observations = 0;  ///< proprio, privileged, AMP assembly [s]
  long steps = 0;           ///< steps accumulated
};

/// The locomotion task over a simulator binding. The task keeps a reference to `sim`, loads
/// the terrain into it and owns its episodes; the caller keeps `sim` alive.
template <RobotSim Sim, Scalar S = float>
class LocomotionTask {
 public:
  using Scalar = S;
  using World = terrain::World<double>;

  LocomotionTask(const Config& config, Sim& sim)
      : cfg_(config), sim_(sim), pool_(core::ThreadPool::shared(config.threads)),
        camera_(config.camera), foot_grid_(config.foot_points) {
    validate(cfg_);
    if (cfg_.evaluation) {
      cfg_.randomization.friction = cfg_.randomization.added_mass = false;
      cfg_.randomization.push = false;
      cfg_.obs.noise_level = 0;
      cfg_.action.noise_std = 0;
    }
    n_ = cfg_.num_envs;
    WMLOCO_REQUIRE(sim.num_envs() == n_, "LocomotionTask: Config.num_envs = ", n_,
                   " but the sim has ", sim.num_envs(), " envs");
    j_ = static_cast<Index>(cfg_.robot.default_pose.size());
    WMLOCO_REQUIRE(sim.num_joints() == j_, "LocomotionTask: Config.robot.default_pose has ", j_,
                   " joints but the sim has ", sim.num_joints());
    dt_ = sim.physics_dt() * sim.decimation();
    WMLOCO_REQUIRE(dt_ > 0, "LocomotionTask: control dt must be > 0, got ", dt_);
    pelvis_ = require_body(cfg_.robot.pelvis, "pelvis");
    feet_[0] = require_body(cfg_.robot.left_foot, "left_foot");
    feet_[1] = require_body(cfg_.robot.right_foot, "right_foot");
    bodies_ = static_cast<Index>(sim.body_names().size());
    check_capabilities();
    build_world();
    build_rewards();
    allocate();
    rngs_.reserve(static_cast<std::size_t>(n_));
    const core::Rng root(cfg_.seed);
    for (Index e = 0; e < n_; ++e) rngs_.push_back(root.split(static_cast<std::uint64_t>(e)));
    core::Rng curriculum_rng = root.split(static_cast<std::uint64_t>(n_));
    if (cfg_.terrain.grid) {
      curriculum_ = terrain::init_curriculum(cfg_.terrain.curriculum, static_cast<int>(n_),
                                             world_.cols(), curriculum_rng);
    } else {
      curriculum_.level.assign(static_cast<std::size_t>(n_), 0);
      curriculum_.column.assign(static_cast<std::size_t>(n_), 0);
    }
  }

  Index num_envs() const { return n_; }
  /// Sizes of every observation group (see `ObservationSpec`).
  ObservationSpec spec() const {
    ObservationSpec s;
    s.proprio_frame = frame_size();
    s.history = cfg_.obs.history;
    s.proprio = s.proprio_frame * s.history;
    s.depth_height = cfg_.blind ? 0 : cfg_.camera.crop_height;
    s.depth_width = cfg_.blind ? 0 : cfg_.camera.crop_width;
    s.depth = s.depth_height * s.depth_width;
    s.command = 3;
    s.privileged = cfg_.obs.privileged ? privileged_size() : 0;
    s.amp_state = 2 * j_ + 6;
    s.action = j_;
    s.control_dt = dt_;
    s.robot_mass = cfg_.robot.mass;
    return s;
  }
  /// The configuration in force (evaluation has switched DR and noise off).
  const Config& config() const { return cfg_; }
  const World& world() const { return world_; }
  const Stats& stats() const { return stats_; }
  /// Row names of `StepInfo::episode_term_sums`.
  const std::vector<std::string>& term_names() const { return term_names_; }
  /// [3 × N] the current commands (base frame, unscaled).
  const MatX<double>& commands() const { return command_; }
  /// Whether env e's current command is a standing command.
  bool standing(Index e) const { return standing_[static_cast<std::size_t>(e)] != 0; }
  /// Curriculum level (grid row) of env e.
  int level(Index e) const { return curriculum_.level[static_cast<std::size_t>(e)]; }
  /// Index into `world().tiles()` of env e's tile.
  int tile_of(Index e) const { return tile_[static_cast<std::size_t>(e)]; }
  /// Control steps since env e's reset.
  long episode_steps(Index e) const { return steps_[static_cast<std::size_t>(e)]; }
  /// The friction and added mass drawn for env e at its last reset (NaN when not randomised).
  double friction_of(Index e) const { return friction_[static_cast<std::size_t>(e)]; }
  double added_mass_of(Index e) const { return added_mass_[static_cast<std::size_t>(e)]; }
  /// Pushes applied so far (all envs).
  long pushes() const { return pushes_; }
  /// The reward inputs of the last step (for logging and tests).
  const rewards::StepInputs<double>& reward_inputs() const { return in_; }
  /// Per-env control steps until the time limit.
  long max_episode_steps() const { return max_steps_; }

  /// Writes the whole state of the task and its sim, with `obs` (the observations the agent
  /// consumes next), to `dir`/env_state.bin atomically. Needs a sim that lists its state.
  void save_state(const std::string& dir, const Observations<S>& obs)
    requires ArchivableSim<Sim>
  {
    core::StateWriter w;
    state_fields(w, obs);
    w.save(dir + "/env_state.bin");
  }
  /// Restores what `save_state` wrote, into a task built with the same configuration, and the
  /// observations into `obs`; the next `step` continues bit-exactly. A file of another
  /// configuration is refused naming the first field that differs (the task is then unusable).
  void load_state(const std::string& dir, Observations<S>& obs)
    requires ArchivableSim<Sim>
  {
    core::StateReader r(dir + "/env_state.bin");
    obs = Observations<S>::zeros(spec(), n_);
    state_fields(r, obs);
    r.finish();
  }

  /// Resets every env and writes their first observations.
  void reset_all(Observations<S>& obs) {
    std::vector<Index> all(static_cast<std::size_t>(n_));
    for (Index e = 0; e < n_; ++e) all[static_cast<std::size_t>(e)] = e;
    std::fill(reset_flag_.begin(), reset_flag_.end(), std::uint8_t(1));
    reset_envs(all);
    observe(obs);
  }

  /// Advances every env one control step (see the file comment).
  /// \param actions [action × N] policy outputs (finite)
  void step(const MatX<S>& actions, Observations<S>& obs, StepInfo<S>& info) {
    WMLOCO_REQUIRE(actions.rows() == j_ && actions.cols() == n_, "LocomotionTask::step: actions "
                   "must be ", j_, " x ", n_, ", got ", actions.rows(), " x ", actions.cols());
    if (!actions.allFinite()) require_finite_actions(actions);
    prepare(info);
    auto t0 = now();
    apply_actions(actions);
    require_finite_readbacks();
    t0 = lap(t0, stats_.physics);
    pool_->parallel_for(n_, [&](Index b, Index e, int thread) {
      sense(b, e, thread);
      measure(info, b, e);
    });
    t0 = lap(t0, stats_.sensing);
    compute_rewards(info);
    t0 = lap(t0, stats_.rewards);
    finish_episodes(info);
    lap(t0, stats_.resets);
    observe(obs);
    ++stats_.steps;
  }

 private:
  // a non-finite action comes from the policy (its weights or inputs are poisoned): stop, saying
  // where, before it reaches the simulator
  void require_finite_actions(const MatX<S>& actions) const {
    for (Index e = 0; e < n_; ++e)
      for (Index j = 0; j < j_; ++j)
        WMLOCO_REQUIRE(std::isfinite(actions(j, e)), "LocomotionTask::step: the action of env ",
                       e, " for joint ", j, " (", sim_.joint_names()[std::size_t(j)], ") is ",
                       actions(j, e), ": the policy's output is not finite");
  }

  // a RobotSim flags a blown-up env and keeps its last good read-back (env::RobotSim): a
  // non-finite read-back would poison the sensors, rewards and observations of its env
  void require_finite_readbacks() const {
    const std::pair<const char*, ConstMatRef<double>> fields[] = {
        {"base_position", sim_.base_position()},   {"base_orientation", sim_.base_orientation()},
        {"base_lin_vel_base", sim_.base_lin_vel_base()},
        {"base_ang_vel_base", sim_.base_ang_vel_base()},
        {"joint_pos", sim_.joint_pos()},           {"joint_vel", sim_.joint_vel()},
        {"joint_torque", sim_.joint_torque()},     {"body_positions", sim_.body_positions()},
        {"contact_forces", sim_.contact_forces()}};
    for (const auto& [name, m] : fields) {
      if (m.allFinite()) continue;
      for (Index e = 0; e < m.cols(); ++e)
        WMLOCO_REQUIRE(m.col(e).allFinite(), "LocomotionTask::step: the simulator's read-back ",
                       name, " of env ", e, " is not finite; a RobotSim flags a blown-up env "
                       "(blown_up()) and keeps its last good read-back");
    }
  }

  using Clock = std::chrono::steady_clock;

  Config cfg_;
  Sim& sim_;
  std::shared_ptr<core::ThreadPool> pool_;  // shared with the other users of this thread count
  sensors::DepthCamera<double> camera_;
  sensors::FootPoints<double> foot_grid_;
  World world_;
  std::vector<sensors::ZoneIndex<double>> zone_index_;  // 0 or 1 entries (no default ctor)
  std::vector<int> tread_offset_, stone_offset_;        // per tile, into world zones
  Index max_treads_ = 0, max_stones_ = 0;
  std::vector<rewards::RewardManager<double>> manager_;  // one entry
  std::vector<std::string> term_names_;
  Index n_ = 0, j_ = 0, bodies_ = 0;
  Index pelvis_ = 0;
  std::array<Index, 2> feet_{};
  double dt_ = 0.02;
  long max_steps_ = 0, resample_steps_ = 0, push_steps_ = 0, stuck_steps_ = 0;
  bool do_friction_ = false, do_mass_ = false, do_push_ = false;
  rewards::GaitClock<double> gait_clock_{};  // the phase terms' clock, for the phase observation

  std::vector<core::Rng> rngs_;
  terrain::CurriculumState curriculum_;
  std::vector<int> tile_;
  std::vector<long> steps_;
  std::vector<std::uint8_t> standing_, reset_flag_;
  std::vector<double> friction_, added_mass_, stuck_x_, score_xy_, score_yaw_;
  std::vector<Termination> reason_;
  std::vector<Index> ended_;
  rewards::EnvMask mask_;
  MatX<double> reset_pose_, reset_joints_;
  long pushes_ = 0;
  Stats stats_;

  MatX<double> command_, action_, prev_action_, targets_, q0_;
  MatX<double> gravity_, yaw_, foot_pos_, foot_pos_prev_, foot_quat_;
  MatX<double> base_vel_prev_, joint_vel_prev_, amp_now_, amp_prev_, frame_, depth_;
  std::vector<core::Pose<double>> foot_pose_, torso_pose_;
  MatX<double> points_;
  std::vector<sensors::FootZoneCounts> counts_;
  std::vector<sensors::ZoneWorkspace> zone_ws_;
  // per pool thread: terrain heights under one foot's sole points, and the privileged height
  // scan's points and heights
  struct HeightScratch {
    VecX<double> sole;
    MatX<double> scan_points;
    VecX<double> scan;
  };
  std::vector<HeightScratch> heights_ws_;
  MatX<double> support_, pit_points_;
  std::vector<sensors::FrameHistory<double>> history_;
  rewards::StepInputs<double> in_;
  RowVecX<double> reward_;

  // the state carried from one step to the next (scratch recomputed every step is left out)
  template <class Archive, class Obs>
  void state_fields(Archive& a, Obs& obs) {
    static_assert(core::StateValue<core::Rng>);
    a.field("task/rngs", rngs_);
    a.field("task/curriculum_level", curriculum_.level);
    a.field("task/curriculum_column", curriculum_.column);
    a.field("task/tile", tile_);
    a.field("task/steps", steps_);
    a.field("task/standing", standing_);
    a.field("task/reset_flag", reset_flag_);
    a.field("task/friction", friction_);
    a.field("task/added_mass", added_mass_);
    a.field("task/stuck_x", stuck_x_);
    a.field("task/score_xy", score_xy_);
    a.field("task/score_yaw", score_yaw_);
    a.field("task/pushes", pushes_);
    a.field("task/command", command_);
    a.field("task/action", action_);
    a.field("task/prev_action", prev_action_);
    a.field("task/gravity", gravity_);
    a.field("task/yaw", yaw_);
    a.field("task/foot_pos", foot_pos_);
    a.field("task/foot_quat", foot_quat_);
    a.field("task/amp_now", amp_now_);
    a.field("task/frame", frame_);
    a.field("task/depth", depth_);
    history_[0].state_fields(a);
    manager_[0].state_fields(a);
    sim_.state_fields(a);
    a.field("obs/proprio", obs.proprio);
    a.field("obs/proprio_frame", obs.proprio_frame);
    a.field("obs/depth", obs.depth);
    a.field("obs/command", obs.command);
    a.field("obs/privileged", obs.privileged);
    a.field("obs/amp_state", obs.amp_state);
  }

  static Clock::time_point now() { return Clock::now(); }
  Clock::time_point lap(Clock::time_point t0, double& acc) const {
    if (!cfg_.profile) return t0;
    const auto t1 = now();
    acc += std::chrono::duration<double>(t1 - t0).count();
    return t1;
  }

  Index frame_size() const { return 3 * j_ + 6 + (cfg_.obs.gait_phase ? 2 : 0); }
  Index privileged_size() const {
    return 3 + Index(cfg_.obs.height_nx) * cfg_.obs.height_ny + 2;
  }

  Index require_body(const std::string& name, const char* field) const {
    const Index b = body_index(sim_, name);
    WMLOCO_REQUIRE(b >= 0, "Config.robot.", field, ": body '", name, "' is not in the sim");
    return b;
  }

  void check_capabilities() {
    const SimCapabilities caps = Sim::capabilities;
    const auto& r = cfg_.randomization;
    auto decide = [&](bool wanted, bool supported, const char* what) {
      if (!wanted || supported) return wanted;
      WMLOCO_REQUIRE(!r.strict, "Config.randomization.", what,
                     " is on but the sim does not support it (randomization.strict)");
      std::cerr << "wmloco::env: the sim does not support randomization." << what
                << "; skipped\n";
      return false;
    };
    do_friction_ = decide(r.friction, caps.friction, "friction");
    do_mass_ = decide(r.added_mass, caps.added_base_mass, "added_mass");
    do_push_ = decide(r.push, caps.push, "push");
  }

  void build_world() {
    const TerrainSetup& t = cfg_.terrain;
    if (t.grid) {
      world_ = terrain::make_grid_world(t.world, t.split, t.seed);
    } else {
      world_ = terrain::make_single_tile_world(
          terrain::make_tier_tile(t.world, t.eval_class, t.eval_tier, t.split, t.seed),
          t.world.cell_size);
    }
    std::vector<core::Aabb<double>> boxes(world_.boxes().begin(), world_.boxes().end());
    sim_.load_terrain(std::span<const core::Aabb<double>>(boxes), t.friction);
    zone_index_.emplace_back(cfg_.zones, world_.zones());
    int tr = 0, st = 0;
    for (const auto& tile : world_.tiles()) {
      tread_offset_.push_back(tr);
      stone_offset_.push_back(st);
      tr += static_cast<int>(tile.zones.treads.size());
      st += static_cast<int>(tile.zones.stones.size());
      max_treads_ = std::max<Index>(max_treads_, Index(tile.zones.treads.size()));
      max_stones_ = std::max<Index>(max_stones_, Index(tile.zones.stones.size()));
    }
  }

  void build_rewards() {
    rewards::Schedule schedule = rewards::builtin_schedule(cfg_.schedule);
    for (const auto& line : cfg_.reward_overrides) rewards::apply_override(schedule, line);
    rewards::ManagerConfig mc;
    mc.only_positive = cfg_.only_positive_rewards;
    mc.quarantine = true;  // a non-finite term ends its env as a blow-up (compute_rewards)
    manager_.emplace_back(mc, schedule, n_);
    for (const auto name : manager_[0].names()) term_names_.emplace_back(name);
  }

  void allocate() {
    const auto un = static_cast<std::size_t>(n_);
    auto steps_of = [&](double seconds) {
      return std::max<long>(1, std::lround(seconds / dt_));
    };
    max_steps_ = steps_of(cfg_.termination.episode_length);
    resample_steps_ = steps_of(cfg_.command.resampling_time);
    push_steps_ = steps_of(cfg_.randomization.push_interval);
    stuck_steps_ = steps_of(cfg_.termination.stuck_window);
    tile_.assign(un, 0);
    steps_.assign(un, 0);
    standing_.assign(un, 0);
    reset_flag_.assign(un, 0);
    friction_.assign(un, std::nan(""));
    added_mass_.assign(un, std::nan(""));
    stuck_x_.assign(un, 0);
    score_xy_.assign(un, 0);
    score_yaw_.assign(un, 0);
    reason_.assign(un, Termination::none);
    ended_.reserve(un);
    mask_ = rewards::EnvMask::Constant(n_, false);
    reset_pose_ = MatX<double>::Zero(7, n_);
    reset_joints_ = MatX<double>::Zero(j_, n_);
    command_ = MatX<double>::Zero(3, n_);
    action_ = MatX<double>::Zero(j_, n_);
    prev_action_ = action_;
    targets_ = action_;
    q0_ = Eigen::Map<const VecX<double>>(cfg_.robot.default_pose.data(), j_);
    gravity_ = MatX<double>::Zero(3, n_);
    yaw_ = MatX<double>::Zero(1, n_);
    foot_pos_ = MatX<double>::Zero(6, n_);
    foot_pos_prev_ = foot_pos_;
    foot_quat_ = MatX<double>::Zero(8, n_);
    base_vel_prev_ = MatX<double>::Zero(3, n_);
    joint_vel_prev_ = MatX<double>::Zero(j_, n_);
    amp_now_ = MatX<double>::Zero(2 * j_ + 6, n_);
    amp_prev_ = amp_now_;
    frame_ = MatX<double>::Zero(frame_size(), n_);
    depth_ = MatX<double>::Zero(cfg_.blind ? 0 : camera_.crop_pixels(), n_);
    foot_pose_.resize(2 * un);
    torso_pose_.resize(un);
    const Index p = foot_grid_.points_per_foot();
    points_ = MatX<double>::Zero(3, 2 * n_ * p);
    counts_.resize(2 * un);
    zone_ws_.emplace_back(p, pool_->size());
    const Index scan = Index(cfg_.obs.height_nx) * cfg_.obs.height_ny;
    heights_ws_.assign(static_cast<std::size_t>(pool_->size()),
                       {VecX<double>(p), MatX<double>(2, scan), VecX<double>(scan)});
    support_ = MatX<double>::Zero(2, n_);
    pit_points_ = MatX<double>::Zero(2, n_);
    history_.emplace_back(frame_size(), cfg_.obs.history, n_);
    reward_ = RowVecX<double>::Zero(n_);
    allocate_inputs();
  }

  void allocate_inputs() {
    rewards::StepInputs<double>& in = in_;
    auto z = [&](Index rows) { return MatX<double>::Zero(rows, n_); };
    in.base_lin_vel = z(3);
    in.base_ang_vel = z(3);
    in.projected_gravity = z(3);
    in.torso_projected_gravity = z(3);
    in.base_yaw = z(1);
    in.target_heading = z(1);
    in.command = z(3);
    in.joint_pos = z(j_);
    in.joint_vel = z(j_);
    in.joint_vel_prev = z(j_);
    in.joint_torque = z(j_);
    auto vec = [&](const std::vector<double>& v) {
      return VecX<double>(Eigen::Map<const VecX<double>>(v.data(), j_));
    };
    in.default_joint_pos = vec(cfg_.robot.default_pose);
    in.joint_pos_lower = vec(cfg_.robot.pos_lower);
    in.joint_pos_upper = vec(cfg_.robot.pos_upper);
    in.joint_vel_limit = vec(cfg_.robot.vel_limit);
    in.torque_limit = vec(cfg_.robot.torque_limit);
    in.action = z(j_);
    in.prev_action = z(j_);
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
    in.tread_ratio = z(2 * max_treads_);
    in.tread_depth = z(max_treads_);
    in.stone_ratio = z(2 * max_stones_);
    in.stone_plateau_ratio = z(2 * max_stones_);
    in.stone_lane = z(max_stones_);
    in.pillar_contacts = z(1);
    in.undesired_contacts = z(1);
    in.terminated = z(1);
    in.timed_out = z(1);
    in.episode_time = z(1);
    in.dt = dt_;
  }

  void prepare(StepInfo<S>& info) const {
    auto rows = [&](auto& m, Index r) {
      if (m.rows() != r || m.cols() != n_) m.setZero(r, n_);
    };
    rows(info.reward, 1);
    rows(info.base_position, 3);
    rows(info.goal_distance, 1);
    rows(info.episode_time, 1);
    rows(info.foot_contact, 2);
    rows(info.foot_position, 6);
    rows(info.mechanical_power, 1);
    rows(info.pelvis_acceleration, 1);
    rows(info.action_rate, 1);
    rows(info.torque_ratio, 1);
    rows(info.velocity_error, 1);
    rows(info.illegal_foot_points, 2);
    rows(info.amp_transition, 2 * (2 * j_ + 6));
    rows(info.episode_term_sums, static_cast<Index>(term_names_.size()));
    rows(info.episode_xy_tracking, 1);
    rows(info.episode_yaw_tracking, 1);
    rows(info.terrain_level, 1);
    const auto un = static_cast<std::size_t>(n_);
    info.terminated.assign(un, 0);
    info.truncated.assign(un, 0);
    info.reason.assign(un, Termination::none);
    if (info.term_names != term_names_) info.term_names = term_names_;
  }

  void apply_actions(const MatX<S>& actions) {
    prev_action_ = action_;
    const double clip = cfg_.action.clip;
    action_ = actions.template cast<double>().cwiseMax(-clip).cwiseMin(clip);
    if (cfg_.action.noise_std > 0) {
      for (Index e = 0; e < n_; ++e)
        for (Index j = 0; j < j_; ++j)
          action_(j, e) += cfg_.action.noise_std * rng(e).template normal<double>();
    }
    targets_ = (cfg_.action.scale * action_).colwise() + q0_.col(0);
    amp_prev_ = amp_now_;
    base_vel_prev_ = sim_.base_lin_vel_world();
    joint_vel_prev_ = sim_.joint_vel();
    foot_pos_prev_ = foot_pos_;
    if (do_push_) {
      for (Index e = 0; e < n_; ++e) {
        const long k = steps_[static_cast<std::size_t>(e)] + 1;
        if (k % push_steps_ != 0) continue;
        const double v = cfg_.randomization.push_vel;
        Vec3<double> dv(rng(e).uniform(-v, v), rng(e).uniform(-v, v), 0.0);
        sim_.push(e, dv);
        ++pushes_;
      }
    }
    sim_.step(targets_);
    for (auto& s : steps_) ++s;
  }

  core::Rng& rng(Index e) { return rngs_[static_cast<std::size_t>(e)]; }

  // derived read-backs of envs [begin, end): gravity, yaw, foot and torso poses
  void read_state(Index begin, Index end) {
    const ConstMatRef<double> quat = sim_.base_orientation();
    const ConstMatRef<double> pos = sim_.base_position();
    const ConstMatRef<double> bp = sim_.body_positions();
    const ConstMatRef<double> bq = sim_.body_orientations();
    for (Index e = begin; e < end; ++e) {
      const Quat<double> q =
          Quat<double>(quat(0, e), quat(1, e), quat(2, e), quat(3, e)).normalized();
      gravity_.col(e) = core::projected_gravity(q);
      yaw_(0, e) = core::yaw_of(q);
      torso_pose_[static_cast<std::size_t>(e)] = {
          pos.col(e) + q * cfg_.robot.torso_offset, q};
      for (int f = 0; f < 2; ++f) {
        const Index b = feet_[static_cast<std::size_t>(f)];
        const Quat<double> fq = Quat<double>(bq(4 * b, e), bq(4 * b + 1, e), bq(4 * b + 2, e),
                                             bq(4 * b + 3, e)).normalized();
        foot_pos_.col(e).segment<3>(3 * f) = bp.col(e).segment<3>(3 * b);
        foot_quat_.col(e).segment<4>(4 * f) << fq.w(), fq.x(), fq.y(), fq.z();
        foot_pose_[static_cast<std::size_t>(2 * e + f)] = {bp.col(e).segment<3>(3 * b), fq};
      }
    }
  }

  // Everything of envs [begin, end) that needs only their own state, in one pass, so that it
  // finds their read-backs in this thread's cache and the step makes one dispatch, not six:
  // derived state, foot points, zone counts, support ratios, commands, terminations and reward
  // inputs.
  void sense(Index begin, Index end, int thread) {
    read_state(begin, end);
    const Index p = foot_grid_.points_per_foot();
    const auto mask = zone_ws_[0].mask(thread);
    VecX<double>& ground = heights_ws_[static_cast<std::size_t>(thread)].sole;
    // support ratio: sole points within the contact band of the surface under them
    const double lo = cfg_.zones.contact_lo, hi = cfg_.zones.contact_hi;
    for (Index e = begin; e < end; ++e)
      for (int f = 0; f < 2; ++f) {
        const Index foot = 2 * e + f;
        auto points = points_.middleCols(foot * p, p);
        foot_grid_.to_world(foot_pose_[static_cast<std::size_t>(foot)], points);
        zone_index_[0].count_foot(points, counts_[static_cast<std::size_t>(foot)], mask);
        world_.heights_at(points, ground.data());
        int supported = 0, pit = 0;
        for (Index i = 0; i < p; ++i) {
          const double h = ground[i];
          const double dz = points(2, i) - h;
          supported += dz >= lo && dz <= hi;
          pit += h < -cfg_.pit_depth;
        }
        support_(f, e) = double(supported) / double(p);
        pit_points_(f, e) = pit;
      }
    update_commands(begin, end);
    terminate(begin, end);
    fill_inputs(begin, end);
  }

  void update_commands(Index begin, Index end) {
    for (Index e = begin; e < end; ++e) {
      const auto ue = static_cast<std::size_t>(e);
      if (steps_[ue] % resample_steps_ == 0) draw_command(e);
      if (cfg_.command.heading_command && !standing_[ue]) {
        const double err = core::wrap_angle(target_heading() - yaw_(0, e));
        command_(2, e) = std::clamp(cfg_.command.heading_gain * err, cfg_.command.yaw_lo,
                                    cfg_.command.yaw_hi);
      }
    }
  }

  // the goal line is x = const on every tile: the heading across it is +x
  static constexpr double target_heading() { return 0.0; }

  void draw_command(Index e) {
    const Command c = sample_command(cfg_.command, rng(e));
    command_.col(e) = c.value;
    standing_[static_cast<std::size_t>(e)] = c.standing ? 1 : 0;
  }

  const terrain::Tile<double>& tile(Index e) const {
    return world_.tiles()[static_cast<std::size_t>(tile_[static_cast<std::size_t>(e)])];
  }

  void terminate(Index begin, Index end) {
    const ConstMatRef<double> pos = sim_.base_position();
    const ConstMatRef<double> force = sim_.contact_forces();
    const auto blown = sim_.blown_up();
    const TerminationConfig& t = cfg_.termination;
    for (Index e = begin; e < end; ++e) {
      const auto ue = static_cast<std::size_t>(e);
      Termination r = Termination::none;
      const double tilt = std::acos(std::clamp(-gravity_(2, e), -1.0, 1.0));
      const double ground = world_.height_at(pos(0, e), pos(1, e));
      const bool low = pos(2, e) - ground < t.min_height || pos(2, e) < -t.min_height;
      const bool hit = force.col(e).segment<3>(3 * pelvis_).norm() > t.contact_force;
      if (blown[ue]) {
        r = Termination::blow_up;
      } else if (tilt > t.max_tilt || low || hit) {
        r = Termination::fall;
      } else if (t.goal_line && tile(e).goal.crossed(pos(0, e))) {
        r = Termination::goal_reached;
      } else if (t.stuck && steps_[ue] % stuck_steps_ == 0) {
        if (!standing_[ue] && pos(0, e) - stuck_x_[ue] < t.stuck_progress)
          r = Termination::stuck;
        stuck_x_[ue] = pos(0, e);
      }
      if (r == Termination::none && steps_[ue] >= max_steps_) r = Termination::time_out;
      reason_[ue] = r;
    }
  }

  void compute_rewards(StepInfo<S>& info) {
    in_.joint_pos = sim_.joint_pos();
    in_.joint_vel = sim_.joint_vel();
    in_.joint_vel_prev = joint_vel_prev_;
    in_.joint_torque = sim_.joint_torque();
    in_.base_lin_vel = sim_.base_lin_vel_base();
    in_.base_ang_vel = sim_.base_ang_vel_base();
    in_.action = action_;
    in_.prev_action = prev_action_;
    manager_[0].compute(in_, reward_);
    // a poisoned env is reset, never the run: its bad term counted 0, its episode ends here
    for (const auto& f : manager_[0].faults()) {
      std::cerr << "wmloco: env " << f.env << ", step " << steps_[static_cast<std::size_t>(f.env)]
                << " of its episode: reward term '" << f.term << "' is " << f.value
                << "; counted as 0, the env ends as blow_up and is reset\n";
      reason_[static_cast<std::size_t>(f.env)] = Termination::blow_up;
    }
    info.reward = reward_.template cast<S>();
  }

  void fill_inputs(Index begin, Index end) {
    rewards::StepInputs<double>& in = in_;
    const ConstMatRef<double> base_pos = sim_.base_position();
    const ConstMatRef<double> force = sim_.contact_forces();
    const double thr = cfg_.contact_threshold;
    const double p = double(foot_grid_.points_per_foot());
    const auto& zones = world_.zones();
    for (Index e = begin; e < end; ++e) {
      const auto ue = static_cast<std::size_t>(e);
      in.projected_gravity.col(e) = gravity_.col(e);
      in.torso_projected_gravity.col(e) = gravity_.col(e);
      in.base_yaw(0, e) = yaw_(0, e);
      in.target_heading(0, e) = target_heading();
      in.command.col(e) = command_.col(e);
      in.base_height(0, e) = base_pos(2, e) - surface_at(base_pos(0, e), base_pos(1, e));
      int boundary = 0, riser = 0;
      in.tread_ratio.col(e).setZero();
      in.stone_ratio.col(e).setZero();
      in.stone_plateau_ratio.col(e).setZero();
      const auto& t = tile(e);
      const int tile_index = tile_[ue];
      const int tr0 = tread_offset_[static_cast<std::size_t>(tile_index)];
      const int st0 = stone_offset_[static_cast<std::size_t>(tile_index)];
      for (Index k = 0; k < max_treads_; ++k)
        in.tread_depth(k, e) =
            k < Index(t.zones.treads.size()) ? t.zones.treads[std::size_t(k)].depth : 0.0;
      for (Index m = 0; m < max_stones_; ++m)
        in.stone_lane(m, e) =
            m < Index(t.zones.stones.size()) ? t.zones.stones[std::size_t(m)].lane : -2.0;
      for (int f = 0; f < 2; ++f) {
        const Index b = feet_[static_cast<std::size_t>(f)];
        const double fn = force.col(e).segment<3>(3 * b).norm();
        in.foot_contact(f, e) = fn > thr ? 1.0 : 0.0;
        in.foot_force(f, e) = fn;
        in.foot_pos.col(e).segment<3>(3 * f) = foot_pos_.col(e).segment<3>(3 * f);
        in.foot_height(f, e) =
            foot_pos_(3 * f + 2, e) - surface_at(foot_pos_(3 * f, e), foot_pos_(3 * f + 1, e));
        in.foot_vel.col(e).segment<3>(3 * f) =
            (foot_pos_.col(e).segment<3>(3 * f) - foot_pos_prev_.col(e).segment<3>(3 * f)) / dt_;
        const Vec4<double> fq = foot_quat_.col(e).segment<4>(4 * f);
        in.foot_projected_gravity.col(e).segment<3>(3 * f) =
            core::projected_gravity(Quat<double>(fq[0], fq[1], fq[2], fq[3]));
        in.foot_support_ratio(f, e) = support_(f, e);
        const auto& c = counts_[2 * ue + static_cast<std::size_t>(f)];
        boundary += c.boundary;
        riser += c.riser;
        const int k = c.best_tread - tr0;
        if (c.best_tread >= 0 && k >= 0 && k < Index(t.zones.treads.size()))
          in.tread_ratio(2 * k + f, e) = double(c.best_tread_points) / p;
        const int m = c.best_stone - st0;
        if (c.best_stone >= 0 && m >= 0 && m < Index(t.zones.stones.size())) {
          in.stone_ratio(2 * m + f, e) = double(c.best_stone_points) / p;
          const auto& stone = zones.stones[static_cast<std::size_t>(c.best_stone)];
          const Index pp = foot_grid_.points_per_foot();
          in.stone_plateau_ratio(2 * m + f, e) = sensors::sole_contact_ratio(
              cfg_.zones, points_.middleCols((2 * e + f) * pp, pp), stone.plateau, stone.top_z);
        }
      }
      in.boundary_points(0, e) = boundary;
      in.riser_points(0, e) = riser;
      int undesired = 0, pillar = 0;
      const bool stones = t.terrain_class == terrain::TerrainClass::stones;
      for (Index b = 0; b < bodies_; ++b) {
        if (b == feet_[0] || b == feet_[1]) continue;
        const Vec3<double> fb = force.col(e).segment<3>(3 * b);
        if (fb.norm() <= thr) continue;
        ++undesired;
        // a stone's side pushes sideways: horizontal force dominating on a stones tile
        if (stones && fb.head<2>().norm() > std::abs(fb.z())) ++pillar;
      }
      for (int f = 0; f < 2 && stones; ++f) {
        const Vec3<double> ff = force.col(e).segment<3>(3 * feet_[static_cast<std::size_t>(f)]);
        if (ff.norm() > thr && ff.head<2>().norm() > std::abs(ff.z())) ++pillar;
      }
      in.undesired_contacts(0, e) = undesired;
      in.pillar_contacts(0, e) = pillar;
      const Termination r = reason_[ue];
      in.terminated(0, e) = r != Termination::none ? 1.0 : 0.0;
      in.timed_out(0, e) =
          r == Termination::time_out || r == Termination::goal_reached ? 1.0 : 0.0;
      in.episode_time(0, e) = double(steps_[ue]) * dt_;
    }
  }

  // gait metrics, curriculum scores and AMP transitions of envs [begin, end)
  void measure(StepInfo<S>& info, Index begin, Index end) {
    const ConstMatRef<double> pos = sim_.base_position();
    const ConstMatRef<double> tau = sim_.joint_torque();
    const ConstMatRef<double> qd = sim_.joint_vel();
    const ConstMatRef<double> vel = sim_.base_lin_vel_world();
    const ConstMatRef<double> lin = sim_.base_lin_vel_base();
    const ConstMatRef<double> ang = sim_.base_ang_vel_base();
    for (Index e = begin; e < end; ++e) {
      const auto ue = static_cast<std::size_t>(e);
      info.base_position.col(e) = pos.col(e).template cast<S>();
      info.goal_distance(e) = S(pos(0, e) - tile(e).goal.x);
      info.episode_time(e) = S(double(steps_[ue]) * dt_);
      info.foot_contact.col(e) = in_.foot_contact.col(e).template cast<S>();
      info.foot_position.col(e) = foot_pos_.col(e).template cast<S>();
      info.mechanical_power(e) = S((tau.col(e).array() * qd.col(e).array()).abs().sum());
      info.pelvis_acceleration(e) = S((vel.col(e) - base_vel_prev_.col(e)).norm() / dt_);
      info.action_rate(e) = S((action_.col(e) - prev_action_.col(e)).norm());
      info.torque_ratio(e) =
          S((tau.col(e).array().abs() / in_.torque_limit.array()).mean());
      for (int f = 0; f < 2; ++f)
        info.illegal_foot_points(f, e) =
            S(counts_[2 * ue + std::size_t(f)].riser + in_.foot_contact(f, e) * pit_points_(f, e));
      // scores of the curriculum (see the file comment)
      const double ex = command_(0, e) - lin(0, e);
      const double ey = command_(1, e) - lin(1, e);
      const double ez = command_(2, e) - ang(2, e);
      info.velocity_error(e) = S(std::hypot(ex, ey));
      score_xy_[ue] += std::exp(-(ex * ex + ey * ey) / 0.25) * dt_;
      score_yaw_[ue] += std::exp(-ez * ez / 0.25) * dt_;
      amp_state(e);
      info.amp_transition.col(e).head(amp_now_.rows()) = amp_prev_.col(e).template cast<S>();
      info.amp_transition.col(e).tail(amp_now_.rows()) = amp_now_.col(e).template cast<S>();
    }
  }

  void finish_episodes(StepInfo<S>& info) {
    const auto& sums = manager_[0].episode_sums();
    std::vector<Index>& ended = ended_;
    rewards::EnvMask& mask = mask_;
    ended.clear();
    mask.setConstant(false);
    std::fill(reset_flag_.begin(), reset_flag_.end(), std::uint8_t(0));
    const double t_max = double(max_steps_) * dt_;
    for (Index e = 0; e < n_; ++e) {
      const auto ue = static_cast<std::size_t>(e);
      const Termination r = reason_[ue];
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
          r == Termination::goal_reached ? double(std::max(steps_[ue], 1L)) * dt_
                                         : t_max;
      const double xy = score_xy_[ue] / horizon, yaw = score_yaw_[ue] / horizon;
      info.episode_xy_tracking(e) = S(xy);
      info.episode_yaw_tracking(e) = S(yaw);
      if (cfg_.terrain.grid && !cfg_.evaluation) {
        const int id = static_cast<int>(e);
        terrain::update_curriculum(cfg_.terrain.curriculum, curriculum_,
                                   std::span<const int>(&id, 1), std::span<const double>(&xy, 1),
                                   std::span<const double>(&yaw, 1), rng(e));
      }
      ended.push_back(e);
      mask[e] = true;
      reset_flag_[ue] = 1;
    }
    for (Index e = 0; e < n_; ++e)
      info.terrain_level(e) = S(curriculum_.level[static_cast<std::size_t>(e)]);
    if (ended.empty()) return;
    manager_[0].reset(mask);
    reset_envs(ended);
  }

  // spawn, DR, commands and counters of the listed envs, then the sim's reset
  void reset_envs(const std::vector<Index>& envs) {
    const auto k = static_cast<Index>(envs.size());
    // views into buffers sized for N: no allocation when envs end
    auto pose = reset_pose_.leftCols(k);
    auto joints = reset_joints_.leftCols(k);
    for (Index i = 0; i < k; ++i) {
      const Index e = envs[static_cast<std::size_t>(i)];
      const auto ue = static_cast<std::size_t>(e);
      core::Rng& r = rng(e);
      tile_[ue] = cfg_.terrain.grid ? curriculum_.level[ue] * world_.cols() + curriculum_.column[ue]
                                    : 0;
      const Vec3<double> spawn = spawn_point(e, r);
      const double yaw = cfg_.terrain.spawn_yaw > 0
                             ? r.uniform(-cfg_.terrain.spawn_yaw, cfg_.terrain.spawn_yaw)
                             : 0.0;
      const Quat<double> q = core::quat_from_rpy(0.0, 0.0, yaw);
      pose.col(i) << spawn.x(), spawn.y(), spawn.z() + cfg_.robot.spawn_height, q.w(), q.x(),
          q.y(), q.z();
      joints.col(i) = q0_.col(0);
      const double lo = cfg_.robot.init_pose_scale_lo, hi = cfg_.robot.init_pose_scale_hi;
      if (lo != 1.0 || hi != 1.0) {
        for (Index j = 0; j < j_; ++j) {
          const double q = q0_(j, 0) * r.uniform(lo, hi);
          joints(j, i) = std::clamp(q, cfg_.robot.pos_lower[std::size_t(j)],
                                    cfg_.robot.pos_upper[std::size_t(j)]);
        }
      }
      const auto& dr = cfg_.randomization;
      if (do_friction_) {
        friction_[ue] = r.uniform(dr.friction_lo, dr.friction_hi);
        sim_.set_friction(e, friction_[ue]);
      }
      if (do_mass_) {
        added_mass_[ue] = r.uniform(dr.mass_lo, dr.mass_hi);
        sim_.set_added_base_mass(e, added_mass_[ue]);
      }
      draw_command(e);
      steps_[ue] = 0;
      score_xy_[ue] = score_yaw_[ue] = 0;
      stuck_x_[ue] = pose(0, i);
      action_.col(e).setZero();
      prev_action_.col(e).setZero();
    }
    sim_.reset(std::span<const Index>(envs), ConstMatRef<double>(pose),
               ConstMatRef<double>(joints));
    for (const Index e : envs) {
      read_state(e, e + 1);
      foot_pos_prev_.col(e) = foot_pos_.col(e);
    }
  }

  // a flat patch near the tile's spawn point, on the start platform; the tile's own spawn
  // point when none is found in a few draws
  Vec3<double> spawn_point(Index e, core::Rng& r) const {
    const auto& t = tile(e);
    const double jit = cfg_.terrain.spawn_jitter;
    if (jit <= 0) return t.spawn;
    const double m = cfg_.terrain.world.tile.spawn_margin;
    const core::Rect<double> region{
        Vec2<double>(t.origin.x() + m, t.origin.y() + m),
        Vec2<double>(std::max(t.origin.x() + m, t.obstacle.lo.x() - m),
                     t.origin.y() + t.size.y() - m)};
    for (int a = 0; a < 16; ++a) {
      const double x = t.spawn.x() + r.uniform(-jit, jit);
      const double y = t.spawn.y() + r.uniform(-jit, jit);
      if (!region.contains(x, y)) continue;
      double h = 0;
      if (terrain::is_flat_patch(cfg_.terrain.world.tile.spawn_patch, world_, x, y, &h))
        return {x, y, h};
    }
    return t.spawn;
  }

  // env e's AMP state into amp_now_: q, base-frame v, base-frame ω, q̇ (2J + 6)
  void amp_state(Index e) {
    auto out = amp_now_.col(e);
    out.head(j_) = sim_.joint_pos().col(e);
    out.segment(j_, 3) = sim_.base_lin_vel_base().col(e);
    out.segment(j_ + 3, 3) = sim_.base_ang_vel_base().col(e);
    out.tail(j_) = sim_.joint_vel().col(e);
  }

  void observe(Observations<S>& obs) {
    const ObservationSpec s = spec();
    auto fit = [&](MatX<S>& m, Index r) {
      if (m.rows() != r || m.cols() != n_) m.setZero(r, n_);
    };
    fit(obs.proprio, s.proprio);
    fit(obs.proprio_frame, s.proprio_frame);
    fit(obs.depth, s.depth);
    fit(obs.command, 3);
    fit(obs.privileged, s.privileged);
    fit(obs.amp_state, s.amp_state);
    auto t0 = now();
    if (!cfg_.blind)
      sensors::render(camera_, world_, std::span<const core::Pose<double>>(torso_pose_), depth_,
                      *pool_);
    t0 = lap(t0, stats_.depth);
    const ObservationConfig& o = cfg_.obs;
    const ConstMatRef<double> q = sim_.joint_pos();
    const ConstMatRef<double> qd = sim_.joint_vel();
    const ConstMatRef<double> w = sim_.base_ang_vel_base();
    const bool noisy = o.noise_level > 0;
    pool_->parallel_for(n_, [&](Index begin, Index end, int thread) {
      HeightScratch& ws = heights_ws_[static_cast<std::size_t>(thread)];
      MatX<double>& scan = ws.scan_points;
      VecX<double>& ground = ws.scan;
      for (Index e = begin; e < end; ++e) {
        auto f = frame_.col(e);
        f.head(j_) = (q.col(e) - q0_.col(0)) * o.dof_pos;
        f.segment(j_, j_) = qd.col(e) * o.dof_vel;
        f.segment(2 * j_, 3) = w.col(e) * o.ang_vel;
        f.segment(2 * j_ + 3, 3) = gravity_.col(e);
        f.segment(2 * j_ + 6, j_) = action_.col(e);
        if (o.gait_phase) {
          const double phi = gait_clock_.phase(double(steps_[static_cast<std::size_t>(e)]) * dt_, 0);
          f(3 * j_ + 6) = std::sin(2 * std::numbers::pi * phi);
          f(3 * j_ + 7) = std::cos(2 * std::numbers::pi * phi);
        }
        if (noisy) add_noise(e, f);
        obs.command.col(e) = command_.col(e).cwiseProduct(o.command).template cast<S>();
        obs.depth.col(e) = depth_.col(e).template cast<S>();
        amp_state(e);
        obs.amp_state.col(e) = amp_now_.col(e).template cast<S>();
        if (o.privileged) privileged(e, obs.privileged.col(e), scan, ground);
      }
      // the history and its casts per env range too: done serially after the loop, they took
      // ≈ 20 µs of this stage's 60–70 a step (N 64, two threads)
      const Index count = end - begin;
      history_[0].push(frame_, std::span<const std::uint8_t>(reset_flag_), begin, end);
      obs.proprio.middleCols(begin, count) =
          history_[0].data().middleCols(begin, count).template cast<S>();
      obs.proprio_frame.middleCols(begin, count) =
          history_[0].frame(0).middleCols(begin, count).template cast<S>();
    });
    lap(t0, stats_.observations);
  }

  // env e's privileged critic observation: base velocity, height scan, foot contacts
  void privileged(Index e, Eigen::Ref<VecX<S>> p, MatX<double>& scan, VecX<double>& ground) const {
    const ObservationConfig& o = cfg_.obs;
    const ConstMatRef<double> v = sim_.base_lin_vel_base();
    const ConstMatRef<double> pos = sim_.base_position();
    const ConstMatRef<double> force = sim_.contact_forces();
    p.head(3) = (v.col(e) * o.lin_vel).template cast<S>();
    const double c = std::cos(yaw_(0, e)), sn = std::sin(yaw_(0, e));
    Index k = 0;
    for (int ix = 0; ix < o.height_nx; ++ix)
      for (int iy = 0; iy < o.height_ny; ++iy, ++k) {
        const double dx = grid(o.height_x_lo, o.height_x_hi, ix, o.height_nx);
        const double dy = grid(o.height_y_lo, o.height_y_hi, iy, o.height_ny);
        scan.col(k) << pos(0, e) + c * dx - sn * dy, pos(1, e) + sn * dx + c * dy;
      }
    world_.heights_at(scan, ground.data());
    Index row = 3;
    for (k = 0; k < scan.cols(); ++k) {
      const double h = std::isfinite(ground[k]) ? ground[k] : -cfg_.terrain.world.tile.pit_depth;
      p(row++) = S(std::clamp(pos(2, e) - 0.5 - h, -1.0, 1.0) * o.height);
    }
    for (int ft = 0; ft < 2; ++ft) {
      const bool contact =
          force.col(e).segment<3>(3 * feet_[std::size_t(ft)]).norm() > cfg_.contact_threshold;
      p(row++) = S(contact ? 1 : 0);
    }
  }

  // terrain height at (x, y); a pit's floor where there is no surface
  double surface_at(double x, double y) const {
    const double h = world_.height_at(x, y);
    return std::isfinite(h) ? h : -cfg_.terrain.world.tile.pit_depth;
  }

  static double grid(double lo, double hi, int i, int n) {
    return n == 1 ? 0.5 * (lo + hi) : lo + (hi - lo) * double(i) / double(n - 1);
  }

  // unitree_rl_gym noise: uniform ±level·scale·obs_scale per entry
  void add_noise(Index e, Eigen::Ref<VecX<double>> f) {
    const ObservationConfig& o = cfg_.obs;
    core::Rng& r = rng(e);
    auto add = [&](Index row, Index count, double amp) {
      for (Index i = row; i < row + count; ++i) f[i] += amp * (2 * r.uniform<double>() - 1);
    };
    add(0, j_, o.noise_level * o.noise_dof_pos * o.dof_pos);
    add(j_, j_, o.noise_level * o.noise_dof_vel * o.dof_vel);
    add(2 * j_, 3, o.noise_level * o.noise_ang_vel * o.ang_vel);
    add(2 * j_ + 3, 3, o.noise_level * o.noise_gravity);
  }
};

}  // namespace wmloco::env
