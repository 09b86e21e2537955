#pragma once
/// \file Control benchmarks (Gymnasium's Pendulum-v1 and MuJoCo v4 tasks) as `env::Env`s, so the
/// library's PPO agent and runner train them unchanged. Example code, not a library header.
///
/// A `gym::Task` is one env instance with Gymnasium's semantics: `reset` draws the initial state
/// (the reset noise) and writes the first observation; `step` takes an action already clipped to
/// the task's bounds and returns the reward and whether the episode terminated (a death). The
/// time limit is not the task's: `VecEnv` counts steps and ends an episode at
/// `max_episode_steps` as a truncation (bootstrapped by the learner, not a death), as Gymnasium's
/// TimeLimit wrapper does.
///
/// `VecEnv<T>` runs N tasks, one column each, stepped in parallel on the shared thread pool;
/// env e draws from `Rng(seed).split(e)`, so results do not depend on the thread count. An env
/// whose episode ended is reset inside `step` (rsl_rl's convention, as the locomotion task).
/// The observation goes into `proprio` (history 1; `proprio_frame` is the same vector).

#include <algorithm>
#include <concepts>
#include <cstdint>
#include <memory>
#include <span>
#include <string>
#include <vector>

#include <wmloco/core/check.hpp>
#include <wmloco/core/eigen.hpp>
#include <wmloco/core/rng.hpp>
#include <wmloco/core/state_file.hpp>
#include <wmloco/core/thread_pool.hpp>
#include <wmloco/env/interface.hpp>

namespace wmloco::gym {

/// Sizes, bounds and timing of a task.
struct TaskSpec {
  std::string name;            ///< Gymnasium id, e.g. "Hopper-v4"
  Index observation = 0;       ///< observation size
  Index action = 0;            ///< action size
  VecX<double> action_low;     ///< [action] lower bounds (actions are clipped to them)
  VecX<double> action_high;    ///< [action] upper bounds
  int max_episode_steps = 1000;  ///< the TimeLimit of the registered id
  double dt = 0;               ///< seconds per step (frame_skip × timestep for MuJoCo)
};

/// What one step of a task returns.
struct TaskStep {
  double reward = 0;
  bool terminated = false;  ///< the episode ended by failure (not by the time limit)
};

/// One env instance (see the file comment).
template <class T>
concept Task = requires(T& t, const T& ct, core::Rng& rng, std::span<const double> action,
                        std::span<double> observation) {
  { ct.spec() } -> std::convertible_to<TaskSpec>;
  t.reset(rng, observation);
  { t.step(action, observation) } -> std::same_as<TaskStep>;
};

/// A task that lists its complete mutable state, so a run over it resumes exactly.
template <class T>
concept ArchivableTask = Task<T> && requires(T& t, core::StateWriter& archive) {
  t.state_fields(archive);
};

/// N tasks as one batched `env::Env` (see the file comment).
template <Task T, Scalar S = float>
class VecEnv {
 public:
  using Scalar = S;

  /// \param tasks N task instances of the same spec
  /// \param seed  root of the envs' random streams
  /// \param threads worker threads including the caller
  VecEnv(std::vector<T> tasks, std::uint64_t seed, int threads)
      : tasks_(std::move(tasks)), pool_(core::ThreadPool::shared(std::max(1, threads))) {
    WMLOCO_REQUIRE(!tasks_.empty(), "gym::VecEnv: needs at least one task");
    task_spec_ = tasks_.front().spec();
    const Index n = num_envs(), obs = task_spec_.observation, act = task_spec_.action;
    WMLOCO_REQUIRE(obs > 0 && act > 0, "gym::VecEnv: task '", task_spec_.name,
                   "' has observation size ", obs, " and action size ", act);
    WMLOCO_REQUIRE(task_spec_.action_low.size() == act && task_spec_.action_high.size() == act,
                   "gym::VecEnv: task '", task_spec_.name, "' bounds must have ", act, " entries");
    for (Index e = 0; e < n; ++e) rngs_.push_back(core::Rng(seed, 0x6E4D).split(std::uint64_t(e)));
    observation_ = MatX<double>::Zero(obs, n);
    action_ = MatX<double>::Zero(act, n);
    reward_ = VecX<double>::Zero(n);
    steps_.assign(static_cast<std::size_t>(n), 0);
  }

  Index num_envs() const { return static_cast<Index>(tasks_.size()); }
  const TaskSpec& task_spec() const { return task_spec_; }
  /// The tasks themselves (tests read their simulator state).
  std::span<T> tasks() { return tasks_; }

