// anchors: mujoco
// Physics steps per second of the reference stepper against MuJoCo 2.2.2 on the same G1
// 12-DoF model (feet-only contact, dt 0.005, PD at the physics rate with the same gains), on
// flat ground and on a 33-box stairs scene, the two timed in turn (the ratio is the median of
// the pair-by-pair ratios); and ReferenceSim's N-env scaling on 2 threads.
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <regex>
#include <sstream>
#include <string>
#include <vector>

#include <unistd.h>

#include <wmloco/core/file.hpp>
#include <wmloco/sim/g1.hpp>
#include <wmloco/sim/pd.hpp>
#include <wmloco/sim/reference_sim.hpp>
#include <wmloco/sim/step.hpp>

#include "support/bench.hpp"

#ifdef WMLOCO_HAVE_MUJOCO
#include <mujoco/mujoco.h>
#endif

using namespace wmloco;
using sim::Vec3d;

namespace {

const std::string g1_mjcf = core::data_file("models/unitree_g1/g1_12dof.xml");
constexpr double gain_scale = 8;  // the standing gains of the tests: contacts stay put

// flat: one ground box. stairs: the ground plus 32 steps (0.3 m treads, 0.1 m risers)
std::vector<core::Aabb<double>> scene(bool stairs) {
  std::vector<core::Aabb<double>> boxes{{Vec3d(-5, -5, -1), Vec3d(5, 5, 0)}};
  if (stairs)
    for (int k = 0; k < 32; ++k)
      boxes.push_back({Vec3d(-0.15 + 0.3 * k, -1, 0), Vec3d(0.15 + 0.3 * k, 1, 0.1 * (k + 1))});
  return boxes;
}

// a 1 Hz squat (knee ±0.2 rad, hip and ankle pitch −0.1 each so the feet stay flat): contacts
// stay loaded but keep changing, so the solver cannot coast on its warm start
VecX<double> squat_targets(const sim::G1& g, double t, bool squat) {
  VecX<double> q = g.default_pose;
  if (!squat) return q;
  const double s = std::sin(2 * M_PI * t);
  for (int leg = 0; leg < 2; ++leg) {
    q[6 * leg + 0] -= 0.1 * s;
    q[6 * leg + 3] += 0.2 * s;
    q[6 * leg + 4] -= 0.1 * s;
  }
  return q;
}

struct Ours {
  sim::G1 g;
  sim::Data d;
  sim::BoxTerrain terrain;
  VecX<double> applied = VecX<double>::Zero(12);
  bool squat = false;
  long steps = 0, sweeps = 0;  // Gauss-Seidel sweeps per step: what the warm start saves
  explicit Ours(bool stairs, bool squat_)
      : g(load()), d(g.model), terrain(scene(stairs)), squat(squat_) {
    d.q = sim::standing_configuration(g, g.default_pose, stairs ? 0.1 : 0.0);
    for (int i = 0; i < 200; ++i) step();  // settle into steady contact
  }
  static sim::G1 load() {
    sim::G1Config cfg;
    cfg.mjcf_path = g1_mjcf;
    cfg.gain_scale = gain_scale;
    return sim::load_g1(cfg);
  }
  void step() {
    sim::apply_pd(g.model, d, g.kp, g.kd, squat_targets(g, d.time, squat), applied);
    sim::step(g.model, d, terrain, terrain.friction());
    ++steps;
    sweeps += d.solver_sweeps;
  }
};

#ifdef WMLOCO_HAVE_MUJOCO
// the upstream MJCF patched for MuJoCo 2.2.2: autolimits, no actuatorfrc* attributes, no
// meshes (feet-only contact: the shoulder cylinders are disabled too), the scene's boxes. The
// PD runs inside MuJoCo as affine actuators (τ = kp·(u − q) − kd·q̇, clamped to the file's
// torque limits) under the implicit integrator: the counterpart of our implicit kd. With the
// PD in ctrl and the Euler integrator, MuJoCo's explicit kd makes the robot fall at these gains.
std::string patched_xml(bool stairs, const sim::G1& g) {
  std::ifstream in(g1_mjcf);
  std::stringstream text;
  text << in.rdbuf();
  std::string xml = text.str();
  xml = std::regex_replace(xml, std::regex(R"(<compiler )"), R"(<compiler autolimits="true" )");
  xml = std::regex_replace(xml, std::regex(R"( actuatorfrc(range|limited)="[^"]*")"), "");
  xml = std::regex_replace(xml, std::regex(R"(<asset>[\s\S]*?</asset>)"), "");
  xml = std::regex_replace(xml, std::regex(R"(<geom [^>]*type="mesh"[^>]*/>)"), "");
  xml = std::regex_replace(xml, std::regex(R"(type="cylinder")"),
                           R"(type="cylinder" contype="0" conaffinity="0")");
  std::string boxes =
      "<option timestep=\"0.005\" integrator=\"implicit\"/>\n<worldbody>\n";
  for (const auto& b : scene(stairs)) {
    const Vec3d c = b.center(), h = b.size() / 2;
    char line[256];
    std::snprintf(line, sizeof line, "<geom type=\"box\" pos=\"%g %g %g\" size=\"%g %g %g\"/>\n",
                  c.x(), c.y(), c.z(), h.x(), h.y(), h.z());
    boxes += line;
  }
  xml = std::regex_replace(xml, std::regex(R"(<worldbody>)"), boxes);
  std::string actuators = "<actuator>\n";
  for (std::size_t i = 0; i < g.model.actuators.size(); ++i) {
    const auto& a = g.model.actuators[i];
    const std::string& joint = g.model.bodies[static_cast<std::size_t>(a.body)].joint_name;
    const auto k = static_cast<Index>(i);
    char line[512];
    std::snprintf(line, sizeof line,
                  "<general joint=\"%s\" gainprm=\"%.17g\" biastype=\"affine\" "
                  "biasprm=\"0 %.17g %.17g\" forcelimited=\"true\" forcerange=\"%g %g\"/>\n",
                  joint.c_str(), g.kp[k], -g.kp[k], -g.kd[k], -a.torque_limit, a.torque_limit);
    actuators += line;
  }
  xml = std::regex_replace(xml, std::regex(R"(<actuator>[\s\S]*?</actuator>)"),
                           actuators + "</actuator>");
  return xml;
}

struct Mujoco {
  mjModel* m = nullptr;
  mjData* d = nullptr;
  const sim::G1* g = nullptr;
  bool squat = false;
  explicit Mujoco(bool stairs, const Ours& ours) : g(&ours.g), squat(ours.squat) {
    char path[] = "/tmp/wmloco_g1_XXXXXX.xml";
    const int fd = mkstemps(path, 4);
    const std::string xml = patched_xml(stairs, ours.g);
    const bool written =
        fd >= 0 && write(fd, xml.data(), xml.size()) == static_cast<ssize_t>(xml.size());
    if (fd >= 0) close(fd);
    char error[1000] = "";
    if (written) m = mj_loadXML(path, nullptr, error, sizeof error);
    unlink(path);
    if (!m) {
      std::printf("# mujoco: %s\n", error);
      return;
    }
    d = mj_makeData(m);
    // same start: our standing configuration (same free-joint layout: position, w x y z)
    const VecX<double> q =
        sim::standing_configuration(ours.g, ours.g.default_pose, stairs ? 0.1 : 0.0);
    for (int i = 0; i < m->nq; ++i) d->qpos[i] = q[i];
    for (int i = 0; i < m->nu; ++i) d->ctrl[i] = ours.g.default_pose[i];
    mj_forward(m, d);
    for (int i = 0; i < 200; ++i) step();
  }
  ~Mujoco() {
    if (d) mj_deleteData(d);
    if (m) mj_deleteModel(m);
  }
  void step() {
    const VecX<double> u = squat_targets(*g, d->time, squat);
    for (int i = 0; i < m->nu; ++i) d->ctrl[i] = u[i];
    mj_step(m, d);
  }
};
#endif

void single_thread(bool stairs, bool squat) {
  const std::string name = std::string("G1 feet-only, ") + (stairs ? "33-box stairs" : "flat") +
                           (squat ? ", squatting" : ", standing") + ", 1 thread";
  Ours ours(stairs, squat);
  const auto print_ours = [&] {
    std::printf("# ours: %d contacts, base z %.3f, %.1f solver sweeps per step\n",
                ours.d.contact_count, ours.d.q[2],
                static_cast<double>(ours.sweeps) / static_cast<double>(ours.steps));
  };
#ifdef WMLOCO_HAVE_MUJOCO
  Mujoco mj(stairs, ours);
  if (!mj.m) {
    std::printf("# mujoco anchor failed to load; skipped\n");
    return;
  }
  // in turn, so the ratio holds while the machine's speed drifts
  const bench::Paired t =
      bench::paired_seconds_per_call([&] { ours.step(); }, [&] { mj.step(); });
  print_ours();
  std::printf("# mujoco: %d contacts, base z %.3f\n", mj.d->ncon, mj.d->qpos[2]);
  bench::report("sim_step", name, 1 / t.a, 1 / t.b, "mujoco_2.2.2", "steps/s", t.ratio);
#else
  const double t_ours = bench::seconds_per_call([&] { ours.step(); });
  print_ours();
  std::printf("# MuJoCo not found: anchor skipped; ours %.4g steps/s\n", 1 / t_ours);
#endif
}

void scaling(Index envs) {
  const sim::G1 g = Ours::load();
  const auto rate = [&](int threads) {
    sim::ReferenceSim s(g, {.num_envs = envs, .decimation = 4, .threads = threads});
    const auto boxes = scene(true);
    s.load_terrain(boxes, 1.0);
    MatX<double> pose(7, envs), joints(12, envs), targets(12, envs);
    std::vector<Index> ids;
    for (Index e = 0; e < envs; ++e) {
      const VecX<double> q =
          sim::standing_configuration(g, g.default_pose, 0.1, 0.001, Vec2<double>(0, 0));
      pose.col(e) = q.head<7>();
      joints.col(e) = g.default_pose;
      targets.col(e) = g.default_pose;
      ids.push_back(e);
    }
    // the same trajectory on every thread count (the stepper is bit-identical across them):
    // from a reset, 50 settling steps, then 100 timed ones; the median of 3 repetitions
    std::vector<double> runs;
    for (int r = 0; r < 3; ++r) {
      s.reset(ids, pose, joints);
      for (int i = 0; i < 50; ++i) s.step(targets);
      const auto t0 = std::chrono::steady_clock::now();
      for (int i = 0; i < 100; ++i) s.step(targets);
      runs.push_back(std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count() /
                     100);
    }
    std::sort(runs.begin(), runs.end());
    return double(envs) * s.decimation() / runs[1];  // physics steps per second over all envs
  };
  const double one = rate(1), two = rate(2);
  bench::report("sim_step", "ReferenceSim " + std::to_string(envs) + " envs, 2 threads vs 1",
                two, one, "ours_1_thread", "steps/s");
}

}  // namespace

int main() {
  for (const bool squat : {false, true}) {
    single_thread(false, squat);
    single_thread(true, squat);
  }
  scaling(64);
  return 0;
}
