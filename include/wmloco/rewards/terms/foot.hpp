#pragma once
/// \file Foot-shaping and periodic gait-clock terms (WM-LOCO Appendix B, groups "Foot shaping"
/// and "Periodic gait clock"). Feet are (left, right). Forms from legged_gym / unitree_rl_gym and,
/// for the clock, the periodic reward composition of Siekmann et al. (2021).

#include <algorithm>
#include <cmath>
#include <string_view>
#include <vector>

#include <wmloco/core/check.hpp>
#include <wmloco/core/eigen.hpp>
#include <wmloco/rewards/inputs.hpp>

namespace wmloco::rewards {

/// Lateral (base-y) distance of the left foot from the right foot (m), in the yaw-aligned
/// base frame: positive when the left foot is on the left.
template <Scalar S>
S feet_lateral_distance(const StepInputs<S>& in, Index j) {
  const S dx = in.foot_pos(0, j) - in.foot_pos(3, j);
  const S dy = in.foot_pos(1, j) - in.foot_pos(4, j);
  const S yaw = in.base_yaw(0, j);
  return -std::sin(yaw) * dx + std::cos(yaw) * dy;
}

/// Fore-aft (base-x) offset of the left foot from the right foot (m), yaw-aligned base frame.
template <Scalar S>
S feet_forward_offset(const StepInputs<S>& in, Index j) {
  const S dx = in.foot_pos(0, j) - in.foot_pos(3, j);
  const S dy = in.foot_pos(1, j) - in.foot_pos(4, j);
  const S yaw = in.base_yaw(0, j);
  return std::cos(yaw) * dx + std::sin(yaw) * dy;
}

/// Air-time bonus (legged_gym `feet_air_time`): Σ_f (t_air,f − 0.5 s)·first_contact_f ·
/// [‖c_xy‖ > 0.1] (s). Contact is filtered with the previous step (contact ∨ last contact), as
/// legged_gym does against PhysX's flicker; t_air counts up by Δt each step and is zeroed while
/// the filtered contact holds. Stateful.
template <Scalar S>
struct FeetAirTime {
  static constexpr std::string_view name = "feet_air_time";
  S target = S(0.5);                        ///< air time that breaks even (s)
  S threshold = zero_command_threshold<S>;  ///< ‖c_xy‖ gate (m/s)
  std::vector<S> air_time;                  ///< [2N] t_air per foot, env-major (s)
  std::vector<char> last_contact;           ///< [2N] contact flag of the previous step

