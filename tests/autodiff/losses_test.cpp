#include <catch2/catch.hpp>

#include <cmath>
#include <numbers>

#include "autodiff/op_check.hpp"

using namespace wmloco;
using wmloco::test::check_op;
using wmloco::test::randn;
using wmloco::test::randu;
namespace ad = wmloco::autodiff;

namespace {
constexpr double log_two_pi = 1.8378770664093454835606594728112;

// log N(x; μ, σ²) of one element, written out
double log_normal(double x, double mu, double sigma) {
  const double z = (x - mu) / sigma;
  return -0.5 * z * z - std::log(sigma) - 0.5 * log_two_pi;
}
}  // namespace

TEST_CASE("mse is the mean of squared differences, differentiable in both", "[autodiff][losses]") {
  check_op({randn(3, 4, 1), randn(3, 4, 2)},
           [](auto& t, auto v) { return ad::mse(t, v[0], v[1]); });
  ad::Tape<double> t;
  const MatX<double> a = randn(3, 4, 1), b = randn(3, 4, 2);
  CHECK(t.scalar(ad::mse(t, t.constant(a), t.constant(b))) ==
        Approx((a - b).array().square().sum() / 12));
  CHECK_THROWS_WITH(ad::mse(t, t.constant(a), t.constant(randn(4, 3, 3))),
                    Catch::Contains("mse"));
}

TEST_CASE("gaussian_log_prob sums the per-feature log-density", "[autodiff][losses]") {
  const MatX<double> x = randn(3, 5, 3), mu = randn(3, 5, 4), sd = randu(3, 5, 5, 0.4, 2.0);
  const MatX<double> sd_col = randu(3, 1, 6, 0.4, 2.0);
  check_op({x, mu, sd},
           [](auto& t, auto v) { return ad::gaussian_log_prob(t, v[0], v[1], v[2]); });
  check_op({x, mu, sd_col},
           [](auto& t, auto v) { return ad::gaussian_log_prob(t, v[0], v[1], v[2]); });
  ad::Tape<double> t;
  const auto lp = ad::gaussian_log_prob(t, t.constant(x), t.constant(mu), t.constant(sd));
  const auto lc = ad::gaussian_log_prob(t, t.constant(x), t.constant(mu), t.constant(sd_col));
  REQUIRE(t.rows(lp) == 1);
  REQUIRE(t.cols(lp) == 5);
  for (Index j = 0; j < 5; ++j) {
    double full = 0, shared = 0;
    for (Index i = 0; i < 3; ++i) {
      full += log_normal(x(i, j), mu(i, j), sd(i, j));
      shared += log_normal(x(i, j), mu(i, j), sd_col(i, 0));
    }
    CHECK(t.value(lp)(0, j) == Approx(full));
    CHECK(t.value(lc)(0, j) == Approx(shared));
  }
}

TEST_CASE("gaussian_entropy is ½ log(2πe σ²) summed over features", "[autodiff][losses]") {
  const MatX<double> sd = randu(4, 3, 7, 0.3, 2.0);
  check_op({sd}, [](auto& t, auto v) { return ad::gaussian_entropy(t, v[0]); });
  ad::Tape<double> t;
  const auto h = ad::gaussian_entropy(t, t.constant(sd));
  for (Index j = 0; j < 3; ++j) {
    double expected = 0;
    for (Index i = 0; i < 4; ++i)
      expected += 0.5 * std::log(2 * std::numbers::pi * std::numbers::e * sd(i, j) * sd(i, j));
    CHECK(t.value(h)(0, j) == Approx(expected));
  }
}

TEST_CASE("gaussian_kl matches the closed form, is zero for equal and positive otherwise",
          "[autodiff][losses]") {
  const MatX<double> mq = randn(3, 4, 8), sq = randu(3, 4, 9, 0.4, 2.0), mp = randn(3, 4, 10),
                     sp = randu(3, 4, 11, 0.4, 2.0);
  check_op({mq, sq, mp, sp},
           [](auto& t, auto v) { return ad::gaussian_kl(t, v[0], v[1], v[2], v[3]); });
  ad::Tape<double> t;
  const auto kl =
      ad::gaussian_kl(t, t.constant(mq), t.constant(sq), t.constant(mp), t.constant(sp));
  const auto self =
      ad::gaussian_kl(t, t.constant(mq), t.constant(sq), t.constant(mq), t.constant(sq));
  for (Index j = 0; j < 4; ++j) {
    double expected = 0;
    for (Index i = 0; i < 3; ++i) {
      const double r = sq(i, j) / sp(i, j), d = (mq(i, j) - mp(i, j)) / sp(i, j);
      expected += 0.5 * (r * r + d * d - 1) - std::log(r);
    }
    CHECK(t.value(kl)(0, j) == Approx(expected));
    CHECK(t.value(kl)(0, j) > 0);
    CHECK(t.value(self)(0, j) == Approx(0).margin(1e-12));
  }
}

TEST_CASE("KL(q‖p) is E_q[log q − log p]: Monte Carlo over the tape's own log-density",
          "[autodiff][losses]") {
  // one feature, one column, many samples drawn from q
  const Index n = 200000;
  core::Rng rng(12);
  MatX<double> z(1, n);
  rng.fill_normal(z);
  const double mq = 0.3, sq = 0.8, mp = -0.2, sp = 1.3;
  ad::Tape<double> t;
  const auto x = t.constant((mq + sq * z.array()).matrix());
  auto full = [&](double v) { return t.constant(MatX<double>::Constant(1, n, v)); };
  const auto lq = ad::gaussian_log_prob(t, x, full(mq), full(sq));
  const auto lp = ad::gaussian_log_prob(t, x, full(mp), full(sp));
  const double mc = t.scalar(ad::mean(t, ad::sub(t, lq, lp)));
  auto one = [&](double v) { return t.constant(MatX<double>::Constant(1, 1, v)); };
  const auto kl = ad::gaussian_kl(t, one(mq), one(sq), one(mp), one(sp));
  CHECK(t.scalar(kl) == Approx(mc).epsilon(0.02));
}

TEST_CASE("distribution shape errors name the op", "[autodiff][losses]") {
  ad::Tape<double> t;
  const auto a = t.input(randn(3, 4, 1)), b = t.input(randn(3, 2, 2));
  CHECK_THROWS_AS(ad::gaussian_log_prob(t, a, a, b), CheckError);
  CHECK_THROWS_WITH(ad::gaussian_log_prob(t, a, b, a), Catch::Contains("gaussian_log_prob"));
  CHECK_THROWS_WITH(ad::gaussian_kl(t, a, a, b, a), Catch::Contains("gaussian_kl"));
}
