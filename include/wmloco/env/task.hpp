#pragma once
/// \file `env::LocomotionTask<Sim>`: the WM-LOCO locomotion task over any `env::RobotSim`,
/// batched over N envs (one env per column), satisfying `env::Env`.
///
/// The task is data plus stages (`task_data.hpp`): a `TaskModel` fixed at construction, a
/// `TaskState` carried from step to step (what a checkpoint saves) and a `TaskWorkspace` of
/// per-step scratch; the stages are free functions over them, one file per concern, and `step`
/// runs them in the order of one 50 Hz control step:
///   1. `remember_previous_step` — action, AMP state, velocities and feet of the step before
///   2. `apply_actions` — clip (+ actuator noise), targets q₀ + 0.25·a   (actions.hpp)
///   3. `push_robots`, `Sim::step` (decimation physics substeps)          (episodes.hpp)
///   4. per env range, in one pass over the pool:
///      `derive_readbacks`, `sense_feet` (sensing.hpp), `update_commands` (commands.hpp),
///      `decide_terminations` (episodes.hpp), `fill_reward_inputs` (reward_inputs.hpp),
///      `measure_step` (measure.hpp)
///   5. `compute_rewards` — `rewards::RewardManager` over all envs        (reward_inputs.hpp)
///   6. `finish_episodes` — episode logs, curriculum, resets of the ended envs (episodes.hpp)
///   7. `render_depth`, `assemble_observations` of every env (the reset envs' first
///      observation, rsl_rl's convention)                                (observation.hpp)
///
/// Internals are double (the sims' type); observations and the step result are `S`.
/// Determinism: every random draw of env e comes from its own stream `Rng(seed).split(e)`, and
/// every batched stage writes per-env columns only, so results do not depend on `threads`.

#include <algorithm>
#include <chrono>
#include <cstdint>
#include <memory>
#include <span>
#include <string>
#include <vector>

#include <wmloco/core/check.hpp>
#include <wmloco/core/eigen.hpp>
#include <wmloco/core/state_file.hpp>
#include <wmloco/core/thread_pool.hpp>
#include <wmloco/env/actions.hpp>
#include <wmloco/env/commands.hpp>
#include <wmloco/env/concepts.hpp>
#include <wmloco/env/config.hpp>
#include <wmloco/env/episodes.hpp>
#include <wmloco/env/interface.hpp>
#include <wmloco/env/measure.hpp>
#include <wmloco/env/observation.hpp>
#include <wmloco/env/reward_inputs.hpp>
#include <wmloco/env/sensing.hpp>
#include <wmloco/env/task_data.hpp>
#include <wmloco/rewards/inputs.hpp>
#include <wmloco/terrain/world.hpp>

namespace wmloco::env {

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
      : sim_(sim), pool_(core::ThreadPool::shared(config.threads)), model_(config, sim),
        state_(model_), ws_(model_, pool_->size()) {
    std::vector<core::Aabb<double>> boxes(model_.world.boxes().begin(),
                                          model_.world.boxes().end());
    sim_.load_terrain(std::span<const core::Aabb<double>>(boxes), model_.config.terrain.friction);
    for (const auto name : state_.rewards.names()) term_names_.emplace_back(name);
  }

