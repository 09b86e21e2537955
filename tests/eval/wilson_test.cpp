#include <catch2/catch.hpp>

#include <cmath>

#include <wmloco/eval/wilson.hpp>

using namespace wmloco;
using namespace wmloco::eval;

TEST_CASE("Wilson 95 % intervals match hand-computed values", "[eval]") {
  // 47/50: p̂ = 0.94, z²/n = 0.076829, centre 0.908607, half-width 0.070778
  const Interval a = wilson_interval(47, 50);
  CHECK(a.lo == Approx(0.83783).margin(1e-5));
  CHECK(a.hi == Approx(0.97939).margin(1e-5));
  // 0/n and n/n have closed forms: [0, z²/(n+z²)] and [n/(n+z²), 1]
  const double z2 = z95 * z95;
  const Interval none = wilson_interval(0, 50);
  CHECK(none.lo == Approx(0.0).margin(1e-12));
  CHECK(none.hi == Approx(z2 / (50 + z2)).epsilon(1e-12));
  CHECK(none.hi == Approx(0.07135).margin(1e-5));
  const Interval all = wilson_interval(50, 50);
  CHECK(all.lo == Approx(50 / (50 + z2)).epsilon(1e-12));
  CHECK(all.lo == Approx(0.92865).margin(1e-5));
  CHECK(all.hi == Approx(1.0).margin(1e-12));
  // symmetric about 1/2 at k = n/2
  const Interval half = wilson_interval(25, 50);
  CHECK(half.lo + half.hi == Approx(1.0));
}

TEST_CASE("Wilson bounds solve the score equation |p̂ − p| = z·√(p(1−p)/n)", "[eval]") {
  for (long n : {10L, 50L, 237L})
    for (long k = 1; k < n; k += n / 5) {
      const Interval w = wilson_interval(k, n);
      const double phat = double(k) / double(n);
      for (double p : {w.lo, w.hi})
        CHECK(std::abs(phat - p) == Approx(z95 * std::sqrt(p * (1 - p) / double(n))));
      CHECK(w.lo < phat);
      CHECK(w.hi > phat);
    }
}

TEST_CASE("Wilson rejects impossible counts", "[eval]") {
  CHECK_THROWS_AS(wilson_interval(1, 0), Error);
  CHECK_THROWS_AS(wilson_interval(51, 50), Error);
  CHECK_THROWS_AS(wilson_interval(-1, 50), Error);
}
