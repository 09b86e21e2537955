#pragma once
/// \file The LayerNorm layer (PyTorch `nn.LayerNorm(features)`): per-sample normalisation over
/// the features with a learned per-feature scale γ (init 1) and offset β (init 0).

#include <string>

#include <wmloco/autodiff/norm.hpp>
#include <wmloco/nn/arena.hpp>

namespace wmloco::nn {

struct LayerNormConfig {
  Index features = 1;   ///< normalised features per sample
  double eps = 1e-5;    ///< added to the biased variance (DreamerV3 / WMP use 1e-3)
  bool affine = true;   ///< learn γ and β
};

/// Handles of γ ("<name>.gamma") and β ("<name>.beta"), both [features × 1].
struct LayerNorm {
  LayerNormConfig cfg;
  Param gamma, beta;
};

template <Scalar S>
LayerNorm make_layer_norm(ParamArena<S>& arena, const std::string& name,
                          const LayerNormConfig& cfg) {
  WMLOCO_REQUIRE(cfg.features > 0, "LayerNormConfig.features must be > 0 for '", name,
                 "', got ", cfg.features);
  WMLOCO_REQUIRE(cfg.eps > 0, "LayerNormConfig.eps must be > 0 for '", name, "', got ", cfg.eps);
  LayerNorm l{cfg, {}, {}};
  if (cfg.affine) {
    l.gamma = arena.add(name + ".gamma", cfg.features, 1);
    l.beta = arena.add(name + ".beta", cfg.features, 1);
    arena.value(l.gamma).setOnes();
  }
  return l;
}

/// LayerNorm on the tape. \param x [features × batch] \return same shape
template <Scalar S>
autodiff::Var forward(autodiff::Tape<S>& t, ParamArena<S>& arena, const LayerNorm& l,
                      autodiff::Var x) {
  const S eps = static_cast<S>(l.cfg.eps);
  if (!l.cfg.affine) return autodiff::layer_norm(t, x, eps);
  return autodiff::layer_norm(t, x, param(t, arena, l.gamma), param(t, arena, l.beta), eps);
}

/// LayerNorm without a tape; x and y may be the same matrix.
/// \param x [features × batch] \param y [features × batch], written
/// \param stats 2·batch scalars of scratch (per-column mean and 1/std)
template <Scalar S, class X, class Y>
void forward(const ParamArena<S>& arena, const LayerNorm& l, const X& x, Y&& y, S* stats) {
  WMLOCO_CHECK_SIZE(x.rows(), l.cfg.features, "LayerNorm forward: x rows");
  const Index batch = x.cols();
  autodiff::layer_norm_columns<S>(x, static_cast<S>(l.cfg.eps), y, stats, stats + batch);
  if (l.cfg.affine) {
    y.array().colwise() *= arena.value(l.gamma).col(0).array();
    y.colwise() += arena.value(l.beta).col(0);
  }
}

}  // namespace wmloco::nn
