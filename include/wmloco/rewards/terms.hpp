#pragma once
/// \file Every term of WM-LOCO's reward table (Appendix B, Table reward-terms), in the table's
/// order, as one `std::tuple` type. A schedule picks weights by name; the manager folds the tuple.

#include <array>
#include <cstddef>
#include <string_view>
#include <tuple>

#include <wmloco/rewards/terms/body.hpp>
#include <wmloco/rewards/terms/foot.hpp>
#include <wmloco/rewards/terms/task.hpp>
#include <wmloco/rewards/terms/terrain.hpp>

namespace wmloco::rewards {

/// The paper's 42 terms in the order of its table, then unitree_rl_gym's G1 gait terms.
template <Scalar S>
using AllTerms = std::tuple<
    // task tracking
    TrackingLinVel<S>, TrackingAngVel<S>, HeadingError<S>, NoProgress<S>, Alive<S>,
    // standing anchor
    StandStillLegacy<S>, StandStillPoseExp<S>, StandStillPoseL2<S>, FeetContactWithoutCommand<S>,
    // action rate / smoothness
    ActionRateStandingExp<S>, ActionRateWalkingL2<S>,
    // stair-specific
    StairBoundary<S>, RiserPenetration<S>, StairTreadSequence<S>,
    // stones-specific
    StoneTopContact<S>, PillarContact<S>,
    // periodic gait clock
    GaitForcePhase<S>, GaitSpeedPhase<S>, GaitSupportForcePhase<S>,
    // foot shaping
    FeetAirTime<S>, FootSlide<S>, FootFlatOrientation<S>, FootOnPlane<S>, FeetCloseXy<S>,
    StanceWidth<S>, FeetTooNear<S>,
    // body / orientation
    HipDeviation<S>, AngVelXyL2<S>, FlatOrientationL2<S>, PelvisOrientationL2<S>, LinVelZL2<S>,
    // joint regularisation
    JointTorqueL2<S>, JointAccL2<S>, JointVelL2<S>, MechanicalEnergy<S>, UpperBodyFreeze<S>,
    // joint safety
    JointPosLimits<S>, JointVelLimits<S>, TorqueLimits<S>, UndesiredContacts<S>,
    // soft landing / termination
    BodyForceSoftCap<S>, Termination<S>,
    // unitree_rl_gym's flat-ground G1 gait (not in the paper's table)
    BaseHeightL2<S>, GaitContact<S>, FeetSwingHeight<S>, ContactNoVel<S>>;

/// Number of terms of the paper's table (the first entries of `AllTerms`).
inline constexpr std::size_t num_paper_terms = 42;

/// Number of terms in the table.
inline constexpr std::size_t num_terms = std::tuple_size_v<AllTerms<double>>;

namespace detail {
template <class Tuple, std::size_t... I>
constexpr std::array<std::string_view, sizeof...(I)> names_of(std::index_sequence<I...>) {
  return {std::tuple_element_t<I, Tuple>::name...};
}
}  // namespace detail

/// The names of all terms, in table order (the keys of schedules and overrides).
inline constexpr std::array<std::string_view, num_terms> term_names =
    detail::names_of<AllTerms<double>>(std::make_index_sequence<num_terms>{});

/// Position of `name` in `term_names`, or −1 when it names no term.
constexpr int term_index(std::string_view name) {
  for (std::size_t i = 0; i < num_terms; ++i)
    if (term_names[i] == name) return static_cast<int>(i);
  return -1;
}

}  // namespace wmloco::rewards
