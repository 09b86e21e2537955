#pragma once
/// \file The rewards module: every term of WM-LOCO's reward table, the Stairs and Stones
/// schedules with overrides, and the weighted composition with per-term episode sums.
#include <wmloco/rewards/concepts.hpp>
#include <wmloco/rewards/inputs.hpp>
#include <wmloco/rewards/manager.hpp>
#include <wmloco/rewards/schedule.hpp>
#include <wmloco/rewards/terms.hpp>
