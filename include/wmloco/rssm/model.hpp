#pragma once
/// \file The RSSM (Hafner et al. 2019; DreamerV3 formulation as WMP uses it) on the tape:
/// its weights, the transition h_t = f(h_{t−1}, z_{t−1}, a_{t−1}), the prior p(z_t | h_t), the
/// posterior q(z_t | h_t, e_t), the decoders of (h_t, z_t) and the feature head f_t = g(h_t).
///
///   x_t   = SiLU(LN(W_in · [z_{t−1}; a_{t−1}]))
///   h_t   = LN-GRU(x_t, h_{t−1})
///   prior = MLP_p(h_t),  posterior = MLP_q([h_t; e_t])   (one LN-SiLU hidden layer each)
///   Gaussian z: stats = [μ; s], σ = 2·sigmoid(s/2) + min_std, z = μ + σ ⊙ ε
///   categorical z: stats = logits of `groups` × `classes`, probs mixed 1 % with uniform,
///                  z = onehot + probs − sg(probs) (straight-through)
///
/// An episode start resets (h, z, a) of that sample to (tanh(h₀), 0, 0), h₀ learned.

#include <string>
#include <type_traits>
#include <vector>

#include <wmloco/autodiff.hpp>
#include <wmloco/core/rng.hpp>
#include <wmloco/nn/arena.hpp>
#include <wmloco/nn/conv.hpp>
#include <wmloco/nn/gru.hpp>
#include <wmloco/nn/layer_norm.hpp>
#include <wmloco/nn/linear.hpp>
#include <wmloco/nn/mlp.hpp>
#include <wmloco/rssm/config.hpp>

