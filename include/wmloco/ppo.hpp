#pragma once
/// \file The PPO module: rollout storage, GAE, losses, the adaptive learning rate, the
/// observation normaliser.
#include <wmloco/ppo/config.hpp>
#include <wmloco/ppo/gae.hpp>
#include <wmloco/ppo/losses.hpp>
#include <wmloco/ppo/normalizer.hpp>
#include <wmloco/ppo/schedule.hpp>
#include <wmloco/ppo/storage.hpp>
