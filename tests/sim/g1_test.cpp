#include <catch2/catch.hpp>

#include <wmloco/core/geometry.hpp>
#include <wmloco/sim/g1.hpp>
#include <wmloco/sim/pd.hpp>
#include <wmloco/sim/step.hpp>

#include "fixtures.hpp"

using namespace wmloco;
using sim::Vec3d;
using sim::Quatd;

namespace {

struct Standing {
  double min_height = 1e9, min_up = 1e9, worst_pen = 0;
};

// holds the default pose under PD for `seconds`; tracks pelvis height, uprightness, and the
// deepest foot-sphere penetration
Standing stand(const sim::G1& g, const sim::BoxTerrain& t, double ground_z, double seconds,
               const Vec2<double>& xy) {
  const sim::Model& m = g.model;
  sim::Data d(m);
  d.q = sim::standing_configuration(g, g.default_pose, ground_z, 0.001, xy);
  VecX<double> applied(12);
  Standing s;
  const int n = int(seconds / m.dt);
  for (int i = 0; i < n; ++i) {
    sim::apply_pd(m, d, g.kp, g.kd, g.default_pose, applied);
    REQUIRE(sim::step(m, d, t, t.friction()) == sim::StepStatus::ok);
    const Quatd rot(d.q[3], d.q[4], d.q[5], d.q[6]);
    s.min_height = std::min(s.min_height, d.q[2] - ground_z);
    s.min_up = std::min(s.min_up, -core::projected_gravity(rot).z());
    for (int k = 0; k < d.contact_count; ++k)
      s.worst_pen = std::max(s.worst_pen, -d.contacts[std::size_t(k)].distance);
  }
  return s;
}

}  // namespace

TEST_CASE("with the raw training gains and no policy the G1 tips within 2 s", "[sim][g1]") {
  // ANCHORS.md: the same happens in MuJoCo (the ankles, 2 × 40 N·m/rad, are softer than the
  // inverted-pendulum stiffness m·g·h ≈ 235 N·m/rad)
  sim::G1Config cfg;
  cfg.mjcf_path = sim::test::g1_path();
  const sim::G1 g = sim::load_g1(cfg);
  const sim::BoxTerrain t({{Vec3d(-5, -5, -1), Vec3d(5, 5, 0)}});
  const Standing s = stand(g, t, 0, 2.0, Vec2<double>::Zero());
  CHECK(s.min_up < 0.5);
}

// G1Config::gain_scale: a policy-less stand needs the gains scaled; measured threshold
// between 5 (tips after ~1.5 s) and 6 (stands); the tests use 8 for margin
constexpr double stand_gain_scale = 8;

TEST_CASE("the G1 holds its default pose for 5 s on flat ground (gains x8)", "[sim][g1]") {
  sim::G1Config cfg;
  cfg.mjcf_path = sim::test::g1_path();
  cfg.gain_scale = stand_gain_scale;
  const sim::G1 g = sim::load_g1(cfg);
  const sim::BoxTerrain t({{Vec3d(-5, -5, -1), Vec3d(5, 5, 0)}});
  const Standing s = stand(g, t, 0, 5.0, Vec2<double>::Zero());
  INFO("min height " << s.min_height << " min up " << s.min_up << " pen " << s.worst_pen);
  CHECK(s.min_height > 0.75);  // base height target 0.78 m
  CHECK(s.min_up > 0.99);
  CHECK(s.worst_pen < 0.002);
}

TEST_CASE("the G1 stands for 5 s on a stair tread (gains x8, body collisions on)",
          "[sim][g1]") {
  sim::G1Config cfg;
  cfg.mjcf_path = sim::test::g1_path();
  cfg.body_collisions = true;
  cfg.gain_scale = stand_gain_scale;
  const sim::G1 g = sim::load_g1(cfg);
  // a 0.15 m riser every 0.3 m in x; the robot stands on the tread of the second step
  std::vector<core::Aabb<double>> steps;
  for (int k = 0; k < 4; ++k)
    steps.push_back({Vec3d(0.3 * k, -1, -1), Vec3d(0.3 * k + 0.3, 1, 0.15 * k)});
  const sim::BoxTerrain t(steps);
  const Standing s = stand(g, t, 0.15, 5.0, Vec2<double>(0.3 + 0.12, 0));
  INFO("min height " << s.min_height << " min up " << s.min_up << " pen " << s.worst_pen);
  CHECK(s.min_height > 0.75);
  CHECK(s.min_up > 0.99);
  CHECK(s.worst_pen < 0.002);
}

TEST_CASE("G1 PD saturates at the file's torque limits", "[sim][g1]") {
  sim::G1Config cfg;
  cfg.mjcf_path = sim::test::g1_path();
  const sim::G1 g = sim::load_g1(cfg);
  sim::Data d(g.model);
  VecX<double> targets = VecX<double>::Constant(12, 10.0), applied(12);
  sim::apply_pd(g.model, d, g.kp, g.kd, targets, applied);
  const double limits[6] = {88, 139, 88, 139, 50, 50};
  for (int i = 0; i < 12; ++i) {
    CHECK(applied[i] == limits[i % 6]);
    CHECK(d.implicit_damping[g.model.bodies[std::size_t(g.model.actuators[std::size_t(i)].body)]
                                 .v_index] == 0);
  }
  targets = g.default_pose;
  sim::apply_pd(g.model, d, g.kp, g.kd, targets, applied);
  CHECK(applied[3] == Approx(150 * 0.3));  // knee: kp (0.3 − 0)
  CHECK_THROWS_WITH(sim::load_g1({.gain_scale = 0}), Catch::Contains("gain_scale"));
}

