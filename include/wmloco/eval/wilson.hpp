#pragma once
/// \file The Wilson score interval on a success rate (Wilson 1927), the interval the reports
/// print next to every success rate: unlike the normal approximation it stays inside [0, 1]
/// and is not degenerate at 0/n or n/n, which the paper's 0 % and 100 % cells need.

#include <algorithm>
#include <cmath>

#include <wmloco/core/check.hpp>

namespace wmloco::eval {

/// A closed interval on a proportion, in [0, 1].
struct Interval {
  double lo = 0, hi = 1;
};

/// z of the two-sided 95 % normal quantile.
inline constexpr double z95 = 1.959963984540054;

/// Wilson score interval of `successes` out of `trials`:
/// (p̂ + z²/2n ± z·√(p̂(1−p̂)/n + z²/4n²)) / (1 + z²/n), p̂ = successes / trials.
/// \pre 0 ≤ successes ≤ trials, trials ≥ 1
inline Interval wilson_interval(long successes, long trials, double z = z95) {
  WMLOCO_REQUIRE(trials >= 1, "wilson_interval: trials must be >= 1, got ", trials);
  WMLOCO_REQUIRE(successes >= 0 && successes <= trials,
                 "wilson_interval: successes must be in [0, trials = ", trials, "], got ",
                 successes);
  WMLOCO_REQUIRE(z > 0, "wilson_interval: z must be > 0, got ", z);
  const double n = double(trials), p = double(successes) / n, z2 = z * z;
  const double denom = 1 + z2 / n;
  const double centre = (p + z2 / (2 * n)) / denom;
  const double half = z * std::sqrt(p * (1 - p) / n + z2 / (4 * n * n)) / denom;
  return {std::max(0.0, centre - half), std::min(1.0, centre + half)};
}

}  // namespace wmloco::eval
