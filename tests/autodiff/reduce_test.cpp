#include <catch2/catch.hpp>

#include <cmath>

#include "autodiff/op_check.hpp"

using namespace wmloco;
using wmloco::test::check_op;
using wmloco::test::randn;
namespace ad = wmloco::autodiff;

TEST_CASE("sum and mean of all elements", "[autodiff][reduce]") {
  check_op({randn(4, 3, 1)}, [](auto& t, auto v) { return ad::sum(t, v[0]); });
  check_op({randn(4, 3, 1)}, [](auto& t, auto v) { return ad::mean(t, v[0]); });
  ad::Tape<double> t;
  const MatX<double> x = randn(4, 3, 1);
  CHECK(t.scalar(ad::mean(t, t.constant(x))) == Approx(x.sum() / 12));
}

TEST_CASE("sum_rows and mean_rows reduce over the batch", "[autodiff][reduce]") {
  check_op({randn(5, 3, 2)}, [](auto& t, auto v) { return ad::sum_rows(t, v[0]); });
  check_op({randn(5, 3, 2)}, [](auto& t, auto v) { return ad::mean_rows(t, v[0]); });
  ad::Tape<double> t;
  const MatX<double> x = randn(5, 3, 2);
  const auto s = ad::sum_rows(t, t.constant(x));
  const auto m = ad::mean_rows(t, t.constant(x));
  REQUIRE(t.rows(s) == 5);
  REQUIRE(t.cols(s) == 1);
  for (Index i = 0; i < 5; ++i) {
    CHECK(t.value(s)(i, 0) == Approx(x(i, 0) + x(i, 1) + x(i, 2)));
    CHECK(t.value(m)(i, 0) == Approx((x(i, 0) + x(i, 1) + x(i, 2)) / 3));
  }
}

TEST_CASE("sum_cols and mean_cols reduce over the features", "[autodiff][reduce]") {
  check_op({randn(5, 3, 3)}, [](auto& t, auto v) { return ad::sum_cols(t, v[0]); });
  check_op({randn(5, 3, 3)}, [](auto& t, auto v) { return ad::mean_cols(t, v[0]); });
  ad::Tape<double> t;
  const MatX<double> x = randn(5, 3, 3);
  const auto s = ad::sum_cols(t, t.constant(x));
  const auto m = ad::mean_cols(t, t.constant(x));
  REQUIRE(t.rows(s) == 1);
  REQUIRE(t.cols(s) == 3);
  for (Index j = 0; j < 3; ++j) {
    CHECK(t.value(s)(0, j) == Approx(x.col(j).sum()));
    CHECK(t.value(m)(0, j) == Approx(x.col(j).sum() / 5));
  }
}

TEST_CASE("logsumexp per column is stable and matches the direct formula",
          "[autodiff][reduce]") {
  check_op({randn(6, 4, 4, 3.0)}, [](auto& t, auto v) { return ad::logsumexp(t, v[0]); });
  ad::Tape<double> t;
  const MatX<double> x = randn(6, 4, 4, 3.0);
  const auto y = ad::logsumexp(t, t.constant(x));
  for (Index j = 0; j < 4; ++j)
    CHECK(t.value(y)(0, j) == Approx(std::log(x.col(j).array().exp().sum())));
  // exp(1000) overflows; the shifted form does not
  MatX<double> big(2, 1);
  big << 1000, 1000;
  CHECK(t.value(ad::logsumexp(t, t.constant(big)))(0, 0) == Approx(1000 + std::log(2.0)));
}
