#pragma once
/// \file Sequence unroll with episode resets and the world-model loss (WM-LOCO Eq. wm-loss):
///   L_WM = MSE(p̂, p) + MSE(d̂, d) + MSE(r̂, r) + β·KL(q ‖ p)
/// with DreamerV3 / WMP's KL balancing and free nats as options (Config).

#include <limits>
#include <span>
#include <vector>

#include <wmloco/rssm/model.hpp>

namespace wmloco::rssm {

/// A sequence of T steps of B samples on the tape, time-major: step t of a `[· × T·B]` node is
/// its columns [t·B, (t + 1)·B).
struct Unroll {
  std::vector<TapeStep> steps;
  autodiff::Var deter, stoch;      ///< [deter × T·B], [stoch × T·B]
  autodiff::Var prior, posterior;  ///< [stats × T·B]
};

/// Observes T steps from `initial` (the state carried in from before the sequence).
/// \param embeds  T embeddings [embed × B]
/// \param actions a_{t−1} of every step [action_input × T·B] (constant)
/// \param starts  [1 × T·B] (constant) episode-start flags
/// \param noise   [noise_size × T·B] the posterior draws of every step
template <Scalar S>
Unroll unroll(const Config& cfg, autodiff::Tape<S>& t, nn::ParamArena<S>& arena, const Weights& w,
              const TapeState& initial, std::span<const autodiff::Var> embeds,
              autodiff::Var actions, autodiff::Var starts, ConstMatArg<S> noise) {
  namespace ad = autodiff;
  const Index steps = static_cast<Index>(embeds.size());
  WMLOCO_CHECK(steps > 0, "rssm unroll: no steps");
  const Index batch = t.cols(embeds[0]);
  WMLOCO_CHECK_SIZE(t.cols(actions), steps * batch, "rssm unroll: action columns");
  WMLOCO_CHECK_SIZE(t.cols(starts), steps * batch, "rssm unroll: start columns");
  WMLOCO_CHECK_SIZE(noise.cols(), steps * batch, "rssm unroll: noise columns");
  Unroll u;
  u.steps.reserve(static_cast<std::size_t>(steps));
  TapeState state = initial;
  for (Index k = 0; k < steps; ++k) {
    const auto a = ad::slice_cols(t, actions, k * batch, batch);
    const auto s = ad::slice_cols(t, starts, k * batch, batch);
    u.steps.push_back(observe_step(cfg, t, arena, w, state, a, embeds[static_cast<std::size_t>(k)],
                                   s, noise.middleCols(k * batch, batch)));
    state = u.steps.back().state;
  }
  std::vector<ad::Var> h, z, prior, post;
  for (const auto& s : u.steps) {
    h.push_back(s.state.deter);
    z.push_back(s.state.stoch);
    prior.push_back(s.prior);
    post.push_back(s.posterior);
  }
  u.deter = ad::concat_cols(t, std::span<const ad::Var>(h));
  u.stoch = ad::concat_cols(t, std::span<const ad::Var>(z));
  u.prior = ad::concat_cols(t, std::span<const ad::Var>(prior));
  u.posterior = ad::concat_cols(t, std::span<const ad::Var>(post));
  return u;
}

/// What the decoders are trained to reproduce, time-major like the unroll (constants).
struct Targets {
  autodiff::Var proprio;  ///< [proprio × T·B]
  autodiff::Var depth;    ///< [C·H·W × T·B], [0, 1] depth
  autodiff::Var reward;   ///< [1 × T·B]
};

/// The loss nodes ([1 × 1] each). With KL balancing, `kl` is dyn·KL_dyn + rep·KL_rep and the
/// two parts are reported separately; without it, `kl` is KL(q‖p) and the total carries β·kl.
/// Free nats floor `kl` (and its parts) per sample; `kl_raw` is the mean KL(q‖p) without the
/// floor, what a log should show: a floored KL reads the floor whatever the posterior does.
struct LossTerms {
  autodiff::Var total, proprio, depth, reward, kl, kl_raw;
  autodiff::Var kl_dyn, kl_rep;  ///< valid only with kl_balancing
};

/// L_WM over an unroll. Decoders run once over all T·B states.
template <Scalar S>
LossTerms world_model_loss(const Config& cfg, autodiff::Tape<S>& t, nn::ParamArena<S>& arena,
                           const Weights& w, const Unroll& u, const Targets& target) {
  namespace ad = autodiff;
  const auto rec = decode(cfg, t, arena, w, TapeState{u.deter, u.stoch});
  LossTerms l;
  l.proprio = ad::mse(t, rec.proprio, target.proprio);
  l.depth = ad::mse(t, rec.depth, target.depth);
  l.reward = ad::mse(t, rec.reward, target.reward);
  const S inf = std::numeric_limits<S>::infinity();
  const auto floor = [&](ad::Var kl) {  // free nats per sample, then the mean
    return ad::mean(t, cfg.free_nats > 0 ? ad::clamp(t, kl, S(cfg.free_nats), inf) : kl);
  };
  ad::Var kl_term;
  if (cfg.kl_balancing) {
    // per sample; the dyn pass holds the posterior fixed, so its values are KL(q‖p)'s
    const auto kl_dyn = kl_divergence(cfg, t, ad::stop_gradient(t, u.posterior), u.prior);
    l.kl_raw = ad::mean(t, kl_dyn);
    l.kl_dyn = cfg.free_nats > 0 ? floor(kl_dyn) : l.kl_raw;
    l.kl_rep = floor(kl_divergence(cfg, t, u.posterior, ad::stop_gradient(t, u.prior)));
    kl_term = ad::add(t, ad::scale(t, l.kl_dyn, S(cfg.dyn_scale)),
                      ad::scale(t, l.kl_rep, S(cfg.rep_scale)));
    l.kl = kl_term;
  } else {
    const auto kl = kl_divergence(cfg, t, u.posterior, u.prior);  // per sample
    l.kl_raw = ad::mean(t, kl);
    l.kl = cfg.free_nats > 0 ? floor(kl) : l.kl_raw;
    kl_term = ad::scale(t, l.kl, S(cfg.beta));
  }
  auto total = ad::add(t, ad::scale(t, l.proprio, S(cfg.proprio_scale)),
                       ad::scale(t, l.depth, S(cfg.depth_scale)));
  total = ad::add(t, total, ad::scale(t, l.reward, S(cfg.reward_scale)));
  l.total = ad::add(t, total, kl_term);
  return l;
}

}  // namespace wmloco::rssm
