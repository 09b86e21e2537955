#pragma once
/// \file The RSSM without a tape: the per-step posterior update the policy runs during
/// collection and deployment. It computes the same numbers as `observe_step` on the tape for
/// the same weights, inputs and noise (tested), from a workspace sized once.

#include <wmloco/nn/gru.hpp>
#include <wmloco/nn/layer_norm.hpp>
#include <wmloco/nn/linear.hpp>
#include <wmloco/nn/mlp.hpp>
#include <wmloco/rssm/model.hpp>

namespace wmloco::rssm {

/// The recurrent state of N envs (one column each).
template <Scalar S>
struct State {
  MatX<S> deter;  ///< h [deter × N]
  MatX<S> stoch;  ///< z [stoch_size × N]
};

/// Scratch of `observe` for up to `capacity` envs.
template <Scalar S>
struct Workspace {
  Index capacity = 0;
  MatX<S> input;            ///< [z; a] [stoch_size + action_input × capacity]
  MatX<S> hidden;           ///< [hidden × capacity]
  VecX<S> stats;            ///< LayerNorm statistics [2 · capacity]
  MatX<S> deter;            ///< h' [deter × capacity]
  MatX<S> posterior_input;  ///< [h'; e]
  MatX<S> posterior;        ///< [stats_size × capacity]
  nn::GruWorkspace<S> gru;
  nn::MlpWorkspace<S> head;
  nn::MlpWorkspace<S> feature;
};

template <Scalar S>
Workspace<S> make_workspace(const Config& cfg, const Weights& w, Index capacity) {
  WMLOCO_REQUIRE(capacity > 0, "rssm workspace capacity must be > 0, got ", capacity);
  Workspace<S> ws;
  ws.capacity = capacity;
  ws.input.resize(cfg.stoch_size() + cfg.action_input(), capacity);
  ws.hidden.resize(cfg.hidden, capacity);
  ws.stats.resize(2 * capacity);
  ws.deter.resize(cfg.deter, capacity);
  ws.posterior_input.resize(cfg.deter + cfg.embed, capacity);
  ws.posterior.resize(cfg.stats_size(), capacity);
  ws.gru = nn::make_workspace<S>(w.gru, capacity);
  ws.head = nn::make_workspace<S>(w.posterior, capacity);
  ws.feature = nn::make_workspace<S>(w.feature_head, capacity);
  return ws;
}

/// Sets the listed envs' state to a fresh episode's: h = tanh(h₀), z = 0.
template <Scalar S>
void reset(const Config&, const nn::ParamArena<S>& arena, const Weights& w, State<S>& s,
           std::span<const Index> envs) {
  const auto h0 = arena.value(w.initial).col(0).array().tanh().matrix();
  for (Index e : envs) {
    s.deter.col(e) = h0;
    s.stoch.col(e).setZero();
  }
}

/// The state of N fresh episodes.
template <Scalar S>
State<S> make_state(const Config& cfg, const nn::ParamArena<S>& arena, const Weights& w, Index n) {
  State<S> s{MatX<S>(cfg.deter, n), MatX<S>(cfg.stoch_size(), n)};
  std::vector<Index> all(static_cast<std::size_t>(n));
  for (Index i = 0; i < n; ++i) all[static_cast<std::size_t>(i)] = i;
  reset(cfg, arena, w, s, all);
  return s;
}

/// One posterior step for N envs in place: h ← f(h, z, a), z ← sample of q(z | h, e).
/// Envs that start an episode must have been `reset` first and get a zero previous action.
/// \param action a_{t−1} [action_input × N] \param embed e_t [embed × N]
/// \param noise  [noise_size × N] posterior draws; with `use_mean`, the Gaussian mean / the
///               categorical mode is used instead and the noise is ignored (deployment)
template <Scalar S>
void observe(const Config& cfg, const nn::ParamArena<S>& arena, const Weights& w, State<S>& s,
             ConstMatArg<S> action, ConstMatArg<S> embed, ConstMatArg<S> noise, bool use_mean,
             Workspace<S>& ws) {
  const Index n = embed.cols(), z = cfg.stoch_size();
  WMLOCO_CHECK(n <= ws.capacity, "rssm observe: ", n, " envs > workspace capacity ", ws.capacity);
  WMLOCO_CHECK_SIZE(s.deter.cols(), n, "rssm observe: state columns");
  WMLOCO_CHECK_SIZE(action.rows(), cfg.action_input(), "rssm observe: action rows");
  WMLOCO_CHECK_SIZE(embed.rows(), cfg.embed, "rssm observe: embedding rows");
  auto input = ws.input.leftCols(n);
  input.topRows(z) = s.stoch;
  input.bottomRows(cfg.action_input()) = action;
  auto hidden = ws.hidden.leftCols(n);
  nn::forward(arena, w.input, input, hidden);
  nn::forward(arena, w.input_norm, hidden, hidden, ws.stats.data());
  nn::activate_inplace(nn::Activation::silu, hidden);
  auto h = ws.deter.leftCols(n);
  nn::forward(arena, w.gru, hidden, s.deter, h, ws.gru);
  s.deter = h;
  auto post_in = ws.posterior_input.leftCols(n);
  post_in.topRows(cfg.deter) = s.deter;
  post_in.bottomRows(cfg.embed) = embed;
  auto post = ws.posterior.leftCols(n);
  nn::forward(arena, w.posterior, post_in, post, ws.head);
  if (cfg.latent == Latent::gaussian) {
    const auto mean = post.topRows(cfg.stoch).array();
    if (use_mean) {
      s.stoch = mean;
    } else {
      WMLOCO_CHECK_SIZE(noise.cols(), n, "rssm observe: noise columns");
      const auto raw = post.bottomRows(cfg.stoch).array();
      const auto std_dev = 2 * (raw * S(0.5)).logistic() + S(cfg.min_std);
      s.stoch = mean + std_dev * noise.array();
    }
    return;
  }
  // categorical: probabilities per group in place, then the draw (or the mode)
  for (Index b = 0; b < n; ++b)
    for (Index g = 0; g < cfg.groups; ++g) {
      auto logits = post.col(b).segment(g * cfg.classes, cfg.classes);
      const S top = logits.maxCoeff();
      logits = (logits.array() - top).exp().matrix();
      logits /= logits.sum();
      logits = (logits.array() * S(1 - cfg.unimix) + S(cfg.unimix / double(cfg.classes))).matrix();
    }
  if (use_mean) {
    s.stoch.setZero();
    for (Index b = 0; b < n; ++b)
      for (Index g = 0; g < cfg.groups; ++g) {
        Index k = 0;
        post.col(b).segment(g * cfg.classes, cfg.classes).maxCoeff(&k);
        s.stoch(g * cfg.classes + k, b) = 1;
      }
  } else {
    one_hot<S>(cfg, post, noise, s.stoch);
  }
}

/// f = g(h) for N envs. \param out [feature × N]
template <Scalar S, class Out>
void features(const Config&, const nn::ParamArena<S>& arena, const Weights& w, ConstMatArg<S> deter,
              Out&& out, Workspace<S>& ws) {
  nn::forward(arena, w.feature_head, deter, out, ws.feature);
}

}  // namespace wmloco::rssm
