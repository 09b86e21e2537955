#pragma once
/// \file The training runner: collect T steps from any `env::Env` with the agent, compute
/// returns, run the joint update (PPO + world model + AMP), log, checkpoint — the same code for
/// WM-LOCO and the PPO baseline, so the comparison is matched by construction.

#include <atomic>
#include <chrono>
#include <deque>
#include <filesystem>
#include <fstream>
#include <functional>
#include <iostream>
#include <string>
#include <utility>
#include <vector>

#include <wmloco/agent.hpp>
#include <wmloco/core/state_file.hpp>
#include <wmloco/env/interface.hpp>
#include <wmloco/train/log.hpp>

namespace wmloco::train {

struct Config {
  std::int64_t iterations = 1500;   ///< total iterations of the run (rsl_rl's max_iterations)
  std::int64_t save_interval = 50;  ///< checkpoint every K iterations (and at the end)
  std::string run_dir = "runs/wmloco";
  double time_budget_s = 0;         ///< stop (and checkpoint) after this wall time; 0 = none
  std::size_t return_window = 100;  ///< episodes in the running means (rsl_rl: 100)
  /// Eigen GEMM threads of the agent: its batched forward in collection and the update (0: leave
  /// Eigen's setting). The env's pool idles while they run, so they may have every core.
  int gemm_threads = 0;
};

inline void validate(const Config& c) {
  WMLOCO_REQUIRE(c.iterations >= 1, "train.iterations must be >= 1, got ", c.iterations);
  WMLOCO_REQUIRE(c.save_interval >= 1, "train.save_interval must be >= 1, got ", c.save_interval);
  WMLOCO_REQUIRE(!c.run_dir.empty(), "train.run_dir must not be empty");
  WMLOCO_REQUIRE(c.time_budget_s >= 0, "train.time_budget_s must be >= 0, got ", c.time_budget_s);
  WMLOCO_REQUIRE(c.return_window >= 1, "train.return_window must be >= 1");
  WMLOCO_REQUIRE(c.gemm_threads >= 0, "train.gemm_threads must be >= 0, got ", c.gemm_threads);
}

/// The agent's input sizes from an env's observation spec; the depth encoder keeps the stage
/// rule of `base` and takes the image size from the env.
inline agent::Inputs agent_inputs(const env::ObservationSpec& s, const agent::Inputs& base) {
  agent::Inputs in = base;
  in.proprio = s.proprio;
  in.proprio_frame = s.proprio_frame;
  in.command = s.command;
  in.privileged = s.privileged;
  in.action = s.action;
  in.amp_state = s.amp_state;
  in.depth.height = s.depth > 0 ? s.depth_height : 0;  // no image: no depth encoder
  in.depth.width = s.depth > 0 ? s.depth_width : 0;
  return in;
}

/// An env whose whole state can be saved and restored, so a resumed run continues exactly.
/// `save_state` is given the observations the agent consumes next (an env may store them or
/// recompute them); `load_state` refills them.
template <class E>
concept CheckpointableEnv =
    env::Env<E> && requires(E& e, const std::string& dir,
                            env::Observations<typename E::Scalar>& obs) {
      e.save_state(dir, std::as_const(obs));
      e.load_state(dir, obs);
    };

/// Sets Eigen's GEMM thread count for a scope (0: unchanged) and restores it, throw or not.
struct GemmThreads {
  int saved = Eigen::nbThreads();
  explicit GemmThreads(int threads) {
    if (threads > 0) Eigen::setNbThreads(threads);
  }
  ~GemmThreads() { Eigen::setNbThreads(saved); }
  GemmThreads(const GemmThreads&) = delete;
  GemmThreads& operator=(const GemmThreads&) = delete;
};

template <env::Env E>
class Runner {
 public:
  using S = typename E::Scalar;

  /// \param expert the AMP motion library (ignored when the agent's AMP is off)
  Runner(const Config& cfg, const agent::Config& agent_cfg, E& env, amp::MotionLibrary expert)
      : cfg_(cfg), env_(env), expert_(std::move(expert)) {
    validate(cfg);
    auto a = agent_cfg;
    a.inputs = agent_inputs(env.spec(), agent_cfg.inputs);
    model_ = agent::make_model<S>(a);
    trainer_ = agent::make_trainer(model_, env.num_envs());
    rollout_ = agent::make_rollout(model_, env.num_envs());
    obs_ = env::Observations<S>::zeros(env.spec(), env.num_envs());
    actions_ = MatX<S>::Zero(env.spec().action, env.num_envs());
    episode_return_ = RowVecX<S>::Zero(env.num_envs());
    episode_length_ = RowVecX<S>::Zero(env.num_envs());
    env_.reset_all(obs_);
  }

