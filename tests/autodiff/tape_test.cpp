#include <catch2/catch.hpp>

#include <cmath>
#include <span>
#include <vector>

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

TEST_CASE("a node used twice accumulates both gradient paths", "[autodiff][tape]") {
  ad::Tape<double> t;
  MatX<double> xv(2, 2);
  xv << 1, -2, 0.5, 3;
  const auto x = t.input(xv);
  // d/dx Σ (x ⊙ x + 3x) = 2x + 3, through two uses in mul and one in affine
  const auto y = ad::add(t, ad::mul(t, x, x), ad::scale(t, x, 3.0));
  t.backward(ad::sum(t, y));
  CHECK(MatX<double>(t.grad(x)).isApprox((2 * xv.array() + 3).matrix()));
}

TEST_CASE("zero_grad clears op and input gradients but not parameters", "[autodiff][tape]") {
  ad::Tape<double> t;
  MatX<double> w = MatX<double>::Constant(2, 2, 0.5), dw = MatX<double>::Zero(2, 2);
  const MatX<double> xv = MatX<double>::Ones(2, 3);
  const auto x = t.input(xv);
  const auto loss = ad::sum(t, ad::matmul(t, t.param(w, dw), x));
  t.backward(loss);
  const MatX<double> first_dx = t.grad(x), first_dw = dw;
  REQUIRE(!first_dx.isZero());
  t.zero_grad();
  CHECK(t.grad(x).isZero());
  CHECK(t.grad(loss).isZero());
  CHECK(dw == first_dw);  // the caller owns parameter gradients
  // a clean second sweep reproduces the input gradient and accumulates into the parameter's
  t.backward(loss);
  CHECK(MatX<double>(t.grad(x)).isApprox(first_dx));
  CHECK(dw.isApprox(2 * first_dw));
}

TEST_CASE("views and params are the caller's memory, not copies", "[autodiff][tape]") {
  ad::Tape<float> t;
  MatX<float> w = MatX<float>::Ones(3, 2), dw = MatX<float>::Zero(3, 2);
  VecX<float> b = VecX<float>::Ones(3), db = VecX<float>::Zero(3);
  const MatX<float> x = MatX<float>::Ones(2, 4);
  std::vector<float> flat(6, 1.0f), dflat(6, 0.0f);
  const auto vw = t.param(w, dw), vb = t.param(b, db), vx = t.view(x);
  const auto vf = t.param(flat.data(), dflat.data(), 3, 2);
  const auto vr = t.view(x.data(), 4, 2);
  CHECK(t.node(vw).value == w.data());
  CHECK(t.node(vw).grad == dw.data());
  CHECK(t.node(vb).value == b.data());
  CHECK(t.node(vb).grad == db.data());
  CHECK(t.node(vx).value == x.data());
  CHECK(!t.requires_grad(vx));
  CHECK(t.node(vf).value == flat.data());
  CHECK(t.node(vr).value == x.data());
  t.backward(ad::sum(t, ad::add(t, ad::linear(t, vw, vx, vb), ad::linear(t, vf, vx))));
  // gradients landed in the caller's buffers: d/dW Σ W·x = 1·xᵀ = 4 per entry
  CHECK(dw.isApprox(MatX<float>::Constant(3, 2, 4)));
  CHECK(db.isApprox(VecX<float>::Constant(3, 4)));
  CHECK(dflat[5] == Approx(4));
}

TEST_CASE("a repeated step of the new ops allocates nothing after the first", "[autodiff][tape]") {
  ad::Tape<float> t(1 << 10);
  MatX<float> w = MatX<float>::Constant(8, 8, 0.1f), dw = MatX<float>::Zero(8, 8);
  const MatX<float> x = MatX<float>::Ones(8, 16);
  const auto m = t.mark();
  Index cap = 0;
  for (int step = 0; step < 3; ++step) {
    const auto h = ad::softmax(t, ad::linear(t, t.param(w, dw), t.view(x)));
    std::vector<ad::Var> parts;
    for (Index c = 0; c < 4; ++c) parts.push_back(ad::slice_cols(t, h, 4 * c, 4));
    const auto seq = ad::concat_rows(t, std::span<const ad::Var>(parts));
    const auto kl = ad::gaussian_kl(t, seq, ad::exp(t, seq), ad::scale(t, seq, 0.5f),
                                    ad::exp(t, ad::neg(t, seq)));
    t.backward(ad::mean(t, ad::sum_rows(t, kl)));
    if (step == 1) cap = t.capacity_scalars();
    if (step == 2) CHECK(t.capacity_scalars() == cap);
    t.rewind(m);
  }
  CHECK(cap > 0);
}

TEST_CASE("push_n keeps every input of a many-input node", "[autodiff][tape]") {
  ad::Tape<double> t;
  std::vector<ad::Var> parts;
  for (int k = 0; k < 7; ++k) parts.push_back(t.input(MatX<double>::Constant(1, 2, k)));
  const auto y = ad::concat_rows(t, std::span<const ad::Var>(parts));
  const auto& n = t.node(y);
  REQUIRE(n.in_count == 7);
  for (int k = 0; k < 7; ++k) CHECK(n.input(k) == parts[static_cast<std::size_t>(k)].id);
  CHECK(n.in[2] == parts[2].id);
  MatX<double> seed(7, 2);
  for (Index i = 0; i < 14; ++i) seed.data()[i] = double(i);
  t.backward(y, seed);
  for (int k = 0; k < 7; ++k) CHECK(MatX<double>(t.grad(parts[k])) == seed.row(k));
}

TEST_CASE("backward checks its root", "[autodiff][tape]") {
  ad::Tape<double> t;
  const auto x = t.input(MatX<double>::Ones(2, 2));
  CHECK_THROWS_AS(t.backward(x), CheckError);  // not 1x1
  const auto c = ad::sum(t, t.constant(MatX<double>::Ones(2, 2)));
  CHECK_THROWS_WITH(t.backward(c), Catch::Contains("depends on no parameter"));
}

TEST_CASE("with gradients disabled ops over parameters get no gradient buffer",
          "[autodiff][tape]") {
  ad::Tape<double> t;
  MatX<double> w = MatX<double>::Ones(3, 3), dw = MatX<double>::Zero(3, 3);
  const MatX<double> x = MatX<double>::Ones(3, 5);
  const auto p = t.param(w, dw);
  t.set_grad_enabled(false);
  const auto y = ad::tanh(t, ad::linear(t, p, t.view(x)));
  const auto c = ad::concat_rows(t, {y, y, y, y});
  t.set_grad_enabled(true);
  CHECK(!t.requires_grad(y));
  CHECK(!t.requires_grad(c));
  CHECK(t.value(y)(0, 0) == Approx(std::tanh(3.0)));
  // the same graph with gradients on differentiates as usual
  const auto z = ad::sum(t, ad::tanh(t, ad::linear(t, p, t.view(x))));
  t.backward(z);
  CHECK(dw(0, 0) == Approx(5 * (1 - std::tanh(3.0) * std::tanh(3.0))));
}
