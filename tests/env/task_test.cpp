#include <catch2/catch.hpp>

#include <cmath>
#include <filesystem>
#include <limits>
#include <string>
#include <vector>

#include <wmloco/core/rng.hpp>
#include <wmloco/env/task.hpp>
#include <wmloco/sim/reference_sim.hpp>

using namespace wmloco;

namespace {

const sim::G1& g1() {
  static const sim::G1 g = [] {
    sim::G1Config c;
    c.body_collisions = true;
    return sim::load_g1(c);
  }();
  return g;
}

// a small, fast configuration: a 2-row grid of flat and stairs tiles
env::Config small_config(Index n, int threads = 1) {
  env::Config c;
  c.num_envs = n;
  c.threads = threads;
  c.terrain.world.levels.num_rows = 2;
  c.terrain.world.levels.steps_per_row = {3, 3, 3, 3, 3, 3, 3, 3, 3, 3};
  c.terrain.world.columns = {terrain::TerrainClass::flat, terrain::TerrainClass::stairs};
  c.terrain.curriculum.num_levels = 2;
  c.terrain.curriculum.max_init_level = 1;
  return c;
}

struct Rig {
  sim::ReferenceSim sim;
  env::LocomotionTask<sim::ReferenceSim, double> task;
  env::Observations<double> obs;
  env::StepInfo<double> info;
  Rig(const env::Config& c, int sim_threads = 1)
      : sim(g1(), sim::ReferenceSimConfig{c.num_envs, 4, sim_threads}), task(c, sim) {
    task.reset_all(obs);
  }
  void step(const MatX<double>& a) { task.step(a, obs, info); }
  void hold(int steps) {
    const MatX<double> zero = MatX<double>::Zero(12, task.num_envs());
    for (int k = 0; k < steps; ++k) step(zero);
  }
};

// the G1 standing at (x, y) on ground z = 0 with the default pose, rotated by rpy
MatX<double> pose_at(double x, double y, double z, double roll = 0, double pitch = 0) {
  MatX<double> p(7, 1);
  const Quat<double> q = core::quat_from_rpy(roll, pitch, 0.0);
  p << x, y, z, q.w(), q.x(), q.y(), q.z();
  return p;
}

void place(Rig& r, Index e, const MatX<double>& pose) {
  const std::vector<Index> envs{e};
  MatX<double> joints = g1().default_pose;
  r.sim.reset(envs, pose, joints);
}

}  // namespace

static_assert(env::Env<env::LocomotionTask<sim::ReferenceSim, float>>);
static_assert(env::Env<env::LocomotionTask<sim::ReferenceSim, double>>);

TEST_CASE("spec: the paper's observation sizes for the 12-DoF G1", "[env]") {
  Rig r(small_config(2));
  const env::ObservationSpec s = r.task.spec();
  CHECK(s.proprio_frame == 12 + 12 + 3 + 3 + 12);
  CHECK(s.history == 5);
  CHECK(s.proprio == 5 * 42);
  CHECK(s.depth == 576);
  CHECK(s.amp_state == 30);
  CHECK(s.privileged == 3 + 17 * 11 + 2);
  CHECK(s.control_dt == Approx(0.02));
  CHECK(r.obs.proprio.rows() == 210);
  CHECK(r.obs.proprio.cols() == 2);
  CHECK(r.obs.depth.rows() == 576);
  CHECK(r.obs.depth.minCoeff() >= 0.0);
  CHECK(r.obs.depth.maxCoeff() <= 1.0);
}

TEST_CASE("observations: the scaled frame against hand-computed values", "[env]") {
  env::Config c = small_config(1);
  c.obs.noise_level = 0;
  Rig r(c);
  MatX<double> a = MatX<double>::Zero(12, 1);
  for (int j = 0; j < 12; ++j) a(j, 0) = 0.1 * (j - 6);
  r.step(a);
  const auto& f = r.obs.proprio_frame;
  const VecX<double> q0 = g1().default_pose;
  for (int j = 0; j < 12; ++j) {
    CHECK(f(j, 0) == Approx(r.sim.joint_pos()(j, 0) - q0[j]).margin(1e-12));
    CHECK(f(12 + j, 0) == Approx(0.05 * r.sim.joint_vel()(j, 0)).margin(1e-12));
    CHECK(f(30 + j, 0) == Approx(a(j, 0)).margin(1e-12));
  }
  for (int i = 0; i < 3; ++i)
    CHECK(f(24 + i, 0) == Approx(0.25 * r.sim.base_ang_vel_base()(i, 0)).margin(1e-12));
  const auto& qw = r.sim.base_orientation();
  const Quat<double> q(qw(0, 0), qw(1, 0), qw(2, 0), qw(3, 0));
  const Vec3<double> g = q.normalized().conjugate() * Vec3<double>(0, 0, -1);
  for (int i = 0; i < 3; ++i) CHECK(f(27 + i, 0) == Approx(g[i]).margin(1e-9));
  const auto& cmd = r.task.commands();
  CHECK(r.obs.command(0, 0) == Approx(2.0 * cmd(0, 0)));
  CHECK(r.obs.command(1, 0) == Approx(2.0 * cmd(1, 0)));
  CHECK(r.obs.command(2, 0) == Approx(0.25 * cmd(2, 0)));
  // AMP state: q, v_base, ω_base, q̇
  CHECK(r.obs.amp_state.col(0).head(12).isApprox(r.sim.joint_pos().col(0)));
  CHECK(r.obs.amp_state.col(0).segment(12, 3).isApprox(r.sim.base_lin_vel_base().col(0)));
  CHECK(r.obs.amp_state.col(0).tail(12).isApprox(r.sim.joint_vel().col(0)));
  // privileged: scaled base velocity first
  CHECK(r.obs.privileged(0, 0) == Approx(2.0 * r.sim.base_lin_vel_base()(0, 0)));
}

