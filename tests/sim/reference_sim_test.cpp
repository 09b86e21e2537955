#include <catch2/catch.hpp>

#include <wmloco/core/rng.hpp>
#include <wmloco/sim/reference_sim.hpp>

#include "fixtures.hpp"

using namespace wmloco;
using sim::Vec3d;
using sim::Quatd;

namespace {

sim::G1 g1(double gain_scale = 8) {
  sim::G1Config cfg;
  cfg.mjcf_path = sim::test::g1_path();
  cfg.gain_scale = gain_scale;
  return sim::load_g1(cfg);
}

std::vector<core::Aabb<double>> flat() { return {{Vec3d(-50, -50, -1), Vec3d(50, 50, 0)}}; }

// resets every env to the default standing pose, env e at x = e (independent spots)
void reset_all(sim::ReferenceSim& s, const sim::G1& g) {
  const Index n = s.num_envs();
  MatX<double> pose(7, n), joints(12, n);
  std::vector<Index> envs;
  for (Index e = 0; e < n; ++e) {
    const VecX<double> q =
        sim::standing_configuration(g, g.default_pose, 0, 0.001, Vec2<double>(double(e), 0));
    pose.col(e) = q.head<7>();
    joints.col(e) = g.default_pose;
    envs.push_back(e);
  }
  s.reset(envs, pose, joints);
}

// 25 control steps of random targets around the default pose, then the full state
MatX<double> rollout(int threads, Index n, std::uint64_t seed) {
  const sim::G1 g = g1();
  sim::ReferenceSim s(g, {.num_envs = n, .decimation = 4, .threads = threads});
  s.load_terrain(flat(), 1.0);
  reset_all(s, g);
  core::Rng rng(seed, 0);
  MatX<double> targets(12, n);
  for (int t = 0; t < 25; ++t) {
    for (Index e = 0; e < n; ++e)
      for (Index j = 0; j < 12; ++j) targets(j, e) = g.default_pose[j] + 0.2 * rng.normal<double>();
    s.step(targets);
  }
  MatX<double> state(19 + 18, n);
  for (Index e = 0; e < n; ++e) {
    state.col(e).head(19) = s.state(e).q;
    state.col(e).tail(18) = s.state(e).v;
  }
  return state;
}

}  // namespace

TEST_CASE("ReferenceSim: same seed gives bit-identical states on 1 and 2 threads",
          "[sim][reference_sim][threads]") {
  const MatX<double> one = rollout(1, 5, 42);
  const MatX<double> two = rollout(2, 5, 42);
  CHECK((one.array() == two.array()).all());
  // and the rollout is not trivially constant: another seed moves the robots differently
  const MatX<double> other = rollout(1, 5, 43);
  CHECK((one - other).cwiseAbs().maxCoeff() > 1e-3);
}

TEST_CASE("ReferenceSim read-backs agree with the physics state", "[sim][reference_sim]") {
  const sim::G1 g = g1();
  sim::ReferenceSim s(g, {.num_envs = 2});
  s.load_terrain(flat(), 1.0);
  reset_all(s, g);
  CHECK(s.physics_dt() == 0.005);
  CHECK(s.decimation() == 4);
  CHECK(s.num_joints() == 12);
  CHECK(s.joint_names()[3] == "left_knee_joint");
  MatX<double> targets(12, 2);
  targets << g.default_pose, g.default_pose;
  for (int t = 0; t < 25; ++t) s.step(targets);  // settle
  s.push(1, Vec3d(0.5, 0, 0));
  s.step(targets);
  CHECK(s.time()[0] == Approx(26 * 0.02));
  for (Index e = 0; e < 2; ++e) {
    const sim::ReferenceSim::EnvState& d = s.state(e);
    const Quatd rot(d.q[3], d.q[4], d.q[5], d.q[6]);
    CHECK((s.base_lin_vel_world().col(e) - rot * s.base_lin_vel_base().col(e)).norm() < 1e-12);
    CHECK((s.base_ang_vel_world().col(e) - rot * s.base_ang_vel_base().col(e)).norm() < 1e-12);
    CHECK((s.base_position().col(e) - d.q.head<3>()).norm() == 0);
    const Index foot = env::body_index(s, "left_ankle_roll_link");
    REQUIRE(foot == g.left_foot);
    CHECK(s.body_positions().col(e).segment<3>(3 * foot).z() < 0.1);
    CHECK(s.joint_pos()(3, e) == d.q[7 + 3]);
    // the feet carry the weight (averaged over the substeps) and nothing else touches
    const double fz = s.contact_forces()(3 * g.left_foot + 2, e) +
                      s.contact_forces()(3 * g.right_foot + 2, e);
    CHECK(fz == Approx(g.model.total_mass() * 9.81).epsilon(0.2));
    CHECK(s.contact_forces().col(e).segment<3>(0).norm() == 0);
  }
  CHECK(s.base_lin_vel_world()(0, 1) > 0.2);  // the push
  CHECK(std::abs(s.base_lin_vel_world()(0, 0)) < 0.1);
}

