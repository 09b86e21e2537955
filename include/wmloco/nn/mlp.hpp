#pragma once
/// \file The multilayer perceptron: hidden layers Linear → [LayerNorm] → act, then an output
/// Linear (→ optional output activation). The LayerNorm option is DreamerV3 / WMP's
/// (`norm='layer'`, eps 1e-3).

#include <string>
#include <vector>

#include <wmloco/nn/activation.hpp>
#include <wmloco/nn/layer_norm.hpp>
#include <wmloco/nn/linear.hpp>

namespace wmloco::nn {

struct MlpConfig {
  Index in = 1;                      ///< input features
  std::vector<Index> hidden{};       ///< hidden sizes, in order (may be empty: one Linear)
  Index out = 1;                     ///< output features
  Activation activation = Activation::elu;         ///< after every hidden layer
  Activation output_activation = Activation::none;  ///< after the output layer
  bool layer_norm = false;           ///< LayerNorm between each hidden Linear and its activation
  double ln_eps = 1e-3;              ///< LayerNorm eps when layer_norm is on
};

/// Handles: "<name>.l<i>" for the Linears (last is the output), "<name>.ln<i>" for the norms.
struct Mlp {
  MlpConfig cfg;
  std::vector<Linear> linears;
  std::vector<LayerNorm> norms;  ///< one per hidden layer when cfg.layer_norm
};

template <Scalar S>
Mlp make_mlp(ParamArena<S>& arena, const std::string& name, const MlpConfig& cfg,
             core::Rng& rng) {
  WMLOCO_REQUIRE(cfg.in > 0 && cfg.out > 0, "MlpConfig for '", name, "': in ", cfg.in, ", out ",
                 cfg.out, " must be > 0");
  Mlp m{cfg, {}, {}};
  Index in = cfg.in;
  for (std::size_t i = 0; i < cfg.hidden.size(); ++i) {
    const Index h = cfg.hidden[i];
    WMLOCO_REQUIRE(h > 0, "MlpConfig.hidden[", i, "] for '", name, "' must be > 0, got ", h);
    m.linears.push_back(
        make_linear(arena, name + ".l" + std::to_string(i), {.in = in, .out = h}, rng));
    if (cfg.layer_norm)
      m.norms.push_back(make_layer_norm(arena, name + ".ln" + std::to_string(i),
                                        {.features = h, .eps = cfg.ln_eps}));
    in = h;
  }
  m.linears.push_back(make_linear(arena, name + ".l" + std::to_string(cfg.hidden.size()),
                                  {.in = in, .out = cfg.out}, rng));
  return m;
}

/// Re-initialises an MLP as CleanRL's `layer_init` does: orthogonal weights (gain
/// `hidden_gain` for the hidden Linears, `output_gain` for the output one) and zero biases.
template <Scalar S>
void init_orthogonal(ParamArena<S>& arena, const Mlp& m, double hidden_gain, double output_gain,
                     core::Rng& rng) {
  for (std::size_t i = 0; i < m.linears.size(); ++i) {
    const auto& l = m.linears[i];
    orthogonal(arena.value(l.w), rng, i + 1 < m.linears.size() ? hidden_gain : output_gain);
    if (l.b.valid()) arena.value(l.b).setZero();
  }
}

/// The MLP on the tape. \param x [in × batch] \return [out × batch]
template <Scalar S>
autodiff::Var forward(autodiff::Tape<S>& t, ParamArena<S>& arena, const Mlp& m,
                      autodiff::Var x) {
  for (std::size_t i = 0; i + 1 < m.linears.size(); ++i) {
    x = forward(t, arena, m.linears[i], x);
    if (m.cfg.layer_norm) x = forward(t, arena, m.norms[i], x);
    x = activate(t, m.cfg.activation, x);
  }
  return activate(t, m.cfg.output_activation, forward(t, arena, m.linears.back(), x));
}

/// Scratch of the tape-free MLP forward, sized once for up to `capacity` samples.
template <Scalar S>
struct MlpWorkspace {
  std::vector<MatX<S>> hidden;  ///< [hidden_i × capacity]
  VecX<S> stats;                ///< [2 · capacity] LayerNorm statistics
  Index capacity = 0;
};

template <Scalar S>
MlpWorkspace<S> make_workspace(const Mlp& m, Index capacity) {
  WMLOCO_REQUIRE(capacity > 0, "MLP workspace capacity must be > 0, got ", capacity);
  MlpWorkspace<S> ws;
  for (Index h : m.cfg.hidden) ws.hidden.emplace_back(h, capacity);
  ws.stats.resize(2 * capacity);
  ws.capacity = capacity;
  return ws;
}

/// The MLP without a tape: no allocation beyond Eigen's GEMM blocking for large batches.
/// \param x [in × batch], batch ≤ ws.capacity \param y [out × batch], written
template <Scalar S, class X, class Y>
void forward(const ParamArena<S>& arena, const Mlp& m, const X& x, Y&& y, MlpWorkspace<S>& ws) {
  const Index batch = x.cols();
  WMLOCO_CHECK(batch <= ws.capacity, "MLP forward: batch ", batch, " > workspace capacity ",
               ws.capacity);
  for (std::size_t i = 0; i + 1 < m.linears.size(); ++i) {
    auto h = ws.hidden[i].leftCols(batch);
    if (i == 0)
      forward(arena, m.linears[i], x, h);
    else
      forward(arena, m.linears[i], ws.hidden[i - 1].leftCols(batch), h);
    if (m.cfg.layer_norm) forward(arena, m.norms[i], h, h, ws.stats.data());
    activate_inplace(m.cfg.activation, h);
  }
  if (m.linears.size() == 1)
    forward(arena, m.linears.back(), x, y);
  else
    forward(arena, m.linears.back(), ws.hidden.back().leftCols(batch), y);
  activate_inplace(m.cfg.output_activation, y);
}

}  // namespace wmloco::nn
