#pragma once
/// \file The PPO objective on the tape (Schulman et al. 2017), exactly as rsl_rl computes it:
/// clipped surrogate, clipped value loss and entropy bonus, combined into one scalar.

#include <wmloco/autodiff/elementwise.hpp>
#include <wmloco/autodiff/reduce.hpp>
#include <wmloco/ppo/config.hpp>

namespace wmloco::ppo {

/// What the minibatch brings from the rollout (constants, [1 × B] each).
template <Scalar S>
struct LossTargets {
  autodiff::Var old_log_prob;  ///< log π_old(a | s)
  autodiff::Var advantages;    ///< normalised GAE advantages
  autodiff::Var returns;       ///< GAE returns (value targets)
  autodiff::Var old_values;    ///< V_old(s)
};

/// The loss nodes, so the caller can read each term.
struct LossTerms {
  autodiff::Var total;      ///< surrogate + c_v·value − c_e·entropy, [1 × 1]
  autodiff::Var surrogate;  ///< mean(max(−A·ρ, −A·clip(ρ, 1 − ε, 1 + ε))), [1 × 1]
  autodiff::Var value;  ///< mean(max((V − R)², (V_clip − R)²)) or mean((V − R)²), [1 × 1]
  autodiff::Var entropy;  ///< mean entropy of the current policy, [1 × 1]
};

/// Builds the PPO loss from the current policy's log-probabilities, values and entropies of the
/// minibatch's actions.
/// \param log_prob [1 × B] log π(a | s) under the current weights
/// \param values   [1 × B] V(s) under the current weights
/// \param entropy  [1 × B] entropy of π(· | s)
template <Scalar S>
LossTerms ppo_loss(const Config& cfg, autodiff::Tape<S>& t, autodiff::Var log_prob,
                   autodiff::Var values, autodiff::Var entropy, const LossTargets<S>& in) {
  namespace ad = autodiff;
  const S eps = static_cast<S>(cfg.clip_param);
  const auto ratio = ad::exp(t, ad::sub(t, log_prob, in.old_log_prob));
  const auto neg_adv = ad::neg(t, in.advantages);
  const auto surrogate = ad::mul(t, neg_adv, ratio);
  const auto surrogate_clipped = ad::mul(t, neg_adv, ad::clamp(t, ratio, S(1) - eps, S(1) + eps));
  const auto surrogate_loss = ad::mean(t, ad::maximum(t, surrogate, surrogate_clipped));

  const auto value_error = ad::square(t, ad::sub(t, values, in.returns));
  ad::Var value_loss;
  if (cfg.use_clipped_value_loss) {
    const auto clipped =
        ad::add(t, in.old_values, ad::clamp(t, ad::sub(t, values, in.old_values), -eps, eps));
    const auto clipped_error = ad::square(t, ad::sub(t, clipped, in.returns));
    value_loss = ad::mean(t, ad::maximum(t, value_error, clipped_error));
  } else {
    value_loss = ad::mean(t, value_error);
  }
  const auto entropy_mean = ad::mean(t, entropy);
  auto total = ad::add(t, surrogate_loss, ad::scale(t, value_loss, S(cfg.value_loss_coef)));
  total = ad::sub(t, total, ad::scale(t, entropy_mean, S(cfg.entropy_coef)));
  return {total, surrogate_loss, value_loss, entropy_mean};
}

}  // namespace wmloco::ppo