namespace wmloco::rssm {

/// Handles of every RSSM tensor in an arena (names under "<prefix>.").
struct Weights {
  nn::Linear input;  ///< [z; a] → hidden, no bias (LayerNorm follows)
  nn::LayerNorm input_norm;
  nn::Gru gru;
  nn::Mlp prior;                  ///< h → hidden → stats
  nn::Mlp posterior;              ///< [h; e] → hidden → stats
  nn::Param initial;              ///< [deter × 1], h₀ = tanh(initial)
  nn::Mlp proprio_decoder;        ///< [h; z] → p̂
  nn::ConvDecoder depth_decoder;  ///< [h; z] → d̂ (C·H·W)
  nn::Mlp reward_decoder;         ///< [h; z] → r̂
  nn::Mlp feature_head;           ///< h → f = g(h)
};

/// Registers the RSSM's tensors and initialises them (PyTorch's defaults; h₀ = 0).
template <Scalar S>
Weights make_weights(const Config& cfg, nn::ParamArena<S>& arena, const std::string& prefix,
                     core::Rng& rng) {
  validate(cfg);
  using nn::Activation;
  const auto head = [&](Index in, Index out) {
    return nn::MlpConfig{in,   {cfg.hidden}, out, Activation::silu, Activation::none,
                         true, cfg.ln_eps};
  };
  const auto decoder = [&](Index out) {
    return nn::MlpConfig{cfg.feat_size(),  cfg.decoder_hidden, out,
                         Activation::silu, Activation::none,   true,
                         cfg.ln_eps};
  };
  Weights w;
  w.input = nn::make_linear(
      arena, prefix + ".input",
      nn::LinearConfig{cfg.stoch_size() + cfg.action_input(), cfg.hidden, false}, rng);
  w.input_norm = nn::make_layer_norm(arena, prefix + ".input_norm",
                                     nn::LayerNormConfig{cfg.hidden, cfg.ln_eps, true});
  w.gru =
      nn::make_gru(arena, prefix + ".gru", nn::GruConfig{cfg.hidden, cfg.deter, cfg.ln_eps}, rng);
  w.prior = nn::make_mlp(arena, prefix + ".prior", head(cfg.deter, cfg.stats_size()), rng);
  w.posterior = nn::make_mlp(arena, prefix + ".posterior",
                             head(cfg.deter + cfg.embed, cfg.stats_size()), rng);
  w.initial = arena.add(prefix + ".initial", cfg.deter, 1);
  w.proprio_decoder = nn::make_mlp(arena, prefix + ".proprio_decoder", decoder(cfg.proprio), rng);
  w.depth_decoder = nn::make_conv_decoder(arena, prefix + ".depth_decoder",
                                          nn::ConvDecoderConfig{cfg.feat_size(), cfg.depth}, rng);
  w.reward_decoder = nn::make_mlp(arena, prefix + ".reward_decoder", decoder(1), rng);
  w.feature_head =
      nn::make_mlp(arena, prefix + ".feature_head",
                   nn::MlpConfig{cfg.deter, cfg.feature_hidden, cfg.feature, Activation::elu}, rng);
  return w;
}

/// The recurrent state on the tape: h [deter × B], z [stoch_size × B].
struct TapeState {
  autodiff::Var deter, stoch;
};

/// One observed step: the new state and the two distributions' statistics [stats_size × B].
struct TapeStep {
  TapeState state;
  autodiff::Var prior, posterior;
};

namespace detail {

/// x ⊙ keep + init·start for a per-sample 0/1 start row; init is [rows × 1] or invalid (zero).
template <Scalar S>
autodiff::Var reset(autodiff::Tape<S>& t, autodiff::Var x, autodiff::Var keep, autodiff::Var start,
                    autodiff::Var init) {
  const auto kept = autodiff::mul(t, x, keep);
  if (!init.valid()) return kept;
  return autodiff::add(t, kept, autodiff::matmul(t, init, start));
}

}  // namespace detail

/// tanh(h₀) for every sample: [deter × batch].
template <Scalar S>
autodiff::Var initial_deter(const Config&, autodiff::Tape<S>& t, nn::ParamArena<S>& arena,
                            const Weights& w, Index batch) {
  const auto h0 = autodiff::tanh(t, nn::param(t, arena, w.initial));
  return autodiff::matmul(t, h0, t.constant(MatX<S>::Ones(1, batch)));
}

/// The initial state of `batch` fresh episodes: (tanh(h₀), 0).
template <Scalar S>
TapeState initial_state(const Config& cfg, autodiff::Tape<S>& t, nn::ParamArena<S>& arena,
                        const Weights& w, Index batch) {
  return {initial_deter(cfg, t, arena, w, batch),
          t.constant(MatX<S>::Zero(cfg.stoch_size(), batch))};
}

/// σ of the Gaussian latent from its raw statistic: 2·sigmoid(s/2) + min_std.
template <Scalar S>
autodiff::Var gaussian_std(const Config& cfg, autodiff::Tape<S>& t, autodiff::Var raw) {
  namespace ad = autodiff;
  return ad::affine(t, ad::sigmoid(t, ad::scale(t, raw, S(0.5))), S(2), S(cfg.min_std));
}

/// Categorical probabilities [groups·classes × B] from logits, mixed with the uniform
/// distribution: (1 − unimix)·softmax + unimix / classes.
template <Scalar S>
autodiff::Var categorical_probs(const Config& cfg, autodiff::Tape<S>& t, autodiff::Var logits) {
  namespace ad = autodiff;
  const Index batch = t.cols(logits);
  const auto grouped = ad::reshape(t, logits, cfg.classes, cfg.groups * batch);
  const auto probs = ad::affine(t, ad::softmax(t, grouped), S(1 - cfg.unimix),
                                S(cfg.unimix / double(cfg.classes)));
  return ad::reshape(t, probs, cfg.groups * cfg.classes, batch);
}

/// Draws the noise of posterior samples: standard normals (Gaussian latent) or uniforms in
/// [0, 1) (categorical latent), in column order. \param noise [noise_size × B], written
template <class M>
void draw_noise(const Config& cfg, M&& noise, core::Rng& rng) {
  using S = typename std::decay_t<M>::Scalar;
  WMLOCO_CHECK_SIZE(noise.rows(), cfg.noise_size(), "rssm draw_noise: rows");
  if (cfg.latent == Latent::gaussian)
    rng.fill_normal(noise);
  else
    rng.fill_uniform(noise, S(0), S(1));
}

/// Inverse-CDF one-hot draws: for each group the first class whose cumulative probability
/// exceeds the uniform draw. \param probs [groups·classes × B] \param uniform [groups × B]
template <Scalar S, class P, class U, class O>
void one_hot(const Config& cfg, const P& probs, const U& uniform, O&& out) {
  out.setZero();
  for (Index b = 0; b < probs.cols(); ++b)
    for (Index g = 0; g < cfg.groups; ++g) {
      S acc = 0;
      Index k = 0;
      for (; k + 1 < cfg.classes; ++k) {
        acc += probs(g * cfg.classes + k, b);
        if (uniform(g, b) < acc) break;
      }
      out(g * cfg.classes + k, b) = 1;
    }
}

/// A sample of z from statistics and explicit noise [noise_size × B]: standard normal draws
/// for the Gaussian (z = μ + σ ⊙ ε), uniform [0, 1) draws per group for the categorical
/// (inverse-CDF one-hot, straight-through). The noise is an input so that the update replays
/// exactly the latents the policy saw during collection.
template <Scalar S>
autodiff::Var sample(const Config& cfg, autodiff::Tape<S>& t, autodiff::Var stats,
                     ConstMatArg<S> noise) {
  namespace ad = autodiff;
  const Index batch = t.cols(stats);
  WMLOCO_CHECK_SIZE(noise.rows(), cfg.noise_size(), "rssm sample: noise rows");
  WMLOCO_CHECK_SIZE(noise.cols(), batch, "rssm sample: noise cols");
  if (cfg.latent == Latent::gaussian) {
    const auto mean = ad::slice_rows(t, stats, 0, cfg.stoch);
    const auto std_dev = gaussian_std(cfg, t, ad::slice_rows(t, stats, cfg.stoch, cfg.stoch));
    return ad::add(t, mean, ad::mul(t, std_dev, t.constant(noise)));
  }
  const auto probs = categorical_probs(cfg, t, stats);
  MatX<S> onehot(t.rows(probs), batch);
  one_hot<S>(cfg, t.value(probs), noise, onehot);
  return ad::add(t, t.constant(onehot), ad::sub(t, probs, ad::stop_gradient(t, probs)));
}

/// KL(q ‖ p) per sample [1 × B] between posterior and prior statistics.
template <Scalar S>
autodiff::Var kl_divergence(const Config& cfg, autodiff::Tape<S>& t, autodiff::Var posterior,
                            autodiff::Var prior) {
  namespace ad = autodiff;
  if (cfg.latent == Latent::gaussian) {
    const auto part = [&](autodiff::Var stats, bool std_part) {
      const auto x = ad::slice_rows(t, stats, std_part ? cfg.stoch : 0, cfg.stoch);
      return std_part ? gaussian_std(cfg, t, x) : x;
    };
    return ad::gaussian_kl(t, part(posterior, false), part(posterior, true), part(prior, false),
                           part(prior, true));
  }
  const auto q = categorical_probs(cfg, t, posterior);
  const auto p = categorical_probs(cfg, t, prior);
  return ad::sum_cols(t, ad::mul(t, q, ad::sub(t, ad::log(t, q), ad::log(t, p))));
}

/// One posterior step on the tape.
/// \param prev   the state after step t − 1 [deter × B], [stoch × B]
/// \param action a_{t−1} [action_input × B] (constant)
/// \param embed  e_t [embed × B]
/// \param start  [1 × B] constant, 1 where step t starts an episode (resets h, z, a first)
/// \param noise  [noise_size × B] the draws of the posterior sample (see `sample`)
template <Scalar S>
TapeStep observe_step(const Config& cfg, autodiff::Tape<S>& t, nn::ParamArena<S>& arena,
                      const Weights& w, const TapeState& prev, autodiff::Var action,
                      autodiff::Var embed, autodiff::Var start, ConstMatArg<S> noise) {
  namespace ad = autodiff;
  WMLOCO_CHECK_SIZE(t.rows(embed), cfg.embed, "rssm observe_step: embedding rows");
  WMLOCO_CHECK_SIZE(t.rows(action), cfg.action_input(), "rssm observe_step: action rows");
  const Index batch = t.cols(embed);
  const auto keep = ad::affine(t, start, S(-1), S(1));
  const auto h0 = ad::tanh(t, nn::param(t, arena, w.initial));
  const auto h_prev = detail::reset(t, prev.deter, keep, start, h0);
  const auto z_prev = detail::reset(t, prev.stoch, keep, start, ad::Var{});
  const auto a_prev = ad::mul(t, action, keep);
  const auto x = ad::silu(
      t, nn::forward(t, arena, w.input_norm,
                     nn::forward(t, arena, w.input, ad::concat_rows(t, {z_prev, a_prev}))));
  const auto h = nn::forward(t, arena, w.gru, x, h_prev);
  const auto prior = nn::forward(t, arena, w.prior, h);
  const auto posterior = nn::forward(t, arena, w.posterior, ad::concat_rows(t, {h, embed}));
  const auto z = sample(cfg, t, posterior, noise);
  WMLOCO_CHECK_SIZE(t.cols(z), batch, "rssm observe_step: batch");
  return {{h, z}, prior, posterior};
}

/// f_t = g(h_t): what the policy sees of the world model. [feature × B]
template <Scalar S>
autodiff::Var features(const Config&, autodiff::Tape<S>& t, nn::ParamArena<S>& arena,
                       const Weights& w, autodiff::Var deter) {
  return nn::forward(t, arena, w.feature_head, deter);
}

/// The decoders' outputs for a batch of states.
struct Reconstruction {
  autodiff::Var proprio;  ///< [proprio × B]
  autodiff::Var depth;    ///< [C·H·W × B]
  autodiff::Var reward;   ///< [1 × B]
};

template <Scalar S>
Reconstruction decode(const Config&, autodiff::Tape<S>& t, nn::ParamArena<S>& arena,
                      const Weights& w, const TapeState& s) {
  const auto feat = autodiff::concat_rows(t, {s.deter, s.stoch});
  return {nn::forward(t, arena, w.proprio_decoder, feat),
          nn::forward(t, arena, w.depth_decoder, feat),
          nn::forward(t, arena, w.reward_decoder, feat)};
}

}  // namespace wmloco::rssm
