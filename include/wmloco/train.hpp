#pragma once
/// \file The training runner and its logs.
#include <wmloco/train/log.hpp>
#include <wmloco/train/plot.hpp>
#include <wmloco/train/policy.hpp>
#include <wmloco/train/runner.hpp>
#include <wmloco/train/settings.hpp>
