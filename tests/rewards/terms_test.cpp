#include <catch2/catch.hpp>

#include <cmath>
#include <string_view>
#include <tuple>
#include <utility>

#include <wmloco/rewards/concepts.hpp>
#include <wmloco/rewards/terms.hpp>

#include "rewards/make_inputs.hpp"

using namespace wmloco;
using namespace wmloco::rewards;
using test::eval;
using test::make_inputs;

TEST_CASE("velocity tracking is exp(-err^2/0.25): 1 at zero error, e^-1 at 0.5", "[rewards]") {
  auto in = make_inputs(2);
  in.command(0, 0) = 0.8;
  in.base_lin_vel(0, 0) = 0.8;
  in.command(0, 1) = 1.0;
  in.base_lin_vel(0, 1) = 0.7;
  in.base_lin_vel(1, 1) = 0.4;  // error (0.3, -0.4), |e|^2 = 0.25
  TrackingLinVel<double> lin;
  auto r = eval(lin, in);
  CHECK(r[0] == Approx(1.0));
  CHECK(r[1] == Approx(std::exp(-1.0)));
  in.command(2, 0) = 1.0;
  in.base_ang_vel(2, 0) = 0.5;
  TrackingAngVel<double> ang;
  r = eval(ang, in);
  CHECK(r[0] == Approx(std::exp(-1.0)));
  CHECK(r[1] == Approx(1.0));
}

TEST_CASE("heading error wraps the angle difference", "[rewards]") {
  auto in = make_inputs(2);
  in.target_heading(0, 0) = 3.0;
  in.base_yaw(0, 0) = -3.0;  // 6 rad apart = 2*pi - 6 the short way
  in.target_heading(0, 1) = 0.5;
  HeadingError<double> h;
  const auto r = eval(h, in);
  CHECK(r[0] == Approx(2 * M_PI - 6.0));
  CHECK(r[1] == Approx(0.5));
}

TEST_CASE("no-progress fires when the filtered speed falls below 0.2 of the command",
          "[rewards]") {
  auto in = make_inputs(3);
  in.command.row(0).setConstant(1.0);
  in.command(0, 2) = 0.05;             // env 2: no motion command
  in.base_lin_vel(0, 1) = 1.0;         // env 1 makes full progress
  NoProgress<double> np;
  np.resize(3);
  // env 0 stands still: p̄ = (1 - α)^n from p̄ = 1, α = dt / (T + dt)
  const double alpha = 0.02 / 1.02;
  const int first = static_cast<int>(std::floor(std::log(0.2) / std::log(1 - alpha))) + 1;
  for (int n = 1; n <= first; ++n) {
    const auto r = eval(np, in);
    CHECK(r[0] == (n < first ? 0.0 : 1.0));
    CHECK(r[1] == 0.0);
    CHECK(r[2] == 0.0);
  }
  EnvMask mask = EnvMask::Constant(3, false);
  mask[0] = true;
  np.reset(mask);
  CHECK(eval(np, in)[0] == 0.0);  // fresh again after the reset
}

TEST_CASE("alive is one", "[rewards]") {
  auto in = make_inputs(3);
  Alive<double> a;
  CHECK(eval(a, in).isApproxToConstant(1.0));
}

