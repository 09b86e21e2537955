#include <catch2/catch.hpp>

#include <cmath>
#include <limits>
#include <string>
#include <tuple>

#include <wmloco/rewards/manager.hpp>

#include "rewards/make_inputs.hpp"

using namespace wmloco;
using namespace wmloco::rewards;
using test::make_inputs;

namespace {

// a busy step: every term sees something non-zero in some env
StepInputs<double> busy_inputs(Index n) {
  auto in = make_inputs(n, 12, 3, 4);
  for (Index j = 0; j < n; ++j) {
    const double s = 0.1 * double(j + 1);
    in.command.col(j) << 0.5 * double(j % 2), 0.1 * s, 0.2 * double(j % 2);
    in.base_lin_vel.col(j) << 0.3 + s, -s, 0.2 * s;
    in.base_ang_vel.col(j) << s, -2 * s, 0.5;
    in.projected_gravity.col(j) << 0.1 * s, -0.05, -0.99;
    in.torso_projected_gravity.col(j) << 0.05, 0.1 * s, -0.99;
    in.base_yaw(0, j) = s;
    in.target_heading(0, j) = -s;
    in.joint_pos.col(j).setLinSpaced(-s, s);
    in.joint_vel.col(j).setConstant(2 * s);
    in.joint_vel_prev.col(j).setConstant(s);
    in.joint_torque.col(j).setLinSpaced(-20 * s, 40 * s);
    in.action.col(j).setConstant(s);
    in.foot_contact.col(j) << 1, double(j % 2);
    in.foot_force.col(j) << 300 + 300 * s, 100;
    in.foot_vel.col(j) << 0.1, s, 0.05, 0.5, 0.2, 0.1;
    in.foot_projected_gravity.col(j) << 0.1, 0.0, -0.99, 0.0, s, -0.99;
    in.foot_support_ratio.col(j) << 0.7, 1.0;
    in.foot_height.col(j) << 0.02, 0.1 + s;
    in.base_height(0, j) = 0.7 + 0.1 * s;
    in.boundary_points(0, j) = double(j);
    in.riser_points(0, j) = 2;
    in.tread_ratio(0, j) = 0.8;
    in.stone_lane.col(j) << 0, 1, -1, -2;
    in.stone_ratio(0, j) = 0.9;
    in.stone_ratio(3, j) = 0.3 * s;
    in.stone_plateau_ratio(0, j) = s;
    in.pillar_contacts(0, j) = 1;
    in.undesired_contacts(0, j) = double(j % 3);
    in.terminated(0, j) = double(j == 1);
    in.episode_time(0, j) = 0.1 * double(j);
  }
  return in;
}

// the reference: fresh terms evaluated one by one, weighted by hand
RowVecX<double> reference_total(const Schedule& s, const StepInputs<double>& in, double scale) {
  const Index n = in.command.cols();
  RowVecX<double> total = RowVecX<double>::Zero(n);
  AllTerms<double> terms{};
  std::apply(
      [&](auto&... t) {
        const auto one = [&](auto& term) {
          const ScheduleEntry* e = s.find(term.name);
          if (!e) return;
          if constexpr (StatefulRewardTerm<std::decay_t<decltype(term)>, double>) term.resize(n);
          RowVecX<double> r(n);
          term.evaluate(in, r);
          total += e->weight * scale * r;
        };
        (one(t), ...);
      },
      terms);
  return total;
}

}  // namespace

TEST_CASE("total = sum of w * r * dt over the present terms", "[rewards][manager]") {
  const Index n = 5;
  const auto in = busy_inputs(n);
  for (const Schedule& s : {stairs_schedule(), stones_schedule(), flat_schedule()}) {
    INFO(s.label);
    RewardManager<double> m({}, s, n);
    RowVecX<double> total(n);
    m.compute(in, total);
    const RowVecX<double> ref = reference_total(s, in, in.dt);
    CHECK(total.isApprox(ref, 1e-12));
    // most rows carry a signal, so the comparison is not between zeros
    const auto nonzero = (m.values().rowwise().squaredNorm().array() > 0).count();
    CHECK(nonzero + 8 >= m.values().rows());
    RewardManager<double> unscaled({.scale_by_dt = false}, s, n);
    RowVecX<double> raw(n);
    unscaled.compute(in, raw);
    CHECK(raw.isApprox(total / in.dt, 1e-12));
    CHECK(static_cast<std::size_t>(m.values().rows()) == s.entries.size());
  }
}

