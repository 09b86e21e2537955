// The Gymnasium MuJoCo v4 tasks of examples/gym/mujoco_tasks.hpp. Every observation, reward
// and termination is re-derived here from the task's raw mjData with Gymnasium's v4 constants
// written as literals. Compiled only when MuJoCo is found (tests/gym/extra.cmake).
#ifdef WMLOCO_HAVE_MUJOCO
#include <catch2/catch.hpp>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <limits>
#include <map>
#include <string>
#include <type_traits>
#include <vector>

#include <wmloco/core/state_file.hpp>

#include "../../examples/gym/mujoco_tasks.hpp"

using namespace wmloco;
using gym::MujocoTask;

static_assert(gym::ArchivableTask<MujocoTask>);
static_assert(std::is_move_constructible_v<MujocoTask> &&
              !std::is_copy_constructible_v<MujocoTask>);

namespace {

/// Gymnasium v4 numbers per id: frame_skip, observation and action sizes, action bound, dt.
struct V4 {
  int frame_skip;
  Index obs, act;
  double bound, dt;
};
const std::map<std::string, V4>& v4() {
  static const std::map<std::string, V4> t{
      {"Hopper-v4", {4, 11, 3, 1.0, 0.008}},
      {"Walker2d-v4", {4, 17, 6, 1.0, 0.008}},
      {"HalfCheetah-v4", {5, 17, 6, 1.0, 0.05}},
      {"Ant-v4", {5, 27, 8, 1.0, 0.05}},
      {"Humanoid-v4", {5, 376, 17, 0.4, 0.015}},
      {"InvertedPendulum-v4", {2, 4, 1, 3.0, 0.04}},
      {"InvertedDoublePendulum-v4", {5, 11, 1, 1.0, 0.05}},
      {"Swimmer-v4", {4, 8, 2, 1.0, 0.04}},
  };
  return t;
}

double clip(double v, double c) { return std::min(c, std::max(-c, v)); }

/// The position Gymnasium differences for the forward reward, read from mjData as it does.
double gym_x(const std::string& id, const mjModel& m, const mjData& d) {
  if (id == "Ant-v4") return d.xpos[3 * mj_name2id(&m, mjOBJ_BODY, "torso")];  // get_body_com
  if (id == "Humanoid-v4") {  // mass_center: Σ body_mass · xipos / Σ body_mass
    double s = 0, mass = 0;
    for (int b = 0; b < m.nbody; ++b) {
      s += m.body_mass[b] * d.xipos[3 * b];
      mass += m.body_mass[b];
    }
    return s / mass;
  }
  return d.qpos[0];
}

/// v4 `_get_obs`. `post` is mjData after an extra mj_rnePostConstraint (for Humanoid's
/// cfrc_ext), `d` the task's own data.
std::vector<double> gym_obs(const std::string& id, const mjModel& m, const mjData& d,
                            const mjData& post) {
  std::vector<double> o;
  const auto qpos_from = [&](int first) {
    for (int i = first; i < m.nq; ++i) o.push_back(d.qpos[i]);
  };
  const auto qvel_clipped = [&](double c) {
    for (int i = 0; i < m.nv; ++i) o.push_back(clip(d.qvel[i], c));
  };
  const double inf = std::numeric_limits<double>::infinity();
  if (id == "Hopper-v4" || id == "Walker2d-v4") {
    qpos_from(1);
    qvel_clipped(10);
  } else if (id == "HalfCheetah-v4") {
    qpos_from(1);
    qvel_clipped(inf);
  } else if (id == "Ant-v4" || id == "Swimmer-v4") {
    qpos_from(2);
    qvel_clipped(inf);
  } else if (id == "Humanoid-v4") {
    qpos_from(2);
    qvel_clipped(inf);
    for (int i = 0; i < 10 * m.nbody; ++i) o.push_back(d.cinert[i]);
    for (int i = 0; i < 6 * m.nbody; ++i) o.push_back(d.cvel[i]);
    for (int i = 0; i < m.nv; ++i) o.push_back(d.qfrc_actuator[i]);
    for (int i = 0; i < 6 * m.nbody; ++i) o.push_back(post.cfrc_ext[i]);
  } else if (id == "InvertedPendulum-v4") {
    qpos_from(0);
    qvel_clipped(inf);
  } else {  // InvertedDoublePendulum-v4
    o.push_back(d.qpos[0]);
    for (int i = 1; i < m.nq; ++i) o.push_back(std::sin(d.qpos[i]));
    for (int i = 1; i < m.nq; ++i) o.push_back(std::cos(d.qpos[i]));
    qvel_clipped(10);
    for (int i = 0; i < m.nv; ++i) o.push_back(clip(d.qfrc_constraint[i], 10));
  }
  return o;
}

/// v4 step reward and `terminated`, from the data after the step.
std::pair<double, bool> gym_reward(const std::string& id, const mjModel& m, const mjData& d,
                                   const std::vector<double>& a, double x_before) {
  const double dt = m.opt.timestep * v4().at(id).frame_skip;
  const double x_velocity = (gym_x(id, m, d) - x_before) / dt;
  double sq = 0;
  for (double v : a) sq += v * v;
  const double z = d.qpos[1], angle = d.qpos[2];
  if (id == "Hopper-v4") {
    bool ok = z > 0.7 && angle > -0.2 && angle < 0.2;
    for (int i = 2; i < m.nq; ++i) ok = ok && std::abs(d.qpos[i]) < 100;
    for (int i = 0; i < m.nv; ++i) ok = ok && std::abs(d.qvel[i]) < 100;
    return {1.0 * x_velocity + 1.0 - 1e-3 * sq, !ok};
  }
  if (id == "Walker2d-v4")
    return {1.0 * x_velocity + 1.0 - 1e-3 * sq, !(z > 0.8 && z < 2.0 && std::abs(angle) < 1.0)};
  if (id == "HalfCheetah-v4") return {1.0 * x_velocity - 0.1 * sq, false};
  if (id == "Ant-v4") {
    bool ok = d.qpos[2] >= 0.2 && d.qpos[2] <= 1.0;
    for (int i = 0; i < m.nq; ++i) ok = ok && std::isfinite(d.qpos[i]);
    for (int i = 0; i < m.nv; ++i) ok = ok && std::isfinite(d.qvel[i]);
    return {x_velocity + 1.0 - 0.5 * sq, !ok};
  }
  if (id == "Humanoid-v4") {
    double ctrl_sq = 0;  // v4 uses data.ctrl
    for (int u = 0; u < m.nu; ++u) ctrl_sq += d.ctrl[u] * d.ctrl[u];
    return {1.25 * x_velocity + 5.0 - 0.1 * ctrl_sq, !(d.qpos[2] > 1.0 && d.qpos[2] < 2.0)};
  }
  if (id == "InvertedPendulum-v4")
    return {1.0, !(std::isfinite(d.qpos[0]) && std::isfinite(d.qpos[1]) &&
                   std::isfinite(d.qvel[0]) && std::isfinite(d.qvel[1])) ||
                     std::abs(d.qpos[1]) > 0.2};
  if (id == "InvertedDoublePendulum-v4") {
    const double x = d.site_xpos[0], y = d.site_xpos[2];
    const double v1 = d.qvel[1], v2 = d.qvel[2];
    return {10 - (0.01 * x * x + (y - 2) * (y - 2)) - (1e-3 * v1 * v1 + 5e-3 * v2 * v2), y <= 1};
  }
  return {1.0 * x_velocity - 1e-4 * sq, false};  // Swimmer-v4
}

/// A scripted action: per-actuator sinusoids at 80% of the bound.
std::vector<double> scripted_action(const gym::TaskSpec& s, int t) {
  std::vector<double> a(static_cast<std::size_t>(s.action));
  for (Index u = 0; u < s.action; ++u)
    a[std::size_t(u)] = 0.8 * s.action_high[u] * std::sin(0.3 * t + 1.7 * double(u));
  return a;
}

/// A copy of `d` with mj_rnePostConstraint run again (what cfrc_ext must hold).
struct PostData {
  mjData* p;
  PostData(const mjModel& m, const mjData& d) : p(mj_copyData(nullptr, &m, &d)) {
    mj_rnePostConstraint(&m, p);
  }
  ~PostData() { mj_deleteData(p); }
  PostData(const PostData&) = delete;
  PostData& operator=(const PostData&) = delete;
};

std::string temp_dir(const std::string& name) {
  const auto dir = std::filesystem::temp_directory_path() / name;
  std::filesystem::remove_all(dir);
  std::filesystem::create_directories(dir);
  return dir.string();
}

}  // namespace

