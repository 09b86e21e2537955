#pragma once
/// \file The adversarial motion prior: motion clips, expert sampling, the discriminator.
#include <wmloco/amp/discriminator.hpp>
#include <wmloco/amp/expert.hpp>
#include <wmloco/amp/motion.hpp>
