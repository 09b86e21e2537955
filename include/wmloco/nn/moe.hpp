#pragma once
/// \file The mixture-of-experts layer: a softmax gate over K expert MLPs,
/// y = Σ_k softmax(G·x + g)_k · expert_k(x). With K = 1 the gate is the constant 1 (its weights
/// would get no gradient), so there is none: the layer is its expert MLP.

#include <string>
#include <vector>

#include <wmloco/autodiff/elementwise.hpp>
#include <wmloco/autodiff/shape.hpp>
#include <wmloco/autodiff/softmax.hpp>
#include <wmloco/nn/mlp.hpp>

namespace wmloco::nn {

struct MoeConfig {
  Index in = 1;       ///< input features
  Index out = 1;      ///< output features of every expert and of the layer
  Index experts = 4;  ///< K
  std::vector<Index> expert_hidden{256, 128};  ///< hidden sizes of each expert MLP
  Activation activation = Activation::elu;     ///< experts' hidden activation
};

/// Handles: "<name>.gate" (Linear in → K, K > 1 only), "<name>.expert<k>" (MLPs in → out).
struct Moe {
  MoeConfig cfg;
  Linear gate;
  std::vector<Mlp> experts;
};

template <Scalar S>
Moe make_moe(ParamArena<S>& arena, const std::string& name, const MoeConfig& cfg,
             core::Rng& rng) {
  WMLOCO_REQUIRE(cfg.experts > 0, "MoeConfig.experts must be > 0 for '", name, "', got ",
                 cfg.experts);
  Moe m{cfg, {}, {}};
  if (cfg.experts > 1)
    m.gate = make_linear(arena, name + ".gate", {.in = cfg.in, .out = cfg.experts}, rng);
  for (Index k = 0; k < cfg.experts; ++k)
    m.experts.push_back(make_mlp(arena, name + ".expert" + std::to_string(k),
                                 {.in = cfg.in, .hidden = cfg.expert_hidden, .out = cfg.out,
                                  .activation = cfg.activation},
                                 rng));
  return m;
}

/// The mixture on the tape. \param x [in × batch] \return [out × batch]
template <Scalar S>
autodiff::Var forward(autodiff::Tape<S>& t, ParamArena<S>& arena, const Moe& m,
                      autodiff::Var x) {
  if (m.cfg.experts == 1) return forward(t, arena, m.experts.front(), x);
  const auto gates = autodiff::softmax(t, forward(t, arena, m.gate, x));
  autodiff::Var y{};
  for (Index k = 0; k < m.cfg.experts; ++k) {
    const auto e = forward(t, arena, m.experts[static_cast<std::size_t>(k)], x);
    const auto weighted = autodiff::mul(t, e, autodiff::slice_rows(t, gates, k, 1));
    y = y.valid() ? autodiff::add(t, y, weighted) : weighted;
  }
  return y;
}

/// Scratch of the tape-free mixture, sized for up to `capacity` samples.
template <Scalar S>
struct MoeWorkspace {
  MatX<S> gates;                ///< [K × capacity]
  MatX<S> expert_out;           ///< [out × capacity]
  MlpWorkspace<S> expert_work;  ///< shared by the experts (same hidden sizes)
  Index capacity = 0;
};

template <Scalar S>
MoeWorkspace<S> make_workspace(const Moe& m, Index capacity) {
  return {MatX<S>(m.cfg.experts, capacity), MatX<S>(m.cfg.out, capacity),
          make_workspace<S>(m.experts.front(), capacity), capacity};
}

/// The mixture without a tape. \param x [in × batch] \param y [out × batch], written
template <Scalar S, class X, class Y>
void forward(const ParamArena<S>& arena, const Moe& m, const X& x, Y&& y, MoeWorkspace<S>& ws) {
  const Index batch = x.cols();
  WMLOCO_CHECK(batch <= ws.capacity, "MoE forward: batch ", batch, " > capacity ", ws.capacity);
  if (m.cfg.experts == 1) {
    forward(arena, m.experts.front(), x, y, ws.expert_work);
    return;
  }
  auto g = ws.gates.leftCols(batch);
  forward(arena, m.gate, x, g);
  // stable softmax per column
  for (Index j = 0; j < batch; ++j) {
    g.col(j).array() = (g.col(j).array() - g.col(j).maxCoeff()).exp();
    g.col(j) /= g.col(j).sum();
  }
  y.setZero();
  auto e = ws.expert_out.leftCols(batch);
  for (Index k = 0; k < m.cfg.experts; ++k) {
    forward(arena, m.experts[static_cast<std::size_t>(k)], x, e, ws.expert_work);
    y.array() += e.array() * g.row(k).array().replicate(m.cfg.out, 1);
  }
}

}  // namespace wmloco::nn
