#pragma once
/// \file The two agents of the paper's matched comparison: WM-LOCO (encoders + RSSM + f = g(h)
/// + MoE actor-critic) and the PPO baseline (the same with the world-model pathway and its loss
/// removed). Everything else — encoders, MoE, AMP, hyper-parameters — is shared by construction.

#include <string>
#include <vector>

#include <wmloco/agent/method.hpp>
#include <wmloco/amp/discriminator.hpp>
#include <wmloco/core/check.hpp>
#include <wmloco/nn/adam.hpp>
#include <wmloco/nn/conv.hpp>
#include <wmloco/nn/moe.hpp>
#include <wmloco/ppo/config.hpp>
#include <wmloco/rssm/config.hpp>

namespace wmloco::agent {

/// Observation sizes the agent is built for (the env's spec, copied by the caller).
struct Inputs {
  Index proprio = 5 * 45;    ///< the 5-frame history, flattened
  Index proprio_frame = 45;  ///< one frame: the world model's proprio target
  Index command = 3;
  Index privileged = 0;  ///< extra critic inputs (0 = symmetric actor-critic)
  Index action = 12;
  Index amp_state = 30;
  nn::ConvEncoderConfig depth{};  ///< 1 × 18 × 32 by default; 0 × 0 pixels: no depth input
};

struct Config {
  Method method = Method::wmloco;
  Inputs inputs{};
  // shared encoders
  std::vector<Index> proprio_encoder_hidden{256};
  /// 0: no shared proprio encoder — the actor and the critic each read the normalised
  /// proprioception itself, so nothing but the log-std is shared (CleanRL's separate networks)
  Index proprio_embed = 128;
  // the world model (WM-LOCO only); embed/action/proprio are set from the inputs
  rssm::Config world_model{};
  double world_model_coef = 1.0;  ///< weight of L_WM in the joint objective (the paper: 1)
  /// PPO gradients through f = g(h) into the RSSM: the paper co-trains end-to-end (false);
  /// WMP stops the gradient (true).
  bool detach_features = false;
  /// the inference policy (evaluation, deployment, ONNX) feeds the world model a posterior
  /// draw, as collection does (true), or the posterior mean (false). The mean puts the GRU on
  /// states training never visits: trained WM-LOCO policies cross 2–66 % of the Easy stairs
  /// with it and 70–76 % with draws (docs/results/stairs/README.md, session 21)
  bool sample_latent_when_acting = true;
  /// the value loss's gradient through the critic into the shared encoders (proprio, depth,
  /// RSSM features): the paper's shared backbone trains on it (true); false detaches the
  /// critic's input, so the encoders learn from the policy and world-model losses only
  bool value_trains_encoders = true;
  // actor-critic
  // the paper gives no sizes: 4 experts of [256, 128] each (one expert of rsl_rl's
  // [512, 256, 128] costs as much as three of these, and four of those would dominate the update)
  nn::MoeConfig actor{.in = 0, .out = 0, .experts = 4, .expert_hidden = {256, 128}};
  nn::MoeConfig critic{.in = 0, .out = 1, .experts = 4, .expert_hidden = {256, 128}};
  double init_action_std = 1.0;   ///< rsl_rl's init_noise_std
  /// CleanRL's layer_init for the actor and critic: orthogonal weights (gain √2 hidden, 0.01 on
  /// the actor's output, 1 on the critic's), zero biases; false: PyTorch's nn.Linear default
  bool orthogonal_init = false;
  bool normalize_proprio = true;  ///< running normaliser on the proprio history (rsl_rl's)
  double observation_clip = 0;    ///< clip the normalised proprio to ±this (0: none; CleanRL 10)
  /// the proprio normaliser's x̂ = (x − μ) / (σ + 0.01) (rsl_rl, false) or (x − μ) / √(σ² + 1e-8)
  /// (Gymnasium's NormalizeObservation, true), which keeps features of tiny variance at unit scale
  bool gymnasium_normalizer = false;
  /// scale rewards by the running std of the discounted return (Gymnasium's NormalizeReward, as
  /// CleanRL's MuJoCo PPO), then clip to ±reward_clip
  bool normalize_rewards = false;
  double reward_clip = 10;
  // learning
  ppo::Config ppo{};
  double adam_eps = 1e-8;
  bool use_amp = true;
  amp::DiscriminatorConfig amp{};
  std::uint64_t seed = 1;

