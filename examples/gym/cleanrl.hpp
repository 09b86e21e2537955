#pragma once
/// \file CleanRL's MuJoCo PPO (`ppo_continuous_action.py`, the configuration of its published
/// benchmark) as an `agent::Config` of the library's PPO baseline.

#include <wmloco/agent/config.hpp>

namespace wmloco::gym {

/// Separate 64 × 64 tanh actor and critic with orthogonal init, state-independent log-std
/// (init std 1), observation normalisation clipped at ±10, rewards scaled by the discounted
/// return's std and clipped at ±10, lr 3e-4 annealed linearly, 2048 steps per update (1 env),
/// 32 minibatches × 10 epochs, γ 0.99, λ 0.95, clip 0.2, no entropy bonus, clipped value loss
/// with coefficient 0.5 · ½ = 0.25 (CleanRL's v_loss carries a ½), advantages normalised per
/// minibatch, grad norm 0.5, Adam ε 1e-5.
inline agent::Config cleanrl_ppo() {
  agent::Config a;
  a.method = agent::Method::ppo;
  a.proprio_embed = 0;
  a.actor = {.in = 0, .out = 0, .experts = 1, .expert_hidden = {64, 64},
             .activation = nn::Activation::tanh};
  a.critic = {.in = 0, .out = 1, .experts = 1, .expert_hidden = {64, 64},
              .activation = nn::Activation::tanh};
  a.orthogonal_init = true;
  a.init_action_std = 1.0;
  a.observation_clip = 10;
  a.normalize_rewards = true;
  a.reward_clip = 10;
  a.use_amp = false;
  a.adam_eps = 1e-5;
  auto& p = a.ppo;
  p.steps_per_env = 2048;
  p.learning_epochs = 10;
  p.mini_batches = 32;
  p.gamma = 0.99;
  p.lam = 0.95;
  p.clip_param = 0.2;
  p.use_clipped_value_loss = true;
  p.value_loss_coef = 0.25;
  p.entropy_coef = 0;
  p.learning_rate = 3e-4;
  p.schedule_adaptive = false;
  p.anneal_learning_rate = true;
  p.max_grad_norm = 0.5;
  p.normalize_advantages = true;
  p.normalize_advantage_per_mini_batch = true;
  return a;
}

}  // namespace wmloco::gym
