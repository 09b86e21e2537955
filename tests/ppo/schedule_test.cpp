#include <cmath>
#include <set>

#include <catch2/catch.hpp>

#include <wmloco/core/rng.hpp>
#include <wmloco/nn/normalizer.hpp>
#include <wmloco/ppo/schedule.hpp>
#include <wmloco/ppo/storage.hpp>

using namespace wmloco;

TEST_CASE("the adaptive learning rate follows rsl_rl's rule", "[ppo][schedule]") {
  const ppo::Config cfg;
  CHECK(ppo::adapt_learning_rate(cfg, 1e-3, 0.03) == Approx(1e-3 / 1.5));  // > 2·0.01
  CHECK(ppo::adapt_learning_rate(cfg, 1e-3, 0.004) == Approx(1.5e-3));     // < 0.01 / 2
  CHECK(ppo::adapt_learning_rate(cfg, 1e-3, 0.01) == Approx(1e-3));        // in band
  CHECK(ppo::adapt_learning_rate(cfg, 1e-3, 0.0) == Approx(1e-3));         // KL 0: unchanged
  CHECK(ppo::adapt_learning_rate(cfg, 1.2e-5, 1.0) == Approx(1e-5));       // floor
  CHECK(ppo::adapt_learning_rate(cfg, 9e-3, 1e-4) == Approx(1e-2));        // cap
  ppo::Config fixed;
  fixed.schedule_adaptive = false;
  CHECK(ppo::adapt_learning_rate(fixed, 1e-3, 1.0) == 1e-3);
}

TEST_CASE("the Gaussian KL of identical policies is ~0 and grows with the shift",
          "[ppo][schedule]") {
  MatX<double> m = MatX<double>::Zero(3, 5), s = MatX<double>::Ones(3, 5);
  CHECK(ppo::mean_gaussian_kl(m, s, m, s) == Approx(0.0).margin(3 * 1e-5));
  MatX<double> m2 = MatX<double>::Constant(3, 5, 0.1);
  // KL = Σ_features Δμ²/2 = 3 · 0.005 (plus the 1e-5 inside the log)
  CHECK(ppo::mean_gaussian_kl(m, s, m2, s) == Approx(0.015).margin(1e-4));
}

TEST_CASE("config validation names the field", "[ppo][config]") {
  ppo::Config c;
  c.gamma = 1.5;
  CHECK_THROWS_WITH(ppo::validate(c), Catch::Contains("ppo.gamma"));
  c = {};
  c.mini_batches = 0;
  CHECK_THROWS_WITH(ppo::validate(c), Catch::Contains("ppo.mini_batches"));
  CHECK_NOTHROW(ppo::validate(ppo::Config{}));
}

TEST_CASE("the running normaliser equals the statistics of all data seen", "[ppo][normalizer]") {
  core::Rng rng(2);
  MatX<double> all(4, 300);
  rng.fill_normal(all, 2.0);
  all.row(1).array() += 5.0;
  nn::Normalizer<double> norm(4);
  for (Index b = 0; b < 300; b += 50) norm.update(all.middleCols(b, 50));
  const VecX<double> mean = all.rowwise().mean();
  const VecX<double> var = (all.colwise() - mean).array().square().rowwise().mean();
  CHECK((norm.mean - mean).norm() < 1e-10);
  CHECK((norm.var - var).norm() < 1e-10);
  MatX<double> out(4, 300);
  norm.apply(all, out);
  CHECK(out(1, 7) == Approx((all(1, 7) - mean(1)) / (std::sqrt(var(1)) + 1e-2)));
}

TEST_CASE("env minibatches partition the envs and need an even split", "[ppo][storage]") {
  core::Rng rng(3);
  const auto batches = ppo::env_minibatches(16, 4, rng);
  std::set<Index> seen;
  for (const auto& b : batches) {
    CHECK(b.size() == 4);
    seen.insert(b.begin(), b.end());
  }
  CHECK(seen.size() == 16);
  CHECK_THROWS_AS(ppo::env_minibatches(10, 4, rng), Error);
  ppo::Storage<float> s(24, 8, {45, 576}, 12);
  CHECK(s.observations[1].cols() == 24 * 8);
  CHECK(s.observation_block(1, 3).cols() == 8);
  CHECK(s.rewards.rows() == 24);
}

TEST_CASE("sample minibatches partition every sample of the rollout", "[ppo][storage]") {
  core::Rng rng(5);
  const auto batches = ppo::sample_minibatches(2048, 32, rng);
  REQUIRE(batches.size() == 32);
  std::set<Index> seen;
  for (const auto& b : batches) {
    CHECK(b.size() == 64);
    seen.insert(b.begin(), b.end());
  }
  CHECK(seen.size() == 2048);
  CHECK(*seen.rbegin() == 2047);
  // shuffled, not in order
  bool ordered = true;
  for (std::size_t i = 1; i < batches.front().size(); ++i)
    ordered = ordered && batches.front()[i] == batches.front()[i - 1] + 1;
  CHECK_FALSE(ordered);
  CHECK_THROWS_AS(ppo::sample_minibatches(100, 32, rng), Error);
}

TEST_CASE("the annealed learning rate falls linearly from lr to 0 over the run", "[ppo][schedule]") {
  ppo::Config c;
  c.learning_rate = 3e-4;
  CHECK(ppo::annealed_learning_rate(c, 7, 10) == 3e-4);  // off: the learning rate itself
  c.anneal_learning_rate = true;
  c.schedule_adaptive = false;
  CHECK(ppo::annealed_learning_rate(c, 0, 488) == 3e-4);  // CleanRL: frac 1 on the first
  CHECK(ppo::annealed_learning_rate(c, 244, 488) == Approx(1.5e-4));
  CHECK(ppo::annealed_learning_rate(c, 487, 488) == Approx(3e-4 / 488));
  ppo::validate(c);
  c.schedule_adaptive = true;
  CHECK_THROWS_WITH(ppo::validate(c), Catch::Contains("exclude each other"));
}

TEST_CASE("the normaliser clips the normalised value when asked", "[ppo][normalizer]") {
  nn::Normalizer<double> norm(1);
  MatX<double> x(1, 4);
  x << -1, 1, -1, 1;  // mean 0, σ 1
  norm.update(x);
  MatX<double> big(1, 2), out(1, 2);
  big << 50, -3;
  norm.apply(big, out);
  CHECK(out(0, 0) == Approx(50 / 1.01));
  norm.clip = 10;
  norm.apply(big, out);
  CHECK(out(0, 0) == 10);
  CHECK(out(0, 1) == Approx(-3 / 1.01));
  // Gymnasium's form: a feature of tiny variance keeps unit scale
  nn::Normalizer<double> gym(1);
  gym.eps = 0;
  gym.variance_eps = 1e-8;
  MatX<double> small(1, 2);
  small << -1e-3, 1e-3;  // σ 1e-3
  gym.update(small);
  gym.apply(small, out);
  CHECK(out(0, 1) == Approx(1e-3 / std::sqrt(1e-6 + 1e-8)));
  norm = nn::Normalizer<double>(1);
  norm.update(small);
  norm.apply(small, out);
  CHECK(out(0, 1) == Approx(1e-3 / 0.011));  // rsl_rl's: shrunk towards 0
}
