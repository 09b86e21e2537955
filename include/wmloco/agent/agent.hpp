#pragma once
/// \file The agent's weights and its two forward paths: on the tape over a whole rollout
/// minibatch (training), and without a tape step by step (collection and deployment).
///
///   e_p = MLP(p̄_t)            (p̄: the normalised 5-frame proprio history)
///   e_d = ConvEncoder(d_t)     (the 1 × 18 × 32 depth image)
///   WM-LOCO: (h_t, z_t) = RSSM posterior step on e_t = [e_p; e_d]; f_t = g(h_t)
///   x_t = [e_p; c_t; e_d; f_t]  (the baseline drops f_t)
///   μ_t = MoE_actor(x_t), a_t ~ N(μ_t, σ²), V_t = MoE_critic([x_t; privileged_t])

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
  WMLOCO_REQUIRE(!c.has_world_model() || c.world_model.interval == 1,
                 "agent: rssm.interval > 1 (WMP's slower world model) is not supported by the "
                 "agent yet, got ",
                 c.world_model.interval);
  core::Rng rng(c.seed, 0xA6E17);
  m.proprio_encoder =
      nn::make_mlp(m.arena, "proprio_encoder",
                   nn::MlpConfig{c.inputs.proprio, c.proprio_encoder_hidden, c.proprio_embed,
                                 nn::Activation::elu, nn::Activation::elu},
                   rng);
  m.depth_encoder = nn::make_conv_encoder(m.arena, "depth_encoder", c.inputs.depth, rng);
  if (c.has_world_model()) m.world_model = rssm::make_weights(c.world_model, m.arena, "wm", rng);
  m.actor = nn::make_moe(m.arena, "actor", c.actor, rng);
  m.critic = nn::make_moe(m.arena, "critic", c.critic, rng);
  m.action_dist = nn::make_diag_gaussian(m.arena, "action",
                                         nn::GaussianConfig{c.inputs.action, c.init_action_std});
  m.proprio_normalizer = nn::Normalizer<S>(c.inputs.proprio);
  if (c.use_amp) m.discriminator = amp::make_discriminator(c.amp, m.amp_arena, "amp", rng);
  return m;
}

// ---- training path (tape) -----------------------------------------------------------------

