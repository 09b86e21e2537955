#pragma once
/// \file What a reward term is: a small aggregate with a name and an `evaluate` that writes one
/// value per env. Stateful terms (tread sequence, stone consumption, air time, no-progress filter)
/// also size their per-env state once and reset it for the envs of a mask.

#include <concepts>
#include <string_view>

#include <wmloco/core/eigen.hpp>
#include <wmloco/core/state_file.hpp>
#include <wmloco/rewards/inputs.hpp>

namespace wmloco::rewards {

/// A reward term over scalar S: `T::name` and `evaluate(inputs, out [1 × N])`.
template <class T, class S>
concept RewardTerm = Scalar<S> && requires(T& t, const StepInputs<S>& in,
                                           Eigen::Ref<RowVecX<S>> out) {
  { T::name } -> std::convertible_to<std::string_view>;
  { t.evaluate(in, out) } -> std::same_as<void>;
};

/// A term with per-env state: `resize(N)` once, `reset(mask)` at episode starts, and
/// `state_fields(archive)` listing that state for checkpoints (core/state_file.hpp).
template <class T, class S>
concept StatefulRewardTerm = RewardTerm<T, S> && requires(T& t, Index n, const EnvMask& mask,
                                                          core::StateWriter& archive) {
  { t.resize(n) } -> std::same_as<void>;
  { t.reset(mask) } -> std::same_as<void>;
  t.state_fields(archive);
};

}  // namespace wmloco::rewards
