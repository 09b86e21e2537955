#pragma once
// Shared checks for op tests: a central-difference gradient check in double of a random
// projection of the op's output, and a float run of the same graph compared with double.
#include <catch2/catch.hpp>

#include <span>
#include <vector>

#include <wmloco/autodiff.hpp>
#include <wmloco/core/rng.hpp>

#include "support/random.hpp"

namespace wmloco::test {

namespace ad = wmloco::autodiff;

/// The scalar of a tape, for generic build lambdas: `using S = scalar_of<decltype(t)>;`.
template <class T>
using scalar_of = typename std::remove_cvref_t<T>::value_type;

/// A matrix of normal draws from a fixed seed.
inline MatX<double> randn(Index rows, Index cols, std::uint64_t seed, double scale = 1,
                          double shift = 0) {
  core::Rng rng(seed);
  return (normal_matrix(rows, cols, rng, scale).array() + shift).matrix();
}

/// Uniform draws in [lo, hi).
inline MatX<double> randu(Index rows, Index cols, std::uint64_t seed, double lo, double hi) {
  core::Rng rng(seed);
  MatX<double> m(rows, cols);
  rng.fill_uniform(m, lo, hi);
  return m;
}

// loss = Σ R ⊙ op(x) for a fixed random R of op's shape, so every output element is weighted
template <class S, class Build>
ad::Var projected_loss(ad::Tape<S>& t, std::span<const ad::Var> leaves, Build& build) {
  const ad::Var y = build(t, leaves);
  const MatX<S> r = randn(t.rows(y), t.cols(y), 977).template cast<S>();
  return ad::sum(t, ad::mul(t, y, t.constant(r)));
}

/// Checks `build(tape, leaves) -> Var` (any output shape, generic in the scalar):
/// 1. tape gradients of Σ R ⊙ y against central differences in double;
/// 2. float values and gradients against double within `float_tol` (relative to max(1, |x|)).
template <class Build>
void check_op(std::vector<MatX<double>> inputs, Build build, double float_tol = 1e-4,
              double abs_tol = 1e-6, double rel_tol = 1e-5) {
  auto loss = [&](auto& t, std::span<const ad::Var> leaves) {
    return projected_loss(t, leaves, build);
  };
  const ad::GradCheck gc = ad::check_gradients(inputs, loss, 1e-6, abs_tol, rel_tol);
  INFO("worst input " << gc.worst_input << " index " << gc.worst_index << ": analytic "
                      << gc.worst_analytic << " numeric " << gc.worst_numeric);
  CHECK(gc.ok);

  ad::Tape<double> td;
  ad::Tape<float> tf;
  std::vector<ad::Var> ld, lf;
  for (const auto& x : inputs) {
    ld.push_back(td.input(x));
    lf.push_back(tf.input(x.cast<float>()));
  }
  const ad::Var yd = build(td, std::span<const ad::Var>(ld));
  const ad::Var yf = build(tf, std::span<const ad::Var>(lf));
  REQUIRE(tf.rows(yf) == td.rows(yd));
  REQUIRE(tf.cols(yf) == td.cols(yd));
  const MatX<double> vd = td.value(yd);
  const MatX<double> vf = tf.value(yf).cast<double>();
  const double scale = std::max(1.0, vd.cwiseAbs().maxCoeff());
  CHECK((vf - vd).cwiseAbs().maxCoeff() <= float_tol * scale);
  if (!td.requires_grad(yd)) return;
  const MatX<double> r = randn(td.rows(yd), td.cols(yd), 977);
  td.backward(yd, r);
  tf.backward(yf, r.cast<float>());
  for (std::size_t k = 0; k < inputs.size(); ++k) {
    if (!td.requires_grad(ld[k])) continue;
    const MatX<double> gd = td.grad(ld[k]);
    const MatX<double> gf = tf.grad(lf[k]).cast<double>();
    const double gscale = std::max(1.0, gd.cwiseAbs().maxCoeff());
    INFO("float gradient of input " << k);
    CHECK((gf - gd).cwiseAbs().maxCoeff() <= float_tol * gscale);
  }
}

}  // namespace wmloco::test
