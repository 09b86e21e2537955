#include <catch2/catch.hpp>

#include <cmath>
#include <initializer_list>

#include "autodiff/op_check.hpp"

using namespace wmloco;
using wmloco::test::check_op;
using wmloco::test::randn;
using wmloco::test::randu;
using wmloco::test::scalar_of;
namespace ad = wmloco::autodiff;

namespace {

// moves every element at least `gap` away from each kink point (central differences need it)
MatX<double> away_from(MatX<double> x, std::initializer_list<double> kinks, double gap = 0.05) {
  for (Index i = 0; i < x.size(); ++i)
    for (double k : kinks)
      if (std::abs(x.data()[i] - k) < gap) x.data()[i] = k + (x.data()[i] < k ? -gap : gap);
  return x;
}

// gradient of sum(op(x)) at the given points, in double
template <class Op>
MatX<double> unit_grad(const MatX<double>& x, Op op) {
  ad::Tape<double> t;
  const auto v = t.input(x);
  t.backward(ad::sum(t, op(t, v)));
  return t.grad(v);
}

MatX<double> row(std::initializer_list<double> values) {
  MatX<double> m(1, static_cast<Index>(values.size()));
  Index j = 0;
  for (double v : values) m(0, j++) = v;
  return m;
}

}  // namespace

TEST_CASE("activations: gradients and float values", "[autodiff][elementwise]") {
  const MatX<double> x = randn(4, 5, 11, 1.5);
  const MatX<double> xk = away_from(x, {0.0});
  check_op({xk}, [](auto& t, auto v) { return ad::relu(t, v[0]); });
  check_op({xk}, [](auto& t, auto v) { return ad::elu(t, v[0]); });
  check_op({xk}, [](auto& t, auto v) { return ad::elu(t, v[0], scalar_of<decltype(t)>(0.7)); });
  check_op({x}, [](auto& t, auto v) { return ad::silu(t, v[0]); });
  check_op({x}, [](auto& t, auto v) { return ad::tanh(t, v[0]); });
  check_op({x}, [](auto& t, auto v) { return ad::sigmoid(t, v[0]); });
  check_op({x}, [](auto& t, auto v) { return ad::exp(t, v[0]); });
  check_op({x}, [](auto& t, auto v) { return ad::square(t, v[0]); });
  check_op({x}, [](auto& t, auto v) { return ad::neg(t, v[0]); });
  check_op({x}, [](auto& t, auto v) {
    using S = scalar_of<decltype(t)>;
    return ad::affine(t, v[0], S(-1.5), S(0.25));
  });
  check_op({x}, [](auto& t, auto v) {
    using S = scalar_of<decltype(t)>;
    return ad::scale(t, v[0], S(3));
  });
}

TEST_CASE("softplus follows PyTorch above its threshold of 20", "[autodiff][elementwise]") {
  MatX<double> x = randn(3, 4, 12, 2.0);
  x(0, 0) = 25;
  x(1, 1) = 21;
  check_op({x}, [](auto& t, auto v) { return ad::softplus(t, v[0]); });
  ad::Tape<double> t;
  const auto y = ad::softplus(t, t.constant(x));
  CHECK(t.value(y)(0, 0) == 25.0);
  CHECK(t.value(y)(2, 2) == Approx(std::log1p(std::exp(x(2, 2)))));
}

TEST_CASE("log, sqrt, reciprocal and pow on positive inputs", "[autodiff][elementwise]") {
  const MatX<double> x = randu(4, 5, 13, 0.3, 3.0);
  check_op({x}, [](auto& t, auto v) { return ad::log(t, v[0]); });
  check_op({x}, [](auto& t, auto v) { return ad::sqrt(t, v[0]); });
  check_op({x}, [](auto& t, auto v) { return ad::reciprocal(t, v[0]); });
  for (double p : {-1.5, 0.5, 2.0, 3.0})
    check_op({x}, [p](auto& t, auto v) {
      using S = scalar_of<decltype(t)>;
      return ad::pow(t, v[0], S(p));
    });
  ad::Tape<double> t;
  const auto y = ad::pow(t, t.constant(x), 3.0);
  CHECK(t.value(y)(1, 2) == Approx(x(1, 2) * x(1, 2) * x(1, 2)));
  // x^0 is 1 with gradient 0, also at x = 0 (PyTorch)
  const MatX<double> z = row({0.0, 2.0});
  CHECK(unit_grad(z, [](auto& tt, ad::Var v) { return ad::pow(tt, v, 0.0); }) == row({0, 0}));
}

TEST_CASE("clamp and abs away from their kinks", "[autodiff][elementwise]") {
  const MatX<double> x = away_from(randn(4, 5, 14), {-0.5, 0.5, 0.0});
  check_op({x}, [](auto& t, auto v) {
    using S = scalar_of<decltype(t)>;
    return ad::clamp(t, v[0], S(-0.5), S(0.5));
  });
  check_op({x}, [](auto& t, auto v) { return ad::abs(t, v[0]); });
}

