#include <catch2/catch.hpp>

#include <algorithm>

#include <wmloco/core/rng.hpp>
#include <wmloco/sim/contact.hpp>
#include <wmloco/sim/g1.hpp>
#include <wmloco/sim/pd.hpp>
#include <wmloco/sim/step.hpp>

#include "fixtures.hpp"

using namespace wmloco;
using sim::Vec3d;
using sim::Quatd;

namespace {

const core::Aabb<double> unit_box{Vec3d(-1, -1, -1), Vec3d(1, 1, 0)};

sim::BoxTerrain ground(double mu) {
  return sim::BoxTerrain({{Vec3d(-10, -10, -1), Vec3d(10, 10, 0)}}, mu);
}

// a free 1 kg cube of side 2·half resting its 8 corners on the terrain
sim::Model free_box(double half) {
  sim::Model m;
  sim::Body b;
  b.name = "cube";
  b.joint = sim::JointType::free;
  const double mass = 1, i = mass * (2 * half) * (2 * half) / 6;
  b.inertia = {mass, Vec3d::Zero(), sim::Mat3d::Identity() * i};
  b.pos = Vec3d(0, 0, half + 0.005);
  sim::add_body(m, b);
  m.geoms.push_back(sim::box_at(0, Vec3d::Zero(), Vec3d::Constant(half), "cube"));
  return m;
}

sim::Model free_sphere(double r, const Vec3d& start) {
  sim::Model m;
  sim::Body b;
  b.name = "ball";
  b.joint = sim::JointType::free;
  b.inertia = {1.0, Vec3d::Zero(), sim::Mat3d::Identity() * 0.4 * r * r};
  b.pos = start;
  sim::add_body(m, b);
  sim::Geom g;
  g.body = 0;
  g.radius = r;
  m.geoms.push_back(g);
  return m;
}

}  // namespace

TEST_CASE("sphere-box distance, normal and point match the analytic cases", "[sim][contact]") {
  Vec3d n, p;
  // above a face
  CHECK(sim::sphere_box(Vec3d(0.2, 0.3, 0.5), 0.1, unit_box, n, p) == Approx(0.4));
  CHECK((n - Vec3d::UnitZ()).norm() < 1e-15);
  CHECK((p - Vec3d(0.2, 0.3, 0.4)).norm() < 1e-15);
  // beyond an edge (x = 1, z = 0): normal along the diagonal
  CHECK(sim::sphere_box(Vec3d(1.3, 0, 0.4), 0.1, unit_box, n, p) == Approx(0.4));
  CHECK((n - Vec3d(0.6, 0, 0.8)).norm() < 1e-12);
  // beyond a corner
  CHECK(sim::sphere_box(Vec3d(2, 2, 1), 0.5, unit_box, n, p) == Approx(std::sqrt(3.0) - 0.5));
  // centre inside, nearest face is the top one
  CHECK(sim::sphere_box(Vec3d(0, 0, -0.1), 0.05, unit_box, n, p) == Approx(-0.15));
  CHECK((n - Vec3d::UnitZ()).norm() < 1e-15);
  // centre inside, nearest face is x = −1
  CHECK(sim::sphere_box(Vec3d(-0.95, 0, -0.5), 0.0, unit_box, n, p) == Approx(-0.05));
  CHECK((n + Vec3d::UnitX()).norm() < 1e-15);
}

