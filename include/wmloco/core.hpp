#pragma once
/// \file The core module: Eigen aliases, checks and the error type, random numbers, small
/// geometry, the thread pool, JSON values, PNG images.
#include <wmloco/core/check.hpp>
#include <wmloco/core/eigen.hpp>
#include <wmloco/core/file.hpp>
#include <wmloco/core/geometry.hpp>
#include <wmloco/core/image.hpp>
#include <wmloco/core/json.hpp>
#include <wmloco/core/rng.hpp>
#include <wmloco/core/state_file.hpp>
#include <wmloco/core/thread_pool.hpp>
