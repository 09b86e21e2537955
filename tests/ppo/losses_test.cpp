#include <catch2/catch.hpp>

#include "support/fixture.hpp"
#include <wmloco/autodiff.hpp>
#include <wmloco/ppo/gae.hpp>
#include <wmloco/ppo/losses.hpp>

using namespace wmloco;
namespace ad = wmloco::autodiff;

namespace {
// the PPO loss of a Gaussian policy with state-independent log-std, built on the tape
template <class S>
ppo::LossTerms build(ad::Tape<S>& t, ad::Var mean, ad::Var log_std, ad::Var value,
                     const test::Fixture& f) {
  auto c = [&](const char* name) { return t.constant(test::get(f, name).cast<S>()); };
  const auto std_dev = ad::exp(t, log_std);
  const auto log_prob = ad::gaussian_log_prob(t, c("actions"), mean, std_dev);
  const auto entropy = ad::gaussian_entropy(t, std_dev);
  return ppo::ppo_loss(
      ppo::Config{}, t, log_prob, value, entropy,
      ppo::LossTargets<S>{c("old_log_prob"), c("advantages"), c("returns"), c("old_values")});
}

double rel_err(const MatX<double>& a, const MatX<double>& b) {
  return (a - b).cwiseAbs().maxCoeff() / std::max(1e-6, b.cwiseAbs().maxCoeff());
}
}  // namespace

TEST_CASE("the PPO loss and its gradients match the PyTorch reference in float", "[ppo][losses]") {
  const auto f = test::load_fixture("tests/ppo/data/ppo_loss.txt");
  MatX<float> mean = test::get(f, "mean").cast<float>(),
              log_std = test::get(f, "log_std").cast<float>(),
              value = test::get(f, "value").cast<float>();
  MatX<float> d_mean = MatX<float>::Zero(mean.rows(), mean.cols()),
              d_log_std = MatX<float>::Zero(log_std.rows(), 1),
              d_value = MatX<float>::Zero(1, value.cols());
  ad::Tape<float> t;
  const auto terms =
      build(t, t.param(mean, d_mean), t.param(log_std, d_log_std), t.param(value, d_value), f);
  t.backward(terms.total);
  CHECK(t.scalar(terms.surrogate) == Approx(test::get(f, "surrogate_loss")(0, 0)).epsilon(1e-4));
  CHECK(t.scalar(terms.value) == Approx(test::get(f, "value_loss")(0, 0)).epsilon(1e-4));
  CHECK(t.scalar(terms.entropy) == Approx(test::get(f, "entropy")(0, 0)).epsilon(1e-4));
  CHECK(t.scalar(terms.total) == Approx(test::get(f, "loss")(0, 0)).epsilon(1e-4));
  CHECK(rel_err(d_mean.cast<double>(), test::get(f, "d_mean")) < 1e-4);
  CHECK(rel_err(d_log_std.cast<double>(), test::get(f, "d_log_std")) < 1e-4);
  CHECK(rel_err(d_value.cast<double>(), test::get(f, "d_value")) < 1e-4);
}

TEST_CASE("the PPO loss gradient matches central differences", "[ppo][losses]") {
  const auto f = test::load_fixture("tests/ppo/data/ppo_loss.txt");
  std::vector<MatX<double>> inputs = {test::get(f, "mean"), test::get(f, "log_std"),
                                      test::get(f, "value")};
  const auto check = ad::check_gradients(
      inputs,
      [&](ad::Tape<double>& t, std::span<const ad::Var> x) {
        return build(t, x[0], x[1], x[2], f).total;
      },
      1e-6, 1e-6, 1e-5);
  INFO("worst abs error " << check.max_abs_error);
  CHECK(check.ok);
}

TEST_CASE("GAE matches the PyTorch reference with dones and time-outs", "[ppo][gae]") {
  const auto f = test::load_fixture("tests/ppo/data/gae.txt");
  MatX<float> rewards = test::get(f, "rewards").cast<float>();
  const MatX<float> values = test::get(f, "values").cast<float>();
  ppo::bootstrap_time_outs(0.99f, rewards, values, test::get(f, "time_outs").cast<float>());
  MatX<float> returns(rewards.rows(), rewards.cols()), adv(rewards.rows(), rewards.cols());
  ppo::compute_gae(0.99f, 0.95f, true, rewards, test::get(f, "dones").cast<float>(), values,
                   test::get(f, "last_values").cast<float>(), returns, adv);
  CHECK(rel_err(returns.cast<double>(), test::get(f, "returns")) < 1e-5);
  CHECK(rel_err(adv.cast<double>(), test::get(f, "advantages_normalized")) < 1e-5);
}
