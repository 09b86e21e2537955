#include <cmath>

#include <catch2/catch.hpp>

#include <wmloco/core/rng.hpp>
#include <wmloco/ppo/gae.hpp>

using namespace wmloco;

namespace {
// the definition: A_t = Σ_l (γλ)^l δ_{t+l}, the sum stopping after the step where an episode ends
double naive_advantage(const MatX<double>& r, const MatX<double>& d, const MatX<double>& v,
                       const MatX<double>& last, double gamma, double lam, Index t, Index n) {
  double a = 0, weight = 1;
  for (Index k = t; k < r.rows(); ++k) {
    const double next = k + 1 < r.rows() ? v(k + 1, n) : last(0, n);
    const double delta = r(k, n) + gamma * (1 - d(k, n)) * next - v(k, n);
    a += weight * delta;
    if (d(k, n) > 0.5) break;
    weight *= gamma * lam;
  }
  return a;
}
}  // namespace

TEST_CASE("GAE equals the discounted sum of TD errors truncated at episode ends", "[ppo][gae]") {
  core::Rng rng(4);
  const Index T = 24, N = 9;
  MatX<double> r(T, N), d(T, N), v(T, N), last(1, N), ret(T, N), adv(T, N);
  rng.fill_normal(r);
  rng.fill_normal(v);
  rng.fill_normal(last);
  for (Index i = 0; i < d.size(); ++i) d.data()[i] = rng.uniform() < 0.1 ? 1.0 : 0.0;
  ppo::compute_gae(0.99, 0.95, false, r, d, v, last, ret, adv);
  for (Index n = 0; n < N; ++n)
    for (Index t = 0; t < T; ++t) {
      CHECK(adv(t, n) == Approx(naive_advantage(r, d, v, last, 0.99, 0.95, t, n)).margin(1e-12));
      CHECK(ret(t, n) == Approx(adv(t, n) + v(t, n)).margin(1e-12));
    }
}

TEST_CASE("GAE on a hand-computed two-step trajectory", "[ppo][gae]") {
  // one env, T = 2, no dones: δ1 = 1 + 0.5·3 − 2 = 0.5; δ0 = 0 + 0.5·2 − 1 = 0; A0 = 0 + 0.25·0.5
  MatX<double> r(2, 1), d = MatX<double>::Zero(2, 1), v(2, 1), last(1, 1), ret(2, 1), adv(2, 1);
  r << 0, 1;
  v << 1, 2;
  last << 3;
  ppo::compute_gae(0.5, 0.5, false, r, d, v, last, ret, adv);
  CHECK(adv(1, 0) == Approx(0.5));
  CHECK(adv(0, 0) == Approx(0.125));
  CHECK(ret(0, 0) == Approx(1.125));
  // a done at step 0 cuts the bootstrap: A0 = δ0 = 0 − 1
  d(0, 0) = 1;
  ppo::compute_gae(0.5, 0.5, false, r, d, v, last, ret, adv);
  CHECK(adv(0, 0) == Approx(-1.0));
}

TEST_CASE("time-outs add the discounted value of the truncated state", "[ppo][gae]") {
  MatX<double> r = MatX<double>::Ones(2, 2), v(2, 2), to = MatX<double>::Zero(2, 2);
  v << 1, 2, 3, 4;
  to(1, 0) = 1;
  ppo::bootstrap_time_outs(0.9, r, v, to);
  CHECK(r(1, 0) == Approx(1 + 0.9 * 3));
  CHECK(r(0, 0) == 1.0);
  CHECK(r(1, 1) == 1.0);
}

TEST_CASE("normalised advantages have zero mean and unit (unbiased) std", "[ppo][gae]") {
  core::Rng rng(8);
  MatX<float> r(24, 16), d = MatX<float>::Zero(24, 16), v(24, 16), last(1, 16), ret(24, 16),
                         adv(24, 16);
  rng.fill_normal(r, 3.0f);
  rng.fill_normal(v);
  rng.fill_normal(last);
  ppo::compute_gae(0.99f, 0.95f, true, r, d, v, last, ret, adv);
  const double mean = adv.cast<double>().mean();
  const double var = (adv.cast<double>().array() - mean).square().sum() / double(adv.size() - 1);
  CHECK(mean == Approx(0.0).margin(1e-5));
  CHECK(std::sqrt(var) == Approx(1.0).margin(1e-4));
}
