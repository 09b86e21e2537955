#pragma once
/// \file The training runner: collect T steps from any `env::Env` with the agent, compute
/// returns, run the joint update (PPO + world model + AMP), log, checkpoint — the same code for
/// WM-LOCO and the PPO baseline, so the comparison is matched by construction.
///
/// Data parallel over K ranks (a `core::Communicator`, e.g. dist::MpiCommunicator): each rank
/// steps its own env of N/K envs (global envs [rank·N/K, (rank+1)·N/K)); the update reduces
/// the gradients, statistics and logs over the ranks, so every rank holds the same weights —
/// checked after every iteration by comparing their hashes. Rank 0 writes the checkpoint (the
/// per-env agent state gathered from every rank, so its layout is a one-process run's); each
/// rank writes its env state into the checkpoint's `rank<r>/`.

#include <algorithm>
#include <atomic>
#include <chrono>
#include <deque>
#include <filesystem>
#include <fstream>
#include <functional>
#include <iostream>
#include <span>
#include <sstream>
#include <string>
#include <utility>
#include <vector>

#include <wmloco/agent.hpp>
#include <wmloco/core/checksum.hpp>
#include <wmloco/core/communicator.hpp>
#include <wmloco/core/products.hpp>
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
  /// Bit-identical weights on any thread count (`core::DeterministicProducts`): the agent's
  /// products in fixed blocks of single-threaded GEMMs instead of Eigen's threaded GEMM.
  bool deterministic = false;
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
  /// \param comm the ranks of a data-parallel run, each with its own `env` of as many envs
  Runner(const Config& cfg, const agent::Config& agent_cfg, E& env, amp::MotionLibrary expert,
         const core::Communicator& comm = core::single_process())
      : cfg_(cfg), env_(env), expert_(std::move(expert)), comm_(comm) {
    validate(cfg);
    auto a = agent_cfg;
    a.inputs = agent_inputs(env.spec(), agent_cfg.inputs);
    model_ = agent::make_model<S>(a);
    trainer_ = agent::make_trainer(model_, env.num_envs());
    rollout_ = agent::make_rollout(model_, env.num_envs());
    trainer_.comm = &comm_;
    trainer_.shard = core::Shard::of(env.num_envs(), comm_.rank(), comm_.size());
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
  /// Env steps of one iteration, over every rank.
  std::int64_t steps_per_iteration() const {
    return model_.cfg.ppo.steps_per_env * trainer_.shard.total;
  }

  /// Saves the agent and trainer (and the env, when it is checkpointable) into `dir`, as one
  /// unit: the checkpoint it replaces stays beside it as "<dir>.prev" (core::replace_directory).
  /// Without an env checkpoint, a resumed run restarts every episode: the weights continue
  /// exactly, the experience does not.
  /// With K ranks every rank calls it: rank 0 writes the agent, each rank its env's state.
  void save(const std::string& dir) {
    auto per_env = gathered_per_env_state();  // collective: before any rank writes
    auto write_own = [&](const std::string& tmp) {
      const std::string own = rank_directory(tmp);
      std::filesystem::create_directories(own);
      if constexpr (CheckpointableEnv<E>) env_.save_state(own, obs_);
      core::StateWriter w;
      statistics_fields(w);
      w.save(own + "/runner_state.bin");
    };
    if (comm_.rank() != 0) {
      comm_.barrier();  // rank 0 has made the fresh directory
      write_own(dir + ".tmp");
      comm_.barrier();  // before rank 0 puts it in place
      return;
    }
    core::replace_directory(dir, [&](const std::string& tmp) {
      comm_.barrier();
      swap_per_env_state(per_env);  // the checkpoint holds every rank's envs, in env order
      try {
        agent::save_checkpoint(tmp, model_, trainer_);
      } catch (...) {
        swap_per_env_state(per_env);
        throw;
      }
      swap_per_env_state(per_env);
      if (!comm_.single())
        core::write_file_atomic(tmp + "/ranks.txt", std::to_string(comm_.size()) + " " +
                                                        std::to_string(trainer_.shard.total) +
                                                        "\n");
      write_own(tmp);
      comm_.barrier();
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
      if (!agent::holds_checkpoint(prev)) throw;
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
    const Index T = model_.cfg.ppo.steps_per_env;
    level_sum_ = 0;
    if (model_.cfg.ppo.anneal_learning_rate)
      trainer_.adam.lr =
          ppo::annealed_learning_rate(model_.cfg.ppo, trainer_.iteration, cfg_.iterations);
    for (Index t = 0; t < T; ++t) {
      {
        const GemmThreads scope(cfg_.gemm_threads);
        const core::DeterministicProducts fixed(cfg_.deterministic);
        agent::act(model_, trainer_, rollout_, t, view(), actions_);
      }
      frame_ = obs_.proprio_frame;
      env_.step(actions_, obs_, info);
      agent::record(model_, trainer_, rollout_, t, frame_, info.amp_transition, info.reward,
                    info.terminated, info.truncated);
      account(info, trainer_.reward, log, term_sum);  // before any reward scaling
    }
    agent::compute_returns(model_, trainer_, rollout_, view());
    const Index all_envs = trainer_.shard.total;
    env_steps_ += T * all_envs;
    log.env_steps = env_steps_;
    log.collection_s = std::chrono::duration<double>(clock::now() - t0).count();
    // the logged statistics over every rank's envs: sums and counts, reduced at once
    term_sum.resize(info.term_names.size(), 0.0);
    std::vector<double> sums = {sum(returns_), double(returns_.size()), sum(lengths_),
                                double(lengths_.size()), level_sum_, double(log.episodes)};
    sums.insert(sums.end(), term_sum.begin(), term_sum.end());
    for (auto c : log.reason_counts) sums.push_back(double(c));
    comm_.allreduce_sum(std::span<double>(sums));
    log.mean_return = sums[1] > 0 ? sums[0] / sums[1] : 0.0;
    log.mean_episode_length = sums[3] > 0 ? sums[2] / sums[3] : 0.0;
    log.mean_terrain_level = sums[4] / double(T * all_envs);
    log.episodes = static_cast<std::int64_t>(sums[5]);
    log.term_names = info.term_names;
    log.term_means.resize(info.term_names.size());
    for (std::size_t i = 0; i < log.term_means.size(); ++i)
      log.term_means[i] = log.episodes > 0 ? sums[6 + i] / double(log.episodes) : 0;
    for (std::size_t i = 0; i < log.reason_counts.size(); ++i)
      log.reason_counts[i] = static_cast<std::int64_t>(sums[6 + term_sum.size() + i]);
    return log;
  }

  /// The second half of `step`: the update on the collected rollout, into `log`.
  void learn(IterationLog& log) {
    using clock = std::chrono::steady_clock;
    const auto t1 = clock::now();
    {
      const GemmThreads scope(cfg_.gemm_threads);
      const core::DeterministicProducts fixed(cfg_.deterministic);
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
      if (cfg_.time_budget_s > 0)  // the budget ends the run first when it is the shorter
        log.eta_s = std::min(log.eta_s, std::max(0.0, cfg_.time_budget_s - log.elapsed_s));
      check_ranks_agree();
      if (comm_.rank() == 0) on_log(log);
      const bool saved = trainer_.iteration % cfg_.save_interval == 0;
      if (saved) save(cfg_.run_dir + "/checkpoint");
      // the ranks stop together (a stop request or the budget, on any rank)
      if (comm_.any((stop != nullptr && stop->load()) ||
                    (cfg_.time_budget_s > 0 && log.elapsed_s + per_it > cfg_.time_budget_s))) {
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
    WMLOCO_REQUIRE(agent::holds_checkpoint(dir), "no checkpoint in '", dir, "'");
    int saved_ranks = 1;
    if (std::filesystem::exists(dir + "/ranks.txt")) {
      std::istringstream in(core::read_file(dir + "/ranks.txt", "checkpoint rank count"));
      Index saved_envs = 0;
      in >> saved_ranks >> saved_envs;
      WMLOCO_REQUIRE(in && saved_ranks >= 1, dir, "/ranks.txt: expected '<ranks> <envs>'");
      WMLOCO_REQUIRE(saved_envs == trainer_.shard.total, dir, ": a run of ", saved_envs,
                     " envs (", saved_ranks, " ranks of ", saved_envs / saved_ranks,
                     "); this one has ", trainer_.shard.total, " (", comm_.size(), " of ",
                     trainer_.shard.count, "): resume with env.num_envs = ", saved_envs);
    }
    // the checkpoint's per-env state is every rank's: load it whole, keep this rank's columns
    auto per_env = gathered_per_env_state();
    swap_per_env_state(per_env);
    try {
      agent::load_checkpoint(dir, model_, trainer_);
    } catch (...) {
      swap_per_env_state(per_env);
      throw;
    }
    for (auto& [loaded, local] : per_env)
      if (loaded->size() > 0) local = loaded->middleCols(trainer_.shard.first, local.cols());
    swap_per_env_state(per_env);
    env_steps_ = trainer_.iteration * steps_per_iteration();
    const bool same_ranks = saved_ranks == comm_.size();
    if (!same_ranks && comm_.rank() == 0)
      std::cout << "resuming a checkpoint of " << saved_ranks << " rank(s) on " << comm_.size()
                << ": the weights, optimisers and normalisers continue exactly; the envs' "
                   "states belong to the old ranks, so every episode restarts\n";
    const std::string own = rank_directory(dir);
    // the logged episode statistics (absent from checkpoints written before they were kept)
    if (same_ranks && std::filesystem::exists(own + "/runner_state.bin")) {
      core::StateReader r(own + "/runner_state.bin");
      statistics_fields(r);
      r.finish();
    }
    bool restored_env = false;
    if constexpr (CheckpointableEnv<E>) {
      if (same_ranks) {
        env_.load_state(own, obs_);
        restored_env = true;
      }
    }
    if (!restored_env) {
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

  /// Where this rank's env state goes in checkpoint `dir` (one process: `dir` itself).
  std::string rank_directory(const std::string& dir) const {
    return comm_.single() ? dir : dir + "/rank" + std::to_string(comm_.rank());
  }

  /// The trainer's per-env state ([rows × envs], one column per env), each beside its
  /// gathered copy over every rank [rows × all envs] (a copy of it with one rank).
  std::vector<std::pair<MatX<S>*, MatX<S>>> gathered_per_env_state() {
    auto& a = trainer_.actor;
    std::vector<std::pair<MatX<S>*, MatX<S>>> out;
    for (MatX<S>* m : {&a.world_model.deter, &a.world_model.stoch, &a.prev_action,
                       &a.action_history, &a.wm_pending, &trainer_.start, &trainer_.last_reward,
                       &trainer_.discounted_return}) {
      const auto all = comm_.allgather(std::span<const S>(m->data(), std::size_t(m->size())));
      out.emplace_back(m, ConstMatMap<S>(all.data(), m->rows(), m->cols() * comm_.size()));
    }
    return out;
  }
  static void swap_per_env_state(std::vector<std::pair<MatX<S>*, MatX<S>>>& state) {
    for (auto& [mine, all] : state) mine->swap(all);
  }

  /// A divergence of the ranks' weights (which identical reduced gradients rule out) stops the
  /// run on every rank with where they first differ.
  void check_ranks_agree() {
    if (comm_.single()) return;
    const auto& w = model_.arena.values();
    std::uint32_t crc = core::crc32c(w.data(), std::size_t(w.size()) * sizeof(S));
    const auto& mu = model_.proprio_normalizer.mean;
    crc = core::crc32c(mu.data(), std::size_t(mu.size()) * sizeof(S), crc);
    const auto hashes = comm_.allgather(std::uint64_t(crc));
    if (std::all_of(hashes.begin(), hashes.end(), [&](auto h) { return h == hashes[0]; }))
      return;
    // rank 0's weights to every rank: each finds its first differing tensor
    VecX<S> reference = w;
    comm_.broadcast(std::as_writable_bytes(std::span(reference.data(), std::size_t(w.size()))), 0);
    float first = -1, largest = 0;
    const auto& entries = model_.arena.entries();
    for (std::size_t i = 0; i < entries.size(); ++i) {
      const auto& e = entries[i];
      const float d = static_cast<float>(
          (w.segment(e.offset, e.rows * e.cols) - reference.segment(e.offset, e.rows * e.cols))
              .cwiseAbs()
              .maxCoeff());
      if (d > 0 && first < 0) first = float(i);
      largest = std::max(largest, d);
    }
    const float mine[2] = {first, largest};
    const auto all = comm_.allgather(std::span<const float>(mine));
    std::ostringstream why;
    for (int r = 1; r < comm_.size(); ++r) {
      const float f = all[std::size_t(2 * r)], d = all[std::size_t(2 * r + 1)];
      why << "; rank " << r << ": hash " << hashes[std::size_t(r)];
      if (f >= 0)
        why << ", first differing tensor '" << entries[std::size_t(f)].name << "', max |diff| "
            << d;
      else if (hashes[std::size_t(r)] != hashes[0])
        why << ", same weights (the proprio normaliser differs)";
    }
    WMLOCO_REQUIRE(false, "the ranks' weights diverged after iteration ", trainer_.iteration,
                   " (rank 0: hash ", hashes[0], why.str(),
                   "): a rank computed a different update; the run stops (the last checkpoint "
                   "is intact)");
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

  static double sum(const std::deque<double>& d) {
    double s = 0;
    for (double v : d) s += v;
    return s;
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
  const core::Communicator& comm_;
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