TEST_CASE("the broad phase lists every box near a rectangle, ascending, once", "[sim][contact]") {
  // a stepping-stone-like field: many small boxes, a few long ones spanning many grid cells
  core::Rng rng(7);
  std::vector<core::Aabb<double>> boxes;
  for (int i = 0; i < 300; ++i) {
    const Vec3d lo(rng.uniform(-4.0, 4.0), rng.uniform(-4.0, 4.0), rng.uniform(-1.0, 0.0));
    const Vec3d size(rng.uniform(0.05, i % 25 == 0 ? 6.0 : 0.4), rng.uniform(0.05, 0.4),
                     rng.uniform(0.05, 0.5));
    boxes.push_back({lo, lo + size});
  }
  const sim::BoxTerrain t(boxes);
  std::vector<int> got;
  for (int q = 0; q < 500; ++q) {
    const double x = rng.uniform(-5.0, 5.0), y = rng.uniform(-5.0, 5.0);
    const double r = rng.uniform(0.0, 0.4);
    t.candidates(x - r, x + r, y - r, y + r, got);
    REQUIRE(std::is_sorted(got.begin(), got.end()));
    REQUIRE(std::adjacent_find(got.begin(), got.end()) == got.end());
    for (int i = 0; i < int(boxes.size()); ++i) {
      const auto& b = boxes[std::size_t(i)];
      const bool overlaps =
          b.lo.x() <= x + r && b.hi.x() >= x - r && b.lo.y() <= y + r && b.hi.y() >= y - r;
      if (overlaps) {
        INFO("query " << q << " box " << i);
        CHECK(std::binary_search(got.begin(), got.end(), i));
      }
    }
  }
}

TEST_CASE("capsule-box contacts: lying flat gives both ends, tilted gives the low end",
          "[sim][contact]") {
  sim::Model m;
  sim::Body b;
  b.joint = sim::JointType::free;
  b.inertia = {1.0, Vec3d::Zero(), sim::Mat3d::Identity() * 0.01};
  sim::add_body(m, b);
  // capsule along body x, half-length 0.2, radius 0.05
  m.geoms.push_back(sim::capsule_between(0, Vec3d(-0.2, 0, 0), Vec3d(0.2, 0, 0), 0.05, "c"));
  sim::Data d(m);
  sim::BoxTerrain t = ground(1);
  d.q.head<3>() = Vec3d(0, 0, 0.049);
  sim::forward_kinematics(m, d, d.q, d.v);
  sim::collide(m, d, t);
  REQUIRE(d.contact_count == 2);
  for (int k = 0; k < 2; ++k) {
    CHECK(d.contacts[std::size_t(k)].distance == Approx(-0.001));
    CHECK(std::abs(std::abs(d.contacts[std::size_t(k)].point.x()) - 0.2) < 1e-12);
  }
  // tilted 30° about y, low end at x > 0: one contact at the low end's sphere
  const Quatd tilt(Eigen::AngleAxis<double>(M_PI / 6, Vec3d::UnitY()));
  d.q.segment<4>(3) << tilt.w(), tilt.x(), tilt.y(), tilt.z();
  d.q.head<3>() = Vec3d(0, 0, 0.2 * std::sin(M_PI / 6) + 0.05 - 0.002);
  sim::forward_kinematics(m, d, d.q, d.v);
  sim::collide(m, d, t);
  REQUIRE(d.contact_count == 1);
  CHECK(d.contacts[0].distance == Approx(-0.002).margin(1e-9));
  CHECK(d.contacts[0].point.x() == Approx(0.2 * std::cos(M_PI / 6)).margin(1e-6));
  // the golden-section minimiser against a brute-force scan of the segment
  const Vec3d a(-0.5, 0.3, 0.7), bb(0.8, -0.2, -0.05);
  const double t_star = sim::segment_box_parameter(a, bb, unit_box);
  double best = 1e9;
  for (int i = 0; i <= 100000; ++i) {
    const Vec3d p = a + (i / 100000.0) * (bb - a);
    best = std::min(best, unit_box.signed_distance(p));
  }
  CHECK(unit_box.signed_distance(a + t_star * (bb - a)) == Approx(best).margin(1e-7));
}

TEST_CASE("a box dropped on flat ground settles with penetration <= 2 mm and no drift",
          "[sim][contact]") {
  const sim::Model m = free_box(0.1);
  sim::Data d(m);
  const auto t = ground(0.8);
  for (int i = 0; i < 200; ++i) REQUIRE(sim::step(m, d, t, t.friction()) == sim::StepStatus::ok);
  const Vec3d settled = d.q.head<3>();
  double worst_pen = 0;
  for (int i = 0; i < 400; ++i) {
    REQUIRE(sim::step(m, d, t, t.friction()) == sim::StepStatus::ok);
    worst_pen = std::max(worst_pen, 0.1 - d.q[2]);
  }
  INFO("penetration " << worst_pen);
  CHECK(worst_pen <= 0.002);
  CHECK(worst_pen >= 0);
  CHECK((d.q.head<3>() - settled).norm() < 1e-5);  // 2 s of rest: no creep
  CHECK(d.v.norm() < 1e-4);
  // the ground carries the weight
  CHECK(d.contact_force[0].z() == Approx(9.81).epsilon(1e-3));
}