TEST_CASE("standing anchors gate on the zero command", "[rewards]") {
  auto in = make_inputs(3);
  in.joint_pos.block(0, 0, 3, 3).setConstant(0.1);  // |q - q0|_1 = 0.3, |q - q0|^2 = 0.03
  in.command(0, 1) = 0.5;                           // env 1 walks
  in.command(2, 2) = 1.0;                           // env 2 turns in place
  StandStillLegacy<double> legacy;
  auto r = eval(legacy, in);
  CHECK(r[0] == Approx(0.3));
  CHECK(r[1] == 0.0);
  CHECK(r[2] == Approx(0.3));  // legged_gym's gate looks at xy only
  StandStillPoseExp<double> pexp;
  r = eval(pexp, in);
  CHECK(r[0] == Approx(std::exp(-0.03 / 0.25)));
  CHECK(r[1] == 0.0);
  CHECK(r[2] == 0.0);
  StandStillPoseL2<double> pl2;
  r = eval(pl2, in);
  CHECK(r[0] == Approx(0.03));
  CHECK(r[1] == 0.0);
  in.foot_contact.setOnes();
  in.foot_contact(1, 0) = 0;
  FeetContactWithoutCommand<double> fc;
  r = eval(fc, in);
  CHECK(r[0] == 0.0);  // one foot up
  CHECK(r[1] == 0.0);  // walking
  in.foot_contact(1, 0) = 1;
  CHECK(eval(fc, in)[0] == 1.0);
}

TEST_CASE("action-rate terms split by the command gate", "[rewards]") {
  auto in = make_inputs(3);
  in.action(0, 0) = 0.5;  // |Δa|^2 = 0.25
  in.action(0, 1) = 0.5;
  in.command(0, 1) = 1.0;
  ActionRateStandingExp<double> s;
  auto r = eval(s, in);
  CHECK(r[0] == Approx(1 - std::exp(-1.0)));
  CHECK(r[1] == 0.0);
  CHECK(r[2] == 0.0);  // standing and still: no penalty
  ActionRateWalkingL2<double> w;
  r = eval(w, in);
  CHECK(r[0] == 0.0);
  CHECK(r[1] == Approx(0.25));
}

TEST_CASE("air time pays t_air - 0.5 on the landing step, only when moving", "[rewards]") {
  auto in = make_inputs(2);
  in.command(0, 0) = 1.0;
  in.foot_contact.row(1).setOnes();  // right foot stays down
  FeetAirTime<double> air;
  air.resize(2);
  for (int n = 1; n <= 30; ++n) {
    const auto r = eval(air, in);
    CHECK(r[0] == 0.0);
  }
  in.foot_contact.row(0).setOnes();
  const auto r = eval(air, in);
  CHECK(r[0] == Approx(31 * 0.02 - 0.5));
  CHECK(r[1] == 0.0);  // same landing, no command
  CHECK(eval(air, in)[0] == 0.0);
}

TEST_CASE("foot slide, flat orientation and on-plane", "[rewards]") {
  auto in = make_inputs(1);
  in.foot_contact(0, 0) = 1;
  in.foot_vel.col(0) << 0.3, 0.4, 1.0, 2.0, 2.0, 0.0;
  FootSlide<double> slide;
  CHECK(eval(slide, in)[0] == Approx(0.5));
  in.foot_projected_gravity(0, 0) = 0.1;
  in.foot_projected_gravity(1, 0) = 0.2;
  in.foot_projected_gravity(3, 0) = 0.3;
  FootFlatOrientation<double> flat;
  CHECK(eval(flat, in)[0] == Approx(0.05 + 0.09));
  in.foot_contact(1, 0) = 1;
  in.foot_support_ratio(0, 0) = 1.0;
  in.foot_support_ratio(1, 0) = 0.4;
  FootOnPlane<double> plane;
  CHECK(eval(plane, in)[0] == Approx(0.6));
  in.foot_contact(1, 0) = 0;
  CHECK(eval(plane, in)[0] == Approx(0.0));
}

