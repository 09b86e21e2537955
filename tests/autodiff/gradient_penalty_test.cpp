// The AMP / WGAN-GP gradient penalty mean_batch ‖∂D/∂x‖² of a ReLU MLP discriminator, built on
// the tape from ordinary ops so that it is itself differentiable in the weights:
//   D(x) = w3·relu(W2·relu(W1·x + b1) + b2) + b3
//   ∂D/∂x = W1ᵀ (m1 ⊙ W2ᵀ (m2 ⊙ w3ᵀ)),   m_k = 1[pre-activation_k > 0] (constant masks)
#include <catch2/catch.hpp>

#include "autodiff/op_check.hpp"

using namespace wmloco;
using wmloco::test::randn;
namespace ad = wmloco::autodiff;

namespace {

constexpr Index in_dim = 4, h1_dim = 6, h2_dim = 5, batch = 3;

// inputs: w1 [h1 × in], b1 [h1 × 1], w2 [h2 × h1], b2 [h2 × 1], w3 [1 × h2], b3 [1 × 1]
std::vector<MatX<double>> discriminator_weights() {
  return {randn(h1_dim, in_dim, 1, 0.7), randn(h1_dim, 1, 2, 0.3), randn(h2_dim, h1_dim, 3, 0.6),
          randn(h2_dim, 1, 4, 0.3),      randn(1, h2_dim, 5),      randn(1, 1, 6)};
}

struct Discriminator {
  ad::Var d;     ///< D(x) [1 × batch]
  ad::Var d_dx;  ///< ∂D/∂x [in × batch], built from masks and transposed products
};

template <class S>
Discriminator discriminator(ad::Tape<S>& t, std::span<const ad::Var> w, ad::Var x) {
  const auto pre1 = ad::linear(t, w[0], x, w[1]);
  const auto pre2 = ad::linear(t, w[2], ad::relu(t, pre1), w[3]);
  const auto d = ad::linear(t, w[4], ad::relu(t, pre2), w[5]);
  // w3ᵀ as a column, broadcast over the batch by mul
  const auto w3_col = ad::matmul_tn(t, w[4], t.constant(MatX<S>::Ones(1, 1)));
  const auto g2 = ad::mul(t, ad::step_mask(t, pre2), w3_col);
  const auto g1 = ad::mul(t, ad::step_mask(t, pre1), ad::matmul_tn(t, w[2], g2));
  return {d, ad::matmul_tn(t, w[0], g1)};
}

template <class S>
ad::Var penalty(ad::Tape<S>& t, std::span<const ad::Var> w, ad::Var x) {
  const auto d_dx = discriminator(t, w, x).d_dx;
  return ad::mean(t, ad::sum_cols(t, ad::square(t, d_dx)));
}

}  // namespace

TEST_CASE("the tape-built ∂D/∂x of a ReLU MLP matches central differences of D",
          "[autodiff][gradient_penalty]") {
  auto weights = discriminator_weights();
  MatX<double> x = randn(in_dim, batch, 7);
  auto evaluate = [&](ad::Tape<double>& t, MatX<double>& d, MatX<double>* d_dx) {
    std::vector<ad::Var> w;
    for (auto& m : weights) w.push_back(t.constant(m));
    const auto out = discriminator(t, w, t.constant(x));
    d = t.value(out.d);
    if (d_dx != nullptr) *d_dx = t.value(out.d_dx);
  };
  ad::Tape<double> t;
  MatX<double> d, d_dx, up, down;
  evaluate(t, d, &d_dx);
  const double eps = 1e-6;
  for (Index j = 0; j < batch; ++j)
    for (Index i = 0; i < in_dim; ++i) {
      const double keep = x(i, j);
      x(i, j) = keep + eps;
      t.clear();
      evaluate(t, up, nullptr);
      x(i, j) = keep - eps;
      t.clear();
      evaluate(t, down, nullptr);
      x(i, j) = keep;
      CHECK(d_dx(i, j) == Approx((up(0, j) - down(0, j)) / (2 * eps)).margin(1e-7));
    }
  // also agrees with the tape's own reverse sweep of D in x
  t.clear();
  std::vector<ad::Var> w;
  for (auto& m : weights) w.push_back(t.constant(m));
  const auto xv = t.input(x);
  t.backward(ad::sum(t, discriminator(t, w, xv).d));
  CHECK(MatX<double>(t.grad(xv)).isApprox(d_dx, 1e-12));
}

TEST_CASE("the gradient penalty's weight gradients match central differences",
          "[autodiff][gradient_penalty]") {
  auto weights = discriminator_weights();
  const MatX<double> x = randn(in_dim, batch, 7);
  const ad::GradCheck gc = ad::check_gradients(
      weights, [&](ad::Tape<double>& t, std::span<const ad::Var> w) {
        return penalty(t, w, t.constant(x));
      });
  INFO("worst " << gc.worst_input << "/" << gc.worst_index << ": " << gc.worst_analytic
                << " vs " << gc.worst_numeric);
  CHECK(gc.ok);
  // the penalty must actually depend on W1, W2 and w3 (else the check would be vacuous)
  ad::Tape<double> t;
  std::vector<ad::Var> w;
  for (auto& m : weights) w.push_back(t.input(m));
  t.backward(penalty(t, w, t.constant(x)));
  for (int k : {0, 2, 4}) CHECK(t.grad(w[static_cast<std::size_t>(k)]).norm() > 1e-3);
}

TEST_CASE("the penalty in float agrees with double", "[autodiff][gradient_penalty]") {
  const auto weights = discriminator_weights();
  const MatX<double> x = randn(in_dim, batch, 7);
  ad::Tape<double> td;
  ad::Tape<float> tf;
  std::vector<ad::Var> wd, wf;
  for (const auto& m : weights) {
    wd.push_back(td.input(m));
    wf.push_back(tf.input(m.cast<float>()));
  }
  const auto pd = penalty(td, wd, td.constant(x));
  const auto pf = penalty(tf, wf, tf.constant(MatX<float>(x.cast<float>())));
  CHECK(tf.scalar(pf) == Approx(td.scalar(pd)).epsilon(1e-4));
  td.backward(pd);
  tf.backward(pf);
  for (std::size_t k = 0; k < weights.size(); ++k)
    CHECK((MatX<double>(tf.grad(wf[k]).cast<double>()) - MatX<double>(td.grad(wd[k])))
              .cwiseAbs()
              .maxCoeff() <= 1e-4 * std::max(1.0, MatX<double>(td.grad(wd[k])).norm()));
}