  env::ObservationSpec spec() const {
    env::ObservationSpec s;
    s.proprio = s.proprio_frame = task_spec_.observation;
    s.history = 1;
    s.depth = s.depth_height = s.depth_width = 0;
    s.command = 0;
    s.action = task_spec_.action;
    s.control_dt = task_spec_.dt;
    return s;
  }

  void reset_all(env::Observations<S>& obs) {
    for (Index e = 0; e < num_envs(); ++e) reset_env(e);
    write(obs);
  }

  /// \param actions [action × N], clipped to the bounds before the tasks see them
  void step(const MatX<S>& actions, env::Observations<S>& obs, env::StepInfo<S>& info) {
    const Index n = num_envs(), act = task_spec_.action;
    WMLOCO_REQUIRE(actions.rows() == act && actions.cols() == n, task_spec_.name,
                   ": actions must be ", act, " x ", n, ", got ", actions.rows(), " x ",
                   actions.cols());
    WMLOCO_REQUIRE(actions.allFinite(), task_spec_.name, ": non-finite action");
    action_ = actions.template cast<double>()
                  .cwiseMax(task_spec_.action_low.replicate(1, n))
                  .cwiseMin(task_spec_.action_high.replicate(1, n));
    info.terminated.assign(static_cast<std::size_t>(n), 0);
    info.truncated.assign(static_cast<std::size_t>(n), 0);
    info.reason.assign(static_cast<std::size_t>(n), env::Termination::none);
    pool_->parallel_for(n, [&](Index begin, Index end, int) {
      for (Index e = begin; e < end; ++e) {
        const auto k = static_cast<std::size_t>(e);
        const TaskStep r = tasks_[k].step(column(action_, e), column(observation_, e));
        reward_(e) = r.reward;
        ++steps_[k];
        if (r.terminated) {
          info.terminated[k] = 1;
          info.reason[k] = env::Termination::fall;
        } else if (steps_[k] >= task_spec_.max_episode_steps) {
          info.truncated[k] = 1;
          info.reason[k] = env::Termination::time_out;
        }
        if (info.terminated[k] || info.truncated[k]) reset_env(e);
      }
    });
    info.reward = reward_.transpose().template cast<S>();
    write(obs);
  }

  /// Saves every task, the step counters and the random streams to `dir`/env_state.bin.
  void save_state(const std::string& dir, const env::Observations<S>& obs)
    requires ArchivableTask<T>
  {
    (void)obs;  // the observations are `observation_`, saved with the tasks
    core::StateWriter w;
    state_fields(w);
    w.save(dir + "/env_state.bin");
  }
  /// Restores what `save_state` wrote; the next `step` continues bit-exactly.
  void load_state(const std::string& dir, env::Observations<S>& obs)
    requires ArchivableTask<T>
  {
    core::StateReader r(dir + "/env_state.bin");
    state_fields(r);
    r.finish();
    write(obs);
  }

 private:
  static std::span<double> column(MatX<double>& m, Index e) {
    return {m.col(e).data(), static_cast<std::size_t>(m.rows())};
  }

  void reset_env(Index e) {
    const auto k = static_cast<std::size_t>(e);
    tasks_[k].reset(rngs_[k], column(observation_, e));
    steps_[k] = 0;
  }

  void write(env::Observations<S>& obs) const {
    obs.proprio = observation_.template cast<S>();
    obs.proprio_frame = obs.proprio;
    const Index n = num_envs();
    obs.depth.resize(0, n);
    obs.command.resize(0, n);
    obs.privileged.resize(0, n);
    obs.amp_state.resize(0, n);
  }

  template <class Archive>
  void state_fields(Archive& a) {
    for (std::size_t k = 0; k < tasks_.size(); ++k) {
      core::PrefixedArchive<Archive> prefixed{a, "env" + std::to_string(k) + "."};
      tasks_[k].state_fields(prefixed);
      auto rng = rngs_[k].state();
      prefixed.field("rng", rng);
      rngs_[k].set_state(rng);
    }
    a.field("steps", steps_);
    a.field("observation", observation_);
  }

  std::vector<T> tasks_;
  std::shared_ptr<core::ThreadPool> pool_;
  TaskSpec task_spec_;
  std::vector<core::Rng> rngs_;
  MatX<double> observation_, action_;
  VecX<double> reward_;
  std::vector<int> steps_;
};

}  // namespace wmloco::gym