TEST_CASE("stance-width terms measure the lateral distance in the yaw frame", "[rewards]") {
  auto in = make_inputs(4);
  // env 1 faces +y: its left is -x
  in.base_yaw(0, 1) = M_PI / 2;
  in.foot_pos.col(1) << -0.1, 0.0, 0.0, 0.1, 0.0, 0.0;
  in.foot_pos(4, 2) = -0.2;  // env 2: width 0.3
  in.foot_pos(1, 3) = -0.15;  // env 3: crossed, width -0.05
  FeetTooNear<double> near;
  StanceWidth<double> width;
  auto r = eval(width, in);
  CHECK(r[0] == Approx(0.0).margin(1e-12));
  CHECK(r[1] == Approx(0.0).margin(1e-12));
  CHECK(r[2] == Approx(0.01));
  r = eval(near, in);
  CHECK(r[0] == 0.0);
  CHECK(r[2] == 0.0);
  CHECK(r[3] == Approx(0.2));
  FeetCloseXy<double> close;
  r = eval(close, in);
  CHECK(r[0] == Approx(1.0));
  CHECK(r[1] == Approx(1.0));
  in.foot_pos(0, 0) = 0.1;  // left foot 10 cm ahead
  CHECK(eval(close, in)[0] == Approx(std::exp(-1.0)));
  in.command(0, 0) = 1.0;
  CHECK(eval(close, in)[0] == 0.0);
}

TEST_CASE("gait clock: legs half a cycle apart, 55 % stance", "[rewards]") {
  const GaitClock<double> clock{};
  CHECK(clock.stance(0.0, 0));
  CHECK(clock.stance(0.0, 1));          // phase 0.5 < 0.55: double support
  CHECK(clock.stance(0.2, 0));          // 0.25
  CHECK_FALSE(clock.stance(0.2, 1));    // 0.75
  CHECK_FALSE(clock.stance(0.6, 0));    // 0.75
  CHECK(clock.stance(0.6, 1));          // 0.25
  CHECK(clock.phase(0.8 + 0.2, 0) == Approx(0.25));

  auto in = make_inputs(2);
  in.episode_time << 0.2, 0.6;
  in.foot_force.row(0).setConstant(100);  // left foot loaded in both envs
  GaitForcePhase<double> force;
  auto r = eval(force, in);
  CHECK(r[0] == Approx(1 - std::exp(-1.0)));   // stance foot pushes
  CHECK(r[1] == Approx(-(1 - std::exp(-1.0))));  // swing foot loaded
  in.foot_vel(3, 0) = 0.5;  // right foot moving: swing in env 0, stance in env 1
  in.foot_vel(3, 1) = 0.5;
  GaitSpeedPhase<double> speed;
  r = eval(speed, in);
  CHECK(r[0] == Approx(1 - std::exp(-1.0)));
  CHECK(r[1] == Approx(-(1 - std::exp(-1.0))));

  GaitSupportForcePhase<double> support;
  const double w = support.body_weight;
  in.episode_time << 0.2, 0.01;  // env 0 single support (left), env 1 double support
  in.foot_force.col(0) << w / 2, 0;
  in.foot_force.col(1) << w / 2, w / 2;
  r = eval(support, in);
  CHECK(r[0] == Approx(0.5));
  CHECK(r[1] == Approx(1.0));
  in.foot_force.col(0) << 2 * w, 0;
  in.foot_force.col(1) << w, 0;
  r = eval(support, in);
  CHECK(r[0] == Approx(1.0));
  CHECK(r[1] == Approx(0.5));
}