  bool has_world_model() const { return method == Method::wmloco; }
  /// the inference policy feeds its world model posterior draws (`sample_latent_when_acting`)
  bool acts_on_latent_draws() const { return has_world_model() && sample_latent_when_acting; }
  bool has_proprio_encoder() const { return proprio_embed > 0; }
  bool has_depth() const { return inputs.depth.height * inputs.depth.width > 0; }
  /// What the proprioception contributes to the policy input: its embedding, or itself.
  Index proprio_features() const { return has_proprio_encoder() ? proprio_embed : inputs.proprio; }
  Index policy_input() const {
    return proprio_features() + inputs.command + depth_embed() +
           (has_world_model() ? world_model.feature : 0);
  }
  Index depth_embed() const {
    if (!has_depth()) return 0;
    const auto grids = nn::encoder_grids(inputs.depth);
    return inputs.depth.stage_channels.back() * grids.back().first * grids.back().second;
  }
};

/// Fills the derived sizes (RSSM embed/action/proprio, MoE in/out) and validates everything;
/// throws `wmloco::Error` naming the field.
inline Config resolve(Config c) {
  const auto& in = c.inputs;
  WMLOCO_REQUIRE(in.proprio > 0 && in.proprio_frame > 0, "agent.inputs.proprio sizes must be > 0");
  WMLOCO_REQUIRE(in.action > 0, "agent.inputs.action must be > 0, got ", in.action);
  WMLOCO_REQUIRE(in.command >= 0 && in.privileged >= 0, "agent.inputs sizes must be >= 0");
  WMLOCO_REQUIRE(c.proprio_embed >= 0, "agent.proprio_embed must be >= 0, got ", c.proprio_embed);
  WMLOCO_REQUIRE(c.observation_clip >= 0, "agent.observation_clip must be >= 0, got ",
                 c.observation_clip);
  WMLOCO_REQUIRE(c.reward_clip > 0, "agent.reward_clip must be > 0, got ", c.reward_clip);
  WMLOCO_REQUIRE(!c.has_world_model() || c.has_depth(),
                 "method wmloco needs a depth image: the env gives none (use method ppo)");
  WMLOCO_REQUIRE(c.world_model_coef >= 0, "agent.world_model_coef must be >= 0, got ",
                 c.world_model_coef);
  WMLOCO_REQUIRE(c.init_action_std > 0, "agent.init_action_std must be > 0, got ",
                 c.init_action_std);
  c.world_model.embed = c.proprio_features() + c.depth_embed();
  c.world_model.action = in.action;
  c.world_model.proprio = in.proprio_frame;
  c.world_model.depth = in.depth;
  if (c.has_world_model()) rssm::validate(c.world_model);
  c.actor.in = c.policy_input();
  c.actor.out = in.action;
  c.critic.in = c.policy_input() + in.privileged;
  c.critic.out = 1;
  ppo::validate(c.ppo);
  // the update replays whole rollouts: each must hold a world-model step to unroll and train
  WMLOCO_REQUIRE(!c.has_world_model() || c.world_model.interval <= c.ppo.steps_per_env,
                 "rssm.interval (", c.world_model.interval, ") must not exceed ppo.steps_per_env (",
                 c.ppo.steps_per_env, "): every rollout must hold a world-model step");
  if (c.use_amp) {
    c.amp.state = in.amp_state;
    amp::validate(c.amp);
  }
  return c;
}

}  // namespace wmloco::agent
