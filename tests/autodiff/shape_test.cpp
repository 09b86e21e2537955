#include <catch2/catch.hpp>

#include "autodiff/op_check.hpp"

using namespace wmloco;
using wmloco::test::check_op;
using wmloco::test::randn;
namespace ad = wmloco::autodiff;

TEST_CASE("slice_rows takes the rows and sends gradients back into them", "[autodiff][shape]") {
  check_op({randn(6, 4, 1)}, [](auto& t, auto v) { return ad::slice_rows(t, v[0], 2, 3); });
  ad::Tape<double> t;
  const MatX<double> x = randn(6, 4, 1);
  const auto y = ad::slice_rows(t, t.constant(x), 1, 2);
  CHECK(MatX<double>(t.value(y)) == x.middleRows(1, 2));
}

TEST_CASE("slice_cols aliases the input's storage and gradient", "[autodiff][shape]") {
  check_op({randn(3, 8, 2)}, [](auto& t, auto v) { return ad::slice_cols(t, v[0], 4, 2); });
  ad::Tape<double> t;
  const auto x = t.input(randn(3, 8, 2));
  const auto y = ad::slice_cols(t, x, 2, 3);
  CHECK(t.node(y).value == t.node(x).value + 2 * 3);
  CHECK(t.node(y).grad == t.node(x).grad + 2 * 3);
  CHECK(t.rows(y) == 3);
  CHECK(t.cols(y) == 3);
}

TEST_CASE("concat_rows stacks any number of parts", "[autodiff][shape]") {
  check_op({randn(2, 3, 3), randn(1, 3, 4), randn(4, 3, 5), randn(2, 3, 6), randn(3, 3, 7)},
           [](auto& t, auto v) { return ad::concat_rows(t, v); });
  check_op({randn(2, 3, 3)}, [](auto& t, auto v) { return ad::concat_rows(t, {v[0]}); });
  ad::Tape<double> t;
  const MatX<double> a = randn(2, 3, 3), b = randn(1, 3, 4);
  const auto y = ad::concat_rows(t, {t.constant(a), t.constant(b), t.constant(a)});
  MatX<double> expected(5, 3);
  expected << a, b, a;
  CHECK(MatX<double>(t.value(y)) == expected);
}

TEST_CASE("concat_rows with a constant part sends gradients only to the others",
          "[autodiff][shape]") {
  ad::Tape<double> t;
  const auto a = t.input(randn(2, 3, 3));
  const auto c = t.constant(randn(3, 3, 4));
  const auto b = t.input(randn(1, 3, 5));
  const auto y = ad::concat_rows(t, {a, c, b, a});
  MatX<double> seed = randn(8, 3, 6);
  t.backward(y, seed);
  CHECK(!t.requires_grad(c));
  CHECK(MatX<double>(t.grad(a)) == seed.topRows(2) + seed.bottomRows(2));
  CHECK(MatX<double>(t.grad(b)) == seed.middleRows(5, 1));
}

TEST_CASE("concat_cols joins time steps in order", "[autodiff][shape]") {
  check_op({randn(3, 2, 3), randn(3, 1, 4), randn(3, 4, 5), randn(3, 2, 6)},
           [](auto& t, auto v) { return ad::concat_cols(t, v); });
  ad::Tape<double> t;
  const MatX<double> a = randn(3, 2, 3), b = randn(3, 1, 4);
  const auto y = ad::concat_cols(t, {t.constant(a), t.constant(b)});
  MatX<double> expected(3, 3);
  expected << a, b;
  CHECK(MatX<double>(t.value(y)) == expected);
}

TEST_CASE("slicing the columns of a concatenation gives the parts back", "[autodiff][shape]") {
  check_op({randn(3, 2, 3), randn(3, 2, 4)}, [](auto& t, auto v) {
    const auto seq = ad::concat_cols(t, {v[0], v[1], v[0]});
    return ad::mul(t, ad::slice_cols(t, seq, 2, 2), ad::slice_cols(t, seq, 4, 2));
  });
}

TEST_CASE("reshape is free and keeps the column-major order", "[autodiff][shape]") {
  check_op({randn(4, 6, 8)}, [](auto& t, auto v) {
    return ad::tanh(t, ad::reshape(t, v[0], 8, 3));
  });
  ad::Tape<double> t;
  const MatX<double> xv = randn(4, 6, 8);
  const auto x = t.input(xv);
  const auto y = ad::reshape(t, x, 2, 12);
  CHECK(t.node(y).value == t.node(x).value);
  CHECK(t.value(y)(1, 5) == xv.data()[5 * 2 + 1]);
}

TEST_CASE("stop_gradient passes the value, no copy, no gradient", "[autodiff][shape]") {
  ad::Tape<double> t;
  const auto x = t.input(randn(3, 2, 9));
  const auto s = ad::stop_gradient(t, ad::tanh(t, x));
  CHECK(!t.requires_grad(s));
  CHECK(t.node(s).value == t.node(ad::Var{s.id - 1}).value);
  // d/dx [x ⊙ stop(tanh x)] = stop(tanh x): the tanh branch contributes nothing
  const auto loss = ad::sum(t, ad::mul(t, x, s));
  t.backward(loss);
  CHECK(MatX<double>(t.grad(x)).isApprox(MatX<double>(t.value(s))));
}

TEST_CASE("shape errors name the op", "[autodiff][shape]") {
  ad::Tape<double> t;
  const auto a = t.input(randn(2, 3, 1)), b = t.input(randn(2, 4, 2));
  CHECK_THROWS_WITH(ad::concat_rows(t, {a, b}), Catch::Contains("concat_rows"));
  CHECK_THROWS_AS(ad::concat_rows(t, {a, b}), CheckError);
  CHECK_THROWS_WITH(ad::concat_cols(t, {a, ad::slice_rows(t, b, 0, 1)}),
                    Catch::Contains("concat_cols"));
  CHECK_THROWS_WITH(ad::slice_rows(t, a, 1, 2), Catch::Contains("slice_rows"));
  CHECK_THROWS_WITH(ad::slice_cols(t, a, 2, 2), Catch::Contains("slice_cols"));
  CHECK_THROWS_WITH(ad::reshape(t, a, 4, 2), Catch::Contains("reshape"));
}
