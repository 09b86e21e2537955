#pragma once
/// \file Elementwise ops: binary arithmetic with broadcasting of the right operand, elementwise
/// minimum / maximum / select, scaling, powers and the activations, plus `step_mask`, the
/// constant 0/1 derivative mask of ReLU. Gradient conventions follow PyTorch: relu'(0) = 0,
/// abs'(0) = 0, clamp passes the gradient on the closed interval [lo, hi], and minimum / maximum
/// split the gradient equally between tied operands.

#include <cmath>

#include <wmloco/autodiff/tape.hpp>

namespace wmloco::autodiff {

/// How the right operand of a binary op is broadcast against the left [rows × cols] one.
enum class Broadcast : Index { none = 0, column = 1, row = 2, scalar = 3 };

/// a + b; b may be a column [rows × 1], a row [1 × cols] or a scalar [1 × 1], broadcast over a.
template <Scalar S>
Var add(Tape<S>& t, Var a, Var b);
/// a − b with b broadcast as in add().
template <Scalar S>
Var sub(Tape<S>& t, Var a, Var b);
/// a ⊙ b with b broadcast as in add().
template <Scalar S>
Var mul(Tape<S>& t, Var a, Var b);
/// a ⊘ b with b broadcast as in add().
template <Scalar S>
Var div(Tape<S>& t, Var a, Var b);

/// Elementwise min(a, b), same shapes; a tie sends half the gradient to each operand.
template <Scalar S>
Var minimum(Tape<S>& t, Var a, Var b);
/// Elementwise max(a, b), same shapes; a tie sends half the gradient to each operand.
template <Scalar S>
Var maximum(Tape<S>& t, Var a, Var b);
/// mask ≠ 0 ? a : b elementwise, same shapes. The mask gets no gradient (make it with
/// `step_mask` or `Tape::constant`); a gets g where the mask is set, b where it is not.
template <Scalar S>
Var where(Tape<S>& t, Var mask, Var a, Var b);
/// The constant 1[x > 0] (ReLU's derivative, 0 at 0), with no gradient. Used to build input
/// gradients of ReLU networks on the tape, e.g. for a gradient penalty.
template <Scalar S>
Var step_mask(Tape<S>& t, Var x);

/// c·x + d for constants c, d.
template <Scalar S>
Var affine(Tape<S>& t, Var x, S c, S d = 0);
/// c·x.
template <Scalar S>
Var scale(Tape<S>& t, Var x, S c);
/// −x.
template <Scalar S>
Var neg(Tape<S>& t, Var x);
/// x clamped to [lo, hi]; the gradient passes where lo ≤ x ≤ hi (bounds included).
template <Scalar S>
Var clamp(Tape<S>& t, Var x, S lo, S hi);
/// |x|, with gradient sign(x) (0 at 0).
template <Scalar S>
Var abs(Tape<S>& t, Var x);
/// x^p for a constant p; gradient p·x^(p−1) (0 for p = 0).
template <Scalar S>
Var pow(Tape<S>& t, Var x, S p);
/// 1 / x.
template <Scalar S>
Var reciprocal(Tape<S>& t, Var x);

/// max(x, 0), gradient 1[x > 0].
template <Scalar S>
Var relu(Tape<S>& t, Var x);
/// ELU with slope alpha for x ≤ 0 (PyTorch default alpha = 1).
template <Scalar S>
Var elu(Tape<S>& t, Var x, S alpha = 1);
/// x·σ(x).
template <Scalar S>
Var silu(Tape<S>& t, Var x);
/// tanh(x), gradient 1 − y².
template <Scalar S>
Var tanh(Tape<S>& t, Var x);
/// σ(x) = 1 / (1 + e^−x).
template <Scalar S>
Var sigmoid(Tape<S>& t, Var x);
/// log(1 + e^x); x above 20 passes through (PyTorch's threshold).
template <Scalar S>
Var softplus(Tape<S>& t, Var x);
/// e^x.
template <Scalar S>
Var exp(Tape<S>& t, Var x);
/// Natural log of x (> 0).
template <Scalar S>
Var log(Tape<S>& t, Var x);
/// x².
template <Scalar S>
Var square(Tape<S>& t, Var x);
/// √x (x > 0 for a finite gradient 1 / (2√x)).
template <Scalar S>
Var sqrt(Tape<S>& t, Var x);

// --- implementation ---

namespace detail {

template <Scalar S>
Broadcast broadcast_of(const Tape<S>& t, Var a, Var b, const char* op) {
  const Index r = t.rows(a), c = t.cols(a), br = t.rows(b), bc = t.cols(b);
  if (br == r && bc == c) return Broadcast::none;
  if (br == 1 && bc == 1) return Broadcast::scalar;
  if (br == r && bc == 1) return Broadcast::column;
  if (br == 1 && bc == c) return Broadcast::row;
  WMLOCO_CHECK(false, op, ": cannot broadcast ", br, "x", bc, " against ", r, "x", c);
  return Broadcast::none;
}

/// Calls fn(a_block, b_expr) with b broadcast to a's shape.
template <Scalar S, class A, class Fn>
void with_broadcast(Broadcast kind, A&& a, const ConstMatMap<S>& b, Fn&& fn) {
  switch (kind) {
    case Broadcast::none: fn(a, b.array()); break;
    case Broadcast::column: fn(a, b.col(0).array().replicate(1, a.cols())); break;
    case Broadcast::row: fn(a, b.row(0).array().replicate(a.rows(), 1)); break;
    case Broadcast::scalar: fn(a, b(0, 0)); break;
  }
}

/// Accumulates a full-shape gradient g into the gradient of a broadcast operand.
template <Scalar S, class G>
void reduce_into(Broadcast kind, MatMap<S> dst, const G& g) {
  switch (kind) {
    case Broadcast::none: dst.array() += g; break;
    case Broadcast::column: dst.col(0).array() += g.rowwise().sum(); break;
    case Broadcast::row: dst.row(0).array() += g.colwise().sum(); break;
    case Broadcast::scalar: dst(0, 0) += g.sum(); break;
  }
}

enum class BinaryOp : Index { add, sub, mul, div };

template <Scalar S>
void binary_backward(Tape<S>& t, std::int32_t self) {
  auto& n = t.node(self);
  const Var a{n.in[0]}, b{n.in[1]};
  const auto kind = static_cast<Broadcast>(n.iattr[0]);
  const auto op = static_cast<BinaryOp>(n.iattr[1]);
  const auto g = MatMap<S>(n.grad, n.rows, n.cols).array();
  const ConstMatMap<S> bv(t.node(b).value, t.rows(b), t.cols(b));
  if (t.requires_grad(a)) {
    auto da = t.grad(a).array();
    switch (op) {
      case BinaryOp::add:
      case BinaryOp::sub: da += g; break;
      case BinaryOp::mul:
        with_broadcast<S>(kind, da, bv, [&](auto& d, const auto& bb) { d += g * bb; });
        break;
      case BinaryOp::div:
        with_broadcast<S>(kind, da, bv, [&](auto& d, const auto& bb) { d += g / bb; });
        break;
    }
  }
  if (t.requires_grad(b)) {
    const auto av = t.value(a).array();
    switch (op) {
      case BinaryOp::add: reduce_into<S>(kind, t.grad(b), g); break;
      case BinaryOp::sub: reduce_into<S>(kind, t.grad(b), -g); break;
      case BinaryOp::mul: reduce_into<S>(kind, t.grad(b), g * av); break;
      case BinaryOp::div: {
        // d(a/b)/db = −a/b² = −y/b
        const auto y = MatMap<S>(n.value, n.rows, n.cols).array();
        auto db = t.grad(b);
        switch (kind) {
          case Broadcast::none: db.array() -= g * y / bv.array(); break;
          case Broadcast::column:
            db.col(0).array() -= (g * y / bv.col(0).array().replicate(1, n.cols)).rowwise().sum();
            break;
          case Broadcast::row:
            db.row(0).array() -= (g * y / bv.row(0).array().replicate(n.rows, 1)).colwise().sum();
            break;
          case Broadcast::scalar: db(0, 0) -= (g * y).sum() / bv(0, 0); break;
        }
        break;
      }
    }
  }
}

template <Scalar S>
Var binary(Tape<S>& t, Var a, Var b, BinaryOp op, const char* name) {
  const Broadcast kind = broadcast_of(t, a, b, name);
  const Var y = t.push(&binary_backward<S>, t.rows(a), t.cols(a), {a, b});
  auto& n = t.node(y);
  n.iattr[0] = static_cast<Index>(kind);
  n.iattr[1] = static_cast<Index>(op);
  auto out = t.value(y).array();
  const auto av = t.value(a).array();
  const ConstMatMap<S> bv(t.node(b).value, t.rows(b), t.cols(b));
  with_broadcast<S>(kind, out, bv, [&](auto& o, const auto& bb) {
    switch (op) {
      case BinaryOp::add: o = av + bb; break;
      case BinaryOp::sub: o = av - bb; break;
      case BinaryOp::mul: o = av * bb; break;
      case BinaryOp::div: o = av / bb; break;
    }
  });
  return y;
}

// iattr[0] = 1 for maximum, 0 for minimum; a's share of g: 1 where a wins, ½ on a tie
template <Scalar S>
void extremum_backward(Tape<S>& t, std::int32_t self) {
  auto& n = t.node(self);
  const Var a{n.in[0]}, b{n.in[1]};
  const auto g = MatMap<S>(n.grad, n.rows, n.cols).array();
  const auto av = t.value(a).array(), bv = t.value(b).array();
  const auto tie = S(0.5) * (av == bv).template cast<S>();
  auto send = [&](const auto& share) {
    if (t.requires_grad(a)) t.grad(a).array() += g * share;
    if (t.requires_grad(b)) t.grad(b).array() += g * (1 - share);
  };
  if (n.iattr[0] == 1)
    send((av > bv).template cast<S>() + tie);
  else
    send((av < bv).template cast<S>() + tie);
}

template <Scalar S>
Var extremum(Tape<S>& t, Var a, Var b, bool is_max, const char* name) {
  WMLOCO_CHECK(t.rows(a) == t.rows(b) && t.cols(a) == t.cols(b), name, ": shapes ", t.rows(a),
               "x", t.cols(a), " and ", t.rows(b), "x", t.cols(b), " differ");
  const Var y = t.push(&extremum_backward<S>, t.rows(a), t.cols(a), {a, b});
  t.node(y).iattr[0] = is_max ? 1 : 0;
  if (is_max)
    t.value(y).array() = t.value(a).array().max(t.value(b).array());
  else
    t.value(y).array() = t.value(a).array().min(t.value(b).array());
  return y;
}

template <Scalar S>
void where_backward(Tape<S>& t, std::int32_t self) {
  auto& n = t.node(self);
  const Var mask{n.in[0]}, a{n.in[1]}, b{n.in[2]};
  const auto g = MatMap<S>(n.grad, n.rows, n.cols).array();
  const auto m = t.value(mask).array() != S(0);
  if (t.requires_grad(a)) t.grad(a).array() += m.select(g, S(0));
  if (t.requires_grad(b)) t.grad(b).array() += m.select(S(0), g);
}

/// y = F::forward(x); dx += F::backward(x, y, g). Both are Eigen array expressions, so they
/// vectorise.
template <Scalar S, class F>
void unary_backward(Tape<S>& t, std::int32_t self) {
  auto& n = t.node(self);
  const Var x{n.in[0]};
  if (!t.requires_grad(x)) return;
  const auto g = MatMap<S>(n.grad, n.rows, n.cols).array();
  const auto y = MatMap<S>(n.value, n.rows, n.cols).array();
  t.grad(x).array() += F::backward(t.value(x).array(), y, g, n.attr);
}

template <Scalar S, class F>
Var unary(Tape<S>& t, Var x, std::array<S, 4> attr = {}) {
  const Var y = t.push(&unary_backward<S, F>, t.rows(x), t.cols(x), {x});
  t.node(y).attr = attr;
  t.value(y).array() = F::forward(t.value(x).array(), attr);
  return y;
}

template <class X>
using ScalarOf = typename std::decay_t<X>::Scalar;

struct Relu {
  static auto forward(const auto& x, const auto&) { return x.max(0); }
  static auto backward(const auto& x, const auto&, const auto& g, const auto&) {
    return g * (x > 0).template cast<ScalarOf<decltype(x)>>();
  }
};
struct Elu {  // alpha = attr[0]
  static auto forward(const auto& x, const auto& a) {
    return (x > 0).select(x, a[0] * (x.exp() - 1));
  }
  static auto backward(const auto& x, const auto& y, const auto& g, const auto& a) {
    return (x > 0).select(g, g * (y + a[0]));
  }
};
struct Sigmoid {
  static auto forward(const auto& x, const auto&) { return x.logistic(); }
  static auto backward(const auto&, const auto& y, const auto& g, const auto&) {
    return g * y * (1 - y);
  }
};
struct Silu {
  static auto forward(const auto& x, const auto&) { return x * x.logistic(); }
  static auto backward(const auto& x, const auto&, const auto& g, const auto&) {
    const auto s = x.logistic();
    return g * s * (1 + x * (1 - s));
  }
};
struct Tanh {
  static auto forward(const auto& x, const auto&) { return x.tanh(); }
  static auto backward(const auto&, const auto& y, const auto& g, const auto&) {
    return g * (1 - y.square());
  }
};
struct Softplus {  // PyTorch's: x above the threshold 20 passes through
  static auto forward(const auto& x, const auto&) { return (x > 20).select(x, x.exp().log1p()); }
  static auto backward(const auto& x, const auto&, const auto& g, const auto&) {
    return (x > 20).select(g, g * x.logistic());
  }
};
struct Exp {
  static auto forward(const auto& x, const auto&) { return x.exp(); }
  static auto backward(const auto&, const auto& y, const auto& g, const auto&) { return g * y; }
};
struct Log {
  static auto forward(const auto& x, const auto&) { return x.log(); }
  static auto backward(const auto& x, const auto&, const auto& g, const auto&) { return g / x; }
};
struct Square {
  static auto forward(const auto& x, const auto&) { return x.square(); }
  static auto backward(const auto& x, const auto&, const auto& g, const auto&) {
    return 2 * g * x;
  }
};
struct Sqrt {
  static auto forward(const auto& x, const auto&) { return x.sqrt(); }
  static auto backward(const auto&, const auto& y, const auto& g, const auto&) {
    return g / (2 * y);
  }
};
struct Affine {  // y = attr[0]·x + attr[1]
  static auto forward(const auto& x, const auto& a) { return a[0] * x + a[1]; }
  static auto backward(const auto&, const auto&, const auto& g, const auto& a) {
    return a[0] * g;
  }
};
struct Clamp {  // [attr[0], attr[1]]
  static auto forward(const auto& x, const auto& a) { return x.max(a[0]).min(a[1]); }
  static auto backward(const auto& x, const auto&, const auto& g, const auto& a) {
    return g * ((x >= a[0]) && (x <= a[1])).template cast<ScalarOf<decltype(x)>>();
  }
};
struct Abs {
  static auto forward(const auto& x, const auto&) { return x.abs(); }
  static auto backward(const auto& x, const auto&, const auto& g, const auto&) {
    return g * x.sign();
  }
};
struct Pow {  // exponent attr[0] ≠ 0
  static auto forward(const auto& x, const auto& a) { return x.pow(a[0]); }
  static auto backward(const auto& x, const auto&, const auto& g, const auto& a) {
    return g * a[0] * x.pow(a[0] - 1);
  }
};
struct Reciprocal {
  static auto forward(const auto& x, const auto&) { return x.inverse(); }
  static auto backward(const auto&, const auto& y, const auto& g, const auto&) {
    return -g * y.square();
  }
};

}  // namespace detail

template <Scalar S>
Var add(Tape<S>& t, Var a, Var b) {
  return detail::binary(t, a, b, detail::BinaryOp::add, "add");
}
template <Scalar S>
Var sub(Tape<S>& t, Var a, Var b) {
  return detail::binary(t, a, b, detail::BinaryOp::sub, "sub");
}
template <Scalar S>
Var mul(Tape<S>& t, Var a, Var b) {
  return detail::binary(t, a, b, detail::BinaryOp::mul, "mul");
}
template <Scalar S>
Var div(Tape<S>& t, Var a, Var b) {
  return detail::binary(t, a, b, detail::BinaryOp::div, "div");
}

template <Scalar S>
Var minimum(Tape<S>& t, Var a, Var b) {
  return detail::extremum(t, a, b, false, "minimum");
}
template <Scalar S>
Var maximum(Tape<S>& t, Var a, Var b) {
  return detail::extremum(t, a, b, true, "maximum");
}

template <Scalar S>
Var where(Tape<S>& t, Var mask, Var a, Var b) {
  const Index r = t.rows(a), c = t.cols(a);
  WMLOCO_CHECK(t.rows(mask) == r && t.cols(mask) == c && t.rows(b) == r && t.cols(b) == c,
               "where: mask ", t.rows(mask), "x", t.cols(mask), ", a ", r, "x", c, ", b ",
               t.rows(b), "x", t.cols(b), " must have one shape");
  const Var y = t.push(&detail::where_backward<S>, r, c, {mask, a, b});
  t.value(y).array() =
      (t.value(mask).array() != S(0)).select(t.value(a).array(), t.value(b).array());
  return y;
}

template <Scalar S>
Var step_mask(Tape<S>& t, Var x) {
  const Var y = t.push(nullptr, t.rows(x), t.cols(x), {});
  t.value(y).array() = (t.value(x).array() > S(0)).template cast<S>();
  return y;
}

template <Scalar S>
Var affine(Tape<S>& t, Var x, S c, S d) {
  return detail::unary<S, detail::Affine>(t, x, {c, d, 0, 0});
}
template <Scalar S>
Var scale(Tape<S>& t, Var x, S c) {
  return affine(t, x, c, S(0));
}
template <Scalar S>
Var neg(Tape<S>& t, Var x) {
  return affine(t, x, S(-1), S(0));
}
template <Scalar S>
Var clamp(Tape<S>& t, Var x, S lo, S hi) {
  WMLOCO_CHECK(lo <= hi, "clamp: lo ", lo, " > hi ", hi);
  return detail::unary<S, detail::Clamp>(t, x, {lo, hi, 0, 0});
}
template <Scalar S>
Var abs(Tape<S>& t, Var x) {
  return detail::unary<S, detail::Abs>(t, x);
}
template <Scalar S>
Var pow(Tape<S>& t, Var x, S p) {
  // x^0 = 1 with gradient 0 everywhere, including at x = 0 where p·x^(p−1) is 0·∞
  if (p == S(0)) return affine(t, x, S(0), S(1));
  return detail::unary<S, detail::Pow>(t, x, {p, 0, 0, 0});
}
template <Scalar S>
Var reciprocal(Tape<S>& t, Var x) {
  return detail::unary<S, detail::Reciprocal>(t, x);
}

template <Scalar S>
Var relu(Tape<S>& t, Var x) {
  return detail::unary<S, detail::Relu>(t, x);
}
template <Scalar S>
Var elu(Tape<S>& t, Var x, S alpha) {
  return detail::unary<S, detail::Elu>(t, x, {alpha, 0, 0, 0});
}
template <Scalar S>
Var silu(Tape<S>& t, Var x) {
  return detail::unary<S, detail::Silu>(t, x);
}
template <Scalar S>
Var tanh(Tape<S>& t, Var x) {
  return detail::unary<S, detail::Tanh>(t, x);
}
template <Scalar S>
Var sigmoid(Tape<S>& t, Var x) {
  return detail::unary<S, detail::Sigmoid>(t, x);
}
template <Scalar S>
Var softplus(Tape<S>& t, Var x) {
  return detail::unary<S, detail::Softplus>(t, x);
}
template <Scalar S>
Var exp(Tape<S>& t, Var x) {
  return detail::unary<S, detail::Exp>(t, x);
}
template <Scalar S>
Var log(Tape<S>& t, Var x) {
  return detail::unary<S, detail::Log>(t, x);
}
template <Scalar S>
Var square(Tape<S>& t, Var x) {
  return detail::unary<S, detail::Square>(t, x);
}
template <Scalar S>
Var sqrt(Tape<S>& t, Var x) {
  return detail::unary<S, detail::Sqrt>(t, x);
}

}  // namespace wmloco::autodiff
