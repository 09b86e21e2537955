#pragma once
/// \file PPO hyper-parameters. Every default equals rsl_rl's (`PPO` and `OnPolicyRunner`
/// defaults, which WM-LOCO's baseline and legged_gym/unitree_rl_gym use).

#include <wmloco/core/check.hpp>
#include <wmloco/core/eigen.hpp>

namespace wmloco::ppo {

struct Config {
  Index steps_per_env = 24;   ///< T: control steps collected per env per iteration
  Index learning_epochs = 5;  ///< passes over the rollout per iteration
  Index mini_batches = 4;     ///< minibatches per epoch (split over envs for recurrent nets)
  double gamma = 0.99;        ///< discount
  double lam = 0.95;          ///< GAE λ
  double clip_param = 0.2;    ///< ε of the clipped surrogate and of the value clipping
  bool use_clipped_value_loss = true;
  double value_loss_coef = 1.0;
  double entropy_coef = 0.01;
  double learning_rate = 1e-3;       ///< initial learning rate (adapted when schedule_adaptive)
  bool schedule_adaptive = true;     ///< rsl_rl's KL-adaptive learning rate
  double desired_kl = 0.01;          ///< target KL of the adaptive schedule
  double lr_min = 1e-5;              ///< floor of the adaptive schedule
  double lr_max = 1e-2;              ///< cap of the adaptive schedule
  double lr_factor = 1.5;            ///< multiplicative step of the adaptive schedule
  /// CleanRL's anneal_lr: lr falls linearly from learning_rate to 0 over the run (exclusive
  /// with schedule_adaptive)
  bool anneal_learning_rate = false;
  double max_grad_norm = 1.0;        ///< global gradient-norm clip
  bool normalize_advantages = true;  ///< over the whole rollout, eps 1e-8
  /// normalise per minibatch instead (CleanRL's norm_adv; rsl_rl's
  /// normalize_advantage_per_mini_batch)
  bool normalize_advantage_per_mini_batch = false;
  /// Data parallel over K ranks: every minibatch takes as many envs (samples) of each rank, each
  /// rank's shuffled apart, so no rank waits for a larger part; off, a minibatch is a random
  /// part of all envs, which makes one process's update (docs/distributed.md)
  bool balanced_ranks = false;
};

/// Throws `wmloco::Error` naming the first field out of range.
inline void validate(const Config& c) {
  WMLOCO_REQUIRE(c.steps_per_env >= 1, "ppo.steps_per_env must be >= 1, got ", c.steps_per_env);
  WMLOCO_REQUIRE(c.learning_epochs >= 1, "ppo.learning_epochs must be >= 1, got ",
                 c.learning_epochs);
  WMLOCO_REQUIRE(c.mini_batches >= 1, "ppo.mini_batches must be >= 1, got ", c.mini_batches);
  WMLOCO_REQUIRE(c.gamma > 0 && c.gamma <= 1, "ppo.gamma must be in (0, 1], got ", c.gamma);
  WMLOCO_REQUIRE(c.lam >= 0 && c.lam <= 1, "ppo.lam must be in [0, 1], got ", c.lam);
  WMLOCO_REQUIRE(c.clip_param > 0, "ppo.clip_param must be > 0, got ", c.clip_param);
  WMLOCO_REQUIRE(c.value_loss_coef >= 0, "ppo.value_loss_coef must be >= 0, got ",
                 c.value_loss_coef);
  WMLOCO_REQUIRE(c.entropy_coef >= 0, "ppo.entropy_coef must be >= 0, got ", c.entropy_coef);
  WMLOCO_REQUIRE(c.learning_rate > 0, "ppo.learning_rate must be > 0, got ", c.learning_rate);
  WMLOCO_REQUIRE(c.desired_kl > 0, "ppo.desired_kl must be > 0, got ", c.desired_kl);
  WMLOCO_REQUIRE(c.lr_min > 0 && c.lr_min <= c.lr_max, "ppo.lr_min must be in (0, lr_max], got ",
                 c.lr_min);
  WMLOCO_REQUIRE(c.lr_factor > 1, "ppo.lr_factor must be > 1, got ", c.lr_factor);
  WMLOCO_REQUIRE(!(c.anneal_learning_rate && c.schedule_adaptive),
                 "ppo.anneal_learning_rate and ppo.schedule_adaptive exclude each other: set one "
                 "of them to false");
  WMLOCO_REQUIRE(c.max_grad_norm > 0, "ppo.max_grad_norm must be > 0, got ", c.max_grad_norm);
}

}  // namespace wmloco::ppo