/// A minibatch of B envs × T steps, time-major ([· × T·B], step t = columns [t·B, (t+1)·B)).
template <Scalar S>
struct Batch {
  Index steps = 0, envs = 0;
  MatX<S> proprio, proprio_frame, depth, command, privileged;  ///< observations (normalised)
  MatX<S> actions, prev_actions;         ///< a_t and a_{t−1} [action × T·B]
  MatX<S> starts;                        ///< [1 × T·B] 1 on the first step of an episode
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

/// The tape forward over a minibatch. The tape views `b` (no copy): `b` must outlive every use
/// of the graph, backward included.
template <Scalar S>
Forward forward(Model<S>& m, autodiff::Tape<S>& t, const Batch<S>& b) {
  namespace ad = autodiff;
  const auto& c = m.cfg;
  const Index cols = b.steps * b.envs;
  const auto e_p = nn::forward(t, m.arena, m.proprio_encoder, t.view(b.proprio));
  const auto e_d = nn::forward(t, m.arena, m.depth_encoder, t.view(b.depth));
  std::vector<ad::Var> policy_parts{e_p, t.view(b.command), e_d};
  Forward out;
  if (c.has_world_model()) {
    const auto embed = ad::concat_rows(t, {e_p, e_d});
    std::vector<ad::Var> embeds;
    for (Index k = 0; k < b.steps; ++k)
      embeds.push_back(ad::slice_cols(t, embed, k * b.envs, b.envs));
    const rssm::TapeState initial{t.view(b.initial_deter), t.view(b.initial_stoch)};
    const auto u = rssm::unroll(c.world_model, t, m.arena, m.world_model, initial,
                                std::span<const ad::Var>(embeds), t.view(b.prev_actions),
                                t.view(b.starts), b.wm_noise);
    const auto deter = c.detach_features ? ad::stop_gradient(t, u.deter) : u.deter;
    policy_parts.push_back(rssm::features(c.world_model, t, m.arena, m.world_model, deter));
    out.world_model = rssm::world_model_loss(
        c.world_model, t, m.arena, m.world_model, u,
        rssm::Targets{t.view(b.proprio_frame), t.view(b.depth), t.view(b.wm_reward)});
    out.world_model_loss = out.world_model.total;
  }
  const auto x = ad::concat_rows(t, std::span<const ad::Var>(policy_parts));
  out.mean = nn::forward(t, m.arena, m.actor, x);
  const auto critic_in =
      c.inputs.privileged > 0 ? ad::concat_rows(t, {x, t.view(b.privileged)}) : x;
  out.value = nn::forward(t, m.arena, m.critic, critic_in);
  WMLOCO_CHECK_SIZE(t.cols(out.mean), cols, "agent forward: batch columns");
  return out;
}

// ---- collection and deployment path (no tape) -----------------------------------------------

/// Per-env recurrent state and the previous action.
template <Scalar S>
struct ActorState {
  rssm::State<S> world_model;  ///< WM-LOCO only
  MatX<S> prev_action;         ///< [action × N]
};

/// Scratch of `act`, sized once for up to `capacity` envs.
template <Scalar S>
struct ActWorkspace {
  Index capacity = 0;
  MatX<S> proprio;  ///< normalised history
  nn::MlpWorkspace<S> proprio_encoder;
  nn::ConvNetWorkspace<S> depth_encoder;
  rssm::Workspace<S> world_model;
  MatX<S> embed;  ///< [e_p; e_d], the world model's input
  MatX<S> policy_input, critic_input;
  nn::MoeWorkspace<S> actor, critic;
};

template <Scalar S>
ActWorkspace<S> make_act_workspace(const Model<S>& m, Index capacity) {
  const auto& c = m.cfg;
  ActWorkspace<S> ws;
  ws.capacity = capacity;
  ws.proprio.resize(c.inputs.proprio, capacity);
  ws.proprio_encoder = nn::make_workspace<S>(m.proprio_encoder, capacity);
  ws.depth_encoder = nn::make_workspace<S>(m.depth_encoder, capacity);
  if (c.has_world_model())
    ws.world_model = rssm::make_workspace<S>(c.world_model, m.world_model, capacity);
  ws.policy_input.resize(c.policy_input(), capacity);
  ws.critic_input.resize(c.critic.in, capacity);
  ws.embed.resize(c.proprio_embed + c.depth_embed(), capacity);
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
  return s;
}

/// Restarts the listed envs' memory (their episodes were reset).
template <Scalar S>
void reset(const Model<S>& m, ActorState<S>& s, std::span<const Index> envs) {
  if (m.cfg.has_world_model())
    rssm::reset(m.cfg.world_model, m.arena, m.world_model, s.world_model, envs);
  for (Index e : envs) s.prev_action.col(e).setZero();
}

/// Raw observations of N envs as the agent consumes them (views of the env's matrices).
template <Scalar S>
struct ObservationView {
  ConstMatMap<S> proprio, depth, command, privileged;
};

/// The policy's distribution mean and the value for N envs, advancing the recurrent state.
/// The proprio history is normalised with the running statistics (not updated here).
/// \param wm_noise [noise_size × N] posterior draws; `deterministic` uses the posterior mean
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
  const Index pe = c.proprio_embed, de = c.depth_embed(), cmd = c.inputs.command;
  nn::forward(m.arena, m.proprio_encoder, proprio, x.topRows(pe), ws.proprio_encoder);
  x.middleRows(pe, cmd) = obs.command;
  const auto e_d = nn::forward(m.arena, m.depth_encoder, obs.depth, ws.depth_encoder);
  x.middleRows(pe + cmd, de) = e_d;
  if (c.has_world_model()) {
    auto embed = ws.embed.leftCols(n);
    embed.topRows(pe) = x.topRows(pe);
    embed.bottomRows(de) = e_d;
    rssm::observe(c.world_model, m.arena, m.world_model, s.world_model, s.prev_action, embed,
                  wm_noise, deterministic, ws.world_model);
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
}

}  // namespace wmloco::agent