TEST_CASE("a falling G1 with body collisions lands on its approximate body set", "[sim][g1]") {
  sim::G1Config cfg;
  cfg.mjcf_path = sim::test::g1_path();
  cfg.body_collisions = true;  // raw gains: it tips (see above) and falls
  const sim::G1 g = sim::load_g1(cfg);
  const sim::Model& m = g.model;
  const sim::BoxTerrain t({{Vec3d(-5, -5, -1), Vec3d(5, 5, 0)}});
  sim::Data d(m);
  d.q = sim::standing_configuration(g, g.default_pose);
  VecX<double> applied(12);
  bool body_contact = false;
  double lowest_pelvis = 1e9;
  for (int i = 0; i < 800; ++i) {
    sim::apply_pd(m, d, g.kp, g.kd, g.default_pose, applied);
    REQUIRE(sim::step(m, d, t, 1.0) == sim::StepStatus::ok);
    // an undesired contact: anything but the feet touching the ground
    for (int b = 0; b < m.body_count(); ++b)
      if (b != g.left_foot && b != g.right_foot && d.contact_force[std::size_t(b)].norm() > 1)
        body_contact = true;
    lowest_pelvis = std::min(lowest_pelvis, d.q[2]);
  }
  CHECK(body_contact);
  // the pelvis box (half height 0.07 m around z 0.02) keeps the pelvis origin above ground
  CHECK(lowest_pelvis > 0.03);
  CHECK(d.v.norm() < 1.0);  // and it comes to rest
}

namespace {

struct SolverError {
  double mean = 0, max = 0, sweeps = 0;
};

// a 1 Hz squat on flat ground (contacts loaded and changing, 4 coplanar spheres per foot): the
// per-step velocity error of `contact` against a 3000-sweep solve from the same state
SolverError squat_solver_error(const sim::G1& g, const sim::ContactConfig& contact) {
  sim::Model model = g.model, exact = g.model;
  model.contact = contact;
  exact.contact.iterations = 3000;
  exact.contact.tolerance = 0;
  const sim::BoxTerrain t({{Vec3d(-5, -5, -1), Vec3d(5, 5, 0)}});
  sim::Data d(model);
  d.q = sim::standing_configuration(g, g.default_pose, 0.0);
  VecX<double> applied(12);
  SolverError e;
  const int settle = 200, steps = 800;
  for (int i = 0; i < settle + steps; ++i) {
    VecX<double> target = g.default_pose;
    const double s = std::sin(2 * M_PI * d.time);
    for (int leg = 0; leg < 2; ++leg) {
      target[6 * leg + 0] -= 0.1 * s;
      target[6 * leg + 3] += 0.2 * s;
      target[6 * leg + 4] -= 0.1 * s;
    }
    sim::apply_pd(model, d, g.kp, g.kd, target, applied);
    sim::Data reference = d;
    REQUIRE(sim::step(model, d, t, t.friction()) == sim::StepStatus::ok);
    REQUIRE(sim::step(exact, reference, t, t.friction()) == sim::StepStatus::ok);
    if (i < settle) continue;
    const double err = (d.v - reference.v).cwiseAbs().maxCoeff();
    e.mean += err / steps;
    e.max = std::max(e.max, err);
    e.sweeps += double(d.solver_sweeps) / steps;
  }
  return e;
}

}  // namespace

TEST_CASE("the default solver (momentum, 15 sweeps) beats plain Gauss-Seidel at 30 sweeps",
          "[sim][g1]") {
  sim::G1Config cfg;
  cfg.mjcf_path = sim::test::g1_path();
  cfg.gain_scale = stand_gain_scale;
  const sim::G1 g = sim::load_g1(cfg);
  const sim::ContactConfig defaults;
  sim::ContactConfig plain = defaults;
  plain.momentum = false;
  plain.iterations = 30;
  sim::ContactConfig plain_15 = plain;
  plain_15.iterations = defaults.iterations;
  const SolverError ours = squat_solver_error(g, defaults);
  const SolverError before = squat_solver_error(g, plain);
  const SolverError same_sweeps = squat_solver_error(g, plain_15);
  INFO("momentum: mean " << ours.mean << " max " << ours.max << " sweeps " << ours.sweeps
                         << "; plain 30: mean " << before.mean << " max " << before.max
                         << "; plain 15: mean " << same_sweeps.mean);
  CHECK(defaults.iterations == 15);
  CHECK(ours.sweeps <= 15 + 1e-9);
  CHECK(ours.mean < before.mean);
  CHECK(ours.max < before.max);
  CHECK(ours.mean < 0.5 * same_sweeps.mean);  // the momentum, not the cap, does it
  CHECK(ours.mean < 3e-4);                    // m/s per step
}
