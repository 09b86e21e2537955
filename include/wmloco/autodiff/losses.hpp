#pragma once
/// \file Losses and diagonal-Gaussian quantities, each one node, differentiable in every
/// argument: the mean-square error and, per sample (per column, summed over the features),
/// the Gaussian log-density, entropy and KL divergence used by PPO (log π, entropy bonus) and
/// by the world model (KL between posterior and prior).

#include <cmath>
#include <span>

#include <wmloco/autodiff/tape.hpp>

namespace wmloco::autodiff {

/// mean((a − b)²) over all elements (PyTorch's `mse_loss`, reduction "mean").
/// \param a [rows × cols] \param b [rows × cols] \return [1 × 1]
template <Scalar S>
Var mse(Tape<S>& t, Var a, Var b);

/// log N(x; mean, diag(std²)) per column:
/// Σ_i −½((x_i − μ_i)/σ_i)² − log σ_i − ½ log 2π.
/// \param x [d × batch] \param mean [d × batch]
/// \param std [d × batch], or [d × 1] shared by every column (a state-independent std); > 0
/// \return [1 × batch]
template <Scalar S>
Var gaussian_log_prob(Tape<S>& t, Var x, Var mean, Var std);

/// Entropy of N(·, diag(std²)) per column: Σ_i ½ + ½ log 2π + log σ_i.
/// \param std [d × batch] (> 0) \return [1 × batch]
template <Scalar S>
Var gaussian_entropy(Tape<S>& t, Var std);

/// KL(q ‖ p) of diagonal Gaussians per column:
/// Σ_i log(σp_i/σq_i) + (σq_i² + (μq_i − μp_i)²) / (2σp_i²) − ½.
/// \param mean_q, std_q, mean_p, std_p [d × batch] each (std > 0) \return [1 × batch]
template <Scalar S>
Var gaussian_kl(Tape<S>& t, Var mean_q, Var std_q, Var mean_p, Var std_p);

// --- implementation ---

namespace detail {

template <Scalar S>
constexpr S half_log_two_pi = S(0.5) * S(1.8378770664093454835606594728112);  // ½ log 2π

template <Scalar S>
void mse_backward(Tape<S>& t, std::int32_t self) {
  auto& n = t.node(self);
  const Var a{n.in[0]}, b{n.in[1]};
  const S c = n.grad[0] * n.attr[0];  // g · 2/N
  const auto diff = t.value(a).array() - t.value(b).array();
  if (t.requires_grad(a)) t.grad(a).array() += c * diff;
  if (t.requires_grad(b)) t.grad(b).array() -= c * diff;
}

// calls fn(σ) with σ as a full [rows × cols] array expression, broadcasting a column
template <Scalar S, class Fn>
void with_std(const ConstMatMap<S>& sd, Index cols, Fn&& fn) {
  if (sd.cols() == cols)
    fn(sd.array());
  else
    fn(sd.col(0).array().replicate(1, cols));
}

template <Scalar S>
void gaussian_log_prob_backward(Tape<S>& t, std::int32_t self) {
  auto& n = t.node(self);
  const Var x{n.in[0]}, mu{n.in[1]}, sd{n.in[2]};
  const Index cols = n.cols;
  const auto g = Eigen::Map<RowVecX<S>>(n.grad, cols).array().replicate(t.rows(x), 1);
  const ConstMatMap<S> sv(t.node(sd).value, t.rows(sd), t.cols(sd));
  const auto xv = t.value(x).array(), mv = t.value(mu).array();
  with_std<S>(sv, cols, [&](const auto& s) {
    // ∂/∂x = −z/σ, ∂/∂μ = z/σ, ∂/∂σ = (z² − 1)/σ with z = (x − μ)/σ
    const auto z = (xv - mv) / s;
    if (t.requires_grad(x)) t.grad(x).array() -= g * z / s;
    if (t.requires_grad(mu)) t.grad(mu).array() += g * z / s;
    if (t.requires_grad(sd)) {
      const auto ds = g * (z.square() - 1) / s;
      if (t.cols(sd) == cols)
        t.grad(sd).array() += ds;
      else
        t.grad(sd).col(0).array() += ds.rowwise().sum();
    }
  });
}

template <Scalar S>
void gaussian_entropy_backward(Tape<S>& t, std::int32_t self) {
  auto& n = t.node(self);
  const Var sd{n.in[0]};
  if (!t.requires_grad(sd)) return;
  const auto g = Eigen::Map<RowVecX<S>>(n.grad, n.cols).array().replicate(t.rows(sd), 1);
  t.grad(sd).array() += g / t.value(sd).array();
}

template <Scalar S>
void gaussian_kl_backward(Tape<S>& t, std::int32_t self) {
  auto& n = t.node(self);
  const Var mq{n.input(0)}, sq{n.input(1)}, mp{n.input(2)}, sp{n.input(3)};
  const auto g = Eigen::Map<RowVecX<S>>(n.grad, n.cols).array().replicate(t.rows(mq), 1);
  const auto mqv = t.value(mq).array(), sqv = t.value(sq).array();
  const auto mpv = t.value(mp).array(), spv = t.value(sp).array();
  const auto d = mqv - mpv;
  const auto inv_var_p = spv.square().inverse();
  if (t.requires_grad(mq)) t.grad(mq).array() += g * d * inv_var_p;
  if (t.requires_grad(mp)) t.grad(mp).array() -= g * d * inv_var_p;
  if (t.requires_grad(sq)) t.grad(sq).array() += g * (sqv * inv_var_p - sqv.inverse());
  if (t.requires_grad(sp))
    t.grad(sp).array() += g * (spv.inverse() - (sqv.square() + d.square()) * inv_var_p / spv);
}

}  // namespace detail

template <Scalar S>
Var mse(Tape<S>& t, Var a, Var b) {
  WMLOCO_CHECK(t.rows(a) == t.rows(b) && t.cols(a) == t.cols(b), "mse: shapes ", t.rows(a), "x",
               t.cols(a), " and ", t.rows(b), "x", t.cols(b), " differ");
  const Index count = t.rows(a) * t.cols(a);
  WMLOCO_CHECK(count > 0, "mse: empty operands");
  const Var y = t.push(&detail::mse_backward<S>, 1, 1, {a, b});
  t.node(y).attr[0] = S(2) / static_cast<S>(count);
  t.node(y).value[0] =
      (t.value(a).array() - t.value(b).array()).square().sum() / static_cast<S>(count);
  return y;
}

template <Scalar S>
Var gaussian_log_prob(Tape<S>& t, Var x, Var mean, Var std) {
  const Index d = t.rows(x), cols = t.cols(x);
  WMLOCO_CHECK(t.rows(mean) == d && t.cols(mean) == cols, "gaussian_log_prob: mean is ",
               t.rows(mean), "x", t.cols(mean), ", x is ", d, "x", cols);
  WMLOCO_CHECK(t.rows(std) == d && (t.cols(std) == cols || t.cols(std) == 1),
               "gaussian_log_prob: std is ", t.rows(std), "x", t.cols(std), ", x is ", d, "x",
               cols);
  const Var y = t.push(&detail::gaussian_log_prob_backward<S>, 1, cols, {x, mean, std});
  const ConstMatMap<S> sv(t.node(std).value, t.rows(std), t.cols(std));
  auto out = t.value(y);
  detail::with_std<S>(sv, cols, [&](const auto& s) {
    const auto z = (t.value(x).array() - t.value(mean).array()) / s;
    out.row(0) = (S(-0.5) * z.square() - s.log()).matrix().colwise().sum();
  });
  out.array() -= static_cast<S>(d) * detail::half_log_two_pi<S>;
  return y;
}

template <Scalar S>
Var gaussian_entropy(Tape<S>& t, Var std) {
  const Var y = t.push(&detail::gaussian_entropy_backward<S>, 1, t.cols(std), {std});
  const S per_dim = S(0.5) + detail::half_log_two_pi<S>;
  t.value(y).row(0) = t.value(std).array().log().matrix().colwise().sum();
  t.value(y).array() += static_cast<S>(t.rows(std)) * per_dim;
  return y;
}

template <Scalar S>
Var gaussian_kl(Tape<S>& t, Var mean_q, Var std_q, Var mean_p, Var std_p) {
  const Index d = t.rows(mean_q), cols = t.cols(mean_q);
  for (Var v : {std_q, mean_p, std_p})
    WMLOCO_CHECK(t.rows(v) == d && t.cols(v) == cols, "gaussian_kl: an argument is ", t.rows(v),
                 "x", t.cols(v), ", mean_q is ", d, "x", cols);
  const Var in[4] = {mean_q, std_q, mean_p, std_p};
  const Var y = t.push_n(&detail::gaussian_kl_backward<S>, 1, cols, std::span<const Var>(in));
  const auto mq = t.value(mean_q).array(), sq = t.value(std_q).array();
  const auto mp = t.value(mean_p).array(), sp = t.value(std_p).array();
  const auto kl =
      (sp / sq).log() + (sq.square() + (mq - mp).square()) / (2 * sp.square()) - S(0.5);
  t.value(y).row(0) = kl.matrix().colwise().sum();
  return y;
}

}  // namespace wmloco::autodiff