TEST_CASE("a block on an incline sticks below the friction angle and slides above it",
          "[sim][contact]") {
  const double mu = 0.5;  // friction angle atan(0.5) = 26.6°
  const auto t = ground(mu);
  const auto slide = [&](double angle_deg, double seconds) {
    sim::Model m = free_box(0.1);
    const double th = angle_deg * M_PI / 180;
    m.gravity = Vec3d(9.81 * std::sin(th), 0, -9.81 * std::cos(th));  // the incline
    sim::Data d(m);
    d.q[2] = 0.1;
    for (int i = 0; i < 20; ++i) sim::step(m, d, t, mu);  // settle the contact
    const double x0 = d.q[0], v0 = d.v[3];
    const int n = int(seconds / m.dt);
    for (int i = 0; i < n; ++i) REQUIRE(sim::step(m, d, t, mu) == sim::StepStatus::ok);
    return std::pair{d.q[0] - x0, (d.v[3] - v0) / (n * m.dt)};
  };
  const auto [stick_dx, stick_a] = slide(20, 1.0);
  CHECK(std::abs(stick_dx) < 1e-4);
  const auto [near_dx, near_a] = slide(25, 1.0);
  CHECK(std::abs(near_dx) < 1e-4);
  const double th = 35 * M_PI / 180;
  const auto [slip_dx, slip_a] = slide(35, 0.5);
  CHECK(slip_dx > 0.1);
  CHECK(slip_a == Approx(9.81 * (std::sin(th) - mu * std::cos(th))).epsilon(0.02));
}

TEST_CASE("a sphere dropped on a box edge is pushed off along the edge normal",
          "[sim][contact]") {
  // the edge x = 1, z = 0 of unit_box; centre 2 cm outside the edge
  const double r = 0.05;
  const sim::Model m = free_sphere(r, Vec3d(1.02, 0, 0.2));
  sim::Data d(m);
  const sim::BoxTerrain t({unit_box}, 0);  // frictionless: the push is pure normal
  double worst_pen = 0;
  bool touched = false;
  for (int i = 0; i < 200; ++i) {
    const Vec3d before = d.q.head<3>();
    REQUIRE(sim::step(m, d, t, t.friction()) == sim::StepStatus::ok);
    Vec3d n, p;
    worst_pen = std::max(worst_pen, -sim::sphere_box(d.q.head<3>(), r, unit_box, n, p));
    if (d.contact_count > 0 && d.contact_force[0].norm() > 0) {
      touched = true;
      // the force points from the edge to the centre
      const Vec3d edge_to_c = (before - Vec3d(1, before.y(), 0)).normalized();
      CHECK(d.contact_force[0].normalized().dot(edge_to_c) > 0.999);
    }
  }
  CHECK(touched);
  CHECK(worst_pen < 0.002);
  CHECK(d.q[0] > 1.0 + r);   // it rolled off the outside
  CHECK(d.q[2] < -0.1);      // and fell past the top face
  CHECK(std::abs(d.q[1]) < 1e-12);
}

TEST_CASE("joint limits stop a hinge at its range", "[sim][contact]") {
  sim::Model m;
  sim::Body b;
  b.joint = sim::JointType::hinge;
  b.axis = Vec3d::UnitY();
  b.limited = true;
  b.lower = -0.3;
  b.upper = 0.3;
  b.inertia = {1.0, Vec3d(0, 0, -0.5), sim::Mat3d::Identity() * 1e-3};
  sim::add_body(m, b);
  sim::Data d(m);
  d.tau[0] = 20;  // drives into the upper stop (gravity torque at the stop ~1.45 N·m)
  const sim::BoxTerrain none;
  double worst = 0;
  for (int i = 0; i < 400; ++i) {
    REQUIRE(sim::step(m, d, none, 0) == sim::StepStatus::ok);
    worst = std::max(worst, d.q[0] - 0.3);
  }
  CHECK(worst < 0.01);
  CHECK(d.q[0] == Approx(0.3).margin(2e-3));
  CHECK(std::abs(d.v[0]) < 1e-3);
}

