#include <catch2/catch.hpp>

#include <string>
#include <vector>

#include <wmloco/eval/runner.hpp>

#include "eval/fake_env.hpp"

using namespace wmloco;
using namespace wmloco::eval;
using env::Termination;
using test::FakeEnv;
using test::Script;
using test::walk;
using test::ZeroPolicy;

namespace {

ProtocolConfig one_episode() {
  ProtocolConfig c;
  c.episodes = 1;
  c.smoke = true;
  return c;
}

EpisodeRecord run_one(const Script& s, const ProtocolConfig& cfg = one_episode()) {
  FakeEnv e({{s}});
  ZeroPolicy p;
  const auto r = run_protocol(cfg, e, p);
  REQUIRE(r.size() == 1);
  return r[0];
}

int steps_at(double t) { return int(t / FakeEnv::dt + 0.5); }

// approaches the goal at 0.2 m/s and reaches it at t_cross; the env ends it there as a success
Script cross_at(double t_cross) {
  return {steps_at(t_cross), Termination::goal_reached, [t_cross](int, StepSample& s) {
            s.goal_distance = 0.2 * (s.episode_time - t_cross);
            s.base_x = 10 + s.goal_distance;
          }};
}

// walks at `speed` (0.5 m/s: the goal 10 m ahead at 20 s); `points` illegal foot points of the
// left foot at step `illegal_step`
Script illegal_then(int illegal_step, double points, int steps, Termination end,
                    double speed = 0.5) {
  return {steps, end, [=](int k, StepSample& s) {
            s.base_x = speed * s.episode_time;
            s.goal_distance = s.base_x - 10;
            if (k == illegal_step) s.illegal_foot_points[0] = points;
          }};
}

}  // namespace

TEST_CASE("crossing the goal line at 44.9 s is a success, at 45.1 s a failure", "[eval]") {
  const EpisodeRecord early = run_one(cross_at(44.9));
  CHECK(early.outcome == Outcome::success);
  CHECK(early.crossing_time_s == Approx(44.9));
  CHECK(run_one(cross_at(45.0)).outcome == Outcome::success);

  // the env runs longer than the protocol: the protocol's own limit cuts the episode at 45 s
  const EpisodeRecord late = run_one(cross_at(45.1));
  CHECK(late.outcome == Outcome::slow);  // it was still progressing
  CHECK(late.end_reason == Termination::time_out);
  CHECK(late.end_time_s == Approx(45.0));
  CHECK(std::isnan(late.crossing_time_s));

  ProtocolConfig longer = one_episode();
  longer.time_limit_s = 46;
  CHECK(run_one(cross_at(45.1), longer).outcome == Outcome::success);
}

TEST_CASE("a fall, the env's stuck termination and blow-ups are classified", "[eval]") {
  const EpisodeRecord fall = run_one(walk(300, Termination::fall, 0.5));
  CHECK(fall.outcome == Outcome::fall);
  CHECK(fall.end_reason == Termination::fall);
  CHECK(fall.end_time_s == Approx(6.0));
  CHECK(fall.progress_m == Approx(0.5 * (6.0 - FakeEnv::dt)));
  CHECK(run_one(walk(500, Termination::stuck, 0.0)).outcome == Outcome::stuck);
  CHECK(run_one(walk(40, Termination::blow_up, 0.5)).outcome == Outcome::blow_up);
}

TEST_CASE("a time-out without progress is stuck, with progress slow", "[eval]") {
  const int limit = steps_at(45);
  CHECK(run_one(walk(limit, Termination::time_out, 0.0)).outcome == Outcome::stuck);
  CHECK(run_one(walk(limit, Termination::time_out, 0.1)).outcome == Outcome::slow);

  // progress for the first 10 s, then standing for 35 s: no progress in the last 5 s
  const Script stops{limit, Termination::time_out, [](int, StepSample& s) {
                       s.base_x = 0.5 * std::min(s.episode_time, 10.0);
                       s.goal_distance = s.base_x - 10;
                     }};
  CHECK(run_one(stops).outcome == Outcome::stuck);

  // stops 3 s before the limit: the last window still holds progress
  const Script late_stop{limit, Termination::time_out, [](int, StepSample& s) {
                           s.base_x = 0.2 * std::min(s.episode_time, 42.0);
                           s.goal_distance = s.base_x - 10;
                         }};
  CHECK(run_one(late_stop).outcome == Outcome::slow);
}