TEST_CASE("actions: targets are q0 + 0.25 * clipped action", "[env]") {
  env::Config c = small_config(1);
  c.action.clip = 2.0;
  Rig r(c);
  MatX<double> a = MatX<double>::Zero(12, 1);
  a(3, 0) = 50.0;  // clipped to 2
  r.step(a);
  CHECK(r.obs.proprio_frame(30 + 3, 0) == Approx(2.0));
  CHECK(r.info.action_rate(0) == Approx(2.0));
  const MatX<double> nan = MatX<double>::Constant(12, 1, std::nan(""));
  CHECK_THROWS_AS(r.step(nan), Error);
}

TEST_CASE("history: newest frame first, filled with the first frame at reset", "[env]") {
  env::Config c = small_config(1);
  c.obs.noise_level = 0;
  Rig r(c);
  const Index d = 42;
  for (int f = 1; f < 5; ++f)
    CHECK(r.obs.proprio.col(0).segment(f * d, d).isApprox(r.obs.proprio.col(0).head(d)));
  MatX<double> a = MatX<double>::Zero(12, 1);
  a(0, 0) = 0.3;
  r.step(a);
  const VecX<double> first = r.obs.proprio.col(0).head(d);
  a(0, 0) = -0.2;
  r.step(a);
  CHECK(r.obs.proprio(30, 0) == Approx(-0.2));
  CHECK(r.obs.proprio(d + 30, 0) == Approx(0.3));
  CHECK(r.obs.proprio.col(0).segment(d, d).isApprox(first));
  CHECK(r.obs.proprio_frame.col(0).isApprox(r.obs.proprio.col(0).head(d)));
  // an episode end refills the history with the new episode's first frame
  place(r, 0, pose_at(1, 1, 0.2));
  r.step(a);
  REQUIRE(r.info.reason[0] == env::Termination::fall);
  CHECK(r.obs.proprio(30, 0) == 0.0);
  for (int f = 1; f < 5; ++f)
    CHECK(r.obs.proprio.col(0).segment(f * d, d).isApprox(r.obs.proprio.col(0).head(d)));
}

TEST_CASE("commands: the standing share and the ranges", "[env]") {
  env::CommandConfig c;
  c.standing_share = 0.25;
  core::Rng rng(7);
  int standing = 0, zero_xy = 0;
  const int n = 20000;
  for (int i = 0; i < n; ++i) {
    const env::Command k = env::sample_command(c, rng);
    if (k.standing) {
      ++standing;
      CHECK(k.value.isZero());
      continue;
    }
    if (k.value.head<2>().isZero()) ++zero_xy;
    CHECK(k.value.x() >= c.vx_lo);
    CHECK(k.value.x() <= c.vx_hi);
    CHECK(std::abs(k.value.y()) <= c.vy_hi);
  }
  // binomial: std of the share is sqrt(0.25·0.75/n) ≈ 0.003
  CHECK(double(standing) / n == Approx(0.25).margin(0.015));
  CHECK(zero_xy > 0);
  c.standing_share = 1.0;
  CHECK(env::sample_command(c, rng).standing);
}

TEST_CASE("commands: standing envs have zero commands, heading turns toward +x", "[env]") {
  env::Config c = small_config(16);
  c.command.standing_share = 0.5;
  Rig r(c);
  int standing = 0;
  for (Index e = 0; e < 16; ++e) {
    if (!r.task.standing(e)) continue;
    ++standing;
    CHECK(r.task.commands().col(e).isZero());
  }
  CHECK(standing > 0);
  CHECK(standing < 16);
  r.hold(1);
  for (Index e = 0; e < 16; ++e) {
    if (r.task.standing(e)) continue;
    const auto& qw = r.sim.base_orientation();
    const Quat<double> q(qw(0, e), qw(1, e), qw(2, e), qw(3, e));
    CHECK(r.task.commands()(2, e) ==
          Approx(std::clamp(-0.5 * core::yaw_of(q.normalized()), -0.5, 0.5)).margin(1e-9));
  }
}

