// Pendulum-v1 against its definition (gymnasium/envs/classic_control/pendulum.py), the batched
// VecEnv's time limit, clipping, seeding and state files, and the library's PPO learning it with
// CleanRL's configuration.
#include <catch2/catch.hpp>

#include <cmath>
#include <filesystem>
#include <numbers>

#include <wmloco/train/runner.hpp>

#include "../../examples/gym/cleanrl.hpp"
#include "../../examples/gym/pendulum.hpp"
#include "../../examples/gym/task.hpp"

using namespace wmloco;
using gym::Pendulum;

static_assert(gym::ArchivableTask<Pendulum>);
static_assert(env::Env<gym::VecEnv<Pendulum>>);
static_assert(train::CheckpointableEnv<gym::VecEnv<Pendulum>>);

TEST_CASE("pendulum: one step follows Gymnasium's equations", "[gym][pendulum]") {
  // θ̈ = 3g/2l · sin θ + 3/(ml²) · u with g = 10, m = l = 1, semi-implicit Euler at dt = 0.05
  Pendulum p;
  std::array<double, 3> obs{};
  const double theta = 0.7, theta_dot = -1.3, u = 1.5;
  p.set_state(theta, theta_dot);
  const auto r = p.step(std::array<double, 1>{u}, obs);
  const double new_dot = theta_dot + (15.0 * std::sin(theta) + 3.0 * u) * 0.05;
  const double new_theta = theta + new_dot * 0.05;
  CHECK(r.reward == Approx(-(theta * theta + 0.1 * theta_dot * theta_dot + 0.001 * u * u)));
  CHECK_FALSE(r.terminated);
  CHECK(p.theta_dot() == Approx(new_dot));
  CHECK(p.theta() == Approx(new_theta));
  CHECK(obs[0] == Approx(std::cos(new_theta)));
  CHECK(obs[1] == Approx(std::sin(new_theta)));
  CHECK(obs[2] == Approx(new_dot));
}

TEST_CASE("pendulum: the cost wraps the angle and the speed saturates at 8", "[gym][pendulum]") {
  Pendulum p;
  std::array<double, 3> obs{};
  p.set_state(2 * std::numbers::pi, 0);  // upright after a full turn: no cost
  CHECK(p.step(std::array<double, 1>{0.0}, obs).reward == Approx(0).margin(1e-12));
  p.set_state(std::numbers::pi + 0.25, 0);  // wraps to −π + 0.25
  const double wrapped = -std::numbers::pi + 0.25;
  CHECK(p.step(std::array<double, 1>{0.0}, obs).reward == Approx(-wrapped * wrapped));
  p.set_state(1.0, 7.9);
  p.step(std::array<double, 1>{2.0}, obs);
  CHECK(p.theta_dot() == 8.0);
  CHECK(Pendulum::wrap(-3 * std::numbers::pi) == Approx(-std::numbers::pi));
}

TEST_CASE("pendulum: resets draw θ in ±π and θ̇ in ±1", "[gym][pendulum]") {
  Pendulum p;
  core::Rng rng(3);
  std::array<double, 3> obs{};
  double lo = 0, hi = 0;
  for (int i = 0; i < 2000; ++i) {
    p.reset(rng, obs);
    REQUIRE(std::abs(p.theta()) <= std::numbers::pi);
    REQUIRE(std::abs(p.theta_dot()) <= 1.0);
    lo = std::min(lo, p.theta());
    hi = std::max(hi, p.theta());
  }
  CHECK(lo < -3.0);  // the whole range is used
  CHECK(hi > 3.0);
}

