#include <catch2/catch.hpp>

#include <wmloco/autodiff/elementwise.hpp>
#include <wmloco/autodiff/finite_diff.hpp>
#include <wmloco/autodiff/norm.hpp>
#include <wmloco/autodiff/reduce.hpp>
#include <wmloco/core/rng.hpp>

#include "support/random.hpp"

using namespace wmloco;
namespace ad = wmloco::autodiff;
using test::normal_matrix;

TEST_CASE("layer_norm matches the definition with the biased variance", "[autodiff][norm]") {
  core::Rng rng(3);
  const MatX<double> x = normal_matrix(7, 5, rng, 2.0);
  const MatX<double> gamma = normal_matrix(7, 1, rng), beta = normal_matrix(7, 1, rng);
  ad::Tape<double> t;
  const double eps = 1e-3;
  const auto y = ad::layer_norm(t, t.constant(x), t.constant(gamma), t.constant(beta), eps);
  const auto y0 = ad::layer_norm(t, t.constant(x), eps);
  for (Index j = 0; j < x.cols(); ++j) {
    double mu = 0, var = 0;
    for (Index i = 0; i < 7; ++i) mu += x(i, j) / 7;
    for (Index i = 0; i < 7; ++i) var += (x(i, j) - mu) * (x(i, j) - mu) / 7;
    for (Index i = 0; i < 7; ++i) {
      const double xhat = (x(i, j) - mu) / std::sqrt(var + eps);
      CHECK(t.value(y0)(i, j) == Approx(xhat).epsilon(1e-12));
      CHECK(t.value(y)(i, j) == Approx(gamma(i, 0) * xhat + beta(i, 0)).epsilon(1e-12));
    }
  }
}

TEST_CASE("layer_norm gradients match central differences", "[autodiff][norm]") {
  core::Rng rng(4);
  for (const Index features : {1, 2, 9}) {
    std::vector<MatX<double>> in{normal_matrix(features, 4, rng, 1.5),
                                 normal_matrix(features, 1, rng), normal_matrix(features, 1, rng),
                                 normal_matrix(features, 4, rng)};
    // a random linear functional of y makes every output element matter
    const auto affine = ad::check_gradients(in, [](ad::Tape<double>& t, auto v) {
      const auto y = ad::layer_norm(t, v[0], v[1], v[2], 1e-3);
      return ad::sum(t, ad::mul(t, ad::tanh(t, y), v[3]));
    });
    INFO("features " << features << " worst " << affine.worst_analytic << " vs "
                     << affine.worst_numeric);
    CHECK(affine.ok);
    std::vector<MatX<double>> plain{in[0], in[3]};
    const auto no_affine = ad::check_gradients(plain, [](ad::Tape<double>& t, auto v) {
      return ad::sum(t, ad::mul(t, ad::tanh(t, ad::layer_norm(t, v[0], 1e-5)), v[1]));
    });
    CHECK(no_affine.ok);
  }
}

TEST_CASE("layer_norm output is invariant to a shift and scale of each column",
          "[autodiff][norm]") {
  core::Rng rng(5);
  const MatX<double> x = normal_matrix(16, 3, rng);
  MatX<double> shifted = x;
  for (Index j = 0; j < 3; ++j) shifted.col(j) = shifted.col(j).array() * (j + 2.0) + 5.0 * j;
  ad::Tape<double> t;
  // eps = 0 makes the invariance exact
  const auto a = ad::layer_norm(t, t.constant(x), 0.0);
  const auto b = ad::layer_norm(t, t.constant(shifted), 0.0);
  CHECK((t.value(a) - t.value(b)).cwiseAbs().maxCoeff() < 1e-12);
  CHECK(t.value(a).colwise().sum().cwiseAbs().maxCoeff() < 1e-12);
}