TEST_CASE("a blown-up state is reported, not hidden", "[sim][contact]") {
  sim::Model m = free_sphere(0.05, Vec3d(0, 0, 1));
  sim::Data d(m);
  const sim::BoxTerrain none;
  d.v[3] = std::numeric_limits<double>::quiet_NaN();
  CHECK(sim::step(m, d, none, 0) == sim::StepStatus::blown_up);
  sim::Data fast(m);
  fast.v[4] = 2 * m.max_speed;
  CHECK(sim::step(m, fast, none, 0) == sim::StepStatus::blown_up);
}

TEST_CASE("the solver's kernels equal Eigen's triangular solve and product at every row count",
          "[sim][contact]") {
  // sizes around the kernels' 4-, 8- and 16-row blocks, on buffers padded as Data pads them (the
  // Delassus matrix with its leading dimension rounded up to 8)
  core::Rng rng(11);
  const int nv = 18, ld = 64;
  MatX<double> spd(nv, nv);
  for (Index i = 0; i < spd.size(); ++i) spd.data()[i] = rng.normal<double>();
  spd = spd * spd.transpose() + nv * MatX<double>::Identity(nv, nv);
  const Eigen::LLT<MatX<double>> llt(spd);
  for (int m = 1; m <= 48; ++m) {
    MatX<double> jac(ld, nv), x(ld, nv);
    for (Index i = 0; i < jac.size(); ++i) jac.data()[i] = rng.normal<double>();
    sim::detail::solve_lower_transpose_right(llt.matrixLLT(), jac.data(), x.data(), ld, m);
    // X Lᵀ = J
    const MatX<double> expected =
        llt.matrixL().solve(jac.topRows(m).transpose()).transpose();
    CHECK((x.topRows(m) - expected).cwiseAbs().maxCoeff() < 1e-12);
    const Index lda = sim::detail::delassus_stride(m);
    std::vector<double> a(static_cast<std::size_t>(lda * lda), std::nan(""));
    sim::detail::delassus_from_scaled_jacobian(x.data(), ld, nv, m, a.data());
    const Eigen::Map<const MatX<double>, 0, Eigen::OuterStride<>> got(a.data(), m, m,
                                                                      Eigen::OuterStride<>(lda));
    const MatX<double> product = x.topRows(m) * x.topRows(m).transpose();
    INFO("m = " << m);
    CHECK(got.allFinite());  // every entry written: no NaN of the fill left
    CHECK((got - product).cwiseAbs().maxCoeff() < 1e-12);
    CHECK(got == got.transpose());  // exactly symmetric
  }
}

TEST_CASE("the solver's buffers hold the kernels' whole chunks at any row capacity",
          "[sim][contact]") {
  // the sweep updates w in 8-row chunks and looks 3 rows past the last one; the Jacobians and
  // the Delassus matrix are read in 16-row blocks: whatever max_contacts makes of max_rows
  for (int contacts = 1; contacts <= 24; ++contacts) {
    sim::Model m = free_box(0.1);
    m.contact.max_contacts = contacts;
    const sim::Data d(m);
    const Index max_rows = 3 * contacts + 2 * m.nv;
    INFO("max_contacts = " << contacts);
    CHECK(d.row_velocity.size() >= (max_rows + 7) / 8 * 8);
    CHECK(d.row_velocity.size() >= max_rows + 4);
    CHECK(d.jac.rows() >= (max_rows + 15) / 16 * 16);
    CHECK(d.delassus.size() >= sim::detail::delassus_stride(int(max_rows)) *
                                   (sim::detail::delassus_stride(int(max_rows)) + 1));
  }
}
