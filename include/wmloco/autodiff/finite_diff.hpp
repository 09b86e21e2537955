#pragma once
/// \file Central-difference gradient checks for anything built on the tape.
///
/// `check_gradients(inputs, build)` evaluates `build(tape, vars)` — a function that turns the
/// input leaves into a 1 × 1 loss — once with a backward sweep, then perturbs every element of
/// every input by ±eps and compares (f(x+eps) − f(x−eps)) / 2eps with the tape's gradient.
/// Run it in double: float round-off swamps a central difference.

#include <algorithm>
#include <cmath>
#include <span>
#include <vector>

#include <wmloco/autodiff/tape.hpp>

namespace wmloco::autodiff {

/// The worst disagreement between the tape's gradient and central differences.
struct GradCheck {
  double max_abs_error = 0;  ///< max |analytic − numeric|
  double max_rel_error = 0;  ///< max |analytic − numeric| / max(1, |numeric|)
  std::size_t worst_input = 0;
  Index worst_index = 0;
  double worst_analytic = 0, worst_numeric = 0;
  /// True when every element agrees within abs_tol + rel_tol·|numeric|.
  bool ok = true;
};

/// \param inputs the leaves to differentiate with respect to (perturbed in place, restored)
/// \param build  `Var build(Tape<double>&, std::span<const Var> leaves)` returning a 1 × 1 loss
template <class Build>
GradCheck check_gradients(std::vector<MatX<double>>& inputs, Build&& build, double eps = 1e-6,
                          double abs_tol = 1e-6, double rel_tol = 1e-5) {
  Tape<double> tape;
  std::vector<Var> leaves;
  auto evaluate = [&](bool with_backward) {
    tape.clear();
    leaves.clear();
    for (auto& x : inputs) leaves.push_back(tape.input(x));
    const Var loss = build(tape, std::span<const Var>(leaves));
    WMLOCO_CHECK(tape.rows(loss) == 1 && tape.cols(loss) == 1, "check_gradients: the loss is ",
                 tape.rows(loss), "x", tape.cols(loss), ", not 1x1");
    if (with_backward) tape.backward(loss);
    return tape.scalar(loss);
  };
  evaluate(true);
  std::vector<MatX<double>> analytic;
  for (Var v : leaves)
    analytic.push_back(tape.requires_grad(v) ? MatX<double>(tape.grad(v))
                                             : MatX<double>::Zero(tape.rows(v), tape.cols(v)));
  GradCheck result;
  for (std::size_t k = 0; k < inputs.size(); ++k) {
    for (Index i = 0; i < inputs[k].size(); ++i) {
      double& x = inputs[k].data()[i];
      const double keep = x;
      x = keep + eps;
      const double up = evaluate(false);
      x = keep - eps;
      const double down = evaluate(false);
      x = keep;
      const double numeric = (up - down) / (2 * eps);
      const double a = analytic[k].data()[i];
      const double err = std::abs(a - numeric);
      const double rel = err / std::max(1.0, std::abs(numeric));
      if (err > result.max_abs_error) {
        result.max_abs_error = err;
        result.worst_input = k;
        result.worst_index = i;
        result.worst_analytic = a;
        result.worst_numeric = numeric;
      }
      result.max_rel_error = std::max(result.max_rel_error, rel);
      if (err > abs_tol + rel_tol * std::abs(numeric)) result.ok = false;
    }
  }
  return result;
}

}  // namespace wmloco::autodiff