TEST_CASE("unitree's G1 gait terms: clock contact, swing height, contact velocity, base height",
          "[rewards]") {
  auto in = make_inputs(3);
  // t = 0.2: left in stance, right in swing (see the gait clock case)
  in.episode_time.setConstant(0.2);
  in.foot_contact.col(0) << 1, 0;  // both match the clock
  in.foot_contact.col(1) << 1, 1;  // the right foot should be in the air
  in.foot_contact.col(2) << 0, 1;  // both wrong
  GaitContact<double> contact;
  auto r = eval(contact, in);
  CHECK(r[0] == 2);
  CHECK(r[1] == 1);
  CHECK(r[2] == 0);

  in.foot_height.col(0) << 0.30, 0.08;  // the swing foot at the target
  in.foot_height.col(1) << 0.30, 0.18;  // a foot in contact counts nothing
  in.foot_height.col(2) << 0.03, 0.00;  // left swinging 5 cm low
  FeetSwingHeight<double> swing;
  r = eval(swing, in);
  CHECK(r[0] == Approx(0.0).margin(1e-15));
  CHECK(r[1] == Approx(0.0).margin(1e-15));
  CHECK(r[2] == Approx(0.05 * 0.05));

  in.foot_vel.col(1) << 0.1, 0.2, 0.2, 0, 0, 0.5;  // both feet in contact in env 1
  in.foot_vel.col(2) << 1, 1, 1, 0.3, 0, 0;        // env 2: only the right foot in contact
  ContactNoVel<double> slip;
  r = eval(slip, in);
  CHECK(r[0] == 0);
  CHECK(r[1] == Approx(0.09 + 0.25));
  CHECK(r[2] == Approx(0.09));

  in.base_height << 0.78, 0.68, 0.90;
  BaseHeightL2<double> height;
  r = eval(height, in);
  CHECK(r[0] == Approx(0.0).margin(1e-15));
  CHECK(r[1] == Approx(0.01));
  CHECK(r[2] == Approx(0.0144));
}

TEST_CASE("body and orientation terms", "[rewards]") {
  auto in = make_inputs(1);
  in.joint_pos(0, 0) = 5.0;  // hip pitch is not a deviation joint
  in.joint_pos(1, 0) = 0.1;
  in.joint_pos(2, 0) = 0.2;
  in.joint_pos(7, 0) = 0.3;
  HipDeviation<double> hip;
  CHECK(eval(hip, in)[0] == Approx(0.14));
  in.base_ang_vel.col(0) << 1, 2, 3;
  AngVelXyL2<double> angxy;
  CHECK(eval(angxy, in)[0] == Approx(5.0));
  in.torso_projected_gravity.col(0) << 0.1, 0.2, -0.97;
  in.projected_gravity.col(0) << 0.3, 0.0, -0.95;
  FlatOrientationL2<double> torso;
  PelvisOrientationL2<double> pelvis;
  CHECK(eval(torso, in)[0] == Approx(0.05));
  CHECK(eval(pelvis, in)[0] == Approx(0.09));
  in.base_lin_vel(2, 0) = 2.0;
  LinVelZL2<double> vz;
  CHECK(eval(vz, in)[0] == Approx(4.0));
}

TEST_CASE("joint regularisation terms", "[rewards]") {
  auto in = make_inputs(1);
  in.joint_torque(0, 0) = 2;
  in.joint_torque(1, 0) = -3;
  in.joint_vel(0, 0) = 1;
  in.joint_vel(1, 0) = 1;
  JointTorqueL2<double> tau;
  CHECK(eval(tau, in)[0] == Approx(13.0));
  MechanicalEnergy<double> energy;
  CHECK(eval(energy, in)[0] == Approx(5.0));
  JointVelL2<double> vel;
  CHECK(eval(vel, in)[0] == Approx(2.0));
  in.joint_vel_prev(0, 0) = 1 - 0.02;  // Δq̇ = 0.02 over 0.02 s: 1 rad/s^2
  in.joint_vel_prev(1, 0) = 1;
  JointAccL2<double> acc;
  CHECK(eval(acc, in)[0] == Approx(1.0));
  in.joint_pos(3, 0) = 0.5;
  UpperBodyFreeze<double> upper;
  CHECK(eval(upper, in)[0] == 0.0);  // the 12-DoF model has no upper body
  upper.joints = {3};
  CHECK(eval(upper, in)[0] == Approx(0.25));
}