TEST_CASE("terminations: tilt, low height, goal, blow-up and exact time-out", "[env]") {
  env::Config c = small_config(1);
  c.termination.episode_length = 0.2;  // 10 steps
  SECTION("tilt past the limit is a fall") {
    Rig r(c);
    place(r, 0, pose_at(1.0, 4.0, 0.9, 1.3, 0));
    r.step(MatX<double>::Zero(12, 1));
    CHECK(r.info.reason[0] == env::Termination::fall);
    CHECK(r.info.terminated[0] == 1);
    CHECK(r.info.truncated[0] == 0);
    CHECK(r.task.episode_steps(0) == 0);  // reset inside step
  }
  SECTION("base below the height limit is a fall") {
    Rig r(c);
    place(r, 0, pose_at(1.0, 4.0, 0.25));
    r.step(MatX<double>::Zero(12, 1));
    CHECK(r.info.reason[0] == env::Termination::fall);
    CHECK(r.info.terminated[0] == 1);
  }
  SECTION("crossing the goal line is success, bootstrapped like a time-out") {
    Rig r(c);
    const double gx = r.task.world().tiles()[std::size_t(r.task.tile_of(0))].goal.x;
    place(r, 0, pose_at(gx + 0.05, 4.0 + r.task.world().tiles()[std::size_t(r.task.tile_of(0))]
                                             .origin.y(), 0.9));
    r.step(MatX<double>::Zero(12, 1));
    CHECK(r.info.reason[0] == env::Termination::goal_reached);
    CHECK(r.info.terminated[0] == 0);  // not a death: its future value is not cut to zero
    CHECK(r.info.truncated[0] == 1);
    CHECK(r.task.reward_inputs().timed_out(0, 0) == 1);  // no termination penalty either
    CHECK(r.info.goal_distance(0) > 0);
  }
  SECTION("without the goal line, crossing it ends nothing") {
    env::Config no_goal = c;
    no_goal.termination.goal_line = false;
    Rig r(no_goal);
    const auto& tile = r.task.world().tiles()[std::size_t(r.task.tile_of(0))];
    place(r, 0, pose_at(tile.goal.x + 0.05, 4.0 + tile.origin.y(), 0.9));
    r.step(MatX<double>::Zero(12, 1));
    CHECK(r.info.reason[0] == env::Termination::none);
  }
  SECTION("the time limit truncates at exactly its step") {
    Rig r(c);
    REQUIRE(r.task.max_episode_steps() == 10);
    for (int k = 1; k < 10; ++k) {
      r.hold(1);
      REQUIRE(r.info.reason[0] == env::Termination::none);
      CHECK(r.info.episode_time(0) == Approx(0.02 * k));
    }
    r.hold(1);
    CHECK(r.info.reason[0] == env::Termination::time_out);
    CHECK(r.info.truncated[0] == 1);
    CHECK(r.info.terminated[0] == 0);
    CHECK(r.info.episode_time(0) == Approx(0.2));
  }
}

namespace {

// the reference sim with a switch that flags env 0 as blown up
struct FlakySim : sim::ReferenceSim {
  using sim::ReferenceSim::ReferenceSim;
  std::vector<std::uint8_t> flags;
  bool blow = false;
  void step(const ConstMatRef<double>& t) { sim::ReferenceSim::step(t); }
  std::span<const std::uint8_t> blown_up() const {
    const auto base = sim::ReferenceSim::blown_up();
    auto& f = const_cast<std::vector<std::uint8_t>&>(flags);
    f.assign(base.begin(), base.end());
    if (blow) f[0] = 1;
    return f;
  }
};
static_assert(env::RobotSim<FlakySim>);

}  // namespace

TEST_CASE("terminations: the sim's blow-up flag ends the episode", "[env]") {
  env::Config c = small_config(2);
  FlakySim s(g1(), sim::ReferenceSimConfig{2, 4, 1});
  env::LocomotionTask<FlakySim, double> task(c, s);
  env::Observations<double> obs;
  env::StepInfo<double> info;
  task.reset_all(obs);
  s.blow = true;
  task.step(MatX<double>::Zero(12, 2), obs, info);
  CHECK(info.reason[0] == env::Termination::blow_up);
  CHECK(info.terminated[0] == 1);
  CHECK(info.reason[1] == env::Termination::none);
}

namespace {

// the reference sim whose torque read-back of env 1 can be replaced: by 1e200 (finite, but its
// square overflows in the torque penalty) or by NaN (a broken read-back); and whose joint
// velocity of env 1 can read 1e41 (finite in double, beyond float's range)
struct TamperedSim : sim::ReferenceSim {
  using sim::ReferenceSim::ReferenceSim;
  double env1_torque = 0;
  bool tamper = false;
  bool beyond_float = false;
  MatX<double> torque, velocity;
  const MatX<double>& joint_torque() const {
    auto& t = const_cast<MatX<double>&>(torque);
    t = sim::ReferenceSim::joint_torque();
    if (tamper) t(0, 1) = env1_torque;
    return t;
  }
  const MatX<double>& joint_vel() const {
    auto& v = const_cast<MatX<double>&>(velocity);
    v = sim::ReferenceSim::joint_vel();
    if (beyond_float) v(0, 1) = 1e41;
    return v;
  }
};
static_assert(env::RobotSim<TamperedSim>);

struct TamperedRig {
  TamperedSim sim;
  env::LocomotionTask<TamperedSim, double> task;
  env::Observations<double> obs;
  env::StepInfo<double> info;
  explicit TamperedRig(const env::Config& c)
      : sim(g1(), sim::ReferenceSimConfig{c.num_envs, 4, 1}), task(c, sim) {
    task.reset_all(obs);
  }
  void step() { task.step(MatX<double>::Zero(12, task.num_envs()), obs, info); }
};

}  // namespace