TEST_CASE("an illegal foothold precedes other failures but not success", "[eval]") {
  const EpisodeRecord r = run_one(illegal_then(99, 3, 200, Termination::fall));
  CHECK(r.outcome == Outcome::illegal_foothold);
  CHECK(r.end_reason == Termination::fall);
  CHECK(r.first_illegal_time_s == Approx(2.0));
  CHECK(r.illegal_steps == 1);

  CHECK(run_one(illegal_then(99, 3, steps_at(45), Termination::time_out, 0.1)).outcome ==
        Outcome::illegal_foothold);
  CHECK(run_one(illegal_then(99, 3, 200, Termination::illegal_foothold)).outcome ==
        Outcome::illegal_foothold);

  const EpisodeRecord ok = run_one(illegal_then(99, 3, steps_at(20), Termination::goal_reached));
  CHECK(ok.outcome == Outcome::success);
  CHECK(ok.illegal_steps == 1);

  ProtocolConfig off = one_episode();
  off.detect_illegal_foothold = false;
  CHECK(run_one(illegal_then(99, 3, 200, Termination::fall), off).outcome == Outcome::fall);
  ProtocolConfig strict = one_episode();
  strict.illegal_min_points = 4;
  CHECK(run_one(illegal_then(99, 3, 200, Termination::fall), strict).outcome == Outcome::fall);
}

TEST_CASE("illegal footholds are counted per foot; the threshold applies to both feet together",
          "[eval]") {
  // left foot alone at step 99, right alone at 120, both at 130 (2 points each)
  const Script feet{200, Termination::fall, [](int k, StepSample& s) {
                      s.base_x = 0.5 * s.episode_time;
                      s.goal_distance = s.base_x - 10;
                      if (k == 99 || k == 130) s.illegal_foot_points[0] = 2;
                      if (k == 120 || k == 130) s.illegal_foot_points[1] = 2;
                    }};
  const EpisodeRecord r = run_one(feet);
  CHECK(r.outcome == Outcome::illegal_foothold);
  CHECK(r.illegal_steps == 3);
  CHECK(r.illegal_steps_by_foot[0] == 2);
  CHECK(r.illegal_steps_by_foot[1] == 2);
  CHECK(r.first_illegal_time_s == Approx(2.0));
  // at 4 points only step 130 (2 + 2) counts
  ProtocolConfig strict = one_episode();
  strict.illegal_min_points = 4;
  const EpisodeRecord s = run_one(feet, strict);
  CHECK(s.outcome == Outcome::illegal_foothold);
  CHECK(s.illegal_steps == 1);
  CHECK(s.illegal_steps_by_foot[0] == 1);
  CHECK(s.illegal_steps_by_foot[1] == 1);
  CHECK(s.first_illegal_time_s == Approx(131 * FakeEnv::dt));
  // needing contact: the right foot is in the air at step 120, the left in contact throughout
  Script swing = feet;
  const auto shape = feet.shape;
  swing.shape = [shape](int k, StepSample& s) {
    shape(k, s);
    s.contact[0] = 1;
    s.contact[1] = k == 120 ? 0 : 1;
  };
  ProtocolConfig contact = one_episode();
  contact.illegal_needs_contact = true;
  const EpisodeRecord c = run_one(swing, contact);
  CHECK(c.illegal_steps == 2);
  CHECK(c.illegal_steps_by_foot[0] == 2);
  CHECK(c.illegal_steps_by_foot[1] == 1);
  CHECK(run_one(swing).illegal_steps == 3);
}

TEST_CASE("the protocol needs at least 50 episodes unless smoke is set", "[eval]") {
  FakeEnv e({{walk(10, Termination::fall, 0.5)}, {walk(20, Termination::fall, 0.5)}});
  ZeroPolicy p;
  ProtocolConfig c;
  c.episodes = 49;
  CHECK_THROWS_WITH(run_protocol(c, e, p), Catch::Contains("episodes >= 50"));
  c.smoke = true;
  CHECK(run_protocol(c, e, p).size() == 49);
  c.smoke = false;
  c.episodes = 50;
  CHECK(run_protocol(c, e, p).size() == 50);
  CHECK_THROWS_WITH(validate(ProtocolConfig{.time_limit_s = 0}), Catch::Contains("time_limit_s"));
  CHECK_THROWS_WITH(validate(ProtocolConfig{.stuck_window_s = -1}),
                    Catch::Contains("stuck_window_s"));
}

TEST_CASE("an env whose time limit is shorter than 45 s is rejected", "[eval]") {
  FakeEnv e({{walk(steps_at(20), Termination::time_out, 0.1)}});
  ZeroPolicy p;
  CHECK_THROWS_WITH(run_protocol(one_episode(), e, p),
                    Catch::Contains("before the protocol's time_limit_s"));
}

TEST_CASE("an env that never ends its episodes hits max_steps", "[eval]") {
  // the episode is cut at 45 s by the protocol, so only a tiny max_steps can trip
  ProtocolConfig c = one_episode();
  c.max_steps = 100;
  FakeEnv e({{walk(1000000, Termination::time_out, 0.1)}});
  ZeroPolicy p;
  CHECK_THROWS_WITH(run_protocol(c, e, p), Catch::Contains("max_steps"));
}