TEST_CASE("ReferenceSim: a blown-up env is flagged and does not poison the others",
          "[sim][reference_sim][threads]") {
  const sim::G1 g = g1();
  const auto run = [&](bool explode) {
    sim::ReferenceSim s(g, {.num_envs = 3, .threads = 2});
    s.load_terrain(flat(), 1.0);
    reset_all(s, g);
    if (explode) s.push(1, Vec3d(1e5, 0, 0));
    MatX<double> targets(12, 3);
    targets << g.default_pose, g.default_pose, g.default_pose;
    for (int t = 0; t < 5; ++t) s.step(targets);
    return std::pair{std::vector<std::uint8_t>(s.blown_up().begin(), s.blown_up().end()),
                     MatX<double>(s.joint_pos())};
  };
  const auto [flags, joints] = run(true);
  const auto [clean_flags, clean_joints] = run(false);
  CHECK(flags == std::vector<std::uint8_t>{0, 1, 0});
  CHECK(clean_flags == std::vector<std::uint8_t>{0, 0, 0});
  CHECK((joints.col(0).array() == clean_joints.col(0).array()).all());
  CHECK((joints.col(2).array() == clean_joints.col(2).array()).all());
  CHECK(joints.allFinite());
}

TEST_CASE("ReferenceSim rejects NaN targets and bad shapes before moving", "[sim][reference_sim]") {
  const sim::G1 g = g1();
  sim::ReferenceSim s(g, {.num_envs = 2});
  s.load_terrain(flat(), 1.0);
  reset_all(s, g);
  MatX<double> targets(12, 2);
  targets << g.default_pose, g.default_pose;
  targets(4, 1) = std::numeric_limits<double>::quiet_NaN();
  CHECK_THROWS_WITH(s.step(targets), Catch::Contains("left_ankle_pitch_joint") &&
                                         Catch::Contains("env 1"));
  CHECK(s.time()[0] == 0);
  CHECK_THROWS_WITH(s.step(MatX<double>::Zero(11, 2)), Catch::Contains("targets must be 12 x 2"));
  CHECK_THROWS_WITH(s.set_friction(0, -1), Catch::Contains("mu"));
  CHECK_THROWS_WITH(s.push(5, Vec3d::Zero()), Catch::Contains("env 5"));
  CHECK_THROWS_WITH(sim::ReferenceSim(g, {.num_envs = 0}), Catch::Contains("num_envs"));
}

TEST_CASE("ReferenceSim domain randomisation: friction and added base mass act per env",
          "[sim][reference_sim]") {
  const sim::G1 g = g1();
  sim::ReferenceSim s(g, {.num_envs = 2});
  s.load_terrain(flat(), 1.0);
  s.set_added_base_mass(1, 5.0);
  reset_all(s, g);
  MatX<double> targets(12, 2);
  targets << g.default_pose, g.default_pose;
  for (int t = 0; t < 25; ++t) s.step(targets);
  const auto weight = [&](Index e) {
    return s.contact_forces()(3 * g.left_foot + 2, e) + s.contact_forces()(3 * g.right_foot + 2, e);
  };
  CHECK(weight(1) - weight(0) == Approx(5.0 * 9.81).epsilon(0.05));
  CHECK(s.state(1).base_mass == Approx(g.model.bodies[0].inertia.mass + 5));
  // the added mass is the env's, not the model's: env 1 steps exactly as env 1 of a sim whose
  // model is 5 kg heavier
  sim::G1 heavy = g;
  heavy.model.bodies[0].inertia.mass += 5.0;
  sim::ReferenceSim h(heavy, {.num_envs = 2});
  h.load_terrain(flat(), 1.0);
  reset_all(h, heavy);
  for (int t = 0; t < 25; ++t) h.step(targets);
  CHECK(h.state(1).q == s.state(1).q);
  CHECK(h.state(1).v == s.state(1).v);
  CHECK_FALSE(h.state(0).q == s.state(0).q);
  // frictionless feet under a sideways push slide; μ = 1 ones stop
  sim::ReferenceSim f(g, {.num_envs = 2});
  f.load_terrain(flat(), 1.0);
  f.set_friction(0, 0.0);
  reset_all(f, g);
  f.push(0, Vec3d(0, 0.3, 0));
  f.push(1, Vec3d(0, 0.3, 0));
  const Index foot = 3 * g.left_foot + 1;
  const double y0 = f.body_positions()(foot, 0), y1 = f.body_positions()(foot, 1);
  for (int t = 0; t < 10; ++t) f.step(targets);
  const double slide = std::abs(f.body_positions()(foot, 0) - y0);
  const double grip = std::abs(f.body_positions()(foot, 1) - y1);  // rolls a little, no slip
  CHECK(slide > 0.03);
  CHECK(slide > 5 * grip);
}
