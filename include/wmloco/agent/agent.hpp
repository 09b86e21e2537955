#pragma once
/// \file The agent's weights and its two forward paths: on the tape over a whole rollout
/// minibatch (training), and without a tape step by step (collection and deployment).
///
///   e_p = MLP(p̄_t)            (p̄: the normalised 5-frame proprio history)
///   e_d = ConvEncoder(d_t)     (the 1 × 18 × 32 depth image)
///   WM-LOCO: (h_t, z_t) = RSSM posterior step on e_t = [e_p; e_d]; f_t = g(h_t)
///   x_t = [e_p; c_t; e_d; f_t]  (the baseline drops f_t)
///   μ_t = MoE_actor(x_t), a_t ~ N(μ_t, σ²), V_t = MoE_critic([x_t; privileged_t])
///
/// A slower world model (rssm.interval = I > 1, WMP's reading): the RSSM steps only on control
/// steps k with k % I == 0, k counting the actor's steps since it was made (one phase shared by
/// all envs), with the last I actions a_{k−I} … a_{k−1} (oldest first) as its action input.
/// Between two world-model steps the policy sees f = g(h) of the latest one (stale by up to
/// I − 1 steps). An env whose episode restarts gets its state reset to the learned initial one
/// at once — so until the next world-model step its policy sees f = g(tanh(h₀)), not the old
/// episode's features — and is marked: its next world-model step starts from the initial state
/// with a zero action input (DreamerV3's is_first, accumulated over the interval). Collection
/// and the tape forward compute the same numbers (tested with resets mid-interval). I = 1 is
/// the paper's reading: the world model steps every control step with a_{k−1}.

#include <cmath>
#include <cstdint>
#include <string>
#include <vector>

#include <wmloco/agent/config.hpp>
#include <wmloco/amp/discriminator.hpp>
#include <wmloco/autodiff.hpp>
#include <wmloco/nn/arena.hpp>
#include <wmloco/nn/conv.hpp>
#include <wmloco/nn/gaussian.hpp>
#include <wmloco/nn/mlp.hpp>
#include <wmloco/nn/moe.hpp>
#include <wmloco/nn/normalizer.hpp>
#include <wmloco/rssm.hpp>

