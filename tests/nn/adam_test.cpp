#include <catch2/catch.hpp>

#include <cmath>

#include <wmloco/nn/adam.hpp>

using namespace wmloco;

TEST_CASE("Adam follows the PyTorch update with bias correction and eps after the sqrt",
          "[nn][adam]") {
  nn::ParamArena<double> arena;
  const auto p = arena.add("p", 2, 1);
  arena.value(p) << 1.0, -2.0;
  auto state = nn::make_adam_state(arena);
  const nn::AdamConfig cfg{.lr = 0.1, .beta1 = 0.8, .beta2 = 0.9, .eps = 1e-3,
                           .weight_decay = 0.5};
  // a scalar re-derivation of the update, step by step
  double x[2] = {1.0, -2.0}, m[2] = {0, 0}, v[2] = {0, 0};
  for (int step = 1; step <= 4; ++step) {
    const double grad[2] = {0.3 * step, -1.0 / step};
    arena.grads() << grad[0], grad[1];
    nn::adam_step(cfg, state, arena);
    for (int i = 0; i < 2; ++i) {
      const double g = grad[i] + 0.5 * x[i];
      m[i] = 0.8 * m[i] + 0.2 * g;
      v[i] = 0.9 * v[i] + 0.1 * g * g;
      const double mhat = m[i] / (1 - std::pow(0.8, step));
      const double denom = std::sqrt(v[i]) / std::sqrt(1 - std::pow(0.9, step)) + 1e-3;
      x[i] -= 0.1 * mhat / denom;
      CHECK(arena.values()(i) == Approx(x[i]).epsilon(1e-12));
    }
  }
  CHECK(state.step == 4);
}

TEST_CASE("Adam rejects bad hyperparameters and a state of the wrong size", "[nn][adam]") {
  nn::ParamArena<float> arena;
  arena.add("p", 3, 1);
  auto state = nn::make_adam_state(arena);
  CHECK_THROWS_WITH(nn::adam_step({.beta1 = 1.0}, state, arena), Catch::Contains("beta1"));
  CHECK_THROWS_WITH(nn::adam_step({.lr = -1}, state, arena), Catch::Contains("lr"));
  arena.add("q", 1, 1);
  CHECK_THROWS_WITH(nn::adam_step({}, state, arena), Catch::Contains("arena has 4"));
}

TEST_CASE("clip_grad_norm returns the norm before clipping and scales like PyTorch",
          "[nn][adam]") {
  nn::ParamArena<double> arena;
  arena.add("a", 2, 1);
  arena.add("b", 1, 2);
  arena.grads() << 3, 0, 4, 0;  // norm 5 across two tensors
  CHECK(nn::clip_grad_norm(arena, 1.0) == Approx(5.0));
  const double coef = 1.0 / (5.0 + 1e-6);
  CHECK(arena.grads()(0) == Approx(3 * coef).epsilon(1e-14));
  CHECK(arena.grads()(2) == Approx(4 * coef).epsilon(1e-14));
  // below the threshold nothing changes
  arena.grads() << 0.3, 0, 0.4, 0;
  CHECK(nn::clip_grad_norm(arena, 1.0) == Approx(0.5));
  CHECK(arena.grads()(0) == 0.3);
  CHECK_THROWS(nn::clip_grad_norm(arena, 0.0));
}

TEST_CASE("the squared norm sums every scalar once, in the 8 partial sums and the tail",
          "[nn][adam]") {
  for (Index n : {0, 1, 7, 8, 9, 16, 19}) {
    // integer squares: exact in double whatever the order of the sum
    const VecX<float> x = VecX<float>::LinSpaced(n, 1.0f, float(n));
    CHECK(nn::squared_norm_in_double(x) == double(n * (n + 1) * (2 * n + 1) / 6));
  }
}
