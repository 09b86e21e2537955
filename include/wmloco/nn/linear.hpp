#pragma once
/// \file The dense layer y = W·x + b (PyTorch `nn.Linear`, weights [out × in]).

#include <string>

#include <wmloco/autodiff/linalg.hpp>
#include <wmloco/core/products.hpp>
#include <wmloco/core/rng.hpp>
#include <wmloco/nn/arena.hpp>
#include <wmloco/nn/init.hpp>

namespace wmloco::nn {

struct LinearConfig {
  Index in = 1;      ///< input features
  Index out = 1;     ///< output features
  bool bias = true;  ///< learn b [out × 1]
};

/// Handles of one dense layer's tensors in an arena.
struct Linear {
  LinearConfig cfg;
  Param w;  ///< [out × in], registered as "<name>.w"
  Param b;  ///< [out × 1], "<name>.b"; invalid without bias
};

/// Registers "<name>.w" (and "<name>.b") and initialises them as `nn.Linear` does:
/// kaiming-uniform (a = √5) weights, U(±1/√in) bias.
template <Scalar S>
Linear make_linear(ParamArena<S>& arena, const std::string& name, const LinearConfig& cfg,
                   core::Rng& rng) {
  WMLOCO_REQUIRE(cfg.in > 0, "LinearConfig.in must be > 0 for '", name, "', got ", cfg.in);
  WMLOCO_REQUIRE(cfg.out > 0, "LinearConfig.out must be > 0 for '", name, "', got ", cfg.out);
  Linear l{cfg, arena.add(name + ".w", cfg.out, cfg.in), {}};
  if (cfg.bias) l.b = arena.add(name + ".b", cfg.out, 1);
  kaiming_uniform(arena.value(l.w), {cfg.in, cfg.out}, rng);
  if (cfg.bias) default_bias(arena.value(l.b), {cfg.in, cfg.out}, rng);
  return l;
}

/// y = W·x + b on the tape. \param x [in × batch] \return [out × batch]
template <Scalar S>
autodiff::Var forward(autodiff::Tape<S>& t, ParamArena<S>& arena, const Linear& l,
                      autodiff::Var x) {
  return autodiff::linear(t, param(t, arena, l.w), x,
                          l.b.valid() ? param(t, arena, l.b) : autodiff::Var{});
}

/// y = W·x + b without a tape. \param x [in × batch] \param y [out × batch], written
template <Scalar S, class X, class Y>
void forward(const ParamArena<S>& arena, const Linear& l, const X& x, Y&& y) {
  WMLOCO_CHECK_SIZE(x.rows(), l.cfg.in, "Linear forward: x rows");
  WMLOCO_CHECK_SIZE(y.rows(), l.cfg.out, "Linear forward: y rows");
  WMLOCO_CHECK_SIZE(y.cols(), x.cols(), "Linear forward: y cols");
  core::gemm(y, arena.value(l.w), x);
  if (l.b.valid()) y.colwise() += arena.value(l.b).col(0);
}

}  // namespace wmloco::nn