  agent::Model<S>& model() { return model_; }
  agent::Trainer<S>& trainer() { return trainer_; }
  /// The AMP prior's motion library.
  const amp::MotionLibrary& expert() const { return expert_; }
  std::int64_t iteration() const { return trainer_.iteration; }
  std::int64_t steps_per_iteration() const {
    return model_.cfg.ppo.steps_per_env * env_.num_envs();
  }

  /// Saves the agent and trainer (and the env, when it is checkpointable) into `dir`, as one
  /// unit: the checkpoint it replaces stays beside it as "<dir>.prev" (core::replace_directory).
  /// Without an env checkpoint, a resumed run restarts every episode: the weights continue
  /// exactly, the experience does not.
  void save(const std::string& dir) {
    core::replace_directory(dir, [&](const std::string& tmp) {
      agent::save_checkpoint(tmp, model_, trainer_);
      if constexpr (CheckpointableEnv<E>) env_.save_state(tmp, obs_);
      core::StateWriter w;
      statistics_fields(w);
      w.save(tmp + "/runner_state.bin");
    });
  }
  /// Restores `dir`; when it is missing or refused (corrupt, cut short), the previous
  /// checkpoint "<dir>.prev" instead, saying so. \return the directory it restored
  std::string load(const std::string& dir) {
    const std::string prev = core::previous_directory(dir);
    try {
      load_from(dir);
      return dir;
    } catch (const Error& e) {
      if (!std::filesystem::exists(prev + "/state.json")) throw;
      std::cerr << "warning: checkpoint '" << dir << "' cannot be restored (" << e.what()
                << "); restoring the previous one, '" << prev << "'\n";
    }
    load_from(prev);
    return prev;
  }

  /// One iteration: collection, returns, update. Returns its log.
  IterationLog step() {
    IterationLog log = collect();
    learn(log);
    return log;
  }

  /// The rollout of the latest `collect`, its returns computed (what `learn` trains on).
  agent::Rollout<S>& rollout() { return rollout_; }

  /// The first half of `step`: one rollout and its returns, with the log's collection fields.
  IterationLog collect() {
    using clock = std::chrono::steady_clock;
    const auto t0 = clock::now();
    env::StepInfo<S> info;
    IterationLog log;
    std::vector<double> term_sum;
    const Index T = model_.cfg.ppo.steps_per_env, N = env_.num_envs();
    level_sum_ = 0;
    if (model_.cfg.ppo.anneal_learning_rate)
      trainer_.adam.lr =
          ppo::annealed_learning_rate(model_.cfg.ppo, trainer_.iteration, cfg_.iterations);
    for (Index t = 0; t < T; ++t) {
      {
        const GemmThreads scope(cfg_.gemm_threads);
        agent::act(model_, trainer_, rollout_, t, view(), actions_);
      }
      frame_ = obs_.proprio_frame;
      env_.step(actions_, obs_, info);
      agent::record(model_, trainer_, rollout_, t, frame_, info.amp_transition, info.reward,
                    info.terminated, info.truncated);
      account(info, trainer_.reward, log, term_sum);  // before any reward scaling
    }
    agent::compute_returns(model_, trainer_, rollout_, view());
    env_steps_ += T * N;
    log.env_steps = env_steps_;
    log.collection_s = std::chrono::duration<double>(clock::now() - t0).count();
    log.mean_return = mean(returns_);
    log.mean_episode_length = mean(lengths_);
    log.mean_terrain_level = level_sum_ / double(T * N);
    log.term_names = info.term_names;
    log.term_means.resize(info.term_names.size());
    for (std::size_t i = 0; i < log.term_means.size(); ++i)
      log.term_means[i] =
          log.episodes > 0 && i < term_sum.size() ? term_sum[i] / double(log.episodes) : 0;
    return log;
  }

  /// The second half of `step`: the update on the collected rollout, into `log`.
  void learn(IterationLog& log) {
    using clock = std::chrono::steady_clock;
    const auto t1 = clock::now();
    {
      const GemmThreads scope(cfg_.gemm_threads);
      log.update = agent::update(model_, trainer_, rollout_,
                                 model_.cfg.use_amp ? &expert_ : nullptr, env_.spec().control_dt);
    }
    log.iteration = trainer_.iteration;
    log.total_iterations = cfg_.iterations;
    log.learning_s = std::chrono::duration<double>(clock::now() - t1).count();
  }

  /// Runs until `cfg.iterations`, the time budget or `stop` (e.g. set by SIGINT), checkpointing
  /// every `save_interval` iterations and at the end. `on_log` sees every iteration's log.
  void run(const std::function<void(const IterationLog&)>& on_log,
           const std::atomic<bool>* stop = nullptr) {
    const auto start = std::chrono::steady_clock::now();
    const std::int64_t first = trainer_.iteration;
    while (trainer_.iteration < cfg_.iterations) {
      auto log = step();
      log.elapsed_s =
          std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
      const double per_it = log.elapsed_s / double(trainer_.iteration - first);
      log.eta_s = per_it * double(cfg_.iterations - trainer_.iteration);
      on_log(log);
      const bool saved = trainer_.iteration % cfg_.save_interval == 0;
      if (saved) save(cfg_.run_dir + "/checkpoint");
      if ((stop != nullptr && stop->load()) ||
          (cfg_.time_budget_s > 0 && log.elapsed_s + per_it > cfg_.time_budget_s)) {
        if (!saved) save(cfg_.run_dir + "/checkpoint");
        return;
      }
    }
    // (the loop's last iteration saved, unless the run was already complete)
    if (trainer_.iteration == first || trainer_.iteration % cfg_.save_interval != 0)
      save(cfg_.run_dir + "/checkpoint");
  }

