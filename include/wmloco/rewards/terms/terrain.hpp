#pragma once
/// \file The terrain-specific terms of WM-LOCO §2.2: stair-boundary and riser-penetration counts,
/// the sequential stair-tread reward (Eq. r_tread), the stepping-stone top-contact reward and the
/// pillar-body contact penalty. The zone geometry stays in `terrain/`; these terms read the
/// per-step counts and sole-contact ratios the task derives from it.

#include <algorithm>
#include <cmath>
#include <string_view>
#include <vector>

#include <wmloco/core/check.hpp>
#include <wmloco/core/eigen.hpp>
#include <wmloco/rewards/inputs.hpp>

namespace wmloco::rewards {

/// Stair-boundary penalty r_bdry = |V_foot ∩ Z_bdry| (Eq. r_bdry): foot volume points inside the
/// flat-ground rectangles flanking a stair footprint (count).
template <Scalar S>
struct StairBoundary {
  static constexpr std::string_view name = "stair_boundary";
  void evaluate(const StepInputs<S>& in, Eigen::Ref<RowVecX<S>> out) const {
    out = in.boundary_points.row(0);
  }
};

/// Riser-penetration penalty r_riser = |V_foot ∩ Z_riser| (Eq. r_riser): foot volume points
/// inside the riser cuboids, whose upper 4 cm are excluded when the zones are built (count).
template <Scalar S>
struct RiserPenetration {
  static constexpr std::string_view name = "riser_penetration";
  void evaluate(const StepInputs<S>& in, Eigen::Ref<RowVecX<S>> out) const {
    out = in.riser_points.row(0);
  }
};

/// Sequential stair-tread reward (WM-LOCO Eq. r_tread). Per env: the current region index k, and
/// for R_k a window that opens when a foot first reaches sole-contact ratio c_min on R_k and lasts
/// τ = clip(ℓ_k / (2·v̄_cmd·Δt), τ_min, τ_max) control steps (v̄_cmd = commanded vx; τ = τ_max
/// when v̄_cmd ≤ 0). While open,
///   r = credit·ρ_seq − 0.7·max(0, ρ_other − 0.05),
/// ρ_seq the ratio of the sequence foot s, ρ_other that of the other foot. Alternation requires
/// the foot opposite to the one that completed R_{k−1}: if it lands, s is that foot with credit
/// 1; if the wrong foot lands, s is the landing foot with credit 0.3. On R_1 either foot gets
/// full credit. Only R_k is ever rewarded, so later regions earn nothing before it completes.
///
/// Frames of a window are counted from 1 (the frame it opens). Rules per step:
/// - completion: once ρ_seq ≥ c_min has been held for ≥ 0.3·τ consecutive frames of the window,
///   that frame is rewarded, k advances, the window closes and the next required foot is 1 − s;
/// - expiry: after the frame n = ⌊τ⌋ without completion the window closes and k stays; R_k
///   re-arms only once both feet are below c_min on it, so a foot parked on a tread cannot farm
///   windows, and a fresh landing opens a new window;
/// - the sequence ends at k = R or at the first region with ℓ_k ≤ 0 (padding): r = 0 after;
/// - reset: k = 0, window closed, armed, no required foot.
template <Scalar S>
struct StairTreadSequence {
  static constexpr std::string_view name = "stair_tread_sequence";
  S contact_min = S(0.5);        ///< c_min, sole-contact ratio that counts as a landing
  S wrong_foot_credit = S(0.3);  ///< credit factor of a wrong-foot landing
  S other_weight = S(0.7);       ///< weight of the other foot's overlap penalty
  S other_tolerance = S(0.05);   ///< overlap of the other foot that goes unpenalised
  S tau_min = S(5);              ///< lower clip of τ (control steps)
  S tau_max = S(50);             ///< upper clip of τ (control steps)
  S hold_fraction = S(0.3);      ///< contact must be held ≥ hold_fraction·τ frames

  /// Per-env sequence state. Saved as raw bytes (core/state_file.hpp), so it has no padding:
  /// the flags are ints, and a checkpoint's bytes depend on the state alone.
  struct EnvState {
    Index k = 0;         ///< current region index
    int open = 0;        ///< the window of R_k is open
    int armed = 1;       ///< a landing on R_k may open a window
    int required = -1;   ///< foot alternation requires on R_k (−1: either)
    int foot = 0;        ///< sequence foot s of the open window
    S credit = S(1);     ///< 1, or the wrong-foot credit
    S tau = S(0);        ///< window length τ (control steps)
    int elapsed = 0;     ///< frames since the window opened (1 on the opening frame)
    int held = 0;        ///< consecutive frames with ρ_seq ≥ c_min
  };
  static_assert(sizeof(EnvState) == sizeof(Index) + 6 * sizeof(int) + 2 * sizeof(S),
                "EnvState must not hold padding bytes");
  std::vector<EnvState> state;  ///< [N]

