#include <catch2/catch.hpp>

#include <wmloco/core/file.hpp>
#include <wmloco/sim/mjcf.hpp>

using namespace wmloco;

namespace {
const std::string g1_path = core::data_file("models/unitree_g1/g1_12dof.xml");
}

TEST_CASE("the G1 12-DoF MJCF loads with the anchored mass, limits and foot spheres",
          "[sim][mjcf]") {
  sim::MjcfInfo info;
  const sim::Model m = sim::load_mjcf(g1_path, &info);
  CHECK(m.body_count() == 13);
  CHECK(m.nq == 7 + 12);
  CHECK(m.nv == 6 + 12);
  CHECK(m.total_mass() == Approx(32.11).margin(0.005));
  CHECK(m.bodies[0].inertia.mass == Approx(17.7349));
  REQUIRE(m.actuators.size() == 12);
  // hip pitch, roll, yaw, knee, ankle pitch, roll (ANCHORS.md)
  const double limits[6] = {88, 139, 88, 139, 50, 50};
  for (int i = 0; i < 12; ++i) CHECK(m.actuators[std::size_t(i)].torque_limit == limits[i % 6]);
  const auto& knee = m.bodies[std::size_t(m.joint_body("left_knee_joint"))];
  CHECK(knee.limited);
  CHECK(knee.lower == Approx(-0.087267));
  CHECK(knee.upper == Approx(2.8798));
  CHECK(knee.armature == Approx(0.01));
  CHECK(knee.damping == Approx(0.001));
  CHECK(knee.frictionloss == Approx(0.1));
  // the feet: 4 spheres r = 5 mm per ankle-roll link; the shoulder cylinders become capsules
  int foot_spheres = 0;
  for (const auto& g : m.geoms)
    if (g.type == sim::GeomType::sphere) {
      ++foot_spheres;
      CHECK(g.radius == Approx(0.005));
      CHECK(std::abs(g.pos.z() + 0.03) < 1e-12);
    }
  CHECK(foot_spheres == 8);
  CHECK(info.mesh_geoms > 0);
  CHECK(m.q0[2] == Approx(0.793));
}

TEST_CASE("the MJCF loader rejects what it cannot represent, naming element and attribute",
          "[sim][mjcf]") {
  const auto load = [](const std::string& body) {
    return sim::load_mjcf_string("<mujoco><worldbody>" + body + "</worldbody></mujoco>");
  };
  const std::string inertial = "<inertial pos='0 0 0' mass='1' diaginertia='1 1 1'/>";
  CHECK_NOTHROW(load("<body name='a'>" + inertial + "<joint type='hinge'/></body>"));
  CHECK_THROWS_WITH(load("<body euler='0 0 1'>" + inertial + "</body>"),
                    Catch::Contains("<body>") && Catch::Contains("'euler'"));
  CHECK_THROWS_WITH(load("<body>" + inertial + "<joint type='slide'/></body>"),
                    Catch::Contains("<joint>") && Catch::Contains("'type'"));
  CHECK_THROWS_WITH(load("<body><joint/></body>"), Catch::Contains("inertial"));
  CHECK_THROWS_WITH(load("<body>" + inertial + "<geom type='ellipsoid' size='1 1 1'/></body>"),
                    Catch::Contains("<geom>") && Catch::Contains("'type'"));
  CHECK_THROWS_WITH(load("<body>" + inertial + "<joint range='1 x'/></body>"),
                    Catch::Contains("'range'"));
  CHECK_THROWS_WITH(sim::load_mjcf_string("<mujoco><worldbody><body></worldbody></mujoco>"),
                    Catch::Contains("closed by"));
  CHECK_THROWS_WITH(sim::load_mjcf("/nonexistent.xml"), Catch::Contains("cannot open"));
}

TEST_CASE("MJCF angles default to degrees unless the compiler says radian", "[sim][mjcf]") {
  const std::string body =
      "<worldbody><body><inertial pos='0 0 0' mass='1' diaginertia='1 1 1'/>"
      "<joint range='-90 90'/></body></worldbody>";
  const auto deg = sim::load_mjcf_string("<mujoco>" + body + "</mujoco>");
  CHECK(deg.bodies[0].upper == Approx(M_PI / 2));
  const auto rad =
      sim::load_mjcf_string("<mujoco><compiler angle='radian'/>" + body + "</mujoco>");
  CHECK(rad.bodies[0].upper == Approx(90));
}
