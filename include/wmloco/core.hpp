#pragma once
/// \file The core module: Eigen aliases, checks and the error type, random numbers, small
/// geometry, the thread pool.
#include <wmloco/core/check.hpp>
#include <wmloco/core/eigen.hpp>
#include <wmloco/core/geometry.hpp>
#include <wmloco/core/rng.hpp>
#include <wmloco/core/thread_pool.hpp>
