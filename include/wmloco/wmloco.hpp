#pragma once
/// \file Everything in wmloco. Meant for examples and quick experiments; library and test code
/// include the module headers they use.
#include <wmloco/core.hpp>
#include <wmloco/autodiff.hpp>
#include <wmloco/nn.hpp>
#include <wmloco/rssm.hpp>
#include <wmloco/ppo.hpp>
#include <wmloco/amp.hpp>
#include <wmloco/agent.hpp>
#include <wmloco/terrain.hpp>
#include <wmloco/sensors.hpp>
#include <wmloco/rewards.hpp>
#include <wmloco/sim.hpp>
#include <wmloco/env.hpp>
#include <wmloco/eval.hpp>
#include <wmloco/train.hpp>
