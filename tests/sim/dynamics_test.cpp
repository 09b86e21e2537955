#include <catch2/catch.hpp>

#include <Eigen/Cholesky>

#include <wmloco/sim/dynamics.hpp>
#include <wmloco/sim/mjcf.hpp>
#include <wmloco/sim/step.hpp>

#include "fixtures.hpp"

using namespace wmloco;
using sim::Vec3d;

TEST_CASE("ABA agrees with CRBA + RNEA on random G1 states", "[sim][dynamics]") {
  const sim::Model m = sim::load_mjcf(sim::test::g1_path());
  sim::Data d(m);
  core::Rng rng(7, 0);
  for (int trial = 0; trial < 20; ++trial) {
    const VecX<double> q = sim::test::random_q(m, rng);
    const VecX<double> v = sim::test::random_vec(m.nv, rng, 2.0);
    const VecX<double> tau = sim::test::random_vec(m.nv, rng, 20.0);
    // a random external push on the pelvis and a foot enters both routes
    d.external_force[0] = sim::test::random_vec(6, rng, 10.0);
    d.external_force[6] = sim::test::random_vec(6, rng, 10.0);
    const VecX<double> qdd = sim::aba(m, d, q, v, tau);
    const MatX<double> h = sim::crba(m, d, q);
    VecX<double> c(m.nv);
    sim::rnea(m, d, q, v, VecX<double>::Zero(m.nv), c);
    const VecX<double> ref = h.llt().solve(tau - c);
    INFO("trial " << trial);
    CHECK((qdd - ref).cwiseAbs().maxCoeff() < 1e-9 * std::max(1.0, ref.cwiseAbs().maxCoeff()));
    // and inverse dynamics of the result gives back the torques
    VecX<double> tau_back(m.nv);
    sim::rnea(m, d, q, v, qdd, tau_back);
    CHECK((tau_back - tau).cwiseAbs().maxCoeff() < 1e-9 * tau.cwiseAbs().maxCoeff());
  }
}

TEST_CASE("the mass matrix is symmetric positive definite and gives the kinetic energy",
          "[sim][dynamics]") {
  const sim::Model m = sim::load_mjcf(sim::test::g1_path());
  sim::Data d(m);
  core::Rng rng(8, 0);
  for (int trial = 0; trial < 5; ++trial) {
    const VecX<double> q = sim::test::random_q(m, rng);
    const VecX<double> v = sim::test::random_vec(m.nv, rng);
    const MatX<double> h = sim::crba(m, d, q);
    CHECK((h - h.transpose()).cwiseAbs().maxCoeff() == 0);
    CHECK(h.llt().info() == Eigen::Success);
    sim::forward_kinematics(m, d, q, v);
    CHECK(sim::kinetic_energy(m, d, v) == Approx(0.5 * v.dot(h * v)).epsilon(1e-12));
    // the base block is the whole robot's spatial inertia: its linear part is the total mass
    CHECK(h(3, 3) == Approx(m.total_mass()));
  }
}

TEST_CASE("body velocities are the time derivatives of body poses (central differences)",
          "[sim][dynamics]") {
  const sim::Model m = sim::load_mjcf(sim::test::g1_path());
  sim::Data d(m), dp(m), dm(m);
  core::Rng rng(9, 0);
  const double h = 1e-6;
  for (int trial = 0; trial < 5; ++trial) {
    const VecX<double> q = sim::test::random_q(m, rng);
    const VecX<double> v = sim::test::random_vec(m.nv, rng);
    VecX<double> qp(m.nq), qm(m.nq);
    sim::integrate(m, q, v, h, qp);
    sim::integrate(m, q, v, -h, qm);
    sim::forward_kinematics(m, d, q, v);
    sim::forward_kinematics(m, dp, qp, v);
    sim::forward_kinematics(m, dm, qm, v);
    for (int b = 0; b < m.body_count(); ++b) {
      const auto ub = std::size_t(b);
      const Vec3d origin = d.body_position[ub];
      const Vec3d lin_fd = (dp.body_position[ub] - dm.body_position[ub]) / (2 * h);
      CHECK((lin_fd - sim::point_velocity(d, b, origin)).norm() < 1e-6);
      const Eigen::AngleAxis<double> rot(dp.body_rotation[ub] * dm.body_rotation[ub].transpose());
      const Vec3d w_fd = rot.axis() * rot.angle() / (2 * h);
      CHECK((w_fd - d.body_velocity[ub].head<3>()).norm() < 1e-6);
      // a point off the origin (the Jacobian row route must agree too)
      const Vec3d p = origin + d.body_rotation[ub] * Vec3d(0.1, -0.05, 0.2);
      const Vec3d p_fd = ((dp.body_position[ub] + dp.body_rotation[ub] * Vec3d(0.1, -0.05, 0.2)) -
                          (dm.body_position[ub] + dm.body_rotation[ub] * Vec3d(0.1, -0.05, 0.2))) /
                         (2 * h);
      RowVecX<double> row(m.nv);
      for (int k = 0; k < 3; ++k) {
        sim::point_direction_jacobian(m, d, b, p, Vec3d::Unit(k), row);
        CHECK(row.dot(v) == Approx(p_fd[k]).margin(1e-6));
      }
    }
  }
}

