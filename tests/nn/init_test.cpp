#include <catch2/catch.hpp>

#include <wmloco/nn/conv.hpp>
#include <wmloco/nn/init.hpp>
#include <wmloco/nn/linear.hpp>

using namespace wmloco;

namespace {
double variance(const MatX<double>& m) {
  const double mu = m.mean();
  return (m.array() - mu).square().mean();
}
}  // namespace

TEST_CASE("orthogonal init gives orthonormal columns or rows times the gain", "[nn][init]") {
  core::Rng rng(1);
  for (const auto& [r, c] : {std::pair<Index, Index>{7, 4}, {4, 7}, {5, 5}}) {
    MatX<double> w(r, c);
    nn::orthogonal(w, rng, 2.0);
    const MatX<double> gram =
        r >= c ? MatX<double>(w.transpose() * w) : MatX<double>(w * w.transpose());
    const Index k = std::min(r, c);
    CHECK((gram - 4.0 * MatX<double>::Identity(k, k)).cwiseAbs().maxCoeff() < 1e-12);
  }
  // different draws differ (the matrix is random, not a fixed basis)
  MatX<double> a(6, 6), b(6, 6);
  nn::orthogonal(a, rng);
  nn::orthogonal(b, rng);
  CHECK((a - b).cwiseAbs().maxCoeff() > 0.1);
}

TEST_CASE("nn.Linear default init: kaiming-uniform a=sqrt(5) bound 1/sqrt(fan_in)",
          "[nn][init]") {
  core::Rng rng(2);
  nn::ParamArena<double> arena;
  const auto l = nn::make_linear(arena, "l", {.in = 64, .out = 300}, rng);
  const auto w = arena.value(l.w);
  const double bound = 1.0 / 8.0;
  CHECK(nn::kaiming_uniform_bound(64) == Approx(bound).epsilon(1e-12));
  CHECK(w.cwiseAbs().maxCoeff() <= bound);
  // U(−b, b) has variance b²/3; 19200 draws give a relative standard error of ≈ 0.8 %
  CHECK(variance(w) == Approx(bound * bound / 3).epsilon(0.04));
  CHECK(w.cwiseAbs().maxCoeff() > 0.95 * bound);
  const auto b = arena.value(l.b);
  CHECK(b.cwiseAbs().maxCoeff() <= bound);
  CHECK(b.cwiseAbs().maxCoeff() > 0.5 * bound);
}

TEST_CASE("conv fan-in follows PyTorch for Conv2d and ConvTranspose2d", "[nn][init]") {
  core::Rng rng(3);
  nn::ParamArena<double> arena;
  const nn::Conv2dShape s{.in_channels = 2, .height = 8, .width = 8, .out_channels = 20,
                          .kernel_h = 3, .kernel_w = 3};
  const auto c = nn::make_conv2d(arena, "c", {.shape = s}, rng);
  const auto ct = nn::make_conv2d(arena, "ct", {.shape = s, .transposed = true}, rng);
  const auto nb = nn::make_conv2d(arena, "nb", {.shape = s, .bias = false}, rng);
  CHECK_FALSE(nb.b.valid());
  CHECK_FALSE(arena.find("nb.b").valid());
  // fan_in: Cin·k·k = 18 for conv, Cout·k·k = 180 for the transposed one (PyTorch's dim 1)
  CHECK(arena.value(c.w).cwiseAbs().maxCoeff() <= 1 / std::sqrt(18.0));
  CHECK(arena.value(c.w).cwiseAbs().maxCoeff() > 0.9 / std::sqrt(18.0));
  CHECK(arena.value(ct.w).cwiseAbs().maxCoeff() <= 1 / std::sqrt(180.0));
  CHECK(arena.value(ct.w).cwiseAbs().maxCoeff() > 0.9 / std::sqrt(180.0));
}

TEST_CASE("xavier uniform / normal have the Glorot variance", "[nn][init]") {
  core::Rng rng(4);
  MatX<double> u(200, 100), n(200, 100);
  nn::xavier_uniform(u, {100, 200}, rng, 1.5);
  nn::xavier_normal(n, {100, 200}, rng, 1.5);
  const double var = 1.5 * 1.5 * 2.0 / 300.0;
  CHECK(u.cwiseAbs().maxCoeff() <= 1.5 * std::sqrt(6.0 / 300.0));
  CHECK(variance(u) == Approx(var).epsilon(0.03));
  CHECK(variance(n) == Approx(var).epsilon(0.03));
  CHECK(std::abs(n.mean()) < 0.01);
}