TEST_CASE("pendulum vec env: clipping, the 200-step truncation, resets", "[gym][pendulum]") {
  gym::VecEnv<Pendulum, double> env(std::vector<Pendulum>(2), 7, 1);
  env::Observations<double> obs;
  env::StepInfo<double> info;
  env.reset_all(obs);
  REQUIRE(env.spec().proprio == 3);
  REQUIRE(env.spec().action == 1);
  // an action beyond the bound acts as the bound: same next state as ±2
  auto& task = env.tasks()[0];
  const double theta = task.theta(), theta_dot = task.theta_dot();
  MatX<double> a(1, 2);
  a << 50.0, -50.0;
  env.step(a, obs, info);
  const double expected_dot = theta_dot + (15.0 * std::sin(theta) + 3.0 * 2.0) * 0.05;
  CHECK(obs.proprio(2, 0) == Approx(expected_dot));
  CHECK(info.reward(0) ==
        Approx(-(std::pow(Pendulum::wrap(theta), 2) + 0.1 * theta_dot * theta_dot + 0.004)));
  for (int t = 2; t < 200; ++t) {
    env.step(MatX<double>::Zero(1, 2), obs, info);
    REQUIRE_FALSE(info.truncated[0]);
    REQUIRE_FALSE(info.terminated[0]);
  }
  const double before = env.tasks()[0].theta();
  env.step(MatX<double>::Zero(1, 2), obs, info);  // step 200: the time limit
  CHECK(info.truncated[0] == 1);
  CHECK(info.truncated[1] == 1);
  CHECK(info.terminated[0] == 0);
  CHECK(info.reason[0] == env::Termination::time_out);
  CHECK(env.tasks()[0].theta() != before);  // reset: a new episode's state
  CHECK(obs.proprio(0, 0) == Approx(std::cos(env.tasks()[0].theta())));
  env.step(MatX<double>::Zero(1, 2), obs, info);
  CHECK(info.truncated[0] == 0);
}

TEST_CASE("pendulum vec env: results do not depend on the thread count; state files resume exactly",
          "[gym][pendulum]") {
  auto run = [](int threads, int steps) {
    gym::VecEnv<Pendulum, double> env(std::vector<Pendulum>(5), 11, threads);
    env::Observations<double> obs;
    env::StepInfo<double> info;
    env.reset_all(obs);
    for (int t = 0; t < steps; ++t)
      env.step(MatX<double>::Constant(1, 5, std::sin(0.1 * t)), obs, info);
    return obs.proprio;
  };
  CHECK(run(1, 450) == run(2, 450));

  const auto dir = std::filesystem::temp_directory_path() / "wmloco_pendulum_state";
  std::filesystem::create_directories(dir);
  gym::VecEnv<Pendulum, double> a(std::vector<Pendulum>(3), 5, 1);
  env::Observations<double> obs_a, obs_b;
  env::StepInfo<double> info;
  a.reset_all(obs_a);
  for (int t = 0; t < 150; ++t) a.step(MatX<double>::Constant(1, 3, 0.5), obs_a, info);
  a.save_state(dir.string(), obs_a);
  gym::VecEnv<Pendulum, double> b(std::vector<Pendulum>(3), 99, 1);
  b.load_state(dir.string(), obs_b);
  CHECK(obs_b.proprio == obs_a.proprio);
  for (int t = 0; t < 120; ++t) {  // across the time limit: the resets draw the same states
    a.step(MatX<double>::Constant(1, 3, -0.5), obs_a, info);
    b.step(MatX<double>::Constant(1, 3, -0.5), obs_b, info);
  }
  CHECK(obs_b.proprio == obs_a.proprio);
  std::filesystem::remove_all(dir);
}

TEST_CASE("pendulum: PPO with CleanRL's configuration swings it up", "[gym][pendulum][learning]") {
  // a random policy scores about −1200 per episode; within 120k steps CleanRL's PPO passes −400
  // (measured: −220 at 100k, −150 at 200k for seed 1)
  for (std::uint64_t seed : {1u, 2u}) {
    auto a = gym::cleanrl_ppo();
    a.seed = seed;
    train::Config tc;
    tc.iterations = 60;  // × 2048 steps
    tc.save_interval = 1000;
    tc.return_window = 10;
    tc.gemm_threads = 1;
    tc.run_dir = (std::filesystem::temp_directory_path() / "wmloco_pendulum_ppo").string();
    gym::VecEnv<Pendulum> env(std::vector<Pendulum>(1), seed, 1);
    train::Runner runner(tc, a, env, amp::MotionLibrary{});
    double first = 0, last = 0;
    for (int i = 0; i < tc.iterations; ++i) {
      const auto log = runner.step();
      if (i == 1) first = log.mean_return;
      last = log.mean_return;
    }
    INFO("seed " << seed << ": return " << first << " → " << last);
    CHECK(first < -900);
    CHECK(last > -400);
  }
}