TEST_CASE("mujoco v4: ids, sizes, bounds and timing match the v4 registrations", "[gym][mujoco]") {
  const std::vector<std::string> ids{"Hopper-v4",
                                     "Walker2d-v4",
                                     "HalfCheetah-v4",
                                     "Ant-v4",
                                     "Humanoid-v4",
                                     "InvertedPendulum-v4",
                                     "InvertedDoublePendulum-v4",
                                     "Swimmer-v4"};
  CHECK(gym::mujoco_task_ids() == ids);
  for (const auto& id : ids) {
    INFO(id);
    const MujocoTask t = gym::make_mujoco_task(id);
    const V4& e = v4().at(id);
    const gym::TaskSpec& s = t.spec();
    CHECK(s.name == id);
    CHECK(s.observation == e.obs);
    CHECK(s.action == e.act);
    CHECK(s.max_episode_steps == 1000);
    CHECK(s.dt == Approx(e.dt).epsilon(1e-12));
    REQUIRE(s.action_low.size() == e.act);
    REQUIRE(s.action_high.size() == e.act);
    CHECK((s.action_low.array() == -e.bound).all());
    CHECK((s.action_high.array() == e.bound).all());
    CHECK(t.model().nu == e.act);
  }
  CHECK(std::filesystem::exists(gym::default_model_dir() + "/LICENSE"));
}

