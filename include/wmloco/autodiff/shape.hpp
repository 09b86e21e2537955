#pragma once
/// \file Shape ops: slices and concatenations along features (rows) and along the batch or time
/// (columns), reshape, and stop_gradient.
///
/// Column-major storage makes a block of whole columns contiguous, so `slice_cols`, `reshape`
/// and `stop_gradient` are free: they alias their input's storage (see `Tape::alias`). A
/// sequence stored time-major as T column blocks of N samples is sliced per step with
/// `slice_cols(x, t * N, N)`. `concat_rows` / `concat_cols` take any number of parts in one node
/// (their ids live in the node's `in_list`).

#include <initializer_list>
#include <span>

#include <wmloco/autodiff/tape.hpp>

namespace wmloco::autodiff {

/// Rows [begin, begin + count) of x (a copy; gradient added back into those rows).
/// \param x [rows × cols] \return [count × cols]
template <Scalar S>
Var slice_rows(Tape<S>& t, Var x, Index begin, Index count);

/// Columns [begin, begin + count) of x, with no copy (value and gradient share x's storage).
/// \param x [rows × cols] \return [rows × count]
template <Scalar S>
Var slice_cols(Tape<S>& t, Var x, Index begin, Index count);

/// The parts stacked along features, in order: Σ rows × cols. Any number of parts ≥ 1, all
/// with the same number of columns.
template <Scalar S>
Var concat_rows(Tape<S>& t, std::span<const Var> parts);
template <Scalar S>
Var concat_rows(Tape<S>& t, std::initializer_list<Var> parts) {
  return concat_rows(t, std::span<const Var>(parts.begin(), parts.size()));
}

/// The parts side by side along columns, in order: rows × Σ cols (e.g. time steps into a
/// time-major sequence). Any number of parts ≥ 1, all with the same number of rows.
template <Scalar S>
Var concat_cols(Tape<S>& t, std::span<const Var> parts);
template <Scalar S>
Var concat_cols(Tape<S>& t, std::initializer_list<Var> parts) {
  return concat_cols(t, std::span<const Var>(parts.begin(), parts.size()));
}

/// x's column-major storage seen as rows × cols (no copy; rows · cols must equal x's size).
template <Scalar S>
Var reshape(Tape<S>& t, Var x, Index rows, Index cols);

/// x's value with no gradient flowing back (no copy): a constant view of x.
template <Scalar S>
Var stop_gradient(Tape<S>& t, Var x) {
  return t.view(t.node(x).value, t.rows(x), t.cols(x));
}

// --- implementation ---

namespace detail {

template <Scalar S>
void slice_rows_backward(Tape<S>& t, std::int32_t self) {
  auto& n = t.node(self);
  const Var x{n.in[0]};
  if (!t.requires_grad(x)) return;
  t.grad(x).middleRows(n.iattr[0], n.rows) += MatMap<S>(n.grad, n.rows, n.cols);
}

template <Scalar S>
void concat_rows_backward(Tape<S>& t, std::int32_t self) {
  const auto& n = t.node(self);
  const MatMap<S> g(n.grad, n.rows, n.cols);
  Index row = 0;
  for (std::int32_t k = 0; k < n.in_count; ++k) {
    const Var part{n.input(k)};
    const Index r = t.rows(part);
    if (t.requires_grad(part)) t.grad(part) += g.middleRows(row, r);
    row += r;
  }
}

template <Scalar S>
void concat_cols_backward(Tape<S>& t, std::int32_t self) {
  const auto& n = t.node(self);
  const MatMap<S> g(n.grad, n.rows, n.cols);
  Index col = 0;
  for (std::int32_t k = 0; k < n.in_count; ++k) {
    const Var part{n.input(k)};
    const Index c = t.cols(part);
    if (t.requires_grad(part)) t.grad(part) += g.middleCols(col, c);
    col += c;
  }
}

}  // namespace detail

template <Scalar S>
Var slice_rows(Tape<S>& t, Var x, Index begin, Index count) {
  WMLOCO_CHECK(begin >= 0 && count >= 0 && begin + count <= t.rows(x), "slice_rows: rows [",
               begin, ", ", begin + count, ") of a node with ", t.rows(x), " rows");
  const Var y = t.push(&detail::slice_rows_backward<S>, count, t.cols(x), {x});
  t.node(y).iattr[0] = begin;
  t.value(y) = t.value(x).middleRows(begin, count);
  return y;
}

template <Scalar S>
Var slice_cols(Tape<S>& t, Var x, Index begin, Index count) {
  WMLOCO_CHECK(begin >= 0 && count >= 0 && begin + count <= t.cols(x), "slice_cols: cols [",
               begin, ", ", begin + count, ") of a node with ", t.cols(x), " cols");
  return t.alias(x, begin * t.rows(x), t.rows(x), count);
}

template <Scalar S>
Var concat_rows(Tape<S>& t, std::span<const Var> parts) {
  WMLOCO_CHECK(!parts.empty(), "concat_rows: no parts");
  const Index cols = t.cols(parts[0]);
  Index rows = 0;
  for (Var p : parts) {
    WMLOCO_CHECK_SIZE(t.cols(p), cols, "concat_rows: cols of a part");
    rows += t.rows(p);
  }
  const Var y = t.push_n(&detail::concat_rows_backward<S>, rows, cols, parts);
  auto out = t.value(y);
  Index row = 0;
  for (Var p : parts) {
    out.middleRows(row, t.rows(p)) = t.value(p);
    row += t.rows(p);
  }
  return y;
}

template <Scalar S>
Var concat_cols(Tape<S>& t, std::span<const Var> parts) {
  WMLOCO_CHECK(!parts.empty(), "concat_cols: no parts");
  const Index rows = t.rows(parts[0]);
  Index cols = 0;
  for (Var p : parts) {
    WMLOCO_CHECK_SIZE(t.rows(p), rows, "concat_cols: rows of a part");
    cols += t.cols(p);
  }
  const Var y = t.push_n(&detail::concat_cols_backward<S>, rows, cols, parts);
  auto out = t.value(y);
  Index col = 0;
  for (Var p : parts) {
    out.middleCols(col, t.cols(p)) = t.value(p);
    col += t.cols(p);
  }
  return y;
}

template <Scalar S>
Var reshape(Tape<S>& t, Var x, Index rows, Index cols) {
  WMLOCO_CHECK(rows >= 0 && cols >= 0 && rows * cols == t.rows(x) * t.cols(x), "reshape: ",
               t.rows(x), "x", t.cols(x), " into ", rows, "x", cols);
  return t.alias(x, 0, rows, cols);
}

}  // namespace wmloco::autodiff