namespace wmloco::agent {

/// Handles of every learned tensor; `arena` is what the joint optimiser updates.
template <Scalar S>
struct Model {
  Config cfg;
  nn::ParamArena<S> arena;
  nn::Mlp proprio_encoder;
  nn::ConvEncoder depth_encoder;
  rssm::Weights world_model;  ///< registered only for WM-LOCO
  nn::Moe actor, critic;
  nn::DiagGaussian action_dist;
  nn::Normalizer<S> proprio_normalizer;
  // the discriminator has its own arena and optimiser (its loss is not part of PPO's clip)
  nn::ParamArena<S> amp_arena;
  amp::Discriminator<S> discriminator;
};

/// Builds and initialises a model (PyTorch's default initialisers, seeded by cfg.seed).
template <Scalar S>
Model<S> make_model(const Config& config) {
  Model<S> m;
  m.cfg = resolve(config);
  const auto& c = m.cfg;
  core::Rng rng(c.seed, 0xA6E17);
  if (c.has_proprio_encoder())
    m.proprio_encoder =
        nn::make_mlp(m.arena, "proprio_encoder",
                     nn::MlpConfig{c.inputs.proprio, c.proprio_encoder_hidden, c.proprio_embed,
                                   nn::Activation::elu, nn::Activation::elu},
                     rng);
  if (c.has_depth())
    m.depth_encoder = nn::make_conv_encoder(m.arena, "depth_encoder", c.inputs.depth, rng);
  if (c.has_world_model()) m.world_model = rssm::make_weights(c.world_model, m.arena, "wm", rng);
  m.actor = nn::make_moe(m.arena, "actor", c.actor, rng);
  m.critic = nn::make_moe(m.arena, "critic", c.critic, rng);
  if (c.orthogonal_init) {
    for (const auto& e : m.actor.experts) nn::init_orthogonal(m.arena, e, std::sqrt(2.0), 0.01, rng);
    for (const auto& e : m.critic.experts) nn::init_orthogonal(m.arena, e, std::sqrt(2.0), 1.0, rng);
  }
  m.action_dist = nn::make_diag_gaussian(m.arena, "action",
                                         nn::GaussianConfig{c.inputs.action, c.init_action_std});
  m.proprio_normalizer = nn::Normalizer<S>(c.inputs.proprio);
  m.proprio_normalizer.clip = static_cast<S>(c.observation_clip);
  if (c.gymnasium_normalizer) {
    m.proprio_normalizer.eps = 0;
    m.proprio_normalizer.variance_eps = S(1e-8);
  }
  if (c.use_amp) m.discriminator = amp::make_discriminator(c.amp, m.amp_arena, "amp", rng);
  return m;
}

// ---- training path (tape) -----------------------------------------------------------------

/// The steps t ∈ [0, steps) of a sequence on which the world model steps, when its step 0 is
/// the actor's step k₀ with k₀ % interval == phase: those with (phase + t) % interval == 0.
inline std::vector<Index> world_model_steps(Index phase, Index interval, Index steps) {
  WMLOCO_CHECK(interval >= 1 && phase >= 0 && phase < interval, "agent: phase ", phase,
               " of interval ", interval);
  std::vector<Index> out;
  for (Index t = (interval - phase) % interval; t < steps; t += interval) out.push_back(t);
  return out;
}

/// A minibatch of B envs × T steps, time-major ([· × T·B], step t = columns [t·B, (t+1)·B)).
/// With rssm.interval I > 1 the world-model columns (`world_model_steps(phase, I, T)`) are
/// picked out of the per-step ones; the other steps' `prev_actions` and `wm_noise` are unused.
template <Scalar S>
struct Batch {
  Index steps = 0, envs = 0;
  Index phase = 0;  ///< the actor's step counter at step 0, modulo rssm.interval
  MatX<S> proprio, proprio_frame, depth, command, privileged;  ///< observations (normalised)
  MatX<S> actions;                                             ///< a_t [action × T·B]
  MatX<S> prev_actions;  ///< the world model's action input at t [action_input × T·B]: a_{t−1}
                         ///< (I = 1), a_{t−I} … a_{t−1} oldest first (I > 1)
  MatX<S> starts;        ///< [1 × T·B] 1 on the first step of an episode
  /// [1 × T·B], I > 1 only: 1 where an episode started since the last world-model step, up to
  /// and including step t (taken before step t's world-model step: its accumulated is_first)
  MatX<S> wm_starts;
  MatX<S> wm_noise;                      ///< [noise_size × T·B] posterior draws of collection
  MatX<S> wm_reward;                     ///< [1 × T·B] reward target of the world model
  MatX<S> initial_deter, initial_stoch;  ///< RSSM state before step 0 [· × B]
};

/// What the tape forward returns.
struct Forward {
  autodiff::Var mean;              ///< [action × T·B]
  autodiff::Var value;             ///< [1 × T·B]
  autodiff::Var world_model_loss;  ///< [1 × 1], WM-LOCO only
  rssm::LossTerms world_model;     ///< WM-LOCO only
};

/// The h each policy column sees with rssm.interval > 1 [deter × T·B]: that of the latest
/// world-model step at or before it (`initial` before the first), or tanh(h₀) for an env whose
/// episode started since then — what `policy_step` reads from the actor state.
template <Scalar S>
autodiff::Var policy_deter(Model<S>& m, autodiff::Tape<S>& t, const Batch<S>& b,
                           const std::vector<Index>& wm_steps, autodiff::Var initial,
                           const rssm::Unroll& u) {
  namespace ad = autodiff;
  const Index envs = b.envs;
  const auto h0 = ad::tanh(t, nn::param(t, m.arena, m.world_model.initial));
  const auto pending = t.view(b.wm_starts);
  std::vector<ad::Var> columns;
  ad::Var latest = initial;
  std::size_t next = 0;
  for (Index k = 0; k < b.steps; ++k) {
    if (next < wm_steps.size() && wm_steps[next] == k) {
      latest = u.steps[next++].state.deter;
      columns.push_back(latest);
      continue;
    }
    if (b.wm_starts.middleCols(k * envs, envs).isZero()) {
      columns.push_back(latest);
      continue;
    }
    const auto start = ad::slice_cols(t, pending, k * envs, envs);
    const auto keep = ad::affine(t, start, S(-1), S(1));
    columns.push_back(ad::add(t, ad::mul(t, latest, keep), ad::matmul(t, h0, start)));
  }
  return ad::concat_cols(t, std::span<const ad::Var>(columns));
}

/// The tape forward over a minibatch. The tape views `b` (no copy): `b` must outlive every use
/// of the graph, backward included.
template <Scalar S>
Forward forward(Model<S>& m, autodiff::Tape<S>& t, const Batch<S>& b) {
  namespace ad = autodiff;
  const auto& c = m.cfg;
  const Index cols = b.steps * b.envs;
  const auto e_p = c.has_proprio_encoder()
                       ? nn::forward(t, m.arena, m.proprio_encoder, t.view(b.proprio))
                       : t.view(b.proprio);
  std::vector<ad::Var> policy_parts{e_p};
  if (c.inputs.command > 0) policy_parts.push_back(t.view(b.command));
  ad::Var e_d{};
  if (c.has_depth()) {
    e_d = nn::forward(t, m.arena, m.depth_encoder, t.view(b.depth));
    policy_parts.push_back(e_d);
  }
  Forward out;
  if (c.has_world_model()) {
    const Index interval = c.world_model.interval, envs = b.envs;
    const bool every = interval == 1;
    // the world model's steps, and the per-step inputs at those steps only (I = 1: all of them)
    const auto wm_steps = world_model_steps(b.phase, interval, b.steps);
    WMLOCO_CHECK(!wm_steps.empty(), "agent forward: ", b.steps, " steps at phase ", b.phase,
                 " hold no world-model step of rssm.interval ", interval);
    const auto at_wm_steps = [&](ad::Var x) {
      if (every) return x;
      std::vector<ad::Var> parts;
      for (Index k : wm_steps) parts.push_back(ad::slice_cols(t, x, k * envs, envs));
      return ad::concat_cols(t, std::span<const ad::Var>(parts));
    };
    const auto embed = ad::concat_rows(t, {e_p, e_d});
    std::vector<ad::Var> embeds;
    for (Index k : wm_steps) embeds.push_back(ad::slice_cols(t, embed, k * envs, envs));
    const rssm::TapeState initial{t.view(b.initial_deter), t.view(b.initial_stoch)};
    // the noise of the world-model steps, gathered into the tape (its blocks never move)
    const auto noise = at_wm_steps(t.view(b.wm_noise));
    const auto u =
        rssm::unroll(c.world_model, t, m.arena, m.world_model, initial,
                     std::span<const ad::Var>(embeds), at_wm_steps(t.view(b.prev_actions)),
                     every ? t.view(b.starts) : at_wm_steps(t.view(b.wm_starts)), t.value(noise));
    auto deter = u.deter;
    if (!every) deter = policy_deter(m, t, b, wm_steps, initial.deter, u);
    if (c.detach_features) deter = ad::stop_gradient(t, deter);
    policy_parts.push_back(rssm::features(c.world_model, t, m.arena, m.world_model, deter));
    out.world_model = rssm::world_model_loss(
        c.world_model, t, m.arena, m.world_model, u,
        rssm::Targets{at_wm_steps(t.view(b.proprio_frame)), at_wm_steps(t.view(b.depth)),
                      at_wm_steps(t.view(b.wm_reward))});
    out.world_model_loss = out.world_model.total;
  }
  const auto x = policy_parts.size() == 1
                     ? policy_parts.front()
                     : ad::concat_rows(t, std::span<const ad::Var>(policy_parts));
  out.mean = nn::forward(t, m.arena, m.actor, x);
  // the critic's view of the shared features; detached, the value loss trains the critic alone
  const auto shared = c.value_trains_encoders ? x : ad::stop_gradient(t, x);
  const auto critic_in =
      c.inputs.privileged > 0 ? ad::concat_rows(t, {shared, t.view(b.privileged)}) : shared;
  out.value = nn::forward(t, m.arena, m.critic, critic_in);
  WMLOCO_CHECK_SIZE(t.cols(out.mean), cols, "agent forward: batch columns");
  return out;
}

// ---- collection and deployment path (no tape) -----------------------------------------------

/// Per-env recurrent state and the previous action. `policy_step` reads `prev_action` (a_{k−1},
/// which the caller sets after each step; zero after a reset) and counts the steps.
template <Scalar S>
struct ActorState {
  rssm::State<S> world_model;  ///< WM-LOCO only
  MatX<S> prev_action;         ///< [action × N]
  std::int64_t step = 0;       ///< control steps since the state was made (the world model's phase)
  /// rssm.interval I > 1 only: a_{k−I} … a_{k−1} oldest first [action·I × N] once step k has
  /// pushed `prev_action` in (zeros after a reset)
  MatX<S> action_history;
  /// rssm.interval > 1 only: [1 × N] 1 where an episode started since the last world-model step
  /// (that step then starts from the initial state with a zero action input)
  MatX<S> wm_pending;
};

/// Whether the next `policy_step` of `s` is a world-model step (every step for interval 1).
template <Scalar S>
bool world_model_step(const Model<S>& m, const ActorState<S>& s) {
  return m.cfg.has_world_model() && s.step % m.cfg.world_model.interval == 0;
}

/// The world model's action input at the latest `policy_step`: the action history (interval
/// > 1, zeroed there for pending envs), or `prev_action` (interval 1, until the caller sets it).
template <Scalar S>
const MatX<S>& world_model_action(const Model<S>& m, const ActorState<S>& s) {
  return m.cfg.world_model.interval > 1 && m.cfg.has_world_model() ? s.action_history
                                                                   : s.prev_action;
}

/// Scratch of `act`, sized once for up to `capacity` envs.
template <Scalar S>
struct ActWorkspace {
  Index capacity = 0;
  MatX<S> proprio;  ///< normalised history
  nn::MlpWorkspace<S> proprio_encoder;
  nn::ConvNetWorkspace<S> depth_encoder;
  rssm::Workspace<S> world_model;
  MatX<S> embed;      ///< [e_p; e_d], the world model's input
  MatX<S> wm_action;  ///< interval > 1: the action history with the pending envs' zeroed
  MatX<S> policy_input, critic_input;
  nn::MoeWorkspace<S> actor, critic;
};

template <Scalar S>
ActWorkspace<S> make_act_workspace(const Model<S>& m, Index capacity) {
  const auto& c = m.cfg;
  ActWorkspace<S> ws;
  ws.capacity = capacity;
  ws.proprio.resize(c.inputs.proprio, capacity);
  if (c.has_proprio_encoder())
    ws.proprio_encoder = nn::make_workspace<S>(m.proprio_encoder, capacity);
  if (c.has_depth()) ws.depth_encoder = nn::make_workspace<S>(m.depth_encoder, capacity);
  if (c.has_world_model())
    ws.world_model = rssm::make_workspace<S>(c.world_model, m.world_model, capacity);
  if (c.has_world_model() && c.world_model.interval > 1)
    ws.wm_action.resize(c.world_model.action_input(), capacity);
  ws.policy_input.resize(c.policy_input(), capacity);
  ws.critic_input.resize(c.critic.in, capacity);
  ws.embed.resize(c.proprio_features() + c.depth_embed(), capacity);
  ws.actor = nn::make_workspace<S>(m.actor, capacity);
  ws.critic = nn::make_workspace<S>(m.critic, capacity);
  return ws;
}

template <Scalar S>
ActorState<S> make_actor_state(const Model<S>& m, Index envs) {
  ActorState<S> s;
  if (m.cfg.has_world_model())
    s.world_model = rssm::make_state(m.cfg.world_model, m.arena, m.world_model, envs);
  s.prev_action = MatX<S>::Zero(m.cfg.inputs.action, envs);
  if (m.cfg.has_world_model() && m.cfg.world_model.interval > 1) {
    s.action_history = MatX<S>::Zero(m.cfg.world_model.action_input(), envs);
    s.wm_pending = MatX<S>::Ones(1, envs);  // fresh episodes
  }
  return s;
}

/// Restarts the listed envs' memory (their episodes were reset): the world model's state is
/// the initial one from now on (what the policy sees until the next world-model step), the
/// actions are forgotten, and with interval > 1 the env is marked for that next step.
template <Scalar S>
void reset(const Model<S>& m, ActorState<S>& s, std::span<const Index> envs) {
  if (m.cfg.has_world_model())
    rssm::reset(m.cfg.world_model, m.arena, m.world_model, s.world_model, envs);
  for (Index e : envs) {
    s.prev_action.col(e).setZero();
    if (s.action_history.size() > 0) s.action_history.col(e).setZero();
    if (s.wm_pending.size() > 0) s.wm_pending(0, e) = 1;
  }
}

/// Raw observations of N envs as the agent consumes them (views of the env's matrices).
template <Scalar S>
struct ObservationView {
  ConstMatMap<S> proprio, depth, command, privileged;
};

/// The policy's distribution mean and the value for N envs, advancing the recurrent state and
/// the step counter. The proprio history is normalised with the running statistics (not
/// updated here). With rssm.interval > 1 it first pushes `s.prev_action` into the action
/// history, steps the world model only on its steps (`world_model_step`) and otherwise reuses
/// the latest h (see the file comment).
/// \param wm_noise [noise_size × N] posterior draws (read on world-model steps only);
///        `deterministic` uses the posterior mean
/// \param mean [action × N], value [1 × N] (may be empty for deployment: then not computed)
template <Scalar S>
void policy_step(const Model<S>& m, ActorState<S>& s, const ObservationView<S>& obs,
                 ConstMatArg<S> wm_noise, bool deterministic, MatArg<S> mean, MatArg<S> value,
                 ActWorkspace<S>& ws) {
  const auto& c = m.cfg;
  const Index n = obs.proprio.cols();
  WMLOCO_CHECK(n <= ws.capacity, "agent act: ", n, " envs > workspace capacity ", ws.capacity);
  auto proprio = ws.proprio.leftCols(n);
  if (c.normalize_proprio)
    m.proprio_normalizer.apply(obs.proprio, proprio);
  else
    proprio = obs.proprio;
  auto x = ws.policy_input.leftCols(n);
  const Index pe = c.proprio_features(), de = c.depth_embed(), cmd = c.inputs.command;
  if (c.has_proprio_encoder())
    nn::forward(m.arena, m.proprio_encoder, proprio, x.topRows(pe), ws.proprio_encoder);
  else
    x.topRows(pe) = proprio;
  x.middleRows(pe, cmd) = obs.command;
  if (c.has_depth())
    x.middleRows(pe + cmd, de) =
        nn::forward(m.arena, m.depth_encoder, obs.depth, ws.depth_encoder);
  if (c.has_world_model()) {
    const Index interval = c.world_model.interval, a = c.inputs.action;
    if (interval > 1) {
      // envs restarted since the last world-model step hold the initial state of the current
      // weights (an update may have moved h₀ since their reset), as the tape's start gives it
      WMLOCO_CHECK_SIZE(s.wm_pending.cols(), n, "agent act: pending starts columns");
      for (Index e = 0; e < n; ++e)
        if (s.wm_pending(0, e) != S(0))
          rssm::reset(c.world_model, m.arena, m.world_model, s.world_model,
                      std::span<const Index>(&e, 1));
      // a_{k−1} joins the history: blocks move one place towards the front (oldest first)
      auto& hist = s.action_history;
      WMLOCO_CHECK_SIZE(hist.cols(), n, "agent act: action history columns");
      for (Index i = 0; i + 1 < interval; ++i)
        hist.middleRows(i * a, a) = hist.middleRows((i + 1) * a, a);
      hist.bottomRows(a) = s.prev_action;
    }
    if (s.step % interval == 0) {
      auto embed = ws.embed.leftCols(n);
      embed.topRows(pe) = x.topRows(pe);
      embed.bottomRows(de) = x.middleRows(pe + cmd, de);
      if (interval == 1) {
        rssm::observe(c.world_model, m.arena, m.world_model, s.world_model, s.prev_action, embed,
                      wm_noise, deterministic, ws.world_model);
      } else {
        // envs restarted since the last world-model step: their state is the initial one (set
        // above), their action input is zero (as observe_step's start does on the tape)
        auto action = ws.wm_action.leftCols(n);
        action = s.action_history;
        for (Index e = 0; e < n; ++e)
          if (s.wm_pending(0, e) != S(0)) action.col(e).setZero();
        rssm::observe(c.world_model, m.arena, m.world_model, s.world_model, action, embed, wm_noise,
                      deterministic, ws.world_model);
        s.wm_pending.setZero();
      }
    }
    rssm::features(c.world_model, m.arena, m.world_model, s.world_model.deter,
                   x.bottomRows(c.world_model.feature), ws.world_model);
  }
  nn::forward(m.arena, m.actor, x, mean, ws.actor);
  if (value.size() > 0) {
    auto ci = ws.critic_input.leftCols(n);
    ci.topRows(x.rows()) = x;
    if (c.inputs.privileged > 0) ci.bottomRows(c.inputs.privileged) = obs.privileged;
    nn::forward(m.arena, m.critic, ci, value, ws.critic);
  }
  ++s.step;
}

}  // namespace wmloco::agent