TEST_CASE("only_positive clips the total at zero before the termination term",
          "[rewards][manager]") {
  Schedule s{"test", {{"alive", 1.0}, {"lin_vel_z_l2", -2.0}, {"termination", -10.0}}};
  auto in = busy_inputs(3);
  in.base_lin_vel.row(2) << 0.0, 1.0, 1.0;  // env 0 earns +1, envs 1 and 2 lose 2 and gain 1
  in.terminated << 0, 0, 1;
  in.timed_out << 0, 0, 0;
  RewardManager<double> plain({.scale_by_dt = false}, s, 3), clipped(
      {.scale_by_dt = false, .only_positive = true}, s, 3);
  RowVecX<double> a(3), b(3);
  plain.compute(in, a);
  clipped.compute(in, b);
  CHECK(a[0] == Approx(1.0));
  CHECK(a[1] == Approx(-1.0));
  CHECK(a[2] == Approx(-11.0));
  CHECK(b[0] == Approx(1.0));
  CHECK(b[1] == 0.0);
  CHECK(b[2] == Approx(-10.0));  // the death penalty survives the clip
  // without a termination term the whole total is clipped
  Schedule t{"test", {{"alive", 1.0}, {"lin_vel_z_l2", -2.0}}};
  RewardManager<double> only({.scale_by_dt = false, .only_positive = true}, t, 3);
  only.compute(in, b);
  CHECK(b[2] == 0.0);
}

TEST_CASE("absent rows are not evaluated, zero rows are logged but add nothing",
          "[rewards][manager]") {
  const Index n = 3;
  auto in = busy_inputs(n);
  in.command.setZero();  // standing: the legacy stand-still row has a value
  Schedule s = stairs_schedule();
  RewardManager<double> m({}, s, n);
  CHECK(m.row_of("stone_top_contact") == -1);
  CHECK(m.row_of("termination") == -1);
  const int legacy = m.row_of("stand_still_legacy");
  REQUIRE(legacy >= 0);
  RowVecX<double> total(n), without(n);
  m.compute(in, total);
  CHECK(m.values().row(legacy).minCoeff() > 0);
  CHECK(m.episode_sums().row(legacy).isZero());
  CHECK(m.raw_episode_sums().row(legacy).isApprox(in.dt * m.values().row(legacy)));
  remove_term(s, "stand_still_legacy");
  RewardManager<double> m2({}, s, n);
  m2.compute(in, without);
  CHECK(total.isApprox(without, 1e-12));
  CHECK(m2.names().size() + 1 == m.names().size());
}

TEST_CASE("episode sums accumulate per env and reset with the mask", "[rewards][manager]") {
  const Index n = 4;
  const auto in = busy_inputs(n);
  RewardManager<double> m({}, stairs_schedule(), n);
  RowVecX<double> total(n), sum = RowVecX<double>::Zero(n);
  for (int step = 0; step < 6; ++step) {
    m.compute(in, total);
    sum += total;
  }
  // the per-term sums add up to the summed totals
  CHECK(m.episode_sums().colwise().sum().isApprox(sum, 1e-12));
  const int alive = m.row_of("alive");
  CHECK(m.episode_sums()(alive, 2) == Approx(6 * 0.5 * in.dt));
  CHECK(m.episode_sum(alive, 2) == Approx(6 * 0.5 * in.dt));
  CHECK(m.raw_episode_sums()(alive, 2) == Approx(6 * in.dt));
  // odd envs walk at 0.5 m/s: τ = 15, so 6 frames on R_1 complete it; even envs stand: τ = 50
  const auto& tread = m.term<StairTreadSequence<double>>();
  CHECK(tread.state[0].k == 0);
  CHECK(tread.state[1].k == 1);
  CHECK(tread.state[3].k == 1);
  EnvMask mask = EnvMask::Constant(n, false);
  mask[1] = true;
  m.reset(mask);
  CHECK(m.episode_sums().col(1).isZero());
  CHECK(m.raw_episode_sums().col(1).isZero());
  CHECK(m.episode_sums()(alive, 0) == Approx(6 * 0.5 * in.dt));
  CHECK(tread.state[1].k == 0);
  CHECK(tread.state[3].k == 1);
  CHECK_THROWS_AS(m.reset(EnvMask::Constant(n + 1, true)), Error);
}

TEST_CASE("the non-finite guard names the term and the env", "[rewards][manager]") {
  const Index n = 3;
  auto in = busy_inputs(n);
  in.joint_torque(4, 1) = std::numeric_limits<double>::quiet_NaN();
  RewardManager<double> m({}, stairs_schedule(), n);
  RowVecX<double> total(n);
  try {
    m.compute(in, total);
    FAIL("no throw");
  } catch (const Error& e) {
    const std::string msg = e.what();
    CHECK(msg.find("reward term 'joint_torque_l2' is not finite") != std::string::npos);
    CHECK(msg.find("for env 1") != std::string::npos);
  }
  in.joint_torque(4, 1) = 0;
  // the force phase saturates at an infinite force; the soft cap does not
  in.foot_force(0, 2) = std::numeric_limits<double>::infinity();
  RewardManager<double> stones({}, stones_schedule(), n);
  CHECK_THROWS_WITH(stones.compute(in, total),
                    Catch::Contains("'body_force_soft_cap'") && Catch::Contains("env 2"));
  RewardManager<double> off({.check_finite = false}, stones_schedule(), n);
  CHECK_NOTHROW(off.compute(in, total));
}