TEST_CASE("mujoco v4: scripted trajectories match observations and rewards re-derived from mjData",
          "[gym][mujoco]") {
  for (const auto& id : gym::mujoco_task_ids()) {
    INFO(id);
    MujocoTask t = gym::make_mujoco_task(id);
    core::Rng rng(11, 3);
    std::vector<double> obs(static_cast<std::size_t>(t.spec().observation));
    t.reset(rng, obs);
    int steps = 0, terminations = 0;
    bool saw_contact_force = false;
    for (int k = 0; k < 150; ++k) {
      const std::vector<double> a = scripted_action(t.spec(), k);
      const double x_before = gym_x(id, t.model(), t.data());  // Gymnasium reads it here
      const gym::TaskStep r = t.step(a, obs);
      ++steps;
      const PostData post(t.model(), t.data());
      const std::vector<double> expected = gym_obs(id, t.model(), t.data(), *post.p);
      REQUIRE(expected.size() == obs.size());
      for (std::size_t i = 0; i < obs.size(); ++i) {
        INFO("step " << k << " observation " << i);
        REQUIRE(obs[i] == expected[i]);
      }
      for (int u = 0; u < t.model().nu; ++u) REQUIRE(t.data().ctrl[u] == a[std::size_t(u)]);
      const auto [reward, terminated] = gym_reward(id, t.model(), t.data(), a, x_before);
      INFO("step " << k);
      REQUIRE(r.reward == Approx(reward).epsilon(1e-12).margin(1e-12));
      REQUIRE(r.terminated == terminated);
      if (id == "Humanoid-v4")
        for (int i = 0; i < 6 * t.model().nbody; ++i)
          saw_contact_force = saw_contact_force || t.data().cfrc_ext[i] != 0;
      if (r.terminated) {
        ++terminations;
        t.reset(rng, obs);
      }
    }
    CHECK(steps == 150);
    if (id == "HalfCheetah-v4" || id == "Swimmer-v4") CHECK(terminations == 0);
    // Humanoid-v4 observes real contact forces (mj_rnePostConstraint after the steps)
    if (id == "Humanoid-v4") CHECK(saw_contact_force);
  }
}

TEST_CASE("mujoco v4: failing trajectories terminate Hopper, Walker2d and InvertedPendulum",
          "[gym][mujoco]") {
  for (const std::string id : {"Hopper-v4", "Walker2d-v4", "InvertedPendulum-v4"}) {
    INFO(id);
    MujocoTask t = gym::make_mujoco_task(id);
    core::Rng rng(5);
    std::vector<double> obs(static_cast<std::size_t>(t.spec().observation));
    t.reset(rng, obs);
    // full positive torque on every joint (full push on the cart)
    const std::vector<double> a(static_cast<std::size_t>(t.spec().action), t.spec().action_high[0]);
    int ended = -1;
    for (int k = 0; k < 1000 && ended < 0; ++k)
      if (t.step(a, obs).terminated) ended = k;
    REQUIRE(ended > 0);  // not at once, but within the episode
    const mjData& d = t.data();
    if (id == "Hopper-v4") CHECK((d.qpos[1] <= 0.7 || std::abs(d.qpos[2]) >= 0.2));
    if (id == "Walker2d-v4") CHECK((d.qpos[1] <= 0.8 || std::abs(d.qpos[2]) >= 1.0));
    if (id == "InvertedPendulum-v4") CHECK(std::abs(d.qpos[1]) > 0.2);
  }
}

