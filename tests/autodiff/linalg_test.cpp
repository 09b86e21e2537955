#include <catch2/catch.hpp>

#include "autodiff/op_check.hpp"

using namespace wmloco;
using wmloco::test::check_op;
using wmloco::test::randn;
namespace ad = wmloco::autodiff;

TEST_CASE("matmul: gradients in both operands and the product", "[autodiff][linalg]") {
  check_op({randn(3, 5, 1), randn(5, 4, 2)},
           [](auto& t, auto v) { return ad::matmul(t, v[0], v[1]); });
  ad::Tape<double> t;
  const MatX<double> a = randn(3, 5, 1), b = randn(5, 4, 2);
  CHECK(MatX<double>(t.value(ad::matmul(t, t.constant(a), t.constant(b)))).isApprox(a * b));
}

TEST_CASE("matmul_tn is Aᵀ·B and matmul_nt is A·Bᵀ", "[autodiff][linalg]") {
  check_op({randn(5, 3, 3), randn(5, 4, 4)},
           [](auto& t, auto v) { return ad::matmul_tn(t, v[0], v[1]); });
  check_op({randn(3, 5, 5), randn(4, 5, 6)},
           [](auto& t, auto v) { return ad::matmul_nt(t, v[0], v[1]); });
  ad::Tape<double> t;
  const MatX<double> a = randn(5, 3, 3), b = randn(5, 4, 4), c = randn(3, 5, 5),
                     d = randn(4, 5, 6);
  const auto tn = ad::matmul_tn(t, t.constant(a), t.constant(b));
  const auto nt = ad::matmul_nt(t, t.constant(c), t.constant(d));
  CHECK(MatX<double>(t.value(tn)).isApprox(a.transpose() * b));
  CHECK(MatX<double>(t.value(nt)).isApprox(c * d.transpose()));
}

TEST_CASE("linear with and without bias", "[autodiff][linalg]") {
  check_op({randn(4, 3, 7), randn(3, 5, 8), randn(4, 1, 9)},
           [](auto& t, auto v) { return ad::linear(t, v[0], v[1], v[2]); });
  check_op({randn(4, 3, 7), randn(3, 5, 8)},
           [](auto& t, auto v) { return ad::linear(t, v[0], v[1]); });
  ad::Tape<double> t;
  const MatX<double> w = randn(4, 3, 7), x = randn(3, 5, 8), b = randn(4, 1, 9);
  const auto y = ad::linear(t, t.constant(w), t.constant(x), t.constant(b));
  const MatX<double> expected = (w * x).colwise() + b.col(0);
  CHECK(MatX<double>(t.value(y)).isApprox(expected));
}

TEST_CASE("products reject mismatched shapes naming the op", "[autodiff][linalg]") {
  ad::Tape<double> t;
  const auto a = t.input(randn(3, 5, 1)), b = t.input(randn(4, 2, 2));
  CHECK_THROWS_AS(ad::matmul(t, a, b), CheckError);
  CHECK_THROWS_WITH(ad::matmul(t, a, b), Catch::Contains("matmul"));
  CHECK_THROWS_WITH(ad::matmul_tn(t, a, b), Catch::Contains("matmul_tn"));
  CHECK_THROWS_WITH(ad::matmul_nt(t, a, b), Catch::Contains("matmul_nt"));
  CHECK_THROWS_WITH(ad::linear(t, a, b), Catch::Contains("linear"));
  CHECK_THROWS_WITH(ad::linear(t, b, t.input(randn(2, 3, 3)), t.input(randn(3, 1, 4))),
                    Catch::Contains("linear: bias rows"));
}