TEST_CASE("quarantine: a non-finite value counts as 0 for its env, the others are untouched",
          "[rewards][manager]") {
  const Index n = 3;
  const auto clean = busy_inputs(n);
  RewardManager<double> reference({}, stairs_schedule(), n);
  RowVecX<double> want(n);
  reference.compute(clean, want);
  auto in = clean;
  in.joint_torque(4, 1) = std::numeric_limits<double>::quiet_NaN();
  RewardManager<double> m({.quarantine = true}, stairs_schedule(), n);
  RowVecX<double> total(n);
  m.compute(in, total);
  // every term that reads the torque is quarantined for env 1, and only there
  REQUIRE_FALSE(m.faults().empty());
  bool torque_term = false;
  for (const auto& f : m.faults()) {
    CHECK(f.env == 1);
    CHECK(std::isnan(f.value));
    CHECK(m.values()(m.row_of(f.term), 1) == 0);
    torque_term |= f.term == "joint_torque_l2";
  }
  CHECK(torque_term);
  CHECK(total[0] == want[0]);  // bit for bit
  CHECK(total[2] == want[2]);
  // env 1's total is the sum of what is left
  double left = 0;
  for (std::size_t i = 0; i < m.weights().size(); ++i)
    left += m.weights()[i] * m.values()(Index(i), 1) * in.dt;
  CHECK(total[1] == Approx(left).epsilon(1e-12));
  CHECK(m.episode_sums().allFinite());
  m.compute(clean, total);  // faults are per step
  CHECK(m.faults().empty());
}

TEST_CASE("the manager validates its schedule and inputs", "[rewards][manager]") {
  Schedule s{"mine", {{"alive", 1.0}, {"walk_fast", 2.0}}};
  CHECK_THROWS_WITH((RewardManager<double>({}, s, 2)), Catch::Contains("valid terms"));
  s.entries = {{"alive", 1.0}, {"alive", 2.0}};
  CHECK_THROWS_WITH((RewardManager<double>({}, s, 2)), Catch::Contains("appears twice"));
  s.entries = {{"alive", std::numeric_limits<double>::infinity()}};
  CHECK_THROWS_WITH((RewardManager<double>({}, s, 2)),
                    Catch::Contains("'alive': weight must be finite"));
  CHECK_THROWS_AS((RewardManager<double>({}, stairs_schedule(), 0)), Error);
  RewardManager<double> m({}, stones_schedule(), 2);
  RowVecX<double> total(2);
  const auto in = busy_inputs(3);
  CHECK_THROWS_WITH(m.compute(in, total), Catch::Contains("expected 2 envs, got 3"));
}

TEST_CASE("the manager works in float", "[rewards][manager]") {
  const Index n = 4;
  const auto ind = busy_inputs(n);
  StepInputs<float> in;
  // the same step in float: every member cast
  in.base_lin_vel = ind.base_lin_vel.cast<float>();
  in.base_ang_vel = ind.base_ang_vel.cast<float>();
  in.projected_gravity = ind.projected_gravity.cast<float>();
  in.torso_projected_gravity = ind.torso_projected_gravity.cast<float>();
  in.base_yaw = ind.base_yaw.cast<float>();
  in.target_heading = ind.target_heading.cast<float>();
  in.command = ind.command.cast<float>();
  in.joint_pos = ind.joint_pos.cast<float>();
  in.joint_vel = ind.joint_vel.cast<float>();
  in.joint_vel_prev = ind.joint_vel_prev.cast<float>();
  in.joint_torque = ind.joint_torque.cast<float>();
  in.default_joint_pos = ind.default_joint_pos.cast<float>();
  in.joint_pos_lower = ind.joint_pos_lower.cast<float>();
  in.joint_pos_upper = ind.joint_pos_upper.cast<float>();
  in.joint_vel_limit = ind.joint_vel_limit.cast<float>();
  in.torque_limit = ind.torque_limit.cast<float>();
  in.action = ind.action.cast<float>();
  in.prev_action = ind.prev_action.cast<float>();
  in.foot_contact = ind.foot_contact.cast<float>();
  in.foot_force = ind.foot_force.cast<float>();
  in.foot_vel = ind.foot_vel.cast<float>();
  in.foot_projected_gravity = ind.foot_projected_gravity.cast<float>();
  in.foot_support_ratio = ind.foot_support_ratio.cast<float>();
  in.foot_pos = ind.foot_pos.cast<float>();
  in.foot_height = ind.foot_height.cast<float>();
  in.base_height = ind.base_height.cast<float>();
  in.boundary_points = ind.boundary_points.cast<float>();
  in.riser_points = ind.riser_points.cast<float>();
  in.tread_ratio = ind.tread_ratio.cast<float>();
  in.tread_depth = ind.tread_depth.cast<float>();
  in.stone_ratio = ind.stone_ratio.cast<float>();
  in.stone_plateau_ratio = ind.stone_plateau_ratio.cast<float>();
  in.stone_lane = ind.stone_lane.cast<float>();
  in.pillar_contacts = ind.pillar_contacts.cast<float>();
  in.undesired_contacts = ind.undesired_contacts.cast<float>();
  in.terminated = ind.terminated.cast<float>();
  in.timed_out = ind.timed_out.cast<float>();
  in.episode_time = ind.episode_time.cast<float>();
  in.dt = 0.02f;
  for (const Schedule& s : {stairs_schedule(), stones_schedule()}) {
    RewardManager<float> mf({}, s, n);
    RewardManager<double> md({}, s, n);
    RowVecX<float> tf(n);
    RowVecX<double> td(n);
    mf.compute(in, tf);
    md.compute(ind, td);
    CHECK(tf.cast<double>().isApprox(td, 1e-4));
  }
}

