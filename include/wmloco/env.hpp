#pragma once
/// \file The env module: the `Env` / `Policy` contract, the `RobotSim` concept, and the WM-LOCO
/// locomotion task over any simulator binding.
#include <wmloco/env/concepts.hpp>
#include <wmloco/env/config.hpp>
#include <wmloco/env/interface.hpp>
#include <wmloco/env/readback.hpp>
#include <wmloco/env/task.hpp>
