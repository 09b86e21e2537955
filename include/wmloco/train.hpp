#pragma once
/// \file The training runner and its logs.
#include <wmloco/train/log.hpp>
#include <wmloco/train/runner.hpp>
