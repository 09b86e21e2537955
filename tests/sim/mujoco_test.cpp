// Cross-checks against MuJoCo 2.2.2 on the same G1 file (compiled only when MuJoCo is found).
#ifdef WMLOCO_HAVE_MUJOCO
#include <catch2/catch.hpp>

#include <cmath>
#include <fstream>
#include <regex>
#include <sstream>

#include <unistd.h>

#include <mujoco/mujoco.h>

#include <wmloco/sim/g1.hpp>
#include <wmloco/sim/pd.hpp>
#include <wmloco/sim/step.hpp>

#include "fixtures.hpp"

using namespace wmloco;
using sim::Vec3d;

namespace {

// the upstream file patched for MuJoCo 2.2.2 (autolimits, no actuatorfrc*, no meshes, no
// shoulder-cylinder contacts); `options` goes before <worldbody>, `floor` adds a ground box,
// a non-empty `actuators` replaces the <actuator> block
mjModel* load_patched(const std::string& options, bool floor, const std::string& actuators) {
  std::ifstream in(sim::test::g1_path());
  std::stringstream text;
  text << in.rdbuf();
  std::string xml = text.str();
  xml = std::regex_replace(xml, std::regex(R"(<compiler )"), R"(<compiler autolimits="true" )");
  xml = std::regex_replace(xml, std::regex(R"( actuatorfrc(range|limited)="[^"]*")"), "");
  xml = std::regex_replace(xml, std::regex(R"(<asset>[\s\S]*?</asset>)"), "");
  xml = std::regex_replace(xml, std::regex(R"(<geom [^>]*type="mesh"[^>]*/>)"), "");
  xml = std::regex_replace(xml, std::regex(R"(type="cylinder")"),
                           R"(type="cylinder" contype="0" conaffinity="0")");
  std::string world = options + "\n<worldbody>\n";
  if (floor) world += "<geom type=\"box\" pos=\"0 0 -0.5\" size=\"5 5 0.5\"/>\n";
  xml = std::regex_replace(xml, std::regex(R"(<worldbody>)"), world);
  if (!actuators.empty())
    xml = std::regex_replace(xml, std::regex(R"(<actuator>[\s\S]*?</actuator>)"), actuators);
  char path[] = "/tmp/wmloco_g1_test_XXXXXX.xml";
  const int fd = mkstemps(path, 4);
  REQUIRE(fd >= 0);
  REQUIRE(write(fd, xml.data(), xml.size()) == static_cast<ssize_t>(xml.size()));
  close(fd);
  char error[1000] = "";
  mjModel* m = mj_loadXML(path, nullptr, error, sizeof error);
  unlink(path);
  INFO(error);
  REQUIRE(m != nullptr);
  return m;
}

}  // namespace

TEST_CASE("without contact the G1 follows MuJoCo's joint trajectories under the same torques",
          "[sim][mujoco]") {
  sim::Model ours = sim::load_mjcf(sim::test::g1_path());
  // rigid-body dynamics only: no dry friction, no joint limits (both are soft in MuJoCo)
  for (auto& b : ours.bodies) {
    b.frictionloss = 0;
    b.limited = false;
  }
  sim::Data d(ours);
  mjModel* m = load_patched("<option timestep=\"0.005\"/>", false, "");
  for (int i = 0; i < m->nv; ++i) m->dof_frictionloss[i] = 0;
  for (int j = 0; j < m->njnt; ++j) m->jnt_limited[j] = 0;
  // MuJoCo applies the <default> joint armature and damping to the free joint's six dofs as
  // well; our loader gives them to hinges only
  for (int i = 0; i < 6; ++i) m->dof_armature[i] = m->dof_damping[i] = 0;
  mjData* md = mj_makeData(m);
  REQUIRE(m->nq == ours.nq);
  REQUIRE(m->nu == 12);
  // start from the default pose; open-loop torques small enough to stay off the joint limits
  const sim::G1 g = sim::load_g1({.mjcf_path = sim::test::g1_path()});
  d.q = sim::standing_configuration(g, g.default_pose, 0, 0.5);
  for (int i = 0; i < m->nq; ++i) md->qpos[i] = d.q[i];
  double worst = 0;
  for (int k = 0; k < 200; ++k) {
    const double t = k * ours.dt;
    d.tau.setZero();
    for (int i = 0; i < 12; ++i) {
      const double tau = 1.5 * std::sin(6.0 * t + 0.7 * i);
      md->ctrl[i] = tau;
      d.tau[ours.bodies[std::size_t(ours.actuators[std::size_t(i)].body)].v_index] = tau;
    }
    mj_step(m, md);
    REQUIRE(sim::step(ours, d, {}, 0) == sim::StepStatus::ok);
    for (int i = 7; i < ours.nq; ++i) worst = std::max(worst, std::abs(d.q[i] - md->qpos[i]));
  }
  // the same semi-implicit Euler on the same dynamics: agreement to round-off (measured
  // 4e-14 rad while the joints travel ~0.1-1 rad); the bound leaves room for compilers
  INFO("worst joint difference over 1 s: " << worst << " rad");
  CHECK(worst < 1e-9);
  double travel = 0;
  for (int i = 7; i < ours.nq; ++i) travel = std::max(travel, std::abs(d.q[i] - ours.q0[i]));
  CHECK(travel > 0.05);
  mj_deleteData(md);
  mj_deleteModel(m);
}

TEST_CASE("standing on flat ground: height and foot forces agree with MuJoCo", "[sim][mujoco]") {
  sim::G1Config cfg;
  cfg.mjcf_path = sim::test::g1_path();
  cfg.gain_scale = 8;
  const sim::G1 g = sim::load_g1(cfg);
  // MuJoCo runs the same PD as affine actuators under its implicit integrator
  std::string actuators = "<actuator>\n";
  for (int i = 0; i < 12; ++i) {
    const auto& a = g.model.actuators[std::size_t(i)];
    std::ostringstream line;
    line.precision(17);
    line << "<general joint=\"" << g.model.bodies[std::size_t(a.body)].joint_name
         << "\" gainprm=\"" << g.kp[i] << "\" biastype=\"affine\" biasprm=\"0 " << -g.kp[i]
         << " " << -g.kd[i] << "\" forcelimited=\"true\" forcerange=\"" << -a.torque_limit
         << " " << a.torque_limit << "\"/>\n";
    actuators += line.str();
  }
  actuators += "</actuator>";
  mjModel* m =
      load_patched("<option timestep=\"0.005\" integrator=\"implicit\"/>", true, actuators);
  mjData* md = mj_makeData(m);
  sim::Data d(g.model);
  d.q = sim::standing_configuration(g, g.default_pose);
  for (int i = 0; i < m->nq; ++i) md->qpos[i] = d.q[i];
  for (int i = 0; i < 12; ++i) md->ctrl[i] = g.default_pose[i];
  const sim::BoxTerrain flat({{Vec3d(-5, -5, -1), Vec3d(5, 5, 0)}});
  VecX<double> applied(12);
  for (int k = 0; k < 400; ++k) {
    sim::apply_pd(g.model, d, g.kp, g.kd, g.default_pose, applied);
    REQUIRE(sim::step(g.model, d, flat, 1.0) == sim::StepStatus::ok);
    mj_step(m, md);
  }
  // MuJoCo's soft contacts sink a little deeper (measured 0.5 mm); both hold the pose
  INFO("base z ours " << d.q[2] << " mujoco " << md->qpos[2]);
  CHECK(std::abs(d.q[2] - md->qpos[2]) < 2e-3);
  // vertical force on each foot (MuJoCo: contact frame normal is the first row)
  double mj_foot[2] = {0, 0};
  const int feet[2] = {g.left_foot + 1, g.right_foot + 1};  // MuJoCo body 0 is the world
  for (int c = 0; c < md->ncon; ++c) {
    mjtNum f[6];
    mj_contactForce(m, md, c, f);
    const mjContact& con = md->contact[c];
    for (int s = 0; s < 2; ++s) {
      const int b1 = m->geom_bodyid[con.geom1], b2 = m->geom_bodyid[con.geom2];
      if (b1 != feet[s] && b2 != feet[s]) continue;
      // world force on the foot along z: frame row 0 is the normal (geom1 → geom2)
      const double fz = f[0] * con.frame[2] + f[1] * con.frame[5] + f[2] * con.frame[8];
      mj_foot[s] += b2 == feet[s] ? fz : -fz;
    }
  }
  const double ours_left = d.contact_force[std::size_t(g.left_foot)].z();
  const double ours_right = d.contact_force[std::size_t(g.right_foot)].z();
  INFO("left ours " << ours_left << " mujoco " << mj_foot[0] << "; right ours " << ours_right
                    << " mujoco " << mj_foot[1]);
  // measured within 0.2 N of each other; bound 2 % of the weight (6 N)
  const double weight = g.model.total_mass() * 9.81;
  CHECK(std::abs(ours_left - mj_foot[0]) < 0.02 * weight);
  CHECK(std::abs(ours_right - mj_foot[1]) < 0.02 * weight);
  CHECK(ours_left + ours_right == Approx(weight).epsilon(0.01));
  mj_deleteData(md);
  mj_deleteModel(m);
}
#endif