TEST_CASE("numerical faults: a non-finite reward term ends its env, the others are untouched",
          "[env][faults]") {
  env::Config c = small_config(3);
  c.randomization.push = false;
  TamperedRig clean(c), poisoned(c);
  for (int k = 0; k < 3; ++k) {
    clean.step();
    poisoned.step();
  }
  poisoned.sim.tamper = true;
  poisoned.sim.env1_torque = 1e200;
  clean.step();
  poisoned.step();
  CHECK(poisoned.info.reason[1] == env::Termination::blow_up);
  CHECK(poisoned.info.terminated[1] == 1);
  CHECK(std::isfinite(poisoned.info.reward(1)));
  CHECK(poisoned.task.episode_steps(1) == 0);  // reset inside the step
  for (const Index e : {Index(0), Index(2)}) {
    CHECK(poisoned.info.reason[std::size_t(e)] == clean.info.reason[std::size_t(e)]);
    CHECK(poisoned.info.reward(e) == clean.info.reward(e));  // bit for bit
    CHECK(poisoned.obs.proprio.col(e) == clean.obs.proprio.col(e));
  }
}

TEST_CASE("numerical faults: a non-finite action or read-back stops the step, saying where",
          "[env][faults]") {
  env::Config c = small_config(2);
  TamperedRig r(c);
  MatX<double> a = MatX<double>::Zero(12, 2);
  a(3, 1) = std::numeric_limits<double>::quiet_NaN();
  CHECK_THROWS_WITH(r.task.step(a, r.obs, r.info),
                    Catch::Contains("the action of env 1 for joint 3 (") &&
                        Catch::Contains("not finite"));
  r.sim.tamper = true;
  r.sim.env1_torque = std::numeric_limits<double>::infinity();
  CHECK_THROWS_WITH(r.step(), Catch::Contains("read-back joint_torque of env 1 is not finite"));
}

TEST_CASE("numerical faults: a non-finite observation of finite read-backs stops, saying where",
          "[env][faults]") {
  // the float observations the agent trains on: a finite double read-back beyond float's range
  // becomes infinite there (the rewards, in double, stay finite)
  env::Config c = small_config(2);
  TamperedSim sim(g1(), sim::ReferenceSimConfig{c.num_envs, 4, 1});
  env::LocomotionTask<TamperedSim, float> task(c, sim);
  env::Observations<float> obs;
  env::StepInfo<float> info;
  task.reset_all(obs);
  const MatX<float> still = MatX<float>::Zero(12, 2);
  task.step(still, obs, info);
  REQUIRE(obs.proprio.allFinite());
  sim.beyond_float = true;
  CHECK_THROWS_WITH(task.step(still, obs, info),
                    Catch::Contains("the observation proprio of env 1 is not finite (row 12"));
}

TEST_CASE("curriculum: up on good scores, down on poor ones", "[env]") {
  env::Config c = small_config(4);
  c.termination.episode_length = 0.2;
  c.randomization.push = false;
  SECTION("standing commands tracked: every env moves up (or re-spreads from the top)") {
    c.command.standing_share = 1.0;
    Rig r(c);
    std::vector<int> before;
    for (Index e = 0; e < 4; ++e) before.push_back(r.task.level(e));
    r.hold(10);
    for (Index e = 0; e < 4; ++e) {
      REQUIRE(r.info.reason[std::size_t(e)] == env::Termination::time_out);
      CHECK(r.info.episode_xy_tracking(e) > 0.75);
      CHECK(r.info.episode_yaw_tracking(e) > 0.5);
      if (before[std::size_t(e)] == 0) CHECK(r.task.level(e) == 1);
      CHECK(r.info.terrain_level(e) == r.task.level(e));
    }
  }
  SECTION("a 1 m/s command not followed: every env moves down (clamped at 0)") {
    c.command.standing_share = 0.0;
    c.command.vx_lo = c.command.vx_hi = 1.0;
    c.command.vy_lo = c.command.vy_hi = 0.0;
    Rig r(c);
    std::vector<int> before;
    for (Index e = 0; e < 4; ++e) before.push_back(r.task.level(e));
    r.hold(10);
    for (Index e = 0; e < 4; ++e) {
      CHECK(r.info.episode_xy_tracking(e) < 0.5);
      CHECK(r.task.level(e) == std::max(0, before[std::size_t(e)] - 1));
    }
  }
}

TEST_CASE("curriculum: an episode that reaches the goal is scored over its own time", "[env]") {
  // 10-step episodes; the goal is crossed at step 3 while tracking the standing command, which
  // scores 0.3 over T_max (a demotion) and about 1 over the episode's own 0.06 s (a promotion)
  env::Config c = small_config(1);
  c.termination.episode_length = 0.2;
  c.randomization.push = false;
  c.command.standing_share = 1.0;
  c.terrain.curriculum.max_init_level = 0;
  Rig r(c);
  REQUIRE(r.task.level(0) == 0);
  r.hold(2);
  const auto& tile = r.task.world().tiles()[std::size_t(r.task.tile_of(0))];
  place(r, 0, pose_at(tile.goal.x + 0.05, 4.0 + tile.origin.y(), 0.8));
  r.hold(1);
  REQUIRE(r.info.reason[0] == env::Termination::goal_reached);
  CHECK(r.info.episode_xy_tracking(0) > 0.75);
  CHECK(r.info.episode_xy_tracking(0) <= 1.0 + 1e-12);
  CHECK(r.info.episode_yaw_tracking(0) > 0.5);
  CHECK(r.task.level(0) == 1);
}