 private:
  void load_from(const std::string& dir) {
    WMLOCO_REQUIRE(std::filesystem::exists(dir + "/state.json"), "no checkpoint in '", dir, "'");
    agent::load_checkpoint(dir, model_, trainer_);
    env_steps_ = trainer_.iteration * steps_per_iteration();
    // the logged episode statistics (absent from checkpoints written before they were kept)
    if (std::filesystem::exists(dir + "/runner_state.bin")) {
      core::StateReader r(dir + "/runner_state.bin");
      statistics_fields(r);
      r.finish();
    }
    if constexpr (CheckpointableEnv<E>) {
      env_.load_state(dir, obs_);
    } else {
      episode_return_.setZero();
      episode_length_.setZero();
      // the envs restart their episodes: so must the agent's memory of them
      std::vector<Index> all(static_cast<std::size_t>(env_.num_envs()));
      for (Index e = 0; e < env_.num_envs(); ++e) all[static_cast<std::size_t>(e)] = e;
      agent::reset(model_, trainer_.actor, all);
      trainer_.start.setOnes();
      trainer_.last_reward.setZero();
      env_.reset_all(obs_);
    }
  }

  agent::ObservationView<S> view() const {
    auto m = [](const MatX<S>& x) { return ConstMatMap<S>(x.data(), x.rows(), x.cols()); };
    return {m(obs_.proprio), m(obs_.depth), m(obs_.command), m(obs_.privileged)};
  }

  /// What the log's running means need to continue exactly: the episodes under way and the
  /// window of finished ones.
  template <class Archive>
  void statistics_fields(Archive& a) {
    std::vector<double> returns(returns_.begin(), returns_.end()),
        lengths(lengths_.begin(), lengths_.end());
    a.field("episode_return", episode_return_);
    a.field("episode_length", episode_length_);
    a.field("finished_returns", returns, /*resize=*/true);
    a.field("finished_lengths", lengths, /*resize=*/true);
    returns_.assign(returns.begin(), returns.end());
    lengths_.assign(lengths.begin(), lengths.end());
  }

  static double mean(const std::deque<double>& d) {
    double s = 0;
    for (double v : d) s += v;
    return d.empty() ? 0.0 : s / double(d.size());
  }

  // episode bookkeeping from one step: returns, lengths, term sums, how episodes ended
  template <class Rewards>
  void account(const env::StepInfo<S>& info, const Rewards& reward, IterationLog& log,
               std::vector<double>& term_sum) {
    const Index N = env_.num_envs();
    if (log.reason_names.empty())
      for (int r = 0; r <= int(env::Termination::blow_up); ++r) {
        log.reason_names.push_back(env::name_of(static_cast<env::Termination>(r)));
        log.reason_counts.push_back(0);
      }
    term_sum.resize(info.term_names.size(), 0.0);
    episode_return_ += reward;
    episode_length_.array() += S(1);
    if (info.terrain_level.size() == N)
      level_sum_ += info.terrain_level.template cast<double>().sum();
    for (Index e = 0; e < N; ++e) {
      const auto k = static_cast<std::size_t>(e);
      if (!(info.terminated[k] || info.truncated[k])) continue;
      returns_.push_back(episode_return_(e));
      lengths_.push_back(episode_length_(e));
      if (returns_.size() > cfg_.return_window) returns_.pop_front();
      if (lengths_.size() > cfg_.return_window) lengths_.pop_front();
      episode_return_(e) = 0;
      episode_length_(e) = 0;
      ++log.episodes;
      ++log.reason_counts[static_cast<std::size_t>(info.reason[k])];
      for (std::size_t i = 0; i < term_sum.size(); ++i)
        term_sum[i] += static_cast<double>(info.episode_term_sums(Index(i), e));
    }
  }

  Config cfg_;
  E& env_;
  amp::MotionLibrary expert_;
  agent::Model<S> model_;
  agent::Trainer<S> trainer_;
  agent::Rollout<S> rollout_;
  env::Observations<S> obs_;
  MatX<S> actions_, frame_;
  RowVecX<S> episode_return_, episode_length_;
  std::deque<double> returns_, lengths_;
  double level_sum_ = 0;
  std::int64_t env_steps_ = 0;
};

}  // namespace wmloco::train
