#pragma once
/// \file Reductions: sum and mean of all elements, per feature over the batch (`sum_rows`,
/// `mean_rows` → [rows × 1]), per sample over the features (`sum_cols`, `mean_cols` →
/// [1 × cols]), and a stable per-sample `logsumexp`.

#include <cmath>

#include <wmloco/autodiff/tape.hpp>

namespace wmloco::autodiff {

/// Σ x over all elements → [1 × 1].
template <Scalar S>
Var sum(Tape<S>& t, Var x);

/// Mean of x over all elements → [1 × 1].
template <Scalar S>
Var mean(Tape<S>& t, Var x);

/// Each row summed over the columns (over the batch): y_i = Σ_j x_ij.
/// \param x [rows × cols] \return [rows × 1]
template <Scalar S>
Var sum_rows(Tape<S>& t, Var x);

/// Each column summed over the rows (over the features): y_j = Σ_i x_ij.
/// \param x [rows × cols] \return [1 × cols]
template <Scalar S>
Var sum_cols(Tape<S>& t, Var x);

/// sum_rows(x) / cols. \return [rows × 1]
template <Scalar S>
Var mean_rows(Tape<S>& t, Var x);

/// sum_cols(x) / rows. \return [1 × cols]
template <Scalar S>
Var mean_cols(Tape<S>& t, Var x);

/// log Σ_i exp(x_ij) per column, computed as m + log Σ exp(x − m) with m the column maximum.
/// Gradient: softmax of the column. \param x [rows × cols] \return [1 × cols]
template <Scalar S>
Var logsumexp(Tape<S>& t, Var x);

// --- implementation ---

namespace detail {

// attr[0] scales the gradient (1 for sums, 1/n for means)
template <Scalar S>
void sum_backward(Tape<S>& t, std::int32_t self) {
  auto& n = t.node(self);
  const Var x{n.in[0]};
  if (t.requires_grad(x)) t.grad(x).array() += n.grad[0] * n.attr[0];
}

template <Scalar S>
void sum_rows_backward(Tape<S>& t, std::int32_t self) {
  auto& n = t.node(self);
  const Var x{n.in[0]};
  if (!t.requires_grad(x)) return;
  const Eigen::Map<VecX<S>> g(n.grad, n.rows);
  t.grad(x).colwise() += n.attr[0] * g;
}

template <Scalar S>
void sum_cols_backward(Tape<S>& t, std::int32_t self) {
  auto& n = t.node(self);
  const Var x{n.in[0]};
  if (!t.requires_grad(x)) return;
  const Eigen::Map<RowVecX<S>> g(n.grad, n.cols);
  t.grad(x).rowwise() += n.attr[0] * g;
}

template <Scalar S>
void logsumexp_backward(Tape<S>& t, std::int32_t self) {
  auto& n = t.node(self);
  const Var x{n.in[0]};
  if (!t.requires_grad(x)) return;
  const Eigen::Map<RowVecX<S>> g(n.grad, n.cols), y(n.value, n.cols);
  auto dx = t.grad(x);
  const auto xv = t.value(x);
  for (Index j = 0; j < n.cols; ++j)
    dx.col(j).array() += g(j) * (xv.col(j).array() - y(j)).exp();
}

template <Scalar S>
Var reduce_rows(Tape<S>& t, Var x, S scale) {
  const Var y = t.push(&sum_rows_backward<S>, t.rows(x), 1, {x});
  t.node(y).attr[0] = scale;
  t.value(y).col(0) = scale * t.value(x).rowwise().sum();
  return y;
}

template <Scalar S>
Var reduce_cols(Tape<S>& t, Var x, S scale) {
  const Var y = t.push(&sum_cols_backward<S>, 1, t.cols(x), {x});
  t.node(y).attr[0] = scale;
  t.value(y).row(0) = scale * t.value(x).colwise().sum();
  return y;
}

}  // namespace detail

template <Scalar S>
Var sum(Tape<S>& t, Var x) {
  const Var y = t.push(&detail::sum_backward<S>, 1, 1, {x});
  t.node(y).attr[0] = S(1);
  t.node(y).value[0] = t.value(x).sum();
  return y;
}

template <Scalar S>
Var mean(Tape<S>& t, Var x) {
  const Var y = t.push(&detail::sum_backward<S>, 1, 1, {x});
  const S scale = S(1) / static_cast<S>(t.rows(x) * t.cols(x));
  t.node(y).attr[0] = scale;
  t.node(y).value[0] = t.value(x).sum() * scale;
  return y;
}

template <Scalar S>
Var sum_rows(Tape<S>& t, Var x) {
  return detail::reduce_rows(t, x, S(1));
}

template <Scalar S>
Var sum_cols(Tape<S>& t, Var x) {
  return detail::reduce_cols(t, x, S(1));
}

template <Scalar S>
Var mean_rows(Tape<S>& t, Var x) {
  WMLOCO_CHECK(t.cols(x) > 0, "mean_rows: a node with no columns");
  return detail::reduce_rows(t, x, S(1) / static_cast<S>(t.cols(x)));
}

template <Scalar S>
Var mean_cols(Tape<S>& t, Var x) {
  WMLOCO_CHECK(t.rows(x) > 0, "mean_cols: a node with no rows");
  return detail::reduce_cols(t, x, S(1) / static_cast<S>(t.rows(x)));
}

template <Scalar S>
Var logsumexp(Tape<S>& t, Var x) {
  WMLOCO_CHECK(t.rows(x) > 0, "logsumexp: a node with no rows");
  const Var y = t.push(&detail::logsumexp_backward<S>, 1, t.cols(x), {x});
  const auto xv = t.value(x);
  auto out = t.value(y);
  for (Index j = 0; j < xv.cols(); ++j) {
    const S m = xv.col(j).maxCoeff();
    out(0, j) = m + std::log((xv.col(j).array() - m).exp().sum());
  }
  return y;
}

}  // namespace wmloco::autodiff
