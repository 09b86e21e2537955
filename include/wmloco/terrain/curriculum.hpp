#pragma once
/// \file Per-env terrain curriculum (WM-LOCO Appendix C, IsaacLab `terrain_levels_vel`): at a
/// reset an env moves up one level when r_xy_exp > 0.75 and r_yaw_exp > 0.5, down one when
/// r_xy_exp < 0.5, clamped below at 0; an env that moves up from the top level is re-spread to
/// a uniformly random level, as IsaacLab does. The scores are the exponential velocity-tracking
/// terms summed over the episode and divided by the maximum episode length (in [0, 1]).

#include <cstdint>
#include <span>
#include <vector>

#include <wmloco/core/check.hpp>
#include <wmloco/core/rng.hpp>

namespace wmloco::terrain {

/// Thresholds and the grid size.
template <Scalar S>
struct CurriculumConfig {
  int num_levels = 10;        ///< grid rows
  int max_init_level = 5;     ///< initial levels are uniform in [0, max_init_level]
  S up_xy = S(0.75);          ///< move up when r_xy_exp > up_xy …
  S up_yaw = S(0.5);          ///< … and r_yaw_exp > up_yaw
  S down_xy = S(0.5);         ///< move down when r_xy_exp < down_xy
};

template <Scalar S>
void validate(const CurriculumConfig<S>& c) {
  WMLOCO_REQUIRE(c.num_levels >= 1, "CurriculumConfig.num_levels must be >= 1, got ",
                 c.num_levels);
  WMLOCO_REQUIRE(c.max_init_level >= 0 && c.max_init_level < c.num_levels,
                 "CurriculumConfig.max_init_level must be in [0, ", c.num_levels, "), got ",
                 c.max_init_level);
  WMLOCO_REQUIRE(c.down_xy <= c.up_xy, "CurriculumConfig.down_xy must be <= up_xy, got ",
                 c.down_xy, " > ", c.up_xy);
}

/// Per-env level (grid row) and terrain column, plain arrays indexed by env.
struct CurriculumState {
  std::vector<int> level;
  std::vector<int> column;
};

/// What `update_curriculum` did, for logging.
struct CurriculumStats {
  int moved_up = 0;
  int moved_down = 0;
  int respread = 0;  ///< envs that finished the top level and were sent to a random level
};

/// Initial state: levels uniform in [0, max_init_level], columns spread evenly over `num_cols`
/// (env i gets column i mod num_cols, as IsaacLab's even split of envs over terrain types).
template <Scalar S>
CurriculumState init_curriculum(const CurriculumConfig<S>& cfg, int num_envs, int num_cols,
                                core::Rng& rng) {
  validate(cfg);
  WMLOCO_REQUIRE(num_envs >= 0, "num_envs must be >= 0, got ", num_envs);
  WMLOCO_REQUIRE(num_cols >= 1, "num_cols must be >= 1, got ", num_cols);
  CurriculumState s;
  s.level.resize(std::size_t(num_envs));
  s.column.resize(std::size_t(num_envs));
  for (int i = 0; i < num_envs; ++i) {
    s.level[std::size_t(i)] = int(rng.below(std::uint64_t(cfg.max_init_level) + 1));
    s.column[std::size_t(i)] = i % num_cols;
  }
  return s;
}

/// Moves the envs in `env_ids` (being reset) by their episode scores. `r_xy[k]` and `r_yaw[k]`
/// belong to `env_ids[k]`.
template <Scalar S>
CurriculumStats update_curriculum(const CurriculumConfig<S>& cfg, CurriculumState& state,
                                  std::span<const int> env_ids, std::span<const S> r_xy,
                                  std::span<const S> r_yaw, core::Rng& rng) {
  WMLOCO_REQUIRE(r_xy.size() == env_ids.size() && r_yaw.size() == env_ids.size(),
                 "curriculum scores must match env_ids (", env_ids.size(), "), got r_xy ",
                 r_xy.size(), ", r_yaw ", r_yaw.size());
  CurriculumStats stats;
  for (std::size_t k = 0; k < env_ids.size(); ++k) {
    const int e = env_ids[k];
    WMLOCO_REQUIRE(e >= 0 && std::size_t(e) < state.level.size(), "env id ", e,
                   " outside [0, ", state.level.size(), ")");
    int& lvl = state.level[std::size_t(e)];
    if (r_xy[k] > cfg.up_xy && r_yaw[k] > cfg.up_yaw) {
      ++lvl;
      ++stats.moved_up;
    } else if (r_xy[k] < cfg.down_xy) {
      --lvl;
      ++stats.moved_down;
    }
    if (lvl >= cfg.num_levels) {
      lvl = int(rng.below(std::uint64_t(cfg.num_levels)));
      ++stats.respread;
    }
    if (lvl < 0) lvl = 0;
  }
  return stats;
}

}  // namespace wmloco::terrain