namespace {
// one link on a hinge about y: a point-like 1 kg bob at distance l below the pivot
sim::Model pendulum(double l) {
  sim::Model m;
  sim::Body b;
  b.name = "bob";
  b.joint = sim::JointType::hinge;
  b.axis = Vec3d::UnitY();
  b.inertia = {1.0, Vec3d(0, 0, -l), sim::Mat3d::Identity() * 1e-9};
  sim::add_body(m, b);
  return m;
}
}  // namespace

TEST_CASE("a small-angle pendulum swings with period 2π√(l/g)", "[sim][dynamics]") {
  const double l = 0.5, g = 9.81;
  sim::Model m = pendulum(l);
  m.dt = 1e-4;
  sim::Data d(m);
  d.q[0] = 0.01;
  const sim::BoxTerrain none;
  // time between the first and the third upward zero crossing = 2 periods
  std::vector<double> crossings;
  double prev = d.q[0];
  while (crossings.size() < 3 && d.time < 10) {
    REQUIRE(sim::step(m, d, none, 0) == sim::StepStatus::ok);
    if (prev < 0 && d.q[0] >= 0) crossings.push_back(d.time - m.dt * d.q[0] / (d.q[0] - prev));
    prev = d.q[0];
  }
  REQUIRE(crossings.size() == 3);
  const double period = (crossings[2] - crossings[0]) / 2;
  CHECK(period == Approx(2 * M_PI * std::sqrt(l / g)).epsilon(1e-3));
}

TEST_CASE("a free body falls with g and keeps its spin", "[sim][dynamics]") {
  sim::Model m = sim::load_mjcf(sim::test::g1_path());
  for (auto& b : m.bodies) b.frictionloss = 0;  // dry friction couples the joints
  m.dt = 1e-3;
  sim::Data d(m);
  d.v[2] = 1.0;  // spin about the base z
  const double z0 = d.q[2];
  const sim::BoxTerrain none;
  for (int i = 0; i < 500; ++i) REQUIRE(sim::step(m, d, none, 0) == sim::StepStatus::ok);
  // centre of mass follows z = z0 − g t²/2 exactly (momentum route); the base origin is
  // only close, so measure the centre of mass
  sim::Data d0(m);
  sim::forward_kinematics(m, d0, m.q0, VecX<double>::Zero(m.nv));
  sim::forward_kinematics(m, d, d.q, d.v);
  double mz = 0, mz0 = 0;
  for (int b = 0; b < m.body_count(); ++b) {
    mz += d.body_inertia[std::size_t(b)].mass * d.body_inertia[std::size_t(b)].com.z();
    mz0 += d0.body_inertia[std::size_t(b)].mass * d0.body_inertia[std::size_t(b)].com.z();
  }
  const double t = d.time;
  // semi-implicit Euler: z_n = z0 − g dt² n(n+1)/2
  const double n = 500;
  CHECK((mz - mz0) / m.total_mass() == Approx(-9.81 * m.dt * m.dt * n * (n + 1) / 2).epsilon(1e-6));
  CHECK(t == Approx(0.5));
  // the spin about the vertical survives (no torque about z through the centre of mass)
  CHECK(d.v.head<3>().norm() > 0.5);
  CHECK(std::abs(d.q[2] - z0) > 1.0);
}

TEST_CASE("a spinning free body without gravity conserves momentum and energy",
          "[sim][dynamics]") {
  sim::Model m;
  sim::Body b;
  b.name = "brick";
  b.joint = sim::JointType::free;
  // an asymmetric top spun near its unstable middle axis tumbles: a demanding case
  b.inertia = {2.0, Vec3d::Zero(), Vec3d(0.1, 0.2, 0.3).asDiagonal()};
  sim::add_body(m, b);
  m.gravity.setZero();
  m.dt = 1e-4;
  sim::Data d(m);
  d.v << 0.1, 5.0, 0.2, 0.3, -0.2, 0.1;
  sim::forward_kinematics(m, d, d.q, d.v);
  const sim::Vec6 h0 = sim::momentum(m, d);
  const double e0 = sim::kinetic_energy(m, d, d.v);
  const sim::BoxTerrain none;
  double worst_h = 0, worst_e = 0;
  for (int i = 0; i < 10000; ++i) {
    REQUIRE(sim::step(m, d, none, 0) == sim::StepStatus::ok);
    sim::forward_kinematics(m, d, d.q, d.v);
    worst_h = std::max(worst_h, (sim::momentum(m, d) - h0).norm() / h0.norm());
    worst_e = std::max(worst_e, std::abs(sim::kinetic_energy(m, d, d.v) - e0) / e0);
  }
  // first-order integrator over 1 s at dt = 0.1 ms: drift bound 1 % (measured ~1e-3)
  CHECK(worst_h < 1e-2);
  CHECK(worst_e < 1e-2);
}
