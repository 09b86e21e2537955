#pragma once
/// \file Adam over a parameter arena with PyTorch 1.13 semantics (`torch.optim.Adam`,
/// amsgrad off), and global-norm gradient clipping (`torch.nn.utils.clip_grad_norm_`).
///
/// One step t (1-based), for every scalar p with gradient g:
///   g ← g + weight_decay · p                      (L2 added to the gradient, not AdamW)
///   m ← β1 m + (1 − β1) g,   v ← β2 v + (1 − β2) g²
///   p ← p − (lr / (1 − β1^t)) · m / (√v / √(1 − β2^t) + eps)
/// eps is added after the square root of the bias-corrected second moment, as PyTorch does.

#include <array>
#include <cmath>
#include <cstdint>

#include <wmloco/core/check.hpp>
#include <wmloco/nn/arena.hpp>

namespace wmloco::nn {

struct AdamConfig {
  double lr = 1e-3;            ///< learning rate (callers may change it between steps)
  double beta1 = 0.9;          ///< first-moment decay
  double beta2 = 0.999;        ///< second-moment decay
  double eps = 1e-8;           ///< added to the corrected √v
  double weight_decay = 0.0;   ///< L2 coefficient added to the gradient
};

/// The optimiser's saveable state: both moments over the whole arena and the step count.
template <Scalar S>
struct AdamState {
  VecX<S> m;              ///< first moment [arena size]
  VecX<S> v;              ///< second moment [arena size]
  std::int64_t step = 0;  ///< steps taken
};

/// Throws `wmloco::Error` naming the field when a hyperparameter is out of range.
inline void validate(const AdamConfig& cfg) {
  WMLOCO_REQUIRE(cfg.lr >= 0, "AdamConfig.lr must be >= 0, got ", cfg.lr);
  WMLOCO_REQUIRE(cfg.beta1 >= 0 && cfg.beta1 < 1, "AdamConfig.beta1 must be in [0, 1), got ",
                 cfg.beta1);
  WMLOCO_REQUIRE(cfg.beta2 >= 0 && cfg.beta2 < 1, "AdamConfig.beta2 must be in [0, 1), got ",
                 cfg.beta2);
  WMLOCO_REQUIRE(cfg.eps >= 0, "AdamConfig.eps must be >= 0, got ", cfg.eps);
  WMLOCO_REQUIRE(cfg.weight_decay >= 0, "AdamConfig.weight_decay must be >= 0, got ",
                 cfg.weight_decay);
}

/// Zero moments sized for the arena (register every tensor first).
template <Scalar S>
AdamState<S> make_adam_state(const ParamArena<S>& arena) {
  return {VecX<S>::Zero(arena.size()), VecX<S>::Zero(arena.size()), 0};
}

/// One Adam step on every tensor of the arena from its accumulated gradients (which are left
/// as they are; zero them before the next accumulation).
template <Scalar S>
void adam_step(const AdamConfig& cfg, AdamState<S>& state, ParamArena<S>& arena) {
  validate(cfg);
  WMLOCO_REQUIRE(state.m.size() == arena.size() && state.v.size() == arena.size(),
                 "adam_step: state sized for ", state.m.size(), " scalars, arena has ",
                 arena.size());
  ++state.step;
  const double t = static_cast<double>(state.step);
  const S b1 = static_cast<S>(cfg.beta1), b2 = static_cast<S>(cfg.beta2);
  const S step_size = static_cast<S>(cfg.lr / (1 - std::pow(cfg.beta1, t)));
  const S bc2_sqrt = static_cast<S>(std::sqrt(1 - std::pow(cfg.beta2, t)));
  const S eps = static_cast<S>(cfg.eps), wd = static_cast<S>(cfg.weight_decay);
  auto p = arena.values().array();
  const auto g0 = arena.grads().array();
  auto m = state.m.array();
  auto v = state.v.array();
  if (wd != 0) {
    const auto g = g0 + wd * p;
    m = b1 * m + (1 - b1) * g;
    v = b2 * v + (1 - b2) * g.square();
  } else {
    m = b1 * m + (1 - b1) * g0;
    v = b2 * v + (1 - b2) * g0.square();
  }
  p -= step_size * m / (v.sqrt() / bc2_sqrt + eps);
}

/// Σ x² over `x` accumulated in double (the arena may hold millions of scalars), in 8 running
/// sums: one sum is a chain of dependent adds (≈ 4 cycles a scalar, 5 % of a small PPO
/// update); independent ones vectorise.
template <Scalar S>
double squared_norm_in_double(const VecX<S>& x) {
  constexpr Index lanes = 8;
  std::array<double, lanes> part{};
  const Index n = x.size(), whole = n - n % lanes;
  for (Index i = 0; i < whole; i += lanes)
    for (Index k = 0; k < lanes; ++k) part[k] += double(x[i + k]) * double(x[i + k]);
  double sum = 0;
  for (double p : part) sum += p;
  for (Index i = whole; i < n; ++i) sum += double(x[i]) * double(x[i]);
  return sum;
}

/// Scales all gradients so their global L2 norm is at most max_norm:
/// coef = max_norm / (norm + 1e-6), applied when coef < 1. \return the norm before clipping
template <Scalar S>
S clip_grad_norm(ParamArena<S>& arena, S max_norm) {
  WMLOCO_REQUIRE(max_norm > 0, "clip_grad_norm: max_norm must be > 0, got ", max_norm);
  const S norm = static_cast<S>(std::sqrt(squared_norm_in_double(arena.grads())));
  const S coef = max_norm / (norm + S(1e-6));
  if (coef < 1) arena.grads() *= coef;
  return norm;
}

}  // namespace wmloco::nn
