#pragma once
/// \file Rollout storage for T steps of N envs, the input of one PPO (+ world model) update.
///
/// Per-step scalars are [T × N] matrices (row t = step t). Vector data is [dim × (T·N)] with the
/// column of (t, n) at t·N + n, so step t of every env is one contiguous block `block(t)` — what
/// a recurrent model consumes step by step — and a minibatch of envs keeps its whole sequences.

#include <vector>

#include <wmloco/core/check.hpp>
#include <wmloco/core/eigen.hpp>

namespace wmloco::ppo {

template <Scalar S>
struct Storage {
  Index steps = 0, envs = 0;
  std::vector<MatX<S>> observations;  ///< per observation group: [dim_g × T·N]
  MatX<S> actions;                    ///< [A × T·N] sampled actions
  MatX<S> action_mean, action_std;    ///< [A × T·N] the policy's distribution (for the KL)
  MatX<S> rewards;                    ///< [T × N]
  MatX<S> dones;                      ///< [T × N] 1 if the episode ended at step t
  MatX<S> time_outs;                  ///< [T × N] 1 if it ended by the time limit
  MatX<S> episode_starts;             ///< [T × N] 1 if step t is the first of an episode
  MatX<S> values;                     ///< [T × N] V(s_t)
  MatX<S> log_probs;                  ///< [T × N] log π(a_t | s_t)
  MatX<S> returns, advantages;        ///< [T × N] filled by compute_gae

  Storage() = default;
  Storage(Index steps_, Index envs_, const std::vector<Index>& observation_dims, Index action_dim)
      : steps(steps_), envs(envs_) {
    WMLOCO_REQUIRE(steps_ > 0 && envs_ > 0, "Storage: steps and envs must be > 0, got ", steps_,
                   " x ", envs_);
    for (Index d : observation_dims) observations.push_back(MatX<S>::Zero(d, steps_ * envs_));
    actions = action_mean = action_std = MatX<S>::Zero(action_dim, steps_ * envs_);
    rewards = dones = time_outs = episode_starts = values = log_probs = returns = advantages =
        MatX<S>::Zero(steps_, envs_);
  }

  /// The columns of step t (all envs) in a [dim × T·N] field.
  template <class M>
  static auto block(M& field, Index t, Index envs) {
    return field.middleCols(t * envs, envs);
  }
  auto observation_block(std::size_t group, Index t) { return block(observations[group], t, envs); }
  auto action_block(Index t) { return block(actions, t, envs); }
};

/// Env indices of each minibatch for one epoch of a recurrent agent: a random permutation of [0, N) cut into
/// `mini_batches` equal parts (N must divide evenly, as rsl_rl's recurrent generator needs).
namespace detail {
/// A random permutation of [0, n) cut into `parts` equal parts (Fisher–Yates).
template <class Rng>
std::vector<std::vector<Index>> shuffled_parts(Index n, Index parts, Rng& rng) {
  std::vector<Index> perm(static_cast<std::size_t>(n));
  for (Index i = 0; i < n; ++i) perm[static_cast<std::size_t>(i)] = i;
  for (Index i = n - 1; i > 0; --i)
    std::swap(perm[static_cast<std::size_t>(i)],
              perm[static_cast<std::size_t>(rng.below(static_cast<std::uint64_t>(i + 1)))]);
  const Index size = n / parts;
  std::vector<std::vector<Index>> out(static_cast<std::size_t>(parts));
  for (Index b = 0; b < parts; ++b)
    out[static_cast<std::size_t>(b)].assign(perm.begin() + b * size, perm.begin() + (b + 1) * size);
  return out;
}
}  // namespace detail

template <class Rng>
std::vector<std::vector<Index>> env_minibatches(Index envs, Index mini_batches, Rng& rng) {
  WMLOCO_REQUIRE(mini_batches >= 1 && envs % mini_batches == 0,
                 "ppo.mini_batches must divide the number of envs evenly: ", envs, " envs, ",
                 mini_batches, " minibatches");
  return detail::shuffled_parts(envs, mini_batches, rng);
}

/// Sample indices of each minibatch for one epoch of a feed-forward agent: a random permutation
/// of the T·N samples [0, samples) cut into `mini_batches` equal parts (rsl_rl's and CleanRL's
/// generators; the samples must divide evenly).
template <class Rng>
std::vector<std::vector<Index>> sample_minibatches(Index samples, Index mini_batches, Rng& rng) {
  WMLOCO_REQUIRE(mini_batches >= 1 && samples % mini_batches == 0,
                 "ppo.mini_batches must divide the samples per iteration (steps_per_env x envs) "
                 "evenly: ", samples, " samples, ", mini_batches, " minibatches");
  return detail::shuffled_parts(samples, mini_batches, rng);
}

}  // namespace wmloco::ppo