  Index num_envs() const { return model_.num_envs; }
  /// Sizes of every observation group (see `ObservationSpec`).
  ObservationSpec spec() const { return observation_spec(model_); }
  /// The configuration in force (evaluation has switched DR and noise off).
  const Config& config() const { return model_.config; }
  const World& world() const { return model_.world; }
  const Stats& stats() const { return stats_; }
  /// Row names of `StepInfo::episode_term_sums`.
  const std::vector<std::string>& term_names() const { return term_names_; }
  /// [3 × N] the current commands (base frame, unscaled).
  const MatX<double>& commands() const { return state_.command; }
  /// Whether env e's current command is a standing command.
  bool standing(Index e) const { return state_.standing[static_cast<std::size_t>(e)] != 0; }
  /// Curriculum level (grid row) of env e.
  int level(Index e) const { return state_.curriculum.level[static_cast<std::size_t>(e)]; }
  /// Index into `world().tiles()` of env e's tile.
  int tile_of(Index e) const { return state_.tile[static_cast<std::size_t>(e)]; }
  /// Control steps since env e's reset.
  long episode_steps(Index e) const { return state_.steps[static_cast<std::size_t>(e)]; }
  /// The friction and added mass drawn for env e at its last reset (NaN when not randomised).
  double friction_of(Index e) const { return state_.friction[static_cast<std::size_t>(e)]; }
  double added_mass_of(Index e) const { return state_.added_mass[static_cast<std::size_t>(e)]; }
  /// Pushes applied so far (all envs).
  long pushes() const { return state_.pushes; }
  /// The reward inputs of the last step (for logging and tests).
  const rewards::StepInputs<double>& reward_inputs() const { return ws_.inputs; }
  /// Per-env control steps until the time limit.
  long max_episode_steps() const { return model_.max_steps; }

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
    obs = Observations<S>::zeros(spec(), model_.num_envs);
    state_fields(r, obs);
    r.finish();
  }

  /// Resets every env and writes their first observations.
  void reset_all(Observations<S>& obs) {
    std::vector<Index> all(static_cast<std::size_t>(model_.num_envs));
    for (Index e = 0; e < model_.num_envs; ++e) all[static_cast<std::size_t>(e)] = e;
    std::fill(state_.reset_flag.begin(), state_.reset_flag.end(), std::uint8_t(1));
    reset_envs(model_, state_, ws_, sim_, all);
    observe(obs);
  }

  /// Advances every env one control step (the stages of the file comment).
  /// \param actions [action × N] policy outputs (finite)
  void step(const MatX<S>& actions, Observations<S>& obs, StepInfo<S>& info) {
    const TaskModel& m = model_;
    WMLOCO_REQUIRE(actions.rows() == m.joints && actions.cols() == m.num_envs,
                   "LocomotionTask::step: actions must be ", m.joints, " x ", m.num_envs,
                   ", got ", actions.rows(), " x ", actions.cols());
    if (!actions.allFinite()) require_finite_actions(sim_, actions);
    size_step_info(m, term_names_, info);
    auto t0 = now();
    remember_previous_step(state_, ws_, sim_);
    apply_actions(m, state_, ws_, actions);
    push_robots(m, state_, sim_);
    sim_.step(ws_.targets);
    advance_episode_clocks(state_);
    require_finite_readbacks(sim_);
    t0 = lap(t0, stats_.physics);
    // everything that needs only an env's own state, in one pass, so that it finds the env's
    // read-backs in this thread's cache and the step makes one dispatch, not six
    pool_->parallel_for(m.num_envs, [&](Index begin, Index end, int thread) {
      derive_readbacks(m, state_, ws_, sim_, begin, end);
      sense_feet(m, ws_, begin, end, thread);
      update_commands(m, state_, begin, end);
      decide_terminations(m, state_, ws_, sim_, begin, end);
      fill_reward_inputs(m, state_, ws_, sim_, begin, end);
      measure_step(m, state_, ws_, sim_, info, begin, end);
    });
    t0 = lap(t0, stats_.sensing);
    compute_rewards(state_, ws_, sim_, info);
    t0 = lap(t0, stats_.rewards);
    finish_episodes(m, state_, ws_, sim_, info);
    lap(t0, stats_.resets);
    observe(obs);
    ++stats_.steps;
  }

 private:
  using Clock = std::chrono::steady_clock;

  Sim& sim_;
  std::shared_ptr<core::ThreadPool> pool_;  // shared with the other users of this thread count
  TaskModel model_;
  TaskState state_;
  TaskWorkspace ws_;
  std::vector<std::string> term_names_;
  Stats stats_;

  void observe(Observations<S>& obs) {
    size_observations(spec(), model_.num_envs, obs);
    auto t0 = now();
    render_depth(model_, state_, ws_, *pool_);
    t0 = lap(t0, stats_.depth);
    assemble_observations(model_, state_, ws_, sim_, *pool_, obs);
    require_finite_observations(obs);
    lap(t0, stats_.observations);
  }

  // the checkpoint: the task's state, the sim's, and the observations the agent consumes next
  template <class Archive, class Obs>
  void state_fields(Archive& a, Obs& obs) {
    state_.state_fields(a);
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
    if (!model_.config.profile) return t0;
    const auto t1 = now();
    acc += std::chrono::duration<double>(t1 - t0).count();
    return t1;
  }
};

}  // namespace wmloco::env
