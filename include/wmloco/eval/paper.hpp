#pragma once
/// \file The paper's reported numbers (Table main, Table stairs-gait, the stepping-stone failure
/// modes), as data, so every report prints them next to ours. Values from the paper's LaTeX
/// macros (`\stairSoftWMEasy` …), copied in SPEC.md.

#include <algorithm>
#include <array>
#include <limits>

#include <wmloco/eval/protocol.hpp>

namespace wmloco::eval::paper {

inline constexpr double nan = std::numeric_limits<double>::quiet_NaN();

namespace detail {
/// Position of `x` in `all`, the tables' order of rows or columns (`all_methods`,
/// `all_terrains`, `all_tiers`): the enums' values are not the tables' indices (agent::Method
/// starts with WM-LOCO, terrain::TerrainClass with flat). Throws for what the tables lack.
template <class E, std::size_t N>
std::size_t index_in(const std::array<E, N>& all, E x) {
  const auto it = std::find(all.begin(), all.end(), x);
  WMLOCO_REQUIRE(it != all.end(), "eval::paper: the paper's tables have no entry for ",
                 eval::label_of(x));
  return std::size_t(it - all.begin());
}
}  // namespace detail

/// Simulation success rate [%], Table main, indexed [method][terrain][tier].
inline constexpr std::array<std::array<std::array<double, 3>, 3>, 2> success_table{{
    {{{87.0, 91.4, 91.3}, {0.0, 0.0, 0.0}, {0.0, 0.0, 0.0}}},     // PPO
    {{{94.2, 95.7, 92.0}, {98.0, 100.0, 90.0}, {87.0, 88.3, 78.2}}}, // WM-LOCO
}};

/// Simulation success rate [%] of (method, terrain, tier) in Table main.
inline double success_pct(Method m, TerrainClass t, Tier r) {
  return success_table[detail::index_in(all_methods, m)][detail::index_in(all_terrains, t)]
                      [detail::index_in(all_tiers, r)];
}

/// Real-robot success rate of WM-LOCO [%] (10 trials per terrain), Table main's last column.
inline double real_success_pct(TerrainClass t) {
  constexpr std::array<double, 3> real{90.0, 90.0, 100.0};
  return real[detail::index_in(all_terrains, t)];
}

/// Stepping-stone failure modes aggregated over the tiers [%] (Section 4); NaN where the
/// paper gives no number. The paper does not state the base of these percentages.
inline double stones_failure_pct(Method m, Outcome o) {
  if (m == Method::ppo) {
    if (o == Outcome::fall) return 61.0;
    if (o == Outcome::stuck) return 36.0;
  } else {
    if (o == Outcome::fall) return 1.9;
    if (o == Outcome::illegal_foothold) return 23.0;
  }
  return nan;
}

/// The stair gait metrics of Table stairs-gait.
enum class GaitMetric : std::uint8_t {
  stride_length = 0, steps_per_m, normalised_energy, pelvis_acceleration, action_rate,
  torque_ratio
};
inline constexpr int gait_metric_count = 6;
inline constexpr std::array<GaitMetric, gait_metric_count> all_gait_metrics{
    GaitMetric::stride_length,       GaitMetric::steps_per_m, GaitMetric::normalised_energy,
    GaitMetric::pelvis_acceleration, GaitMetric::action_rate, GaitMetric::torque_ratio};

/// Row label of a metric, with the preferred direction as in the paper.
inline const char* label_of(GaitMetric g) {
  constexpr std::array<const char*, gait_metric_count> labels{
      "Stride length ↑", "Steps per meter ↓", "Normalized mechanical energy ↓",
      "Pelvis acc. ↓",   "Action rate ↓",     "Torque/limit"};
  return labels[std::size_t(g)];
}

/// Machine name of a metric (CSV).
inline const char* key_of(GaitMetric g) {
  constexpr std::array<const char*, gait_metric_count> keys{
      "stride_length", "steps_per_m", "normalised_energy", "pelvis_acceleration", "action_rate",
      "torque_ratio"};
  return keys[std::size_t(g)];
}

/// Unit of a metric ("-" for dimensionless).
inline const char* unit_of(GaitMetric g) {
  if (g == GaitMetric::stride_length) return "m";
  if (g == GaitMetric::pelvis_acceleration) return "m/s^2";
  return "-";
}

/// Table stairs-gait, indexed [method][metric][tier].
inline constexpr std::array<std::array<std::array<double, 3>, gait_metric_count>, 2> gait_table{{
    {{{0.45, 0.42, 0.40},
      {4.91, 5.04, 5.15},
      {1.01, 1.21, 1.43},
      {6.96, 8.26, 9.89},
      {3.94, 6.19, 8.14},
      {0.56, 0.62, 0.67}}},  // PPO
    {{{0.52, 0.53, 0.54},
      {4.45, 4.26, 4.07},
      {0.95, 1.01, 1.14},
      {5.28, 5.85, 6.58},
      {2.61, 2.88, 3.32},
      {0.59, 0.63, 0.66}}},  // WM-LOCO
}};

/// The paper's value of a stair gait metric for (method, tier).
inline double gait(Method m, GaitMetric g, Tier r) {
  return gait_table[detail::index_in(all_methods, m)][std::size_t(g)]
                   [detail::index_in(all_tiers, r)];
}

}  // namespace wmloco::eval::paper
