#pragma once
/// \file The terrain module: exact-box tiles and generators (flat, stairs, gap, stepping
/// stones), the ten-level grid and tiers, curriculum, reward zones, flat-patch sampling, the
/// spatial index with analytic queries, JSON / OBJ / MJCF export. The FCL bridge is separate:
/// <wmloco/terrain/fcl/collision.hpp>.
#include <wmloco/terrain/concepts.hpp>
#include <wmloco/terrain/curriculum.hpp>
#include <wmloco/terrain/export.hpp>
#include <wmloco/terrain/flat_patch.hpp>
#include <wmloco/terrain/index.hpp>
#include <wmloco/terrain/levels.hpp>
#include <wmloco/terrain/tile.hpp>
#include <wmloco/terrain/world.hpp>
#include <wmloco/terrain/zones.hpp>
