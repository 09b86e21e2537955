#include <catch2/catch.hpp>

#include <cmath>

#include "autodiff/op_check.hpp"

using namespace wmloco;
using wmloco::test::check_op;
using wmloco::test::randn;
namespace ad = wmloco::autodiff;

TEST_CASE("softmax over features: gradient, columns sum to one, stable", "[autodiff][softmax]") {
  check_op({randn(5, 4, 1, 2.0)}, [](auto& t, auto v) { return ad::softmax(t, v[0]); });
  ad::Tape<double> t;
  const MatX<double> x = randn(5, 4, 1, 2.0);
  const auto y = ad::softmax(t, t.constant(x));
  for (Index j = 0; j < 4; ++j) {
    CHECK(t.value(y).col(j).sum() == Approx(1.0));
    const double z = x.col(j).array().exp().sum();
    for (Index i = 0; i < 5; ++i) CHECK(t.value(y)(i, j) == Approx(std::exp(x(i, j)) / z));
  }
  MatX<double> big(3, 1);
  big << 800, 800, -800;
  const auto yb = ad::softmax(t, t.constant(big));
  CHECK(t.value(yb)(0, 0) == Approx(0.5));
  CHECK(t.value(yb)(2, 0) == 0.0);
}

TEST_CASE("log_softmax equals log of softmax and has its gradient", "[autodiff][softmax]") {
  check_op({randn(5, 4, 2, 2.0)}, [](auto& t, auto v) { return ad::log_softmax(t, v[0]); });
  ad::Tape<double> t;
  const MatX<double> x = randn(5, 4, 2, 2.0);
  const auto a = ad::log_softmax(t, t.constant(x));
  const auto b = ad::log(t, ad::softmax(t, t.constant(x)));
  CHECK(MatX<double>(t.value(a)).isApprox(MatX<double>(t.value(b)), 1e-12));
  MatX<double> big(2, 1);
  big << 1000, 0;
  CHECK(t.value(ad::log_softmax(t, t.constant(big)))(1, 0) == Approx(-1000));
}
