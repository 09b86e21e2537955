#pragma once
/// \file Layer normalisation on the tape, PyTorch semantics (`torch.nn.functional.layer_norm`).
///
/// Each column (one sample) of x [features × batch] is normalised over its features with the
/// biased variance: x̂ = (x − μ) / √(σ² + eps), then optionally y = γ ⊙ x̂ + β with γ, β of shape
/// [features × 1]. The op saves μ and 1/√(σ² + eps) per column for the backward sweep.

#include <cmath>

#include <wmloco/autodiff/tape.hpp>

namespace wmloco::autodiff {

/// Writes the per-column mean and reciprocal standard deviation of x into `mean` and `rstd`
/// (each [batch]) and x̂ into `xhat` [features × batch]; shared by the tape op and inference.
/// \param eps added to the biased variance before the square root
template <Scalar S, class X, class Out>
void layer_norm_columns(const X& x, S eps, Out&& xhat, S* mean, S* rstd) {
  const Index f = x.rows();
  const S inv_f = S(1) / static_cast<S>(f);
  for (Index j = 0; j < x.cols(); ++j) {
    const auto col = x.col(j).array();
    const S mu = col.sum() * inv_f;
    const S var = (col - mu).square().sum() * inv_f;
    const S r = S(1) / std::sqrt(var + eps);
    xhat.col(j).array() = (col - mu) * r;
    mean[j] = mu;
    rstd[j] = r;
  }
}

namespace detail {

template <Scalar S>
void layer_norm_backward(Tape<S>& t, std::int32_t self) {
  auto& n = t.node(self);
  const Var x{n.in[0]}, gamma{n.in[1]}, beta{n.in[2]};
  const Index f = n.rows, batch = n.cols;
  const S* mean = n.aux;
  const S* rstd = n.aux + batch;
  const ConstMatMap<S> g(n.grad, f, batch);
  const auto xv = t.value(x);
  const bool affine = gamma.valid();
  const S inv_f = S(1) / static_cast<S>(f);
  for (Index j = 0; j < batch; ++j) {
    const auto xhat = (xv.col(j).array() - mean[j]) * rstd[j];
    if (affine && t.requires_grad(gamma)) t.grad(gamma).col(0).array() += g.col(j).array() * xhat;
    if (affine && t.requires_grad(beta)) t.grad(beta).col(0) += g.col(j);
    if (!t.requires_grad(x)) continue;
    // dx = rstd · (d − mean(d) − x̂ · mean(d ⊙ x̂)) with d = ∂L/∂x̂
    if (affine) {
      const auto d = g.col(j).array() * t.value(gamma).col(0).array();
      const S m1 = d.sum() * inv_f;
      const S m2 = (d * xhat).sum() * inv_f;
      t.grad(x).col(j).array() += rstd[j] * (d - m1 - xhat * m2);
    } else {
      const auto d = g.col(j).array();
      const S m1 = d.sum() * inv_f;
      const S m2 = (d * xhat).sum() * inv_f;
      t.grad(x).col(j).array() += rstd[j] * (d - m1 - xhat * m2);
    }
  }
}

template <Scalar S>
Var layer_norm_impl(Tape<S>& t, Var x, Var gamma, Var beta, S eps) {
  const Index f = t.rows(x), batch = t.cols(x);
  WMLOCO_CHECK(f > 0, "layer_norm: x has no features");
  const Var y = gamma.valid() ? t.push(&layer_norm_backward<S>, f, batch, {x, gamma, beta})
                              : t.push(&layer_norm_backward<S>, f, batch, {x});
  auto& n = t.node(y);
  n.aux = t.alloc(2 * batch);
  n.aux_size = 2 * batch;
  auto out = t.value(y);
  layer_norm_columns<S>(t.value(x), eps, out, n.aux, n.aux + batch);
  if (gamma.valid()) {
    out.array().colwise() *= t.value(gamma).col(0).array();
    out.colwise() += t.value(beta).col(0);
  }
  return y;
}

}  // namespace detail

/// y = γ ⊙ (x − μ) / √(σ² + eps) + β per column (PyTorch `layer_norm` over the feature axis).
/// \param x [features × batch] \param gamma [features × 1] \param beta [features × 1]
/// \param eps added to the biased variance (PyTorch default 1e-5; DreamerV3/WMP use 1e-3)
/// \return [features × batch]
template <Scalar S>
Var layer_norm(Tape<S>& t, Var x, Var gamma, Var beta, S eps = S(1e-5)) {
  WMLOCO_CHECK(gamma.valid() && beta.valid(), "layer_norm: gamma and beta must both be given");
  WMLOCO_CHECK_SIZE(t.rows(gamma), t.rows(x), "layer_norm: gamma rows");
  WMLOCO_CHECK_SIZE(t.cols(gamma), Index(1), "layer_norm: gamma cols");
  WMLOCO_CHECK_SIZE(t.rows(beta), t.rows(x), "layer_norm: beta rows");
  WMLOCO_CHECK_SIZE(t.cols(beta), Index(1), "layer_norm: beta cols");
  return detail::layer_norm_impl(t, x, gamma, beta, eps);
}

/// y = (x − μ) / √(σ² + eps) per column: layer_norm without the affine part
/// (PyTorch `elementwise_affine=False`). \param x [features × batch] \return same shape
template <Scalar S>
Var layer_norm(Tape<S>& t, Var x, S eps = S(1e-5)) {
  return detail::layer_norm_impl(t, x, Var{}, Var{}, eps);
}

}  // namespace wmloco::autodiff