TEST_CASE("kink conventions follow PyTorch", "[autodiff][elementwise]") {
  // values from torch 1.13: relu'(0) = 0, abs'(0) = 0, clamp passes the gradient at the bounds
  const MatX<double> x = row({-1, 0, 0.5, 1, 2});
  CHECK(unit_grad(x, [](auto& t, ad::Var v) { return ad::relu(t, v); }) == row({0, 0, 1, 1, 1}));
  CHECK(unit_grad(x, [](auto& t, ad::Var v) { return ad::abs(t, v); }) == row({-1, 0, 1, 1, 1}));
  CHECK(unit_grad(x, [](auto& t, ad::Var v) { return ad::clamp(t, v, 0.0, 1.0); }) ==
        row({0, 1, 1, 1, 0}));
}

TEST_CASE("minimum and maximum: gradients and tie splitting", "[autodiff][elementwise]") {
  const MatX<double> a = randn(3, 4, 15);
  MatX<double> b = randn(3, 4, 16);
  for (Index i = 0; i < b.size(); ++i)
    if (std::abs(a.data()[i] - b.data()[i]) < 0.05) b.data()[i] += 0.1;
  check_op({a, b}, [](auto& t, auto v) { return ad::minimum(t, v[0], v[1]); });
  check_op({a, b}, [](auto& t, auto v) { return ad::maximum(t, v[0], v[1]); });
  // torch.maximum([1,2,3], [1,1,4]) sends a (0.5, 1, 0) and b (0.5, 0, 1)
  ad::Tape<double> t;
  const auto va = t.input(row({1, 2, 3})), vb = t.input(row({1, 1, 4}));
  t.backward(ad::sum(t, ad::maximum(t, va, vb)));
  CHECK(MatX<double>(t.grad(va)) == row({0.5, 1, 0}));
  CHECK(MatX<double>(t.grad(vb)) == row({0.5, 0, 1}));
  t.zero_grad();
  t.backward(ad::sum(t, ad::minimum(t, va, vb)));
  CHECK(MatX<double>(t.grad(va)) == row({0.5, 0, 1}));
  CHECK(MatX<double>(t.grad(vb)) == row({0.5, 1, 0}));
  CHECK(MatX<double>(t.value(ad::minimum(t, va, vb))) == row({1, 1, 3}));
}

TEST_CASE("binary ops in every broadcast mode", "[autodiff][elementwise]") {
  const MatX<double> a = randn(3, 4, 17);
  for (auto shape : {std::pair<Index, Index>{3, 4}, {3, 1}, {1, 4}, {1, 1}}) {
    INFO("b is " << shape.first << "x" << shape.second);
    const MatX<double> b = randn(shape.first, shape.second, 18);
    const MatX<double> bpos = randu(shape.first, shape.second, 19, 0.5, 2.0);
    check_op({a, b}, [](auto& t, auto v) { return ad::add(t, v[0], v[1]); });
    check_op({a, b}, [](auto& t, auto v) { return ad::sub(t, v[0], v[1]); });
    check_op({a, b}, [](auto& t, auto v) { return ad::mul(t, v[0], v[1]); });
    check_op({a, bpos}, [](auto& t, auto v) { return ad::div(t, v[0], v[1]); });
  }
}

TEST_CASE("where selects by a constant mask and routes gradients", "[autodiff][elementwise]") {
  const MatX<double> mask = (randn(3, 4, 20).array() > 0).cast<double>();
  check_op({randn(3, 4, 21), randn(3, 4, 22)}, [mask](auto& t, auto v) {
    using S = scalar_of<decltype(t)>;
    return ad::where(t, t.constant(mask.cast<S>()), v[0], v[1]);
  });
  ad::Tape<double> t;
  const MatX<double> a = randn(3, 4, 21), b = randn(3, 4, 22);
  const auto y = ad::where(t, t.constant(mask), t.constant(a), t.constant(b));
  for (Index i = 0; i < a.size(); ++i)
    CHECK(t.value(y).data()[i] == (mask.data()[i] != 0 ? a.data()[i] : b.data()[i]));
}

TEST_CASE("step_mask is the constant 0/1 derivative of relu", "[autodiff][elementwise]") {
  ad::Tape<double> t;
  const auto x = t.input(row({-1, 0, 0.5, 2}));
  const auto m = ad::step_mask(t, x);
  CHECK(!t.requires_grad(m));
  CHECK(MatX<double>(t.value(m)) == row({0, 0, 1, 1}));
}

TEST_CASE("elementwise shape errors name the op", "[autodiff][elementwise]") {
  ad::Tape<double> t;
  const auto a = t.input(randn(3, 4, 1)), b = t.input(randn(2, 4, 2));
  CHECK_THROWS_AS(ad::add(t, a, b), CheckError);
  CHECK_THROWS_WITH(ad::mul(t, a, b), Catch::Contains("mul: cannot broadcast"));
  CHECK_THROWS_WITH(ad::maximum(t, a, b), Catch::Contains("maximum"));
  CHECK_THROWS_WITH(ad::where(t, a, a, b), Catch::Contains("where"));
}
