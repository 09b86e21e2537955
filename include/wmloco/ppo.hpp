#pragma once
/// \file The PPO module: rollout storage, GAE, losses, the adaptive learning rate. (The running
/// observation normaliser is `nn::Normalizer`, shared with the AMP discriminator.)
#include <wmloco/ppo/config.hpp>
#include <wmloco/ppo/gae.hpp>
#include <wmloco/ppo/losses.hpp>
#include <wmloco/ppo/schedule.hpp>
#include <wmloco/ppo/storage.hpp>