  void resize(Index n) { state.assign(static_cast<std::size_t>(n), EnvState{}); }
  template <class Archive>
  void state_fields(Archive& a) {
    if constexpr (requires { a.format_version(); }) {
      if (a.format_version() == 1) {  // before the flags were ints: the natural (padded) layout
        struct Padded {
          Index k;
          bool open, armed;
          int required, foot;
          S credit, tau;
          int elapsed, held;
        };
        std::vector<Padded> old(state.size());
        a.field("state", old);
        for (std::size_t j = 0; j < old.size(); ++j) {
          const Padded& o = old[j];
          state[j] = {o.k, o.open, o.armed, o.required, o.foot, o.credit, o.tau, o.elapsed, o.held};
        }
      } else {
        a.field("state", state);
      }
      for (const EnvState& st : state)  // a state read from a file indexes the regions and feet
        WMLOCO_REQUIRE(st.k >= 0 && (st.open == 0 || st.open == 1) &&
                           (st.armed == 0 || st.armed == 1) && st.required >= -1 &&
                           st.required <= 1 && (st.foot == 0 || st.foot == 1),
                       "stair_tread_sequence: a saved env state is invalid (k ", st.k, ", open ",
                       st.open, ", armed ", st.armed, ", required ", st.required, ", foot ",
                       st.foot, ")");
    } else {
      a.field("state", state);
    }
  }
  void reset(const EnvMask& mask) {
    for (Index j = 0; j < mask.size(); ++j)
      if (mask[j]) state[static_cast<std::size_t>(j)] = EnvState{};
  }

  /// τ for a region of depth ℓ (m) at commanded forward speed v (m/s) and step Δt (s).
  S window_length(S depth, S v, S dt) const {
    if (!(v > S(0))) return tau_max;
    return std::clamp(depth / (2 * v * dt), tau_min, tau_max);
  }

  /// Validates the tread inputs: tread_depth [R × N], tread_ratio [2R × N].
  void check(const StepInputs<S>& in) const {
    const Index n = in.command.cols();
    detail::require_shape(in.tread_depth, in.tread_depth.rows(), n, "tread_depth");
    detail::require_shape(in.tread_ratio, 2 * in.tread_depth.rows(), n, "tread_ratio");
  }

  void evaluate(const StepInputs<S>& in, Eigen::Ref<RowVecX<S>> out) {
    WMLOCO_CHECK_SIZE(static_cast<Index>(state.size()), out.size(), "stair_tread_sequence state");
    WMLOCO_CHECK_SIZE(in.tread_ratio.rows(), 2 * in.tread_depth.rows(), "tread_ratio rows");
    const Index regions = in.tread_depth.rows();
    for (Index j = 0; j < out.size(); ++j) {
      EnvState& st = state[static_cast<std::size_t>(j)];
      out[j] = S(0);
      if (st.k >= regions || !(in.tread_depth(st.k, j) > S(0))) continue;
      const S rho[2] = {in.tread_ratio(2 * st.k, j), in.tread_ratio(2 * st.k + 1, j)};
      if (!st.open) {
        if (!st.armed && rho[0] < contact_min && rho[1] < contact_min) st.armed = true;
        if (st.armed && (rho[0] >= contact_min || rho[1] >= contact_min)) {
          const bool both = rho[0] >= contact_min && rho[1] >= contact_min;
          const int land = both ? (st.required >= 0 ? st.required : (rho[0] >= rho[1] ? 0 : 1))
                                : (rho[0] >= contact_min ? 0 : 1);
          st.foot = land;
          st.credit = (st.required < 0 || land == st.required) ? S(1) : wrong_foot_credit;
          st.tau = window_length(in.tread_depth(st.k, j), in.command(0, j), in.dt);
          st.open = true;
          st.armed = false;
          st.elapsed = 0;
          st.held = 0;
        }
      }
      if (!st.open) continue;
      ++st.elapsed;
      const S seq = rho[st.foot], other = rho[1 - st.foot];
      out[j] = st.credit * seq - other_weight * std::max(S(0), other - other_tolerance);
      st.held = seq >= contact_min ? st.held + 1 : 0;
      if (S(st.held) >= hold_fraction * st.tau) {
        ++st.k;
        st.required = 1 - st.foot;
        st.open = false;
        st.armed = true;
      } else if (S(st.elapsed) >= std::floor(st.tau)) {
        st.open = false;
      }
    }
  }
};

/// Stepping-stone top-contact reward (WM-LOCO §2.2, stones schedule). All valid stone tops
/// (lane ≠ −2) are active at reset and each is consumed independently, in any order and by
/// either foot, by its first qualifying contact: a sole-contact ratio ≥ c_min by a foot allowed
/// on the stone (its lane's foot, or either foot on an untagged stone). Consumption pays once
///   base + plateau·ρ_plateau ∈ [0.5, 1]  (centre-plateau shaping: a centred foothold earns 1),
/// the better of the two feet if both qualify on the same step. Lane gating: every step, each
/// foot overlapping a stone tagged for the other foot costs lane_penalty·ρ (consumed or not), and
/// that contact never consumes the stone. Stateful: consumed flags, sized at the first step from
/// the stone count M, which must then stay fixed (pad tiles with fewer stones with lane −2).
template <Scalar S>
struct StoneTopContact {
  static constexpr std::string_view name = "stone_top_contact";
  S contact_min = S(0.5);     ///< c_min, sole-contact ratio that qualifies
  S base_credit = S(0.5);     ///< paid for any qualifying contact
  S plateau_credit = S(0.5);  ///< paid in proportion to the sole's overlap with the plateau
  S lane_penalty = S(0.1);    ///< per step and unit wrong-foot overlap on a lane-tagged stone