TEST_CASE("inputs are validated at the boundary, naming the member", "[rewards][manager]") {
  const Index n = 3;
  RowVecX<double> total(n);
  RewardManager<double> stairs({}, stairs_schedule(), n);
  RewardManager<double> stones({}, stones_schedule(), n);
  auto in = busy_inputs(n);
  in.foot_vel = MatX<double>::Zero(3, n);
  CHECK_THROWS_WITH(stairs.compute(in, total),
                    Catch::Contains("reward input foot_vel: expected 6 x 3, got 3 x 3"));
  in = busy_inputs(n);
  in.default_joint_pos = VecX<double>::Zero(11);
  CHECK_THROWS_WITH(stairs.compute(in, total), Catch::Contains("default_joint_pos"));
  in = busy_inputs(n);
  in.dt = 0;
  CHECK_THROWS_WITH(stairs.compute(in, total), Catch::Contains("dt must be > 0"));
  // a stairs task need not fill the stone inputs; the stones schedule needs them
  in = busy_inputs(n);
  in.stone_lane.resize(0, 0);
  in.stone_ratio.resize(0, 0);
  in.stone_plateau_ratio.resize(0, 0);
  CHECK_NOTHROW(stairs.compute(in, total));
  CHECK_THROWS_WITH(stones.compute(in, total), Catch::Contains("stone_lane"));
  in = busy_inputs(n);
  in.tread_ratio = MatX<double>::Zero(4, n);  // 3 regions need 6 rows
  CHECK_THROWS_WITH(stairs.compute(in, total), Catch::Contains("tread_ratio: expected 6 x 3"));
  CHECK_NOTHROW(stones.compute(in, total));
  // the G1 hip indices need at least 9 joints
  const auto six = make_inputs(n, 6);
  CHECK_THROWS_WITH(stones.compute(six, total),
                    Catch::Contains("hip_deviation: joint index 7 out of range for 6 joints"));
}

TEST_CASE("make_step_inputs sizes every member and leaves the model constants to the task",
          "[rewards][manager]") {
  auto in = make_step_inputs<float>({.envs = 8, .joints = 12, .regions = 5, .stones = 6});
  CHECK(in.tread_ratio.rows() == 10);
  CHECK(in.stone_plateau_ratio.rows() == 12);
  CHECK((in.stone_lane.array() == -2.0f).all());
  CHECK_THROWS_WITH(require_inputs(in), Catch::Contains("default_joint_pos: expected 12 x 1"));
  in.default_joint_pos = VecX<float>::Zero(12);
  in.joint_pos_lower = VecX<float>::Constant(12, -1);
  in.joint_pos_upper = VecX<float>::Constant(12, 1);
  in.joint_vel_limit = VecX<float>::Constant(12, 10);
  CHECK_THROWS_WITH(require_inputs(in), Catch::Contains("torque_limit"));
  in.torque_limit = VecX<float>::Constant(12, 88);
  CHECK_NOTHROW(require_inputs(in));
  RewardManager<float> m({}, stones_schedule(), 8);
  RowVecX<float> total(8);
  m.compute(in, total);
  // standing still as commanded: perfect tracking; every stone is padding, none pays
  CHECK(m.values().row(m.row_of("stone_top_contact")).isZero());
  CHECK(m.values().row(m.row_of("tracking_lin_vel")).isOnes());
  CHECK_THROWS_AS(make_step_inputs<float>({.envs = 0}), Error);
}