  void resize(Index n) {
    air_time.assign(static_cast<std::size_t>(2 * n), S(0));
    last_contact.assign(static_cast<std::size_t>(2 * n), 0);
  }
  template <class Archive>
  void state_fields(Archive& a) {
    a.field("air_time", air_time);
    a.field("last_contact", last_contact);
  }
  void reset(const EnvMask& mask) {
    for (Index j = 0; j < mask.size(); ++j)
      if (mask[j])
        for (std::size_t f = 0; f < 2; ++f) {
          air_time[static_cast<std::size_t>(2 * j) + f] = S(0);
          last_contact[static_cast<std::size_t>(2 * j) + f] = 0;
        }
  }
  void evaluate(const StepInputs<S>& in, Eigen::Ref<RowVecX<S>> out) {
    WMLOCO_CHECK_SIZE(static_cast<Index>(air_time.size()), 2 * out.size(), "feet_air_time state");
    for (Index j = 0; j < out.size(); ++j) {
      S r = 0;
      for (Index f = 0; f < 2; ++f) {
        const auto u = static_cast<std::size_t>(2 * j + f);
        const bool contact = in.foot_contact(f, j) > S(0.5);
        const bool filtered = contact || last_contact[u];
        last_contact[u] = contact;
        const bool first_contact = air_time[u] > S(0) && filtered;
        air_time[u] += in.dt;
        if (first_contact) r += air_time[u] - target;
        if (filtered) air_time[u] = S(0);
      }
      out[j] = command_speed(in, j) > threshold ? r : S(0);
    }
  }
};

/// Foot slide: Σ_f ‖v_f,xy‖ · contact_f (m/s).
template <Scalar S>
struct FootSlide {
  static constexpr std::string_view name = "foot_slide";
  void evaluate(const StepInputs<S>& in, Eigen::Ref<RowVecX<S>> out) const {
    for (Index j = 0; j < out.size(); ++j) {
      S r = 0;
      for (Index f = 0; f < 2; ++f) {
        const S vx = in.foot_vel(3 * f, j), vy = in.foot_vel(3 * f + 1, j);
        r += in.foot_contact(f, j) * std::sqrt(vx * vx + vy * vy);
      }
      out[j] = r;
    }
  }
};

/// Foot flat orientation: Σ_f ‖g_f,xy‖², g_f the gravity in the sole frame (unitless).
template <Scalar S>
struct FootFlatOrientation {
  static constexpr std::string_view name = "foot_flat_orientation";
  void evaluate(const StepInputs<S>& in, Eigen::Ref<RowVecX<S>> out) const {
    for (Index j = 0; j < out.size(); ++j) {
      S r = 0;
      for (Index f = 0; f < 2; ++f) {
        const S gx = in.foot_projected_gravity(3 * f, j);
        const S gy = in.foot_projected_gravity(3 * f + 1, j);
        r += gx * gx + gy * gy;
      }
      out[j] = r;
    }
  }
};

/// Foot on plane: Σ_f contact_f · (1 − support ratio_f): a foot in contact should be fully
/// supported, not hanging over an edge (unitless, ∈ [0, 2]).
template <Scalar S>
struct FootOnPlane {
  static constexpr std::string_view name = "foot_on_plane";
  void evaluate(const StepInputs<S>& in, Eigen::Ref<RowVecX<S>> out) const {
    for (Index j = 0; j < out.size(); ++j)
      out[j] = in.foot_contact(0, j) * (S(1) - in.foot_support_ratio(0, j)) +
               in.foot_contact(1, j) * (S(1) - in.foot_support_ratio(1, j));
  }
};

/// Feet-close-in-xy bonus: exp(−(Δx² + (Δy − w)²) / σ²) · [standing], with (Δx, Δy) the left
/// foot relative to the right in the yaw-aligned base frame and w the nominal stance width. It
/// rewards returning the feet side by side when standing is commanded (unitless, ∈ [0, 1]).
template <Scalar S>
struct FeetCloseXy {
  static constexpr std::string_view name = "feet_close_xy";
  S nominal_width = S(0.2);  ///< w (m)
  S sigma_sq = S(0.01);      ///< σ² (m²), σ = 10 cm
  void evaluate(const StepInputs<S>& in, Eigen::Ref<RowVecX<S>> out) const {
    for (Index j = 0; j < out.size(); ++j) {
      if (!is_standing(in, j)) {
        out[j] = S(0);
        continue;
      }
      const S ex = feet_forward_offset(in, j);
      const S ey = feet_lateral_distance(in, j) - nominal_width;
      out[j] = std::exp(-(ex * ex + ey * ey) / sigma_sq);
    }
  }
};

/// Stance-width anchor: (Δy − w)², the squared deviation of the lateral foot distance from the
/// nominal stance width (m²), at every step.
template <Scalar S>
struct StanceWidth {
  static constexpr std::string_view name = "stance_width";
  S nominal_width = S(0.2);  ///< w (m)
  void evaluate(const StepInputs<S>& in, Eigen::Ref<RowVecX<S>> out) const {
    for (Index j = 0; j < out.size(); ++j) {
      const S e = feet_lateral_distance(in, j) - nominal_width;
      out[j] = e * e;
    }
  }
};

/// Feet too near: max(0, d_min − Δy) (m), Δy the lateral foot distance; also catches crossed
/// feet (Δy < 0).
template <Scalar S>
struct FeetTooNear {
  static constexpr std::string_view name = "feet_too_near";
  S min_width = S(0.15);  ///< d_min (m)
  void evaluate(const StepInputs<S>& in, Eigen::Ref<RowVecX<S>> out) const {
    for (Index j = 0; j < out.size(); ++j)
      out[j] = std::max(S(0), min_width - feet_lateral_distance(in, j));
  }
};

/// The periodic gait clock shared by the three phase terms: leg f has phase
/// φ_f = frac(t / period + f·offset) and is in stance while φ_f < duty (unitree_rl_gym's G1
/// clock: period 0.8 s, the legs half a cycle apart, stance for 55 % of the cycle).
template <Scalar S>
struct GaitClock {
  S period = S(0.8);  ///< cycle length (s), i.e. 1.25 Hz
  S offset = S(0.5);  ///< phase lag of the right leg behind the left (cycles)
  S duty = S(0.55);   ///< stance fraction of a cycle
  /// Phase φ_f ∈ [0, 1) of foot f at episode time t (s).
  S phase(S t, Index f) const {
    const S x = t / period + S(f) * offset;
    return x - std::floor(x);
  }
  /// True when foot f is in its stance phase at time t.
  bool stance(S t, Index f) const { return phase(t, f) < duty; }
};

/// Force phase (Siekmann et al. 2021): Σ_f ±(1 − exp(−F_f² / σ_F²)), + in stance (the stance
/// foot should push) and − in swing (the swing foot should carry no load). ∈ [−2, 2].
template <Scalar S>
struct GaitForcePhase {
  static constexpr std::string_view name = "gait_force_phase";
  GaitClock<S> clock{};
  S force_scale = S(100);  ///< σ_F (N)
  void evaluate(const StepInputs<S>& in, Eigen::Ref<RowVecX<S>> out) const {
    for (Index j = 0; j < out.size(); ++j) {
      S r = 0;
      for (Index f = 0; f < 2; ++f) {
        const S x = in.foot_force(f, j) / force_scale;
        const S q = S(1) - std::exp(-x * x);
        r += clock.stance(in.episode_time(0, j), f) ? q : -q;
      }
      out[j] = r;
    }
  }
};

/// Speed phase (Siekmann et al. 2021): Σ_f ±(1 − exp(−‖v_f‖² / σ_v²)), − in stance (the stance
/// foot should not move) and + in swing (the swing foot should). ∈ [−2, 2].
template <Scalar S>
struct GaitSpeedPhase {
  static constexpr std::string_view name = "gait_speed_phase";
  GaitClock<S> clock{};
  S speed_scale = S(0.5);  ///< σ_v (m/s)
  void evaluate(const StepInputs<S>& in, Eigen::Ref<RowVecX<S>> out) const {
    for (Index j = 0; j < out.size(); ++j) {
      S r = 0;
      for (Index f = 0; f < 2; ++f) {
        const S v2 = in.foot_vel.template block<3, 1>(3 * f, j).squaredNorm();
        const S q = S(1) - std::exp(-v2 / (speed_scale * speed_scale));
        r += clock.stance(in.episode_time(0, j), f) ? -q : q;
      }
      out[j] = r;
    }
  }
};

/// Support-force phase: the stance feet should carry the body weight W, split evenly among the
/// n legs the clock puts in stance: Σ_{f in stance} min(F_f, W/n) / W ∈ [0, 1] (0 when n = 0).
template <Scalar S>
struct GaitSupportForcePhase {
  static constexpr std::string_view name = "gait_support_force_phase";
  GaitClock<S> clock{};
  S body_weight = S(32.11 * 9.81);  ///< W (N): the 12-DoF G1's 32.11 kg times g
  void evaluate(const StepInputs<S>& in, Eigen::Ref<RowVecX<S>> out) const {
    for (Index j = 0; j < out.size(); ++j) {
      const S t = in.episode_time(0, j);
      const bool st[2] = {clock.stance(t, 0), clock.stance(t, 1)};
      const int n = int(st[0]) + int(st[1]);
      S r = 0;
      for (Index f = 0; f < 2; ++f)
        if (st[f]) r += std::min(in.foot_force(f, j), body_weight / S(n)) / body_weight;
      out[j] = r;
    }
  }
};

/// Gait contact (unitree_rl_gym G1 `contact`): Σ_f [contact_f = stance_f(t)], the number of feet
/// whose contact state matches the clock (unitree's contact: vertical force > 1 N; here the
/// task's contact flag). ∈ {0, 1, 2}.
template <Scalar S>
struct GaitContact {
  static constexpr std::string_view name = "gait_contact";
  GaitClock<S> clock{};
  void evaluate(const StepInputs<S>& in, Eigen::Ref<RowVecX<S>> out) const {
    for (Index j = 0; j < out.size(); ++j) {
      S r = 0;
      for (Index f = 0; f < 2; ++f)
        r += (in.foot_contact(f, j) > S(0.5)) == clock.stance(in.episode_time(0, j), f) ? 1 : 0;
      out[j] = r;
    }
  }
};

/// Feet swing height (unitree_rl_gym G1 `feet_swing_height`): Σ_f (1 − contact_f)·(h_f − h*)²,
/// h_f the foot's height above the terrain under it (m²).
template <Scalar S>
struct FeetSwingHeight {
  static constexpr std::string_view name = "feet_swing_height";
  S target = S(0.08);  ///< h* (m), unitree_rl_gym's 0.08 for the ankle-roll link
  void evaluate(const StepInputs<S>& in, Eigen::Ref<RowVecX<S>> out) const {
    for (Index j = 0; j < out.size(); ++j) {
      S r = 0;
      for (Index f = 0; f < 2; ++f) {
        const S e = in.foot_height(f, j) - target;
        r += (S(1) - in.foot_contact(f, j)) * e * e;
      }
      out[j] = r;
    }
  }
};

/// Contact without velocity (unitree_rl_gym G1 `contact_no_vel`): Σ_f contact_f·‖v_f‖², the
/// full 3-D foot velocity of feet in contact (m²/s²).
template <Scalar S>
struct ContactNoVel {
  static constexpr std::string_view name = "contact_no_vel";
  void evaluate(const StepInputs<S>& in, Eigen::Ref<RowVecX<S>> out) const {
    for (Index j = 0; j < out.size(); ++j) {
      S r = 0;
      for (Index f = 0; f < 2; ++f)
        r += in.foot_contact(f, j) * in.foot_vel.template block<3, 1>(3 * f, j).squaredNorm();
      out[j] = r;
    }
  }
};

}  // namespace wmloco::rewards
