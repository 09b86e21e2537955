#pragma once
/// \file The AMP discriminator (Peng et al. 2021, as WMP / amp_rsl_rl use it): a ReLU MLP on
/// normalised transition pairs (s, s′), the least-squares GAN loss with a gradient penalty on
/// expert samples, and the style reward.
///
///   L_D   = ½·(mean (D(expert) − 1)² + mean (D(policy) + 1)²) + λ·mean ‖∇ₓD(expert)‖²
///   r_amp = scale · max(0, 1 − ¼·(D(s, s′) − 1)²)
///
/// ∇ₓD is built on the tape from ordinary ops: ReLU's derivative is a piecewise-constant mask
/// m = 1[u > 0], so ∇ₓD = W₁ᵀ(m₁ ⊙ W₂ᵀ(m₂ ⊙ w_outᵀ)) is exact and differentiable in the weights.

#include <string>
#include <vector>

#include <wmloco/autodiff.hpp>
#include <wmloco/nn/arena.hpp>
#include <wmloco/nn/mlp.hpp>
#include <wmloco/nn/normalizer.hpp>

namespace wmloco::amp {

struct DiscriminatorConfig {
  Index state = 30;                      ///< one AMP state (G1 12-DoF: 30)
  std::vector<Index> hidden{1024, 512};  ///< WMP / amp_rsl_rl
  double gradient_penalty = 10.0;        ///< λ
  double reward_scale = 0.01;            ///< WMP's style-reward coefficient
  double learning_rate = 1e-4;           ///< the discriminator's own Adam (not KL-adapted)
};

inline void validate(const DiscriminatorConfig& c) {
  WMLOCO_REQUIRE(c.state > 0, "amp.state must be > 0, got ", c.state);
  WMLOCO_REQUIRE(!c.hidden.empty(), "amp.hidden must list at least one layer");
  for (Index h : c.hidden) WMLOCO_REQUIRE(h > 0, "amp.hidden sizes must be > 0, got ", h);
  WMLOCO_REQUIRE(c.gradient_penalty >= 0, "amp.gradient_penalty must be >= 0, got ",
                 c.gradient_penalty);
  WMLOCO_REQUIRE(c.reward_scale >= 0, "amp.reward_scale must be >= 0, got ", c.reward_scale);
  WMLOCO_REQUIRE(c.learning_rate > 0, "amp.learning_rate must be > 0, got ", c.learning_rate);
}

/// The discriminator's tensors ("<prefix>.net") and its input normaliser over single states.
template <Scalar S>
struct Discriminator {
  DiscriminatorConfig cfg;
  nn::Mlp net;                   ///< [2·state] → hidden (ReLU) → 1
  nn::Normalizer<S> normalizer;  ///< running statistics of AMP states (policy and expert)
};

template <Scalar S>
Discriminator<S> make_discriminator(const DiscriminatorConfig& cfg, nn::ParamArena<S>& arena,
                                    const std::string& prefix, core::Rng& rng) {
  validate(cfg);
  return {cfg,
          nn::make_mlp(arena, prefix + ".net",
                       nn::MlpConfig{2 * cfg.state, cfg.hidden, 1, nn::Activation::relu}, rng),
          nn::Normalizer<S>(cfg.state)};
}

/// Normalises each half of transition pairs [2·state × B] with the state normaliser.
template <Scalar S>
MatX<S> normalize_pairs(const Discriminator<S>& d, ConstMatArg<S> pairs) {
  const Index n = d.cfg.state;
  WMLOCO_CHECK_SIZE(pairs.rows(), 2 * n, "AMP transition pairs rows");
  MatX<S> out(pairs.rows(), pairs.cols());
  d.normalizer.apply(pairs.topRows(n), out.topRows(n));
  d.normalizer.apply(pairs.bottomRows(n), out.bottomRows(n));
  return out;
}

/// D(x) on the tape and, when `input_gradient` is set, ∇ₓD as a tape node too.
struct DiscriminatorOutput {
  autodiff::Var score;           ///< [1 × B]
  autodiff::Var input_gradient;  ///< [2·state × B], valid when requested
};

template <Scalar S>
DiscriminatorOutput forward(autodiff::Tape<S>& t, nn::ParamArena<S>& arena,
                            const Discriminator<S>& d, autodiff::Var x, bool input_gradient) {
  namespace ad = autodiff;
  std::vector<ad::Var> masks, weights;
  for (const auto& layer : d.net.linears) weights.push_back(nn::param(t, arena, layer.w));
  ad::Var h = x;
  const std::size_t hidden = d.net.linears.size() - 1;
  for (std::size_t i = 0; i < hidden; ++i) {
    const auto& l = d.net.linears[i];
    const auto pre = ad::linear(t, weights[i], h, nn::param(t, arena, l.b));
    if (input_gradient) masks.push_back(ad::step_mask(t, pre));
    h = ad::relu(t, pre);
  }
  const auto& out = d.net.linears.back();
  DiscriminatorOutput o{ad::linear(t, weights.back(), h, nn::param(t, arena, out.b)), {}};
  if (input_gradient) {
    // ∂D/∂h_last = w_outᵀ for every sample, then back through each mask and weight
    const Index batch = t.cols(x);
    auto g = ad::matmul_tn(t, weights.back(), t.constant(MatX<S>::Ones(1, batch)));
    for (std::size_t i = hidden; i-- > 0;)
      g = ad::matmul_tn(t, weights[i], ad::mul(t, masks[i], g));
    o.input_gradient = g;
  }
  return o;
}

/// The discriminator loss terms ([1 × 1] each).
struct DiscriminatorLoss {
  autodiff::Var total, expert, policy, gradient_penalty;
};

/// L_D on normalised expert and policy transition pairs (constants [2·state × B]).
template <Scalar S>
DiscriminatorLoss discriminator_loss(autodiff::Tape<S>& t, nn::ParamArena<S>& arena,
                                     const Discriminator<S>& d, autodiff::Var expert,
                                     autodiff::Var policy) {
  namespace ad = autodiff;
  const auto e = forward(t, arena, d, expert, d.cfg.gradient_penalty > 0);
  const auto p = forward(t, arena, d, policy, false);
  DiscriminatorLoss l;
  l.expert = ad::mean(t, ad::square(t, ad::affine(t, e.score, S(1), S(-1))));
  l.policy = ad::mean(t, ad::square(t, ad::affine(t, p.score, S(1), S(1))));
  l.total = ad::scale(t, ad::add(t, l.expert, l.policy), S(0.5));
  if (d.cfg.gradient_penalty > 0) {
    // λ · mean over samples of ‖∇ₓD‖²
    const auto sq = ad::sum(t, ad::square(t, e.input_gradient));
    l.gradient_penalty = ad::scale(t, sq, S(d.cfg.gradient_penalty / double(t.cols(expert))));
    l.total = ad::add(t, l.total, l.gradient_penalty);
  }
  return l;
}

/// The style reward of policy transitions without a tape: scale·max(0, 1 − ¼(D − 1)²).
/// \param pairs raw (unnormalised) (s, s′) [2·state × B] \param reward [1 × B] out
template <Scalar S>
void style_reward(const nn::ParamArena<S>& arena, const Discriminator<S>& d, ConstMatArg<S> pairs,
                  MatArg<S> reward, nn::MlpWorkspace<S>& ws) {
  WMLOCO_CHECK_SIZE(reward.cols(), pairs.cols(), "AMP style reward columns");
  const MatX<S> x = normalize_pairs(d, pairs);
  MatX<S> score(1, pairs.cols());
  nn::forward(arena, d.net, x, score, ws);
  reward = (S(1) - S(0.25) * (score.array() - S(1)).square()).max(S(0)) *
           static_cast<S>(d.cfg.reward_scale);
}

}  // namespace wmloco::amp