TEST_CASE("kept episodes follow the (ordinal, env) order, not finish order", "[eval]") {
  // env 0: long successes; env 1: quick falls; env 2: medium stuck; each episode tagged by its
  // torque ratio = 10·env + ordinal
  auto tagged = [](Index env, int steps, Termination end, double speed) {
    std::vector<Script> list;
    for (int o = 0; o < 6; ++o)
      list.push_back({steps, end, [=](int, StepSample& s) {
                        s.base_x = speed * s.episode_time;
                        const double goal = speed * steps * FakeEnv::dt;
                        s.goal_distance = end == Termination::goal_reached ? s.base_x - goal : -5;
                        s.torque_ratio = double(10 * env + o);
                      }});
    return list;
  };
  const std::vector<std::vector<Script>> scripts{tagged(0, 400, Termination::goal_reached, 0.5),
                                                 tagged(1, 30, Termination::fall, 0.5),
                                                 tagged(2, 150, Termination::stuck, 0.0)};
  ProtocolConfig c;
  c.episodes = 8;
  c.smoke = true;
  FakeEnv e(scripts);
  ZeroPolicy p;
  const auto r = run_protocol(c, e, p);
  REQUIRE(r.size() == 8);
  int falls = 0, successes = 0;
  for (std::size_t i = 0; i < r.size(); ++i) {
    CHECK(r[i].env == Index(i % 3));
    CHECK(r[i].ordinal == Index(i / 3));
    CHECK(r[i].gait.torque_ratio == Approx(10.0 * double(i % 3) + double(i / 3)));
    falls += r[i].outcome == Outcome::fall;
    successes += r[i].outcome == Outcome::success;
  }
  // envs 0 and 1 give 3 episodes each, env 2 gives 2; finish order would keep 8 falls
  CHECK(falls == 3);
  CHECK(successes == 3);
  // the run lasts until env 0's third episode is decided
  CHECK(e.steps == 3 * 400);
  CHECK(e.resets == 1);
  REQUIRE_FALSE(p.resets.empty());
  CHECK(p.resets.front() == std::vector<Index>{0, 1, 2});
  CHECK(p.resets[1] == std::vector<Index>{1});  // env 1's first fall at step 30

  FakeEnv again(scripts);
  ZeroPolicy q;
  const auto r2 = run_protocol(c, again, q);
  for (std::size_t i = 0; i < r.size(); ++i) {
    CHECK(r2[i].outcome == r[i].outcome);
    CHECK(r2[i].end_time_s == r[i].end_time_s);
  }
}

TEST_CASE("a float env is classified like a double one", "[eval]") {
  for (double t : {44.9, 45.0, 45.1}) {
    test::FakeEnvT<float> e({{cross_at(t)}});
    test::ZeroPolicyT<float> p;
    const EpisodeRecord f = run_protocol(one_episode(), e, p)[0];
    const EpisodeRecord d = run_one(cross_at(t));
    CHECK(f.outcome == d.outcome);
    CHECK(f.end_time_s == Approx(d.end_time_s).epsilon(1e-6));
  }
}

TEST_CASE("the flat protocol: surviving 20 s is the success, the goal line does not count",
          "[eval]") {
  ProtocolConfig flat = flat_protocol();
  flat.episodes = 1;
  flat.smoke = true;
  CHECK(flat.time_limit_s == 20);
  const int limit = steps_at(20);
  // walks past the goal line at 0.5 m/s (at 20 s from 10 m ahead), tracking 0.1 m/s off
  const Script survives{limit, Termination::time_out, [](int, StepSample& s) {
                          s.base_x = 0.6 * s.episode_time;
                          s.goal_distance = s.base_x - 10;
                          s.velocity_error = 0.1;
                        }};
  const EpisodeRecord ok = run_one(survives, flat);
  CHECK(ok.outcome == Outcome::success);
  CHECK(ok.end_time_s == Approx(20.0));
  CHECK(ok.velocity_error_m_s == Approx(0.1));
  CHECK(std::isnan(ok.crossing_time_s));
  // standing still the whole time is a survival too (tracking is measured apart)
  CHECK(run_one(walk(limit, Termination::time_out, 0.0), flat).outcome == Outcome::success);
  CHECK(run_one(walk(300, Termination::fall, 0.5), flat).outcome == Outcome::fall);
  // the paper's protocol on the same walk: the goal crossing at 16.7 s is its success
  CHECK(run_one(survives).crossing_time_s == Approx(10 / 0.6).margin(FakeEnv::dt));
}
