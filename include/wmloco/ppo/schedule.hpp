#pragma once
/// \file rsl_rl's KL-adaptive learning rate.

#include <algorithm>
#include <cstdint>

#include <wmloco/ppo/config.hpp>

namespace wmloco::ppo {

/// After each minibatch: KL > 2·desired → lr / factor (floor lr_min); 0 < KL < desired / 2 →
/// lr · factor (cap lr_max); otherwise unchanged. Returns the new learning rate.
inline double adapt_learning_rate(const Config& cfg, double lr, double kl) {
  if (!cfg.schedule_adaptive) return lr;
  if (kl > 2.0 * cfg.desired_kl) return std::max(cfg.lr_min, lr / cfg.lr_factor);
  if (kl > 0.0 && kl < cfg.desired_kl / 2.0) return std::min(cfg.lr_max, lr * cfg.lr_factor);
  return lr;
}

/// CleanRL's linear annealing: the learning rate of iteration `iteration` (0-based) of
/// `iterations`, lr₀·(1 − iteration / iterations); `learning_rate` itself when annealing is off.
inline double annealed_learning_rate(const Config& cfg, std::int64_t iteration,
                                     std::int64_t iterations) {
  if (!cfg.anneal_learning_rate || iterations <= 0) return cfg.learning_rate;
  return cfg.learning_rate * (1.0 - double(iteration) / double(iterations));
}

/// Mean over samples of KL(old ‖ new) between diagonal Gaussians (rsl_rl's formula).
/// \param old_mean, old_std, new_mean, new_std [A × B]
template <class M>
double mean_gaussian_kl(const M& old_mean, const M& old_std, const M& new_mean, const M& new_std) {
  const auto kl = ((new_std.array() / old_std.array() + 1e-5).log() +
                   (old_std.array().square() + (old_mean.array() - new_mean.array()).square()) /
                       (2.0 * new_std.array().square()) -
                   0.5)
                      .colwise()
                      .sum();
  return static_cast<double>(kl.mean());
}

}  // namespace wmloco::ppo