TEST_CASE("domain randomisation: on in training, off in evaluation", "[env]") {
  env::Config c = small_config(4);
  c.randomization.push_interval = 0.04;
  {
    Rig r(c);
    for (Index e = 0; e < 4; ++e) {
      CHECK(r.task.friction_of(e) >= 0.1);
      CHECK(r.task.friction_of(e) <= 1.25);
      CHECK(r.task.added_mass_of(e) >= -1.0);
      CHECK(r.task.added_mass_of(e) <= 3.0);
      CHECK(r.sim.state(e).base_mass ==
            Approx(g1().model.bodies[0].inertia.mass + r.task.added_mass_of(e)));
    }
    r.hold(2);
    CHECK(r.task.pushes() == 4);
  }
  env::Config e = env::evaluation_config(terrain::Tier::easy, terrain::TerrainClass::stairs, c);
  e.num_envs = 4;
  Rig r(e);
  CHECK(r.task.config().termination.episode_length == 45.0);
  CHECK(r.task.max_episode_steps() == 2250);
  r.hold(2);
  CHECK(r.task.pushes() == 0);
  for (Index k = 0; k < 4; ++k) {
    CHECK(std::isnan(r.task.friction_of(k)));
    CHECK(r.sim.state(k).base_mass == g1().model.bodies[0].inertia.mass);
  }
  CHECK(r.task.world().tiles().size() == 1);
}

TEST_CASE("evaluation tiers keep the paper's laws whatever the training grid used", "[env]") {
  env::Config c = small_config(4);
  c.terrain.world.columns = {terrain::TerrainClass::stairs};
  c.terrain.world.levels.num_rows = 2;  // a gentler, shorter training grid
  c.terrain.curriculum.num_levels = 2;
  c.terrain.world.levels.riser_base = 0.02;
  c.terrain.world.levels.riser_slope = 0.18;
  {
    Rig r(c);
    for (const auto& t : r.task.world().tiles())
      CHECK(t.params.riser == Approx(0.02 + 0.18 * t.params.difficulty));
  }
  env::Config e = env::evaluation_config(terrain::Tier::easy, terrain::TerrainClass::stairs, c);
  Rig r(e);
  const double riser = r.task.world().tiles().at(0).params.riser;
  CHECK(riser >= 0.092);  // Table tier-dims, Easy: 9.2-10.4 cm
  CHECK(riser <= 0.104);
}

TEST_CASE("determinism: the same seed gives the same run on 1 and 2 threads", "[env][threads]") {
  auto run = [](int threads) {
    env::Config c = small_config(4, threads);
    c.termination.episode_length = 0.1;
    c.randomization.push_interval = 0.06;
    c.action.noise_std = 0.05;
    Rig r(c, threads);
    core::Rng rng(3);
    MatX<double> a(12, 4), out(210 + 576 + 30 + 1, 4 * 0 + 4);
    MatX<double> trace = MatX<double>::Zero(1, 4);
    for (int k = 0; k < 12; ++k) {
      for (Index i = 0; i < a.size(); ++i) a.data()[i] = 0.3 * rng.normal<double>();
      r.step(a);
      trace += r.info.reward;
    }
    out << r.obs.proprio, r.obs.depth, r.obs.amp_state, trace;
    return out;
  };
  const MatX<double> one = run(1), two = run(2);
  CHECK(one == two);
}

TEST_CASE("shards: envs [2, 4) of a batch of 4 step exactly as a task of those two envs",
          "[env][shard]") {
  env::Config c = small_config(4);
  c.termination.episode_length = 0.1;  // resets, curriculum moves and new commands
  c.randomization.push_interval = 0.06;
  c.action.noise_std = 0.05;
  c.obs.noise_level = 1.0;
  env::Config half = c;
  half.num_envs = 2;
  half.first_env = 2;
  half.total_envs = 4;
  Rig whole(c), shard(half);
  core::Rng rng(8);
  MatX<double> a(12, 4);
  for (int k = 0; k < 12; ++k) {
    for (Index i = 0; i < a.size(); ++i) a.data()[i] = 0.3 * rng.normal<double>();
    whole.step(a);
    shard.step(a.rightCols(2));
    CHECK(shard.obs.proprio == whole.obs.proprio.rightCols(2));
    CHECK(shard.obs.depth == whole.obs.depth.rightCols(2));
    CHECK(shard.info.reward == whole.info.reward.rightCols(2));
  }
  for (Index e = 0; e < 2; ++e) {
    CHECK(shard.task.level(e) == whole.task.level(e + 2));
    CHECK(shard.task.commands().col(e) == whole.task.commands().col(e + 2));
  }
  half.first_env = 3;
  CHECK_THROWS_WITH(env::validate(half), Catch::Contains("first_env (3)"));
}

