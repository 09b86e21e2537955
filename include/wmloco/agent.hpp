#pragma once
/// \file The agents (WM-LOCO and the PPO baseline): model, collection, joint update, warm start.
#include <wmloco/agent/agent.hpp>
#include <wmloco/agent/collect.hpp>
#include <wmloco/agent/checkpoint.hpp>
#include <wmloco/agent/config.hpp>
#include <wmloco/agent/update.hpp>
#include <wmloco/agent/warm_start.hpp>
