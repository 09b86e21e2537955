#pragma once
/// \file The RSSM world model: config, weights, observe step, unroll with resets, L_WM.
#include <wmloco/rssm/config.hpp>
#include <wmloco/rssm/inference.hpp>
#include <wmloco/rssm/loss.hpp>
#include <wmloco/rssm/model.hpp>