TEST_CASE("soft limits at and beyond the bound", "[rewards]") {
  auto in = make_inputs(4, 2);
  in.joint_pos_lower << -1, 0;
  in.joint_pos_upper << 1, 2;  // soft ranges [-0.9, 0.9] and [0.1, 1.9]
  in.joint_pos.row(1).setConstant(1.0);
  in.joint_pos.row(0) << 0.9, 1.0, -1.2, 0.0;
  in.joint_pos(1, 3) = 0.0;
  JointPosLimits<double> pos;
  auto r = eval(pos, in);
  CHECK(r[0] == Approx(0.0).margin(1e-12));
  CHECK(r[1] == Approx(0.1));
  CHECK(r[2] == Approx(0.3));
  CHECK(r[3] == Approx(0.1));
  in.joint_vel.row(0) << 10, 10.5, 15, -10.25;  // limit 10
  JointVelLimits<double> vel;
  r = eval(vel, in);
  CHECK(r[0] == 0.0);
  CHECK(r[1] == Approx(0.5));
  CHECK(r[2] == Approx(1.0));  // excess capped at 1 rad/s
  CHECK(r[3] == Approx(0.25));
  in.joint_torque.row(0) << 100, -120, 0, 101;  // limit 100
  TorqueLimits<double> tau;
  r = eval(tau, in);
  CHECK(r[0] == 0.0);
  CHECK(r[1] == Approx(20.0));
  CHECK(r[3] == Approx(1.0));
}

TEST_CASE("contact counts, force cap and termination", "[rewards]") {
  auto in = make_inputs(3);
  in.undesired_contacts << 3, 0, 1;
  in.boundary_points << 7, 0, 2;
  in.riser_points << 0, 5, 0;
  in.pillar_contacts << 1, 0, 2;
  UndesiredContacts<double> uc;
  StairBoundary<double> bd;
  RiserPenetration<double> rs;
  PillarContact<double> pc;
  CHECK(eval(uc, in) == in.undesired_contacts);
  CHECK(eval(bd, in) == in.boundary_points);
  CHECK(eval(rs, in) == in.riser_points);
  CHECK(eval(pc, in) == in.pillar_contacts);
  in.foot_force.col(0) << 600, 400;
  in.foot_force.col(1) << 700, 800;
  BodyForceSoftCap<double> cap;
  auto r = eval(cap, in);
  CHECK(r[0] == Approx(100.0));
  CHECK(r[1] == Approx(500.0));
  CHECK(r[2] == 0.0);
  in.terminated << 1, 1, 0;
  in.timed_out << 0, 1, 0;
  Termination<double> term;
  r = eval(term, in);
  CHECK(r[0] == 1.0);
  CHECK(r[1] == 0.0);  // a time-out is not a failure
  CHECK(r[2] == 0.0);
}

namespace {
// the minimal term the concept admits
struct TermArchetype {
  static constexpr std::string_view name = "archetype";
  void evaluate(const StepInputs<double>&, Eigen::Ref<RowVecX<double>>) {}
};
struct NotATerm {
  static constexpr std::string_view name = "nothing";
};
template <class Tuple, std::size_t... I>
constexpr int count_stateful(std::index_sequence<I...>) {
  return (int(StatefulRewardTerm<std::tuple_element_t<I, Tuple>, double>) + ...);
}
}  // namespace

TEST_CASE("the term concepts admit exactly what they promise", "[rewards]") {
  STATIC_REQUIRE(RewardTerm<TermArchetype, double>);
  STATIC_REQUIRE_FALSE(RewardTerm<NotATerm, double>);
  STATIC_REQUIRE_FALSE(StatefulRewardTerm<TermArchetype, double>);
  STATIC_REQUIRE(StatefulRewardTerm<StairTreadSequence<double>, double>);
  STATIC_REQUIRE(StatefulRewardTerm<StoneTopContact<double>, double>);
  STATIC_REQUIRE(StatefulRewardTerm<FeetAirTime<double>, double>);
  STATIC_REQUIRE(StatefulRewardTerm<NoProgress<double>, double>);
  // those four are the only terms with per-env state
  STATIC_REQUIRE(count_stateful<AllTerms<double>>(std::make_index_sequence<num_terms>{}) == 4);
}