TEST_CASE("mujoco v4: reset noise stays within the documented bounds", "[gym][mujoco]") {
  // reset_noise_scale of qpos (uniform) and qvel, and whether qvel noise is normal
  const std::map<std::string, std::pair<double, bool>> noise{
      {"Hopper-v4", {5e-3, false}},
      {"Walker2d-v4", {5e-3, false}},
      {"HalfCheetah-v4", {0.1, true}},
      {"Ant-v4", {0.1, true}},
      {"Humanoid-v4", {1e-2, false}},
      {"InvertedPendulum-v4", {0.01, false}},
      {"InvertedDoublePendulum-v4", {0.1, true}},
      {"Swimmer-v4", {0.1, false}}};
  for (const auto& id : gym::mujoco_task_ids()) {
    INFO(id);
    const auto [scale, normal] = noise.at(id);
    MujocoTask t = gym::make_mujoco_task(id);
    const mjModel& m = t.model();
    const mjData& d = t.data();
    std::vector<double> obs(static_cast<std::size_t>(t.spec().observation));
    double max_qpos = 0, max_qvel = 0, sum = 0, sum_sq = 0;
    int n = 0;
    for (int e = 0; e < 100; ++e) {
      core::Rng rng = core::Rng(21).split(std::uint64_t(e));
      t.reset(rng, obs);
      CHECK(d.time == 0);
      // a free joint's quaternion (qpos 3..6 of Ant and Humanoid) gets the noise too, but
      // mj_forward normalises it in place, so it is checked for unit norm instead
      const bool free_joint = m.jnt_type[0] == mjJNT_FREE;
      for (int i = 0; i < m.nq; ++i)
        if (!free_joint || i < 3 || i > 6)
          max_qpos = std::max(max_qpos, std::abs(d.qpos[i] - m.qpos0[i]));
      if (free_joint) {
        const double* q = d.qpos + 3;
        CHECK(q[0] * q[0] + q[1] * q[1] + q[2] * q[2] + q[3] * q[3] == Approx(1).epsilon(1e-12));
        CHECK(q[1] != 0);  // perturbed
      }
      for (int i = 0; i < m.nv; ++i) {
        max_qvel = std::max(max_qvel, std::abs(d.qvel[i]));
        sum += d.qvel[i];
        sum_sq += d.qvel[i] * d.qvel[i];
        ++n;
      }
      const PostData post(m, d);
      REQUIRE(obs == gym_obs(id, m, d, *post.p));
      if (id == "Humanoid-v4")  // no constraint solve has run: cfrc_ext is 0 after a reset
        for (int i = 0; i < 6 * m.nbody; ++i) REQUIRE(d.cfrc_ext[i] == 0);
    }
    CHECK(max_qpos <= scale);
    CHECK(max_qpos > 0.8 * scale);  // the noise is drawn over the whole range
    if (normal) {
      const double mean = sum / n, sd = std::sqrt(sum_sq / n - mean * mean);
      CHECK(std::abs(mean) < 0.25 * scale);
      CHECK(sd == Approx(scale).epsilon(0.2));
      CHECK(max_qvel > scale);  // a normal exceeds its σ somewhere in hundreds of draws
    } else {
      CHECK(max_qvel <= scale);
      CHECK(max_qvel > 0.8 * scale);
    }
  }
}

TEST_CASE("mujoco v4: state_fields round trip continues bit-exactly", "[gym][mujoco]") {
  const std::string dir = temp_dir("wmloco_gym_mujoco_state");
  for (const auto& id : gym::mujoco_task_ids()) {
    INFO(id);
    MujocoTask a = gym::make_mujoco_task(id);
    std::vector<double> obs(static_cast<std::size_t>(a.spec().observation));
    core::Rng rng(8);
    a.reset(rng, obs);
    for (int k = 0; k < 40; ++k) a.step(scripted_action(a.spec(), k), obs);
    const std::string path = dir + "/" + id + ".bin";
    {
      core::StateWriter w;
      a.state_fields(w);
      w.save(path);
    }
    std::vector<std::vector<double>> obs_a;
    std::vector<double> reward_a;
    for (int k = 40; k < 80; ++k) {
      reward_a.push_back(a.step(scripted_action(a.spec(), k), obs).reward);
      obs_a.push_back(obs);
    }
    // a task elsewhere in another episode, then loaded
    MujocoTask b = gym::make_mujoco_task(id);
    core::Rng other(99);
    b.reset(other, obs);
    for (int k = 0; k < 7; ++k) b.step(scripted_action(b.spec(), 3 * k + 1), obs);
    {
      core::StateReader r(path);
      b.state_fields(r);
      r.finish();
    }
    for (int k = 40; k < 80; ++k) {
      const double reward = b.step(scripted_action(b.spec(), k), obs).reward;
      REQUIRE(reward == reward_a[std::size_t(k - 40)]);
      REQUIRE(obs == obs_a[std::size_t(k - 40)]);
    }
  }
  std::filesystem::remove_all(dir);
}

