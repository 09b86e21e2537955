#pragma once
// The agent's named settings (agent.*, actor.*, critic.*, rssm.*, amp.*, ppo.*, seed), shared by
// every program that builds an agent: `train` and the locomotion examples (setup.hpp) and
// `gym_train`, which needs no locomotion task and so does not include setup.hpp.
#include <string>

#include <wmloco/agent/config.hpp>
#include <wmloco/nn/activation.hpp>
#include <wmloco/train/settings.hpp>

namespace wmloco::examples {

/// A hidden activation as a choice setting.
inline void add_activation(train::Settings& s, const std::string& key, nn::Activation& a,
                           const std::string& help) {
  s.add_choice(
      key, {"elu", "relu", "silu", "tanh"},
      [&a](const std::string& v) {
        for (auto x : {nn::Activation::elu, nn::Activation::relu, nn::Activation::silu,
                       nn::Activation::tanh})
          if (nn::name_of(x) == v) a = x;
      },
      [&a] { return std::string(nn::name_of(a)); }, help);
}

/// Registers every setting of the agent `a` (keys are what --set and config files use).
inline void add_agent_settings(train::Settings& s, agent::Config& a) {
  s.add_choice(
      "method", {"wmloco", "ppo"},
      [&a](const std::string& v) {
        a.method = v == "ppo" ? agent::Method::ppo : agent::Method::wmloco;
      },
      [&a] { return std::string(agent::name_of(a.method)); }, "which agent");
  s.add("seed", a.seed, "seed of the agent and the trainer (the envs draw from env.seed)");
  s.add("agent.world_model_coef", a.world_model_coef, "weight of L_WM in the joint objective");
  s.add("agent.detach_features", a.detach_features, "stop PPO gradients into the RSSM (WMP)");
  s.add("agent.sample_latent_when_acting", a.sample_latent_when_acting,
        "evaluation and deployment feed the world model posterior draws, as training does");
  s.add("agent.value_trains_encoders", a.value_trains_encoders,
        "the value loss trains the shared encoders (the paper); false: the critic alone");
  s.add("agent.proprio_embed", a.proprio_embed, "proprio embedding size");
  s.add("agent.init_action_std", a.init_action_std, "initial action noise std");
  s.add("agent.use_amp", a.use_amp, "adversarial motion prior on");
  s.add("amp.reward_scale", a.amp.reward_scale, "style reward coefficient");
  s.add("amp.gradient_penalty", a.amp.gradient_penalty, "discriminator gradient penalty λ");
  s.add("amp.learning_rate", a.amp.learning_rate, "discriminator learning rate");
  s.add("rssm.deter", a.world_model.deter, "deterministic state size h");
  s.add("rssm.stoch", a.world_model.stoch, "stochastic latent size z (Gaussian)");
  s.add("rssm.hidden", a.world_model.hidden, "RSSM hidden width");
  s.add("rssm.interval", a.world_model.interval, "an RSSM step every K control steps (WMP: 5)");
  s.add("rssm.beta", a.world_model.beta, "β of the KL term");
  s.add("rssm.kl_balancing", a.world_model.kl_balancing, "DreamerV3 KL balancing");
  s.add("rssm.free_nats", a.world_model.free_nats, "free nats per sample (0 = off)");
  s.add("rssm.reward_scale", a.world_model.reward_scale, "weight of the reward MSE");
  s.add("actor.experts", a.actor.experts, "actor MoE experts");
  s.add("actor.expert_hidden", a.actor.expert_hidden, "actor expert MLP hidden sizes");
  s.add("critic.experts", a.critic.experts, "critic MoE experts");
  s.add("critic.expert_hidden", a.critic.expert_hidden, "critic expert MLP hidden sizes");
  s.add("agent.proprio_encoder_hidden", a.proprio_encoder_hidden, "proprio encoder hidden sizes");
  s.add("rssm.decoder_hidden", a.world_model.decoder_hidden, "proprio/reward decoder hidden sizes");
  s.add("amp.hidden", a.amp.hidden, "discriminator hidden sizes");
  auto& p = a.ppo;
  s.add("ppo.steps_per_env", p.steps_per_env, "T: steps collected per env per iteration");
  s.add("ppo.learning_epochs", p.learning_epochs, "epochs per update");
  s.add("ppo.mini_batches", p.mini_batches, "minibatches per epoch (must divide env.num_envs; without a world model, the samples)");
  s.add("ppo.balanced_ranks", p.balanced_ranks, "under MPI: as many envs of each rank per minibatch (faster; not one process's shuffle)");
  s.add("ppo.learning_rate", p.learning_rate, "initial learning rate");
  s.add("ppo.schedule_adaptive", p.schedule_adaptive, "KL-adaptive learning rate");
  s.add("ppo.desired_kl", p.desired_kl, "target KL");
  s.add("ppo.gamma", p.gamma, "discount");
  s.add("ppo.lam", p.lam, "GAE λ");
  s.add("ppo.clip_param", p.clip_param, "PPO clip ε");
  s.add("ppo.entropy_coef", p.entropy_coef, "entropy bonus");
  s.add("ppo.value_loss_coef", p.value_loss_coef, "value loss coefficient");
  s.add("ppo.max_grad_norm", p.max_grad_norm, "global gradient-norm clip");
  s.add("agent.orthogonal_init", a.orthogonal_init,
        "CleanRL's layer_init for actor and critic (orthogonal, gains sqrt 2 / 0.01 / 1)");
  s.add("agent.normalize_proprio", a.normalize_proprio, "running normaliser on the observation");
  s.add("agent.observation_clip", a.observation_clip, "clip the normalised observation (0: none)");
  s.add("agent.gymnasium_normalizer", a.gymnasium_normalizer,
        "normalise by sqrt(var + 1e-8) as Gymnasium does, not by std + 0.01 as rsl_rl does");
  s.add("agent.normalize_rewards", a.normalize_rewards,
        "scale rewards by the running std of the discounted return");
  s.add("agent.reward_clip", a.reward_clip, "clip of the scaled reward");
  s.add("agent.adam_eps", a.adam_eps, "Adam epsilon");
  add_activation(s, "actor.activation", a.actor.activation, "actor hidden activation");
  add_activation(s, "critic.activation", a.critic.activation, "critic hidden activation");
  s.add("ppo.anneal_learning_rate", p.anneal_learning_rate,
        "lr falls linearly to 0 over the run (CleanRL's anneal_lr)");
  s.add("ppo.use_clipped_value_loss", p.use_clipped_value_loss, "clipped value loss");
  s.add("ppo.normalize_advantages", p.normalize_advantages, "normalise the advantages");
  s.add("ppo.normalize_advantage_per_mini_batch", p.normalize_advantage_per_mini_batch,
        "normalise the advantages per minibatch (CleanRL) instead of per rollout");
  s.add("ppo.lr_min", p.lr_min, "floor of the adaptive learning rate");
  s.add("ppo.lr_max", p.lr_max, "cap of the adaptive learning rate");
}

}  // namespace wmloco::examples
