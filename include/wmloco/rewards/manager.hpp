#pragma once
/// \file Weighted composition of a schedule's terms over N envs, with per-term episode sums and
/// a non-finite guard (the role of IsaacLab's reward manager, without virtual dispatch: the term
/// tuple is folded at compile time and absent terms are skipped).

#include <array>
#include <cmath>
#include <cstddef>
#include <string>
#include <string_view>
#include <tuple>
#include <utility>
#include <vector>

#include <wmloco/core/check.hpp>
#include <wmloco/core/eigen.hpp>
#include <wmloco/rewards/concepts.hpp>
#include <wmloco/rewards/inputs.hpp>
#include <wmloco/rewards/schedule.hpp>
#include <wmloco/rewards/terms.hpp>

namespace wmloco::rewards {

/// Options of the composition.
struct ManagerConfig {
  /// Multiply every weight by the control Δt, as IsaacLab and legged_gym do, so a schedule's
  /// weights are per second and the per-step reward is w·r·Δt. On by default.
  bool scale_by_dt = true;
  /// Scan every term's output for NaN / ±Inf and throw `wmloco::Error` naming the term and the
  /// env (one pass over a [1 × N] row per term).
  bool check_finite = true;
  /// With check_finite: instead of throwing, a non-finite value counts as 0 and is listed in
  /// `faults()`, so the caller can end that env (the task resets it as a blow-up) while the
  /// other envs' rewards stay exactly what they would have been.
  bool quarantine = false;
  /// Clip each step's total at zero before the termination term is added (legged_gym
  /// `only_positive_rewards`): early in training, when penalties outweigh the positive terms,
  /// an early fall would otherwise pay better than surviving. Off by default (the paper's).
  bool only_positive = false;
};

/// A term value that was not finite, quarantined (`ManagerConfig::quarantine`).
template <Scalar S>
struct RewardFault {
  Index env = 0;
  std::string_view term;
  S value{};
};

/// Evaluates the present terms of a schedule and sums them: for env j,
///   r_j = Σ_i w_i · r_i,j · (Δt if scale_by_dt),
/// keeps each term's raw values of the step and its per-env episode sums, and resets the
/// stateful terms and the sums at episode starts.
/// \invariant term state and buffers are sized once for N envs at construction.
template <Scalar S>
class RewardManager {
 public:
  using Terms = AllTerms<S>;
  using RowMatrix = Eigen::Matrix<S, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>;

  /// \param schedule present terms and weights (names and finiteness are checked)
  /// \param num_envs N > 0
  RewardManager(const ManagerConfig& cfg, const Schedule& schedule, Index num_envs)
      : cfg_(cfg), envs_(num_envs) {
    WMLOCO_REQUIRE(num_envs > 0, "RewardManager: num_envs must be > 0, got ", num_envs);
    slot_.fill(-1);
    for (const auto& e : schedule.entries) {
      require_term_name(e.name);
      WMLOCO_REQUIRE(std::isfinite(e.weight), "reward term '", e.name,
                     "': weight must be finite, got ", e.weight);
      const int idx = term_index(e.name);
      WMLOCO_REQUIRE(slot_[static_cast<std::size_t>(idx)] < 0, "reward term '", e.name,
                     "' appears twice in schedule '", schedule.label, "'");
      slot_[static_cast<std::size_t>(idx)] = 0;
    }
    // slots follow the table order, whatever the schedule's order
    for (std::size_t i = 0; i < num_terms; ++i) {
      if (slot_[i] < 0) continue;
      slot_[i] = static_cast<int>(names_.size());
      names_.push_back(term_names[i]);
      weights_.push_back(static_cast<S>(schedule.find(term_names[i])->weight));
    }
    const auto active = static_cast<Index>(names_.size());
    values_ = RowMatrix::Zero(active, envs_);
    raw_episode_sums_ = RowMatrix::Zero(active, envs_);
    for_each_term([&](auto& term) {
      using T = std::decay_t<decltype(term)>;
      static_assert(StatefulRewardTerm<T, S> || !requires { term.resize(envs_); },
                    "a reward term with per-env state must also list it in state_fields");
      if constexpr (StatefulRewardTerm<T, S>) term.resize(envs_);
    });
  }

  /// Evaluates every present term and writes the total per env.
  /// \param[in]  in    step inputs for N envs
  /// \param[out] total [1 × N] Σ_i w_i·r_i (·Δt when scale_by_dt)
  /// \throws wmloco::Error naming the term and env when check_finite and a value is not finite
  /// (unless quarantined: then see `faults()`)
  void compute(const StepInputs<S>& in, Eigen::Ref<RowVecX<S>> total) {
    require_inputs(in);
    faults_.clear();
    WMLOCO_REQUIRE(num_envs(in) == envs_, "reward inputs: expected ", envs_, " envs, got ",
                   num_envs(in));
    // terms with inputs of their own validate them, when present
    [&]<std::size_t... I>(std::index_sequence<I...>) {
      ((slot_[I] >= 0 ? check_one(std::get<I>(terms_), in) : void()), ...);
    }(std::make_index_sequence<num_terms>{});
    WMLOCO_CHECK_SIZE(total.size(), envs_, "reward total");
    total.setZero();
    const S scale = cfg_.scale_by_dt ? in.dt : S(1);
    [&]<std::size_t... I>(std::index_sequence<I...>) {
      (evaluate_one<I>(in, scale, total), ...);
    }(std::make_index_sequence<num_terms>{});
    if (cfg_.only_positive) {
      const int t = row_of("termination");
      if (t < 0) {
        total = total.cwiseMax(S(0));
      } else {
        const S w = weights_[static_cast<std::size_t>(t)] * scale;
        for (Index j = 0; j < envs_; ++j) {
          const S end = w * values_(t, j);
          total[j] = std::max(total[j] - end, S(0)) + end;
        }
      }
    }
  }

