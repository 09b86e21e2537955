#pragma once
/// \file Reductions to a scalar: sum and mean of all elements.

#include <wmloco/autodiff/tape.hpp>

namespace wmloco::autodiff {

namespace detail {
template <Scalar S>
void sum_backward(Tape<S>& t, std::int32_t self) {
  auto& n = t.node(self);
  const Var x{n.in[0]};
  if (t.requires_grad(x)) t.grad(x).array() += n.grad[0] * n.attr[0];
}
}  // namespace detail

/// Σ x over all elements → [1 × 1].
template <Scalar S>
Var sum(Tape<S>& t, Var x) {
  const Var y = t.push(&detail::sum_backward<S>, 1, 1, {x});
  t.node(y).attr[0] = S(1);
  t.node(y).value[0] = t.value(x).sum();
  return y;
}

/// Mean of x over all elements → [1 × 1].
template <Scalar S>
Var mean(Tape<S>& t, Var x) {
  const Var y = t.push(&detail::sum_backward<S>, 1, 1, {x});
  const S scale = S(1) / static_cast<S>(t.rows(x) * t.cols(x));
  t.node(y).attr[0] = scale;
  t.node(y).value[0] = t.value(x).sum() * scale;
  return y;
}

}  // namespace wmloco::autodiff
