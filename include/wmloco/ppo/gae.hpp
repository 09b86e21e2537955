#pragma once
/// \file Generalised advantage estimation (Schulman et al. 2016) over a [T × N] rollout, with
/// rsl_rl's time-out bootstrapping and advantage normalisation.

#include <cmath>
#include <span>
#include <type_traits>

#include <wmloco/core/check.hpp>
#include <wmloco/core/communicator.hpp>
#include <wmloco/core/eigen.hpp>

namespace wmloco::ppo {

/// Adds the bootstrap for episodes cut by the time limit, as rsl_rl does at collection time:
/// r_t ← r_t + γ·V(s_t)·timeout_t. (The value of the truncated state stands in for the value
/// of the unobserved next state.) All arguments [T × N].
template <Scalar S>
void bootstrap_time_outs(S gamma, MatArg<S> rewards, ConstMatArg<S> values,
                         ConstMatArg<S> time_outs) {
  WMLOCO_CHECK(values.rows() == rewards.rows() && values.cols() == rewards.cols(), "values shape");
  WMLOCO_CHECK(time_outs.rows() == rewards.rows() && time_outs.cols() == rewards.cols(),
               "time_outs shape");
  rewards.array() += gamma * values.array() * time_outs.array();
}

/// x ← (x − mean) / (std + 1e-8) over all its elements, std the unbiased estimate (torch.std);
/// with K ranks, mean and std are those of every rank's elements together.
template <class M>
void normalize(M&& x, const core::Communicator& comm = core::single_process()) {
  double moments[2] = {x.template cast<double>().sum(), static_cast<double>(x.size())};
  comm.allreduce_sum(std::span<double>(moments));
  const double count = moments[1];
  const double mean = moments[0] / count;
  double squares = (x.template cast<double>().array() - mean).square().sum();
  comm.allreduce_sum(std::span<double>(&squares, 1));
  const double var = count > 1 ? squares / (count - 1) : 0.0;
  using S = typename std::decay_t<M>::Scalar;
  x.array() = (x.array() - static_cast<S>(mean)) / static_cast<S>(std::sqrt(var) + 1e-8);
}

/// GAE: δ_t = r_t + γ(1−d_t)V_{t+1} − V_t, A_t = δ_t + γλ(1−d_t)A_{t+1}, R_t = A_t + V_t.
/// \param rewards    [T × N] (time-out bootstrap already added)
/// \param dones      [T × N] 1 where the episode ended at step t (terminated or timed out)
/// \param values     [T × N] V(s_t) from the rollout
/// \param last_values [1 × N] V(s_T) of the observation after the last step
/// \param returns    [T × N] out
/// \param advantages [T × N] out; normalised to zero mean, unit std (eps 1e-8) when `normalize`
template <Scalar S>
void compute_gae(S gamma, S lam, bool normalize, ConstMatArg<S> rewards, ConstMatArg<S> dones,
                 ConstMatArg<S> values, ConstMatArg<S> last_values, MatArg<S> returns,
                 MatArg<S> advantages) {
  const Index T = rewards.rows(), N = rewards.cols();
  WMLOCO_CHECK_SIZE(dones.rows(), T, "dones rows");
  WMLOCO_CHECK_SIZE(values.rows(), T, "values rows");
  WMLOCO_CHECK_SIZE(last_values.cols(), N, "last_values cols");
  WMLOCO_CHECK_SIZE(returns.rows(), T, "returns rows");
  WMLOCO_CHECK_SIZE(advantages.cols(), N, "advantages cols");
  for (Index n = 0; n < N; ++n) {
    S advantage = 0;
    for (Index t = T - 1; t >= 0; --t) {
      const S next_value = t == T - 1 ? last_values(0, n) : values(t + 1, n);
      const S not_done = S(1) - dones(t, n);
      const S delta = rewards(t, n) + not_done * gamma * next_value - values(t, n);
      advantage = delta + not_done * gamma * lam * advantage;
      returns(t, n) = advantage + values(t, n);
    }
  }
  advantages = returns - values;
  if (normalize) ppo::normalize(advantages);
}

}  // namespace wmloco::ppo
