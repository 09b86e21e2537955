#include <catch2/catch.hpp>

#include <wmloco/autodiff.hpp>
#include <wmloco/core/rng.hpp>

using namespace wmloco;
namespace ad = wmloco::autodiff;

namespace {
// loss of a 2-layer tanh MLP, rebuilt on the tape for each evaluation
double mlp_loss(ad::Tape<double>& t, MatX<double>& w1, MatX<double>& g1, VecX<double>& b1,
                VecX<double>& gb1, MatX<double>& w2, MatX<double>& g2, const MatX<double>& x) {
  const auto h = ad::tanh(t, ad::linear(t, t.param(w1, g1), t.view(x), t.param(b1, gb1)));
  const auto y = ad::matmul(t, t.param(w2, g2), h);
  const auto loss = ad::mean(t, ad::square(t, y));
  return t.scalar(loss);
}
}  // namespace

TEST_CASE("parameter gradients of a small MLP match central differences", "[autodiff][tape]") {
  core::Rng rng(1);
  MatX<double> w1(5, 3), w2(2, 5), x(3, 4), g1 = MatX<double>::Zero(5, 3),
                                            g2 = MatX<double>::Zero(2, 5);
  VecX<double> b1(5), gb1 = VecX<double>::Zero(5);
  rng.fill_normal(w1);
  rng.fill_normal(w2);
  rng.fill_normal(x);
  for (auto& v : b1) v = rng.normal();
  ad::Tape<double> t;
  const auto m = t.mark();
  const auto h = ad::tanh(t, ad::linear(t, t.param(w1, g1), t.view(x), t.param(b1, gb1)));
  const auto loss = ad::mean(t, ad::square(t, ad::matmul(t, t.param(w2, g2), h)));
  t.backward(loss);
  t.rewind(m);
  REQUIRE(t.size() == 0);
  const double eps = 1e-6;
  MatX<double> scratch1 = g1, scratch2 = g2;
  VecX<double> scratchb = gb1;
  for (Index i = 0; i < w1.size(); ++i) {
    const double keep = w1.data()[i];
    w1.data()[i] = keep + eps;
    const double up = mlp_loss(t, w1, scratch1, b1, scratchb, w2, scratch2, x);
    t.clear();
    w1.data()[i] = keep - eps;
    const double down = mlp_loss(t, w1, scratch1, b1, scratchb, w2, scratch2, x);
    t.clear();
    w1.data()[i] = keep;
    CHECK(g1.data()[i] == Approx((up - down) / (2 * eps)).margin(1e-8));
  }
}

TEST_CASE("rewinding reuses memory: a repeated step allocates no new blocks", "[autodiff][tape]") {
  ad::Tape<float> t(1 << 12);
  MatX<float> x = MatX<float>::Ones(64, 64);
  const auto m = t.mark();
  for (int step = 0; step < 3; ++step) {
    auto v = t.input(x);
    for (int i = 0; i < 10; ++i) v = ad::tanh(t, v);
    t.backward(ad::sum(t, v));
    if (step == 0) REQUIRE(t.capacity_scalars() > 0);
    const auto cap = t.capacity_scalars();
    t.rewind(m);
    if (step > 0) CHECK(t.capacity_scalars() == cap);
  }
}