TEST_CASE("mujoco v4: VecEnv over Hopper tasks saves and resumes bit-exactly across resets",
          "[gym][mujoco]") {
  const std::string dir = temp_dir("wmloco_gym_mujoco_vecenv");
  using Vec = gym::VecEnv<MujocoTask, double>;
  const auto actions = [](int k) {
    MatX<double> a(3, 2);
    for (Index e = 0; e < 2; ++e)
      for (Index u = 0; u < 3; ++u) a(u, e) = 1.2 * std::sin(0.2 * k + double(u) + 2.0 * double(e));
    return a;  // partly outside the bounds: VecEnv clips
  };
  env::Observations<double> obs;
  env::StepInfo<double> info;
  Vec env(gym::make_mujoco_tasks("Hopper-v4", 2), 17, 2);
  env.reset_all(obs);
  for (int k = 0; k < 30; ++k) env.step(actions(k), obs, info);
  env.save_state(dir, obs);
  std::vector<MatX<double>> obs_a;
  std::vector<RowVecX<double>> reward_a;
  int ends = 0;
  for (int k = 30; k < 130; ++k) {
    env.step(actions(k), obs, info);
    obs_a.push_back(obs.proprio);
    reward_a.push_back(info.reward);
    for (auto t : info.terminated) ends += t;
  }
  CHECK(ends > 0);  // the continuation crosses auto-resets (the envs' random streams matter)

  Vec resumed(gym::make_mujoco_tasks("Hopper-v4", 2), 123, 1);
  resumed.reset_all(obs);
  resumed.load_state(dir, obs);
  for (int k = 30; k < 130; ++k) {
    resumed.step(actions(k), obs, info);
    REQUIRE(obs.proprio == obs_a[std::size_t(k - 30)]);
    REQUIRE(info.reward == reward_a[std::size_t(k - 30)]);
  }
  std::filesystem::remove_all(dir);
}

TEST_CASE("mujoco v4: tasks are movable and independent", "[gym][mujoco]") {
  std::vector<MujocoTask> tasks;
  for (int e = 0; e < 3; ++e) tasks.push_back(gym::make_mujoco_task("Ant-v4"));  // reallocates
  std::vector<std::vector<double>> obs(3, std::vector<double>(27));
  for (std::size_t e = 0; e < 3; ++e) {
    core::Rng rng(4);  // same noise for all three
    tasks[e].reset(rng, obs[e]);
  }
  for (int k = 0; k < 20; ++k)
    for (std::size_t e = 0; e < 3; ++e) tasks[e].step(scripted_action(tasks[e].spec(), k), obs[e]);
  CHECK(obs[0] == obs[1]);
  CHECK(obs[1] == obs[2]);
  CHECK(&tasks[0].data() != &tasks[1].data());
  CHECK(&tasks[0].model() != &tasks[1].model());
}

TEST_CASE("mujoco v4: bad ids and model files are reported", "[gym][mujoco]") {
  using Catch::Matchers::Contains;
  REQUIRE_THROWS_AS(gym::make_mujoco_task("Hopper-v5"), Error);
  REQUIRE_THROWS_WITH(gym::make_mujoco_task("Hopper-v5"),
                      Contains("'Hopper-v5'") && Contains("Hopper-v4") &&
                          Contains("InvertedDoublePendulum-v4") && Contains("Swimmer-v4"));
  const std::string dir = temp_dir("wmloco_gym_mujoco_models");
  // missing file: the path and MuJoCo's message
  REQUIRE_THROWS_WITH(gym::make_mujoco_task("Walker2d-v4", dir + "/nowhere"),
                      Contains(dir + "/nowhere/walker2d.xml") && Contains("FILE_NOT_FOUND"));
  // a file MuJoCo refuses
  { std::ofstream(dir + "/hopper.xml") << "<mujoco><worldbody><bogus/></worldbody></mujoco>\n"; }
  REQUIRE_THROWS_WITH(gym::make_mujoco_task("Hopper-v4", dir),
                      Contains(dir + "/hopper.xml") && Contains("bogus"));
  // a valid model of the wrong task
  std::filesystem::copy_file(gym::default_model_dir() + "/swimmer.xml", dir + "/ant.xml");
  REQUIRE_THROWS_WITH(gym::make_mujoco_tasks("Ant-v4", 2, dir),
                      Contains(dir + "/ant.xml") && Contains("Ant-v4 has 8"));
  REQUIRE_THROWS_WITH(gym::make_mujoco_tasks("Ant-v4", 0), Contains("count"));
  std::filesystem::remove_all(dir);
}

#endif  // WMLOCO_HAVE_MUJOCO