TEST_CASE("checkpoint: a restored task continues bit-exactly", "[env][checkpoint]") {
  const auto dir = std::filesystem::temp_directory_path() / "wmloco_task_state";
  std::filesystem::create_directories(dir);
  auto column = GENERATE(terrain::TerrainClass::stairs, terrain::TerrainClass::stones);
  env::Config c = small_config(4);
  c.terrain.world.columns = {terrain::TerrainClass::flat, column};
  if (column == terrain::TerrainClass::stones) c.schedule = "stones";
  c.termination.episode_length = 0.3;  // several resets, curriculum moves and commands
  c.randomization.push_interval = 0.1;
  c.action.noise_std = 0.05;
  c.obs.noise_level = 1;
  core::Rng rng(11);
  auto draw = [&rng] {
    MatX<double> a(12, 4);
    for (Index i = 0; i < a.size(); ++i) a.data()[i] = 0.5 * rng.normal<double>();
    return a;
  };
  Rig straight(c);
  for (int k = 0; k < 20; ++k) straight.step(draw());
  straight.task.save_state(dir.string(), straight.obs);
  std::vector<MatX<double>> actions;
  for (int k = 0; k < 25; ++k) actions.push_back(draw());
  // a fresh task (another process, after a resume) restored from the file
  Rig resumed(c);
  resumed.hold(3);  // its own different state, overwritten by the load
  resumed.task.load_state(dir.string(), resumed.obs);
  CHECK(resumed.obs.proprio == straight.obs.proprio);
  CHECK(resumed.obs.depth == straight.obs.depth);
  for (const auto& a : actions) {
    straight.step(a);
    resumed.step(a);
    REQUIRE(resumed.info.reward == straight.info.reward);
    REQUIRE(resumed.info.terminated == straight.info.terminated);
    for (Index e = 0; e < 4; ++e)  // the sums are written for the envs that ended
      if (straight.info.reason[std::size_t(e)] != env::Termination::none)
        REQUIRE(resumed.info.episode_term_sums.col(e) == straight.info.episode_term_sums.col(e));
    REQUIRE(resumed.info.terrain_level == straight.info.terrain_level);
    REQUIRE(resumed.obs.proprio == straight.obs.proprio);
    REQUIRE(resumed.obs.depth == straight.obs.depth);
    REQUIRE(resumed.obs.command == straight.obs.command);
  }
  CHECK(straight.task.pushes() > 0);
  // a state of another configuration is refused, naming the field
  Rig other(small_config(3));
  CHECK_THROWS_WITH(other.task.load_state(dir.string(), other.obs),
                    Catch::Contains("task/rngs") && Catch::Contains("another configuration"));
}

TEST_CASE("logs: per-term episode sums add up to the episode's reward", "[env]") {
  env::Config c = small_config(2);
  c.termination.episode_length = 0.3;
  Rig r(c);
  RowVecX<double> total = RowVecX<double>::Zero(2);
  for (int k = 0; k < 15; ++k) {
    r.hold(1);
    total += r.info.reward;
  }
  REQUIRE(r.info.reason[0] == env::Termination::time_out);
  REQUIRE(r.info.term_names.size() == std::size_t(r.info.episode_term_sums.rows()));
  CHECK(r.info.term_names.front() == "tracking_lin_vel");
  for (Index e = 0; e < 2; ++e)
    CHECK(r.info.episode_term_sums.col(e).sum() == Approx(total(e)).epsilon(1e-9));
}

TEST_CASE("measurements: base, feet, power and AMP transition are filled", "[env]") {
  Rig r(small_config(1));
  const MatX<double> amp0 = r.obs.amp_state;
  r.hold(1);
  CHECK(r.info.base_position.col(0).isApprox(r.sim.base_position().col(0)));
  const Index lf = env::body_index(r.sim, "left_ankle_roll_link");
  CHECK(r.info.foot_position.col(0).head(3).isApprox(r.sim.body_positions().col(0).segment(
      3 * lf, 3)));
  double power = 0;
  for (int j = 0; j < 12; ++j)
    power += std::abs(r.sim.joint_torque()(j, 0) * r.sim.joint_vel()(j, 0));
  CHECK(r.info.mechanical_power(0) == Approx(power));
  CHECK(r.info.amp_transition.col(0).head(30).isApprox(amp0.col(0)));
  CHECK(r.info.amp_transition.col(0).tail(30).isApprox(r.obs.amp_state.col(0)));
  CHECK(r.info.torque_ratio(0) > 0);
}

TEST_CASE("the step before: foot velocity, pelvis acceleration, action rate against it",
          "[env]") {
  Rig r(small_config(2));
  const double dt = r.task.spec().control_dt;
  MatX<double> a1 = MatX<double>::Constant(12, 2, 0.3), a2 = MatX<double>::Constant(12, 2, -0.2);
  a1(0, 1) = 0.5;
  r.step(a1);
  const MatX<double> feet = r.info.foot_position;
  const MatX<double> joint_vel = r.sim.joint_vel();
  const MatX<double> base_vel = r.sim.base_lin_vel_world();
  r.step(a2);
  const rewards::StepInputs<double>& in = r.task.reward_inputs();
  CHECK(in.prev_action.isApprox(a1));
  CHECK(in.action.isApprox(a2));
  CHECK(in.joint_vel_prev.isApprox(joint_vel));
  CHECK_FALSE(in.joint_vel.isApprox(joint_vel));
  for (Index e = 0; e < 2; ++e) {
    const MatX<double> foot_vel = (r.info.foot_position.col(e) - feet.col(e)) / dt;
    CHECK(in.foot_vel.col(e).isApprox(foot_vel));
    CHECK(r.info.pelvis_acceleration(e) ==
          Approx((r.sim.base_lin_vel_world().col(e) - base_vel.col(e)).norm() / dt));
    CHECK(r.info.action_rate(e) == Approx((a2.col(e) - a1.col(e)).norm()));
  }
}

