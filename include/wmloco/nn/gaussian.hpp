#pragma once
/// \file The diagonal Gaussian policy head with a learned, state-independent log-std
/// (rsl_rl's ActorCritic): π(a | μ) = N(μ, diag(σ²)), σ = exp(log_std).

#include <cmath>
#include <numbers>
#include <string>

#include <wmloco/autodiff/elementwise.hpp>
#include <wmloco/autodiff/reduce.hpp>
#include <wmloco/core/rng.hpp>
#include <wmloco/nn/arena.hpp>

namespace wmloco::nn {

struct GaussianConfig {
  Index dim = 1;          ///< action dimensions
  double init_std = 1.0;  ///< initial σ of every dimension (rsl_rl: 1.0)
};

/// Handle of "<name>.log_std" [dim × 1].
struct DiagGaussian {
  GaussianConfig cfg;
  Param log_std;
};

template <Scalar S>
DiagGaussian make_diag_gaussian(ParamArena<S>& arena, const std::string& name,
                                const GaussianConfig& cfg) {
  WMLOCO_REQUIRE(cfg.dim > 0, "GaussianConfig.dim must be > 0 for '", name, "', got ", cfg.dim);
  WMLOCO_REQUIRE(cfg.init_std > 0, "GaussianConfig.init_std must be > 0 for '", name, "', got ",
                 cfg.init_std);
  DiagGaussian g{cfg, arena.add(name + ".log_std", cfg.dim, 1)};
  arena.value(g.log_std).setConstant(static_cast<S>(std::log(cfg.init_std)));
  return g;
}

namespace detail {

// log N(a; μ, σ²) summed over rows, per column; inputs mean, log_std, action
template <Scalar S>
void gaussian_log_prob_backward(autodiff::Tape<S>& t, std::int32_t self) {
  auto& n = t.node(self);
  const autodiff::Var mu{n.in[0]}, ls{n.in[1]}, a{n.in[2]};
  const auto g = ConstMatMap<S>(n.grad, 1, n.cols).row(0).array();
  const auto inv_var = (-2 * t.value(ls).col(0).array()).exp();
  for (Index j = 0; j < n.cols; ++j) {
    const auto diff = t.value(a).col(j).array() - t.value(mu).col(j).array();
    if (t.requires_grad(mu)) t.grad(mu).col(j).array() += g(j) * diff * inv_var;
    if (t.requires_grad(a)) t.grad(a).col(j).array() -= g(j) * diff * inv_var;
    if (t.requires_grad(ls)) t.grad(ls).col(0).array() += g(j) * (diff.square() * inv_var - 1);
  }
}

}  // namespace detail

/// log π(a | μ) per sample on the tape: −½ Σ_i ((a_i − μ_i)/σ_i)² − Σ_i log σ_i − ½ D log 2π.
/// \param mean, action [dim × batch] \return [1 × batch]
template <Scalar S>
autodiff::Var log_prob(autodiff::Tape<S>& t, ParamArena<S>& arena, const DiagGaussian& g,
                       autodiff::Var mean, autodiff::Var action) {
  WMLOCO_CHECK_SIZE(t.rows(mean), g.cfg.dim, "log_prob: mean rows");
  WMLOCO_CHECK_SIZE(t.rows(action), g.cfg.dim, "log_prob: action rows");
  WMLOCO_CHECK_SIZE(t.cols(action), t.cols(mean), "log_prob: action cols");
  const auto ls = param(t, arena, g.log_std);
  const auto y =
      t.push(&detail::gaussian_log_prob_backward<S>, 1, t.cols(mean), {mean, ls, action});
  const auto lsv = t.value(ls).col(0).array();
  const S c = lsv.sum() + S(0.5) * static_cast<S>(g.cfg.dim) * std::log(2 * std::numbers::pi_v<S>);
  const auto inv_std = (-lsv).exp();
  for (Index j = 0; j < t.cols(mean); ++j)
    t.value(y)(0, j) =
        -S(0.5) * ((t.value(action).col(j).array() - t.value(mean).col(j).array()) * inv_std)
                      .square()
                      .sum() -
        c;
  return y;
}

/// Entropy of the head (the same for every sample): Σ_i log σ_i + ½ D (1 + log 2π).
/// \return [1 × 1]
template <Scalar S>
autodiff::Var entropy(autodiff::Tape<S>& t, ParamArena<S>& arena, const DiagGaussian& g) {
  const S c = S(0.5) * static_cast<S>(g.cfg.dim) * (1 + std::log(2 * std::numbers::pi_v<S>));
  return autodiff::affine(t, autodiff::sum(t, param(t, arena, g.log_std)), S(1), c);
}

/// a = μ + σ ⊙ ε, ε ~ N(0, I). \param mean [dim × batch] \param action [dim × batch], written
template <Scalar S, class M, class A>
void sample(const ParamArena<S>& arena, const DiagGaussian& g, const M& mean, A&& action,
            core::Rng& rng) {
  WMLOCO_CHECK_SIZE(mean.rows(), g.cfg.dim, "sample: mean rows");
  const auto ls = arena.value(g.log_std);
  for (Index j = 0; j < mean.cols(); ++j)
    for (Index i = 0; i < g.cfg.dim; ++i)
      action(i, j) = mean(i, j) + std::exp(ls(i, 0)) * rng.normal<S>();
}

/// log π(a | μ) per sample without a tape. \param out [1 × batch] (or [batch]), written
template <Scalar S, class M, class A, class O>
void log_prob(const ParamArena<S>& arena, const DiagGaussian& g, const M& mean, const A& action,
              O&& out) {
  const auto ls = arena.value(g.log_std).col(0).array();
  const S c = ls.sum() + S(0.5) * static_cast<S>(g.cfg.dim) * std::log(2 * std::numbers::pi_v<S>);
  for (Index j = 0; j < mean.cols(); ++j)
    out(j) = -S(0.5) * ((action.col(j).array() - mean.col(j).array()) * (-ls).exp())
                           .square()
                           .sum() -
             c;
}

}  // namespace wmloco::nn
