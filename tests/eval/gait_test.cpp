#include <catch2/catch.hpp>

#include <cmath>

#include <wmloco/eval/report.hpp>
#include <wmloco/eval/runner.hpp>

#include "eval/fake_env.hpp"

using namespace wmloco;
using namespace wmloco::eval;
using env::Termination;
using test::FakeEnv;
using test::Script;
using test::ZeroPolicy;

namespace {

constexpr double speed = 0.5;   // base speed along x [m/s]
constexpr int cycle = 50;       // steps per gait cycle (1 s): left stance first, then right
constexpr double lead = 0.1;    // a foot lands 0.1 m ahead of the base [m]

// the constructed gait: contact of foot f at step k, and the step of its latest touchdown
bool in_contact(int f, int k) { return f == 0 ? k % cycle < cycle / 2 : k % cycle >= cycle / 2; }
int last_touchdown(int f, int k) {
  const int offset = f == 0 ? 0 : cycle / 2;
  return k < offset ? -1 : offset + ((k - offset) / cycle) * cycle;
}
double base_x(int k) { return speed * double(k + 1) * FakeEnv::dt; }

// walks 10 m to the goal (reached at 20 s, step 999) on the constructed gait
Script stair_walk(int steps, Termination end) {
  return {steps, end, [](int k, StepSample& s) {
            s.base_x = base_x(k);
            s.base_y = 0.3;
            s.goal_distance = s.base_x - 9.999;  // crossed at step 999, not before
            for (int f = 0; f < 2; ++f) {
              s.contact[f] = in_contact(f, k) ? 1 : 0;
              const int td = last_touchdown(f, k);
              s.foot_x[f] = td < 0 ? -1 : base_x(td) + lead;
              s.foot_y[f] = f == 0 ? 0.4 : 0.2;
            }
            s.mechanical_power = 200;
            s.pelvis_acceleration = 3;
            s.action_rate = k % 2 == 0 ? 1 : 3;
            s.torque_ratio = 0.5;
          }};
}

ProtocolConfig smoke(int episodes) {
  ProtocolConfig c;
  c.episodes = episodes;
  c.smoke = true;
  return c;
}

}  // namespace

TEST_CASE("stride, steps per metre and the step means of a constructed gait", "[eval]") {
  FakeEnv e({{stair_walk(1000, Termination::goal_reached)}});
  ZeroPolicy p;
  const EpisodeRecord r = run_protocol(smoke(1), e, p)[0];
  REQUIRE(r.outcome == Outcome::success);
  const GaitEpisode& g = r.gait;
  // rising edges after the first sample: left at 50, 100, …, 950 (19), right at 25, …, 975 (20)
  CHECK(g.touchdowns == 39);
  CHECK(g.strides == 37);
  CHECK(g.stride_length_m == Approx(speed * cycle * FakeEnv::dt));  // 0.5 m
  const double distance = base_x(999) - base_x(0);
  CHECK(g.distance_m == Approx(distance));
  CHECK(g.steps_per_m == Approx(39 / distance));
  CHECK(g.duration_s == Approx(20.0));
  CHECK(g.pelvis_acceleration == Approx(3.0));
  CHECK(g.action_rate == Approx(2.0));
  CHECK(g.torque_ratio == Approx(0.5));
}

TEST_CASE("normalised energy of constant power is P·T / (m·g·d)", "[eval]") {
  FakeEnv e({{stair_walk(1000, Termination::goal_reached)}});
  ZeroPolicy p;
  const EpisodeRecord r = run_protocol(smoke(1), e, p)[0];
  const double distance = base_x(999) - base_x(0);
  const double expected = 200.0 * 20.0 / (FakeEnv::mass * 9.81 * distance);
  CHECK(r.gait.normalised_energy == Approx(expected));
  // the same energy over three times the distance: a third
  FakeEnv fast({{{1000, Termination::goal_reached, [](int k, StepSample& s) {
                   s.base_x = 3 * base_x(k);
                   s.goal_distance = s.base_x - 30;
                   s.mechanical_power = 200;
                 }}}});
  ZeroPolicy q;
  const EpisodeRecord f = run_protocol(smoke(1), fast, q)[0];
  CHECK(f.gait.normalised_energy == Approx(expected / 3));
}

TEST_CASE("the gait segment ends at the decision and failed episodes stay out of the means",
          "[eval]") {
  // an env that keeps walking past the goal: only the steps up to the crossing count
  FakeEnv past({{stair_walk(2000, Termination::time_out)}});
  ZeroPolicy p;
  const EpisodeRecord r = run_protocol(smoke(1), past, p)[0];
  REQUIRE(r.outcome == Outcome::success);
  CHECK(r.gait.touchdowns == 39);
  CHECK(r.crossing_time_s == Approx(20.0));

  // two episodes per env: a success and a fall with a different torque ratio
  auto falling = stair_walk(400, Termination::fall);
  auto shape = falling.shape;
  falling.shape = [shape](int k, StepSample& s) {
    shape(k, s);
    s.torque_ratio = 0.9;
  };
  FakeEnv mixed({{stair_walk(1000, Termination::goal_reached), falling}});
  ZeroPolicy q;
  const auto records = run_protocol(smoke(2), mixed, q);
  const CellSummary c = summarize({Method::wmloco, TerrainClass::stairs, Tier::easy}, records);
  CHECK(c.successes == 1);
  CHECK(c.count(Outcome::fall) == 1);
  CHECK(c.gait.episodes == 1);
  CHECK(c.gait.value(paper::GaitMetric::torque_ratio) == Approx(0.5));
  CHECK(c.gait.value(paper::GaitMetric::stride_length) == Approx(0.5));
}

TEST_CASE("evaluate_setting runs and summarises one setting", "[eval]") {
  FakeEnv e({{stair_walk(1000, Termination::goal_reached)}, {stair_walk(300, Termination::fall)}});
  ZeroPolicy p;
  const CellKey key{Method::ppo, TerrainClass::stairs, Tier::medium};
  const CellSummary c = evaluate_setting(key, smoke(4), e, p);
  CHECK(c.key == key);
  CHECK(c.episodes == 4);
  CHECK(c.successes == 2);
  CHECK(c.count(Outcome::fall) == 2);
  CHECK(c.gait.episodes == 2);
  CHECK(c.gait.value(paper::GaitMetric::steps_per_m) == Approx(39 / (base_x(999) - base_x(0))));
}