  /// Resets the stateful terms and zeroes the episode sums of the envs in `mask` (read the sums
  /// before calling this at an episode end).
  void reset(const EnvMask& mask) {
    WMLOCO_REQUIRE(mask.size() == envs_, "reward reset mask: expected ", envs_,
                   " entries, got ", mask.size());
    for_each_term([&](auto& term) {
      if constexpr (StatefulRewardTerm<std::decay_t<decltype(term)>, S>) term.reset(mask);
    });
    for (Index j = 0; j < envs_; ++j)
      if (mask[j]) {
        raw_episode_sums_.col(j).setZero();
      }
  }

  /// The episode sums and every stateful term's state, for checkpoints (core/state_file.hpp).
  template <class Archive>
  void state_fields(Archive& a) {
    a.field("rewards/raw_episode_sums", raw_episode_sums_);
    a.field("rewards/values", values_);
    for_each_term([&](auto& term) {
      using T = std::decay_t<decltype(term)>;
      if constexpr (StatefulRewardTerm<T, S>) {
        core::PrefixedArchive<Archive> p{a, "rewards/" + std::string(T::name) + "/"};
        term.state_fields(p);
      }
    });
  }

  /// N, the number of envs.
  Index envs() const { return envs_; }
  /// Present term names, in table order; row i of the buffers below is term i.
  const std::vector<std::string_view>& names() const { return names_; }
  /// Weights of the present terms (as scheduled, before any Δt scaling).
  const std::vector<S>& weights() const { return weights_; }
  /// Row of `name` in the buffers, or −1 when the term is absent.
  int row_of(std::string_view name) const {
    const int idx = term_index(name);
    return idx < 0 ? -1 : slot_[static_cast<std::size_t>(idx)];
  }
  /// [T × N] each present term's raw value r_i of the last step.
  const RowMatrix& values() const { return values_; }
  /// The quarantined values of the last `compute` (empty without faults).
  const std::vector<RewardFault<S>>& faults() const { return faults_; }
  /// [T × N] Σ over the episode of w_i·r_i (·Δt): what the task logs per term at episode end.
  /// Formed from the raw sums on demand (weights are constant), so it allocates: call it for
  /// logging, not every step.
  RowMatrix episode_sums() const {
    return Eigen::Map<const VecX<S>>(weights_.data(), static_cast<Index>(weights_.size()))
               .asDiagonal() *
           raw_episode_sums_;
  }
  /// Σ over the episode of w·r (·Δt) of the term in `row` for env j (no allocation).
  S episode_sum(int row, Index j) const {
    return weights_[static_cast<std::size_t>(row)] * raw_episode_sums_(row, j);
  }
  /// [T × N] Σ over the episode of r_i (·Δt), unweighted: the signal of weight-0 rows.
  const RowMatrix& raw_episode_sums() const { return raw_episode_sums_; }

  /// The term object of type T (to tune its parameters or read its state).
  template <class T>
  T& term() {
    return std::get<T>(terms_);
  }
  template <class T>
  const T& term() const {
    return std::get<T>(terms_);
  }

 private:
  template <class Fn>
  void for_each_term(Fn&& fn) {
    std::apply([&](auto&... t) { (fn(t), ...); }, terms_);
  }

  template <class T>
  static void check_one(const T& term, const StepInputs<S>& in) {
    if constexpr (requires { term.check(in); }) term.check(in);
  }

  template <std::size_t I>
  void evaluate_one(const StepInputs<S>& in, S scale, Eigen::Ref<RowVecX<S>> total) {
    const int slot = slot_[I];
    if (slot < 0) return;
    auto& term = std::get<I>(terms_);
    static_assert(RewardTerm<std::decay_t<decltype(term)>, S>);
    auto row = values_.row(slot);
    term.evaluate(in, row);
    // the guard runs first, so a throw leaves the total and the sums of earlier terms only;
    // one vectorised pass, the env is looked up only on failure
    S* v = row.data();
    if (cfg_.check_finite && !row.allFinite()) {
      for (Index j = 0; j < envs_; ++j) {
        if (std::isfinite(v[j])) continue;
        WMLOCO_REQUIRE(cfg_.quarantine, "reward term '", term.name, "' is not finite (", v[j],
                       ") for env ", j);
        faults_.push_back({j, term.name, v[j]});
        v[j] = S(0);
      }
    }
    // the total and the episode sums in one pass
    const S w = weights_[static_cast<std::size_t>(slot)] * scale;
    S* t = total.data();
    S* sums = raw_episode_sums_.row(slot).data();
    for (Index j = 0; j < envs_; ++j) {
      t[j] += w * v[j];
      sums[j] += scale * v[j];
    }
  }

  ManagerConfig cfg_;
  Index envs_;
  Terms terms_{};
  std::array<int, num_terms> slot_{};
  std::vector<std::string_view> names_;
  std::vector<S> weights_;
  RowMatrix values_;
  RowMatrix raw_episode_sums_;
  std::vector<RewardFault<S>> faults_;
};

}  // namespace wmloco::rewards