TEST_CASE("config: bad fields are named", "[env]") {
  env::Config c = small_config(1);
  c.command.standing_share = 1.5;
  CHECK_THROWS_WITH(env::validate(c), Catch::Contains("standing_share"));
  c = small_config(1);
  c.robot.vel_limit.pop_back();
  CHECK_THROWS_WITH(env::validate(c), Catch::Contains("robot limits"));
  c = small_config(1);
  c.schedule = "hills";
  CHECK_THROWS_WITH(env::validate(c), Catch::Contains("schedule"));
  c = small_config(3);
  sim::ReferenceSim s(g1(), sim::ReferenceSimConfig{2, 4, 1});
  CHECK_THROWS_WITH((env::LocomotionTask<sim::ReferenceSim>(c, s)), Catch::Contains("num_envs"));
}

TEST_CASE("reward inputs: a foot on a stair tread fills that tread's ratio", "[env]") {
  env::Config c = env::evaluation_config(terrain::Tier::easy, terrain::TerrainClass::stairs);
  Rig r(c);
  const auto& tile = r.task.world().tiles()[0];
  REQUIRE(tile.zones.treads.size() >= 2);
  const auto& tread = tile.zones.treads[0];
  place(r, 0, pose_at(tread.rect.center().x() - 0.03, tread.rect.center().y(),
                      tread.top_z + 0.785));
  r.hold(10);
  REQUIRE(r.info.reason[0] == env::Termination::none);
  const auto& in = r.task.reward_inputs();
  REQUIRE(in.tread_depth.rows() == Index(tile.zones.treads.size()));
  CHECK(in.tread_depth(0, 0) == Approx(tread.depth));
  for (int f = 0; f < 2; ++f) {
    CHECK(in.foot_contact(f, 0) == 1.0);
    CHECK(in.tread_ratio(f, 0) > 0.9);   // row 2·0 + f
    CHECK(in.tread_ratio(2 + f, 0) == 0.0);
    CHECK(in.foot_support_ratio(f, 0) > 0.9);
  }
  CHECK(in.riser_points(0, 0) == 0);
  CHECK(r.info.illegal_foot_points.col(0).sum() == 0);
}

TEST_CASE("privileged heights on flat ground are clip(z - 0.5) * 5", "[env]") {
  env::Config c = env::evaluation_config(terrain::Tier::easy, terrain::TerrainClass::flat);
  Rig r(c);
  r.hold(3);
  const double z = r.sim.base_position()(2, 0);
  for (Index k = 3; k < 3 + 17 * 11; ++k)
    CHECK(r.obs.privileged(k, 0) == Approx(std::clamp(z - 0.5, -1.0, 1.0) * 5.0));
  CHECK(r.obs.privileged(3 + 187, 0) == 1.0);  // left foot in contact
}

TEST_CASE("schedule: chosen by config and changed by overrides", "[env]") {
  env::Config c = small_config(1);
  c.reward_overrides = {"rewards.alive=none", "rewards.tracking_lin_vel = 2.5"};
  Rig r(c);
  const auto& names = r.task.term_names();
  CHECK(std::find(names.begin(), names.end(), "alive") == names.end());
  CHECK(std::find(names.begin(), names.end(), "stair_tread_sequence") != names.end());
  env::Config s = env::evaluation_config(terrain::Tier::easy, terrain::TerrainClass::stones);
  Rig st(s);
  const auto& sn = st.task.term_names();
  CHECK(std::find(sn.begin(), sn.end(), "stone_top_contact") != sn.end());
  c.reward_overrides = {"rewards.no_such_term=1"};
  sim::ReferenceSim bad(g1(), sim::ReferenceSimConfig{1, 4, 1});
  CHECK_THROWS_WITH((env::LocomotionTask<sim::ReferenceSim>(c, bad)),
                    Catch::Contains("no_such_term"));
}

TEST_CASE("terminations: no progress under a moving command is stuck", "[env]") {
  env::Config c = small_config(1);
  c.termination.stuck = true;
  c.termination.stuck_window = 0.1;  // 5 steps
  c.command.standing_share = 0;
  c.command.vx_lo = c.command.vx_hi = 1.0;
  c.randomization.push = false;
  Rig r(c);
  for (int k = 1; k < 5; ++k) {
    r.hold(1);
    REQUIRE(r.info.reason[0] == env::Termination::none);
  }
  r.hold(1);
  CHECK(r.info.reason[0] == env::Termination::stuck);
  CHECK(r.info.terminated[0] == 1);
}

namespace {

// the reference sim declaring no randomisation support
struct BareSim : sim::ReferenceSim {
  using sim::ReferenceSim::ReferenceSim;
  static constexpr env::SimCapabilities capabilities{false, false, false};
};
static_assert(env::RobotSim<BareSim>);

}  // namespace