  Index envs = 0;              ///< N
  Index stones = 0;            ///< M, fixed by the first step after `resize`
  bool sized = false;          ///< the flags have been sized for M
  std::vector<char> consumed;  ///< [M·N] env-major: consumed[j·M + m]

  void resize(Index n) {
    envs = n;
    stones = 0;
    sized = false;
    consumed.clear();
  }
  /// M is fixed by the first step, so the flags' size is state too.
  template <class Archive>
  void state_fields(Archive& a) {
    a.field("stones", stones);
    a.field("sized", sized);
    a.field("consumed", consumed, /*resize=*/true);
  }
  void reset(const EnvMask& mask) {
    for (Index j = 0; j < mask.size(); ++j)
      if (mask[j])
        std::fill_n(consumed.begin() + j * stones, static_cast<std::size_t>(stones), char(0));
  }
  /// True when stone m of env j has been consumed since the env's last reset.
  bool is_consumed(Index j, Index m) const {
    return m < stones && consumed[static_cast<std::size_t>(j * stones + m)] != 0;
  }

  /// Validates the stone inputs: stone_lane [M × N], stone_ratio and stone_plateau_ratio
  /// [2M × N].
  void check(const StepInputs<S>& in) const {
    const Index n = in.command.cols(), m = in.stone_lane.rows();
    detail::require_shape(in.stone_lane, m, n, "stone_lane");
    detail::require_shape(in.stone_ratio, 2 * m, n, "stone_ratio");
    detail::require_shape(in.stone_plateau_ratio, 2 * m, n, "stone_plateau_ratio");
  }

  void evaluate(const StepInputs<S>& in, Eigen::Ref<RowVecX<S>> out) {
    WMLOCO_CHECK_SIZE(envs, out.size(), "stone_top_contact state");
    WMLOCO_CHECK_SIZE(in.stone_ratio.rows(), 2 * in.stone_lane.rows(), "stone_ratio rows");
    WMLOCO_CHECK_SIZE(in.stone_plateau_ratio.rows(), in.stone_ratio.rows(), "stone_plateau rows");
    const Index m_count = in.stone_lane.rows();
    // the stone count is fixed for a run, so this sizes the flags once
    if (!sized) {
      stones = m_count;
      consumed.assign(static_cast<std::size_t>(stones * envs), 0);
      sized = true;
    }
    WMLOCO_REQUIRE(m_count == stones, "stone_top_contact: the stone count changed from ", stones,
                   " to ", m_count, "; pad every tile to one count with lane -2");
    for (Index j = 0; j < out.size(); ++j) {
      // raw column pointers: the flag stores would otherwise force reloads of `in` each stone
      const S* ratio = &in.stone_ratio(0, j);
      const S* plateau = &in.stone_plateau_ratio(0, j);
      const S* lanes = &in.stone_lane(0, j);
      char* used = consumed.data() + j * stones;
      S r = 0;
      for (Index m = 0; m < stones; ++m) {
        const S c[2] = {ratio[2 * m], ratio[2 * m + 1]};
        // most stones are far from both feet
        if (c[0] <= S(0) && c[1] <= S(0)) continue;
        if (lanes[m] < S(-1.5)) continue;
        const int lane = lanes[m] > S(0.5) ? 1 : (lanes[m] > S(-0.5) ? 0 : -1);
        S best = 0;
        bool qualifies = false;
        for (int f = 0; f < 2; ++f) {
          if (lane >= 0 && f != lane) {
            r -= lane_penalty * c[f];
          } else if (!used[m] && c[f] >= contact_min) {
            qualifies = true;
            best = std::max(best, base_credit + plateau_credit * plateau[2 * m + f]);
          }
        }
        if (qualifies) {
          r += best;
          used[m] = 1;
        }
      }
      out[j] = r;
    }
  }
};

/// Pillar-body contact penalty: the count of robot bodies touching a stone's pillar side (input).
template <Scalar S>
struct PillarContact {
  static constexpr std::string_view name = "pillar_contact";
  void evaluate(const StepInputs<S>& in, Eigen::Ref<RowVecX<S>> out) const {
    out = in.pillar_contacts.row(0);
  }
};

}  // namespace wmloco::rewards
