#pragma once
/// \file Running observation normaliser: per-feature running mean and variance merged batch by
/// batch, x̂ = (x − μ) / (√(σ² + variance_eps) + eps), optionally clipped to ±clip. rsl_rl's
/// EmpiricalNormalization is eps = 0.01, variance_eps = 0; Gymnasium's NormalizeObservation (with
/// CleanRL's clip at 10) is eps = 0, variance_eps = 1e-8.

#include <cmath>

#include <wmloco/core/check.hpp>
#include <wmloco/core/communicator.hpp>
#include <wmloco/core/eigen.hpp>

namespace wmloco::nn {

template <Scalar S>
struct Normalizer {
  VecX<S> mean;      ///< [dim]
  VecX<S> var;       ///< [dim], population variance
  double count = 0;  ///< samples merged so far
  S eps = S(1e-2);   ///< added to σ (rsl_rl's default)
  S variance_eps = S(0);  ///< added to σ² under the root (Gymnasium: 1e-8)
  S clip = S(0);     ///< |x̂| ≤ clip when > 0

  explicit Normalizer(Index dim = 0, S eps_ = S(1e-2))
      : mean(VecX<S>::Zero(dim)), var(VecX<S>::Ones(dim)), eps(eps_) {}

  Index dim() const { return mean.size(); }

  /// Merges a batch [dim × B] into the running statistics; with K ranks, the batch is every
  /// rank's columns together (each rank passes its own; all end with the same statistics).
  void update(ConstMatRef<S> x, const core::Communicator& comm = core::single_process()) {
    WMLOCO_CHECK_SIZE(x.rows(), dim(), "normaliser update: feature rows");
    const Index d = dim();
    VecX<S> sums(d + 1);  // the feature sums and the column count, reduced together
    sums.head(d) = x.rowwise().sum();
    sums(d) = static_cast<S>(x.cols());
    comm.allreduce_sum(sums);
    const Index b = static_cast<Index>(sums(d));
    if (b == 0) return;
    count += static_cast<double>(b);
    const S rate = static_cast<S>(static_cast<double>(b) / count);
    const VecX<S> batch_mean = sums.head(d) / static_cast<S>(b);
    VecX<S> batch_var = (x.colwise() - batch_mean).array().square().rowwise().sum();
    comm.allreduce_sum(batch_var);
    batch_var /= static_cast<S>(b);
    const VecX<S> delta = batch_mean - mean;
    mean += rate * delta;
    var.array() +=
        rate * (batch_var.array() - var.array() + delta.array() * (batch_mean - mean).array());
  }

  /// out = (x − μ) / (√(σ² + variance_eps) + eps) (clipped to ±clip when clip > 0), column by
  /// column. `out` may alias `x`.
  void apply(ConstMatRef<S> x, MatRef<S> out) const {
    WMLOCO_CHECK_SIZE(x.rows(), dim(), "normaliser apply: feature rows");
    // column by column: a colwise quotient by an expression would evaluate it into a heap
    // temporary, and apply runs on every control step of a deployed policy
    for (Index j = 0; j < x.cols(); ++j)
      out.col(j).array() =
          (x.col(j).array() - mean.array()) / ((var.array() + variance_eps).sqrt() + eps);
    if (clip > 0) out = out.cwiseMax(-clip).cwiseMin(clip);
  }
};

}  // namespace wmloco::nn
