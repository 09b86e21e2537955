#pragma once
/// \file Matrix products on the tape: matmul, the transposed products Aᵀ·B and A·Bᵀ (without
/// materialising a transpose), and the fused linear layer `W·X + b`.

#include <wmloco/autodiff/tape.hpp>
#include <wmloco/core/products.hpp>

namespace wmloco::autodiff {

namespace detail {

template <Scalar S>
void matmul_backward(Tape<S>& t, std::int32_t self) {
  auto& n = t.node(self);
  const Var a{n.in[0]}, b{n.in[1]};
  const MatMap<S> g(n.grad, n.rows, n.cols);
  if (t.requires_grad(a)) core::gemm_add(t.grad(a), g, t.value(b).transpose());
  if (t.requires_grad(b)) core::gemm_add(t.grad(b), t.value(a).transpose(), g);
}

// y = Aᵀ·B: dA = B·gᵀ, dB = A·g
template <Scalar S>
void matmul_tn_backward(Tape<S>& t, std::int32_t self) {
  auto& n = t.node(self);
  const Var a{n.in[0]}, b{n.in[1]};
  const MatMap<S> g(n.grad, n.rows, n.cols);
  if (t.requires_grad(a)) core::gemm_add(t.grad(a), t.value(b), g.transpose());
  if (t.requires_grad(b)) core::gemm_add(t.grad(b), t.value(a), g);
}

// y = A·Bᵀ: dA = g·B, dB = gᵀ·A
template <Scalar S>
void matmul_nt_backward(Tape<S>& t, std::int32_t self) {
  auto& n = t.node(self);
  const Var a{n.in[0]}, b{n.in[1]};
  const MatMap<S> g(n.grad, n.rows, n.cols);
  if (t.requires_grad(a)) core::gemm_add(t.grad(a), g, t.value(b));
  if (t.requires_grad(b)) core::gemm_add(t.grad(b), g.transpose(), t.value(a));
}

template <Scalar S>
void linear_backward(Tape<S>& t, std::int32_t self) {
  auto& n = t.node(self);
  const Var w{n.in[0]}, x{n.in[1]}, b{n.in[2]};
  const MatMap<S> g(n.grad, n.rows, n.cols);
  if (t.requires_grad(w)) core::gemm_add(t.grad(w), g, t.value(x).transpose());
  if (t.requires_grad(x)) core::gemm_add(t.grad(x), t.value(w).transpose(), g);
  if (b.valid() && t.requires_grad(b)) t.grad(b) += g.rowwise().sum();
}

}  // namespace detail

/// Y = A·B.  \param a [m × k] \param b [k × n] \return [m × n]
template <Scalar S>
Var matmul(Tape<S>& t, Var a, Var b) {
  WMLOCO_CHECK_SIZE(t.rows(b), t.cols(a), "matmul: rows of B vs cols of A");
  const Var y = t.push(&detail::matmul_backward<S>, t.rows(a), t.cols(b), {a, b});
  core::gemm(t.value(y), t.value(a), t.value(b));
  return y;
}

/// Y = Aᵀ·B.  \param a [k × m] \param b [k × n] \return [m × n]
template <Scalar S>
Var matmul_tn(Tape<S>& t, Var a, Var b) {
  WMLOCO_CHECK_SIZE(t.rows(b), t.rows(a), "matmul_tn: rows of B vs rows of A");
  const Var y = t.push(&detail::matmul_tn_backward<S>, t.cols(a), t.cols(b), {a, b});
  core::gemm(t.value(y), t.value(a).transpose(), t.value(b));
  return y;
}

/// Y = A·Bᵀ.  \param a [m × k] \param b [n × k] \return [m × n]
template <Scalar S>
Var matmul_nt(Tape<S>& t, Var a, Var b) {
  WMLOCO_CHECK_SIZE(t.cols(b), t.cols(a), "matmul_nt: cols of B vs cols of A");
  const Var y = t.push(&detail::matmul_nt_backward<S>, t.rows(a), t.rows(b), {a, b});
  core::gemm(t.value(y), t.value(a), t.value(b).transpose());
  return y;
}

/// Y = W·X + b (b broadcast over columns), the fused dense layer.
/// \param w [out × in] \param x [in × batch] \param b [out × 1], or an invalid Var for no bias
template <Scalar S>
Var linear(Tape<S>& t, Var w, Var x, Var b = Var{}) {
  WMLOCO_CHECK_SIZE(t.rows(x), t.cols(w), "linear: input features vs weight cols");
  if (b.valid()) {
    WMLOCO_CHECK_SIZE(t.rows(b), t.rows(w), "linear: bias rows");
    WMLOCO_CHECK_SIZE(t.cols(b), Index(1), "linear: bias cols");
  }
  const Var y = b.valid() ? t.push(&detail::linear_backward<S>, t.rows(w), t.cols(x), {w, x, b})
                          : t.push(&detail::linear_backward<S>, t.rows(w), t.cols(x), {w, x});
  auto out = t.value(y);
  core::gemm(out, t.value(w), t.value(x));
  if (b.valid()) out.colwise() += t.value(b).col(0);
  return y;
}

}  // namespace wmloco::autodiff