TEST_CASE("randomisation the sim lacks: skipped, or an error when strict", "[env]") {
  env::Config c = small_config(1);
  BareSim s(g1(), sim::ReferenceSimConfig{1, 4, 1});
  env::LocomotionTask<BareSim, double> task(c, s);
  env::Observations<double> obs;
  task.reset_all(obs);
  CHECK(std::isnan(task.friction_of(0)));
  CHECK(std::isnan(task.added_mass_of(0)));
  c.randomization.strict = true;
  CHECK_THROWS_WITH((env::LocomotionTask<BareSim, double>(c, s)), Catch::Contains("friction"));
}

TEST_CASE("blind, with the gait phase: no depth, sin/cos of the clock in every frame", "[env]") {
  env::Config c = small_config(2);
  c.blind = true;
  c.obs.gait_phase = true;
  c.obs.noise_level = 0;
  Rig r(c);
  const env::ObservationSpec s = r.task.spec();
  CHECK(s.depth == 0);
  CHECK(s.depth_height == 0);
  CHECK(s.proprio_frame == 42 + 2);
  CHECK(r.obs.depth.rows() == 0);
  const rewards::GaitClock<double> clock{};
  for (int k = 1; k <= 7; ++k) {
    r.hold(1);
    const double phi = clock.phase(0.02 * k, 0);
    for (Index e = 0; e < 2; ++e) {
      CHECK(r.obs.proprio_frame(42, e) == Approx(std::sin(2 * M_PI * phi)));
      CHECK(r.obs.proprio_frame(43, e) == Approx(std::cos(2 * M_PI * phi)));
    }
  }
  // the action block stays where it was, before the phase
  MatX<double> a = MatX<double>::Constant(12, 2, 0.3);
  r.step(a);
  CHECK(r.obs.proprio_frame(30, 0) == Approx(0.3));
  CHECK(r.obs.proprio_frame(41, 1) == Approx(0.3));
}

TEST_CASE("reward inputs: base and foot heights above the terrain; the tracking error", "[env]") {
  env::Config c = small_config(1);
  Rig r(c);
  r.hold(2);
  const auto& in = r.task.reward_inputs();
  const auto& pos = r.sim.base_position();
  const double ground = r.task.world().height_at(pos(0, 0), pos(1, 0));
  CHECK(in.base_height(0, 0) == Approx(pos(2, 0) - ground));
  for (int f = 0; f < 2; ++f) {
    const double x = in.foot_pos(3 * f, 0), y = in.foot_pos(3 * f + 1, 0);
    CHECK(in.foot_height(f, 0) == Approx(in.foot_pos(3 * f + 2, 0) -
                                         r.task.world().height_at(x, y)));
  }
  const auto& v = r.sim.base_lin_vel_base();
  const auto& cmd = r.task.commands();
  CHECK(r.info.velocity_error(0) ==
        Approx(std::hypot(cmd(0, 0) - v(0, 0), cmd(1, 0) - v(1, 0))));
}

TEST_CASE("reset poses: q0 scaled per joint within the range, exactly q0 by default", "[env]") {
  env::Config c = small_config(8);
  Rig exact(c);
  for (Index e = 0; e < 8; ++e)
    CHECK(exact.sim.joint_pos().col(e).isApprox(g1().default_pose, 1e-12));
  c.robot.init_pose_scale_lo = 0.5;
  c.robot.init_pose_scale_hi = 1.5;
  Rig scaled(c);
  bool differs = false;
  for (Index e = 0; e < 8; ++e)
    for (Index j = 0; j < 12; ++j) {
      const double q0 = g1().default_pose[j], q = scaled.sim.joint_pos()(j, e);
      CHECK(std::abs(q) >= 0.5 * std::abs(q0) - 1e-12);
      CHECK(std::abs(q) <= 1.5 * std::abs(q0) + 1e-12);
      differs = differs || std::abs(q - q0) > 1e-6;
    }
  CHECK(differs);
  c.robot.init_pose_scale_lo = 2.0;
  c.robot.init_pose_scale_hi = 1.0;
  CHECK_THROWS_WITH(env::validate(c), Catch::Contains("init_pose_scale"));
}

TEST_CASE("the flat evaluation config: one flat tile, 20 s, drawn commands, no goal line",
          "[env]") {
  env::Config c = small_config(4);
  c.terrain.world.levels.num_rows = 1;  // as the flat training configuration has it
  c.terrain.curriculum.num_levels = 1;
  const env::Config e = env::flat_evaluation_config(c, 3);
  CHECK(e.evaluation);
  CHECK_FALSE(e.terrain.grid);
  CHECK(e.terrain.eval_class == terrain::TerrainClass::flat);
  CHECK(e.termination.episode_length == 20.0);
  CHECK_FALSE(e.termination.goal_line);
  CHECK(e.schedule == "flat");
  CHECK_FALSE(e.command.heading_command);
  CHECK(e.command.vx_lo == 0.3);
  CHECK(e.command.vx_hi == 1.0);
  CHECK(e.command.standing_share == 0);
  Rig r(e);
  for (int k = 0; k < 5; ++k) {
    r.hold(1);
    for (Index j = 0; j < 4; ++j) {
      CHECK(r.task.commands()(0, j) >= 0.3);
      CHECK(std::abs(r.task.commands()(2, j)) <= 0.5);
    }
  }
}
