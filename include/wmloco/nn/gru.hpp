#pragma once
/// \file The LayerNorm-GRU cell of DreamerV3 / WMP.
///
///   [r̃; c̃; ũ] = LN(W · [x; h])            (one bias-free Linear → 3·deter, then LayerNorm)
///   r = σ(r̃),  c = tanh(r ⊙ c̃),  u = σ(ũ − 1)
///   h' = u ⊙ c + (1 − u) ⊙ h
///
/// W is [3·deter × (input + deter)] (PyTorch `nn.Linear(input + deter, 3·deter, bias=False)`
/// weight); its first `input` columns multiply x and the rest multiply h, so no concatenation
/// is materialised. The gate block is fused into one tape node.

#include <cmath>
#include <string>

#include <wmloco/autodiff/norm.hpp>
#include <wmloco/core/products.hpp>
#include <wmloco/nn/layer_norm.hpp>
#include <wmloco/nn/linear.hpp>

namespace wmloco::nn {

struct GruConfig {
  Index input = 1;     ///< features of x
  Index deter = 512;   ///< size of h (WMP / DreamerV3: 512)
  double ln_eps = 1e-3;  ///< LayerNorm eps on the 3·deter gate pre-activations (WMP: 1e-3)
};

/// Handles: "<name>.w" [3·deter × (input + deter)], "<name>.ln.gamma/beta" [3·deter × 1].
struct Gru {
  GruConfig cfg;
  Param w;
  LayerNorm norm;
};

/// Registers the cell; W gets PyTorch's nn.Linear default (kaiming-uniform, a = √5).
template <Scalar S>
Gru make_gru(ParamArena<S>& arena, const std::string& name, const GruConfig& cfg,
             core::Rng& rng) {
  WMLOCO_REQUIRE(cfg.input > 0, "GruConfig.input must be > 0 for '", name, "', got ", cfg.input);
  WMLOCO_REQUIRE(cfg.deter > 0, "GruConfig.deter must be > 0 for '", name, "', got ", cfg.deter);
  Gru g{cfg, arena.add(name + ".w", 3 * cfg.deter, cfg.input + cfg.deter), {}};
  g.norm = make_layer_norm(arena, name + ".ln", {.features = 3 * cfg.deter, .eps = cfg.ln_eps});
  kaiming_uniform(arena.value(g.w), {cfg.input + cfg.deter, 3 * cfg.deter}, rng);
  return g;
}

/// h' from normalised gate pre-activations (3·deter rows: reset, candidate, update) and h.
/// Shared by the tape op and inference. \param gates [3D × batch] \param h, out [D × batch]
template <Scalar S, class G, class H, class O>
void gru_gates(const G& gates, const H& h, O&& out) {
  const Index d = h.rows();
  const auto r = gates.topRows(d).array().logistic();
  const auto c = (r * gates.middleRows(d, d).array()).tanh();
  const auto u = (gates.bottomRows(d).array() - S(1)).logistic();
  out.array() = u * c + (S(1) - u) * h.array();
}

namespace detail {

// y = W[:, :in]·x + W[:, in:]·h
template <Scalar S>
void split_linear_backward(autodiff::Tape<S>& t, std::int32_t self) {
  auto& n = t.node(self);
  const autodiff::Var w{n.in[0]}, x{n.in[1]}, h{n.in[2]};
  const Index in = t.rows(x), d = t.rows(h);
  const ConstMatMap<S> g(n.grad, n.rows, n.cols);
  if (t.requires_grad(w)) {
    auto dw = t.grad(w);
    if (n.cols == 1) {
      // a rank-1 update: keeps single-sample steps off Eigen's threaded GEMM path
      dw.leftCols(in).noalias() += g.col(0) * t.value(x).col(0).transpose();
      dw.rightCols(d).noalias() += g.col(0) * t.value(h).col(0).transpose();
    } else {
      core::gemm_add(dw.leftCols(in), g, t.value(x).transpose());
      core::gemm_add(dw.rightCols(d), g, t.value(h).transpose());
    }
  }
  if (t.requires_grad(x)) core::gemm_add(t.grad(x), t.value(w).leftCols(in).transpose(), g);
  if (t.requires_grad(h)) core::gemm_add(t.grad(h), t.value(w).rightCols(d).transpose(), g);
}

template <Scalar S>
autodiff::Var split_linear(autodiff::Tape<S>& t, autodiff::Var w, autodiff::Var x,
                           autodiff::Var h) {
  const Index in = t.rows(x), d = t.rows(h);
  WMLOCO_CHECK_SIZE(t.cols(w), in + d, "GRU: weight cols (input + deter)");
  WMLOCO_CHECK_SIZE(t.cols(h), t.cols(x), "GRU: h batch");
  const auto y = t.push(&split_linear_backward<S>, t.rows(w), t.cols(x), {w, x, h});
  auto out = t.value(y);
  core::gemm(out, t.value(w).leftCols(in), t.value(x));
  core::gemm_add(out, t.value(w).rightCols(d), t.value(h));
  return y;
}

template <Scalar S>
void gru_gates_backward(autodiff::Tape<S>& t, std::int32_t self) {
  auto& n = t.node(self);
  const autodiff::Var a{n.in[0]}, h{n.in[1]};
  const Index d = n.rows;
  const auto g = ConstMatMap<S>(n.grad, d, n.cols).array();
  const auto av = t.value(a);
  const auto hv = t.value(h).array();
  const auto ar = av.topRows(d).array(), ac = av.middleRows(d, d).array();
  const auto r = ar.logistic();
  const auto c = (r * ac).tanh();
  const auto u = (av.bottomRows(d).array() - S(1)).logistic();
  if (t.requires_grad(h)) t.grad(h).array() += g * (S(1) - u);
  if (!t.requires_grad(a)) return;
  auto da = t.grad(a);
  // dc̃ = g·u·(1 − c²)·r, dr̃ = g·u·(1 − c²)·c̃·r(1 − r), dũ = g·(c − h)·u(1 − u)
  const auto dpre = g * u * (S(1) - c.square());
  da.middleRows(d, d).array() += dpre * r;
  da.topRows(d).array() += dpre * ac * r * (S(1) - r);
  da.bottomRows(d).array() += g * (c - hv) * u * (S(1) - u);
}

template <Scalar S>
autodiff::Var gru_gates(autodiff::Tape<S>& t, autodiff::Var gates, autodiff::Var h) {
  WMLOCO_CHECK_SIZE(t.rows(gates), 3 * t.rows(h), "GRU: gate rows (3·deter)");
  const auto y = t.push(&gru_gates_backward<S>, t.rows(h), t.cols(h), {gates, h});
  nn::gru_gates<S>(t.value(gates), t.value(h), t.value(y));
  return y;
}

}  // namespace detail

/// One cell step on the tape. \param x [input × batch] \param h [deter × batch]
/// \return h' [deter × batch]
template <Scalar S>
autodiff::Var forward(autodiff::Tape<S>& t, ParamArena<S>& arena, const Gru& g, autodiff::Var x,
                      autodiff::Var h) {
  WMLOCO_CHECK_SIZE(t.rows(x), g.cfg.input, "GRU: x rows");
  WMLOCO_CHECK_SIZE(t.rows(h), g.cfg.deter, "GRU: h rows");
  const auto pre = detail::split_linear(t, param(t, arena, g.w), x, h);
  return detail::gru_gates(t, forward(t, arena, g.norm, pre), h);
}

/// Scratch of the tape-free step, sized for up to `capacity` samples.
template <Scalar S>
struct GruWorkspace {
  MatX<S> gates;  ///< [3·deter × capacity]
  VecX<S> stats;  ///< [2 · capacity]
  Index capacity = 0;
};

template <Scalar S>
GruWorkspace<S> make_workspace(const Gru& g, Index capacity) {
  WMLOCO_REQUIRE(capacity > 0, "GRU workspace capacity must be > 0, got ", capacity);
  return {MatX<S>(3 * g.cfg.deter, capacity), VecX<S>(2 * capacity), capacity};
}

/// One cell step without a tape. `h_next` must not alias `h`.
/// \param x [input × batch] \param h [deter × batch] \param h_next [deter × batch], written
template <Scalar S, class X, class H, class O>
void forward(const ParamArena<S>& arena, const Gru& g, const X& x, const H& h, O&& h_next,
             GruWorkspace<S>& ws) {
  const Index batch = x.cols(), in = g.cfg.input, d = g.cfg.deter;
  WMLOCO_CHECK(batch <= ws.capacity, "GRU forward: batch ", batch, " > capacity ", ws.capacity);
  WMLOCO_CHECK_SIZE(x.rows(), in, "GRU forward: x rows");
  WMLOCO_CHECK_SIZE(h.rows(), d, "GRU forward: h rows");
  auto gates = ws.gates.leftCols(batch);
  const auto w = arena.value(g.w);
  core::gemm(gates, w.leftCols(in), x);
  core::gemm_add(gates, w.rightCols(d), h);
  forward(arena, g.norm, gates, gates, ws.stats.data());
  gru_gates<S>(gates, h, h_next);
}

}  // namespace wmloco::nn
