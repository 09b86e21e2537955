#pragma once
/// \file Softmax and log-softmax over the features of each column (each sample), computed
/// stably by subtracting the column maximum.

#include <cmath>

#include <wmloco/autodiff/tape.hpp>

namespace wmloco::autodiff {

/// y_ij = exp(x_ij) / Σ_k exp(x_kj) per column. Gradient: dx = y ⊙ (g − Σ_k g_k y_k).
/// \param x [rows × cols] \return [rows × cols], each column summing to 1
template <Scalar S>
Var softmax(Tape<S>& t, Var x);

/// y_ij = x_ij − log Σ_k exp(x_kj) per column. Gradient: dx = g − softmax(x) · Σ_k g_k.
/// \param x [rows × cols] \return [rows × cols]
template <Scalar S>
Var log_softmax(Tape<S>& t, Var x);

// --- implementation ---

namespace detail {

template <Scalar S>
void softmax_backward(Tape<S>& t, std::int32_t self) {
  auto& n = t.node(self);
  const Var x{n.in[0]};
  if (!t.requires_grad(x)) return;
  const MatMap<S> g(n.grad, n.rows, n.cols), y(n.value, n.rows, n.cols);
  auto dx = t.grad(x);
  for (Index j = 0; j < n.cols; ++j) {
    const S gy = g.col(j).dot(y.col(j));
    dx.col(j).array() += y.col(j).array() * (g.col(j).array() - gy);
  }
}

template <Scalar S>
void log_softmax_backward(Tape<S>& t, std::int32_t self) {
  auto& n = t.node(self);
  const Var x{n.in[0]};
  if (!t.requires_grad(x)) return;
  const MatMap<S> g(n.grad, n.rows, n.cols), y(n.value, n.rows, n.cols);
  auto dx = t.grad(x);
  for (Index j = 0; j < n.cols; ++j) {
    const S gs = g.col(j).sum();
    dx.col(j).array() += g.col(j).array() - y.col(j).array().exp() * gs;
  }
}

}  // namespace detail

template <Scalar S>
Var softmax(Tape<S>& t, Var x) {
  WMLOCO_CHECK(t.rows(x) > 0, "softmax: a node with no rows");
  const Var y = t.push(&detail::softmax_backward<S>, t.rows(x), t.cols(x), {x});
  const auto xv = t.value(x);
  auto out = t.value(y);
  for (Index j = 0; j < xv.cols(); ++j) {
    out.col(j).array() = (xv.col(j).array() - xv.col(j).maxCoeff()).exp();
    out.col(j) /= out.col(j).sum();
  }
  return y;
}

template <Scalar S>
Var log_softmax(Tape<S>& t, Var x) {
  WMLOCO_CHECK(t.rows(x) > 0, "log_softmax: a node with no rows");
  const Var y = t.push(&detail::log_softmax_backward<S>, t.rows(x), t.cols(x), {x});
  const auto xv = t.value(x);
  auto out = t.value(y);
  for (Index j = 0; j < xv.cols(); ++j) {
    const S m = xv.col(j).maxCoeff();
    const S lse = m + std::log((xv.col(j).array() - m).exp().sum());
    out.col(j).array() = xv.col(j).array() - lse;
  }
  return y;
}

}  // namespace wmloco::autodiff
