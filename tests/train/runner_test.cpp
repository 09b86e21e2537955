#include <cmath>
#include <filesystem>
#include <fstream>

#include <catch2/catch.hpp>

#include <wmloco/core/file.hpp>
#include <wmloco/core/state_file.hpp>
#include <wmloco/train.hpp>

using namespace wmloco;

namespace {

// a point mass in the plane that must reach the origin; observations are its state, a tiny
// "depth" image that brightens with the distance, and the AMP state; checkpointable
class PlaneEnv {
 public:
  using Scalar = float;
  static constexpr int horizon = 30;
  explicit PlaneEnv(Index n) : n_(n), x_(2, n), v_(2, n), age_(n), rng_(4) {
    spec_.proprio = 4;
    spec_.proprio_frame = 4;
    spec_.history = 1;
    spec_.depth = 64;
    spec_.depth_height = 8;
    spec_.depth_width = 8;
    spec_.command = 3;
    spec_.amp_state = 3;
    spec_.action = 2;
    spec_.control_dt = 0.05;
    spec_.robot_mass = 1;
  }
  Index num_envs() const { return n_; }
  env::ObservationSpec spec() const { return spec_; }
  void reset_all(env::Observations<float>& obs) {
    for (Index e = 0; e < n_; ++e) reset(e);
    observe(obs);
  }
  void step(const MatX<float>& a, env::Observations<float>& obs, env::StepInfo<float>& info) {
    info.reward.resize(n_);
    info.terminated.assign(static_cast<std::size_t>(n_), 0);
    info.truncated.assign(static_cast<std::size_t>(n_), 0);
    info.reason.assign(static_cast<std::size_t>(n_), env::Termination::none);
    info.amp_transition.resize(6, n_);
    info.term_names = {"distance"};
    info.episode_term_sums = MatX<float>::Zero(1, n_);
    info.terrain_level = RowVecX<float>::Zero(n_);
    for (Index e = 0; e < n_; ++e) {
      info.amp_transition.col(e).head(3) << x_(0, e), x_(1, e), v_(0, e);
      v_.col(e) = 0.8f * v_.col(e) + 0.3f * a.col(e).cwiseMax(-1.0f).cwiseMin(1.0f);
      x_.col(e) += 0.2f * v_.col(e);
      info.amp_transition.col(e).tail(3) << x_(0, e), x_(1, e), v_(0, e);
      info.reward(e) = -x_.col(e).squaredNorm();
      sums_(e) += info.reward(e);
      if (++age_[e] >= horizon) {
        info.truncated[static_cast<std::size_t>(e)] = 1;
        info.reason[static_cast<std::size_t>(e)] = env::Termination::time_out;
        info.episode_term_sums(0, e) = sums_(e);
        reset(e);
      }
    }
    observe(obs);
  }
  void save_state(const std::string& dir, const env::Observations<float>&) {
    core::StateWriter w;
    state_fields(w);
    w.save(dir + "/plane_env.bin");
  }
  void load_state(const std::string& dir, env::Observations<float>& obs) {
    core::StateReader r(dir + "/plane_env.bin");
    state_fields(r);
    r.finish();
    observe(obs);
  }
  template <class Archive>
  void state_fields(Archive& a) {
    a.field("x", x_);
    a.field("v", v_);
    a.field("age", age_);
    a.field("sums", sums_);
    a.field("rng", rng_);
  }

 private:
  void reset(Index e) {
    x_(0, e) = rng_.uniform(-1.0f, 1.0f);
    x_(1, e) = rng_.uniform(-1.0f, 1.0f);
    v_.col(e).setZero();
    age_[e] = 0;
    sums_(e) = 0;
  }
  void observe(env::Observations<float>& obs) const {
    obs = env::Observations<float>::zeros(spec_, n_);
    obs.proprio.topRows(2) = x_;
    obs.proprio.bottomRows(2) = v_;
    obs.proprio_frame = obs.proprio;
    for (Index e = 0; e < n_; ++e) obs.depth.col(e).setConstant(std::min(1.0f, x_.col(e).norm()));
    obs.amp_state.resize(3, n_);
  }
  Index n_;
  env::ObservationSpec spec_;
  MatX<float> x_, v_;
  std::vector<int> age_;
  RowVecX<float> sums_ = RowVecX<float>::Zero(64);
  core::Rng rng_;
};

agent::Config small_agent(agent::Method method) {
  agent::Config c;
  c.method = method;
  c.inputs.depth.stage_channels = {4};
  c.proprio_encoder_hidden = {32};
  c.proprio_embed = 16;
  c.world_model.deter = 32;
  c.world_model.hidden = 32;
  c.world_model.stoch = 4;
  c.world_model.decoder_hidden = {32};
  c.world_model.feature_hidden = {16};
  c.world_model.feature = 8;
  c.actor.expert_hidden = {32, 32};
  c.actor.experts = 2;
  c.critic.expert_hidden = {32, 32};
  c.critic.experts = 2;
  c.amp.hidden = {32};
  c.init_action_std = 0.5;
  c.ppo.learning_rate = 3e-3;
  return c;
}

amp::MotionLibrary plane_library() {
  amp::MotionLibrary lib;
  lib.state_size = 3;
  lib.fps = {20};
  MatX<double> states(3, 40);
  for (Index f = 0; f < 40; ++f) states.col(f) << std::exp(-0.1 * double(f)), 0, -0.1;
  lib.states = {states};
  return lib;
}

// 4 iterations straight against the same run stopped at iteration 2 (its checkpoint) and
// resumed in a new process: the weights, the step count and the actor's memory must agree
void check_resume_is_exact(const std::string& name, const agent::Config& a_cfg) {
  const auto dir = (std::filesystem::temp_directory_path() / name).string();
  std::filesystem::remove_all(dir);
  train::Config cfg;
  cfg.iterations = 4;
  cfg.run_dir = dir;
  cfg.save_interval = 2;
  PlaneEnv straight_env(16);
  train::Runner straight(cfg, a_cfg, straight_env, plane_library());
  std::vector<std::int64_t> straight_steps, resumed_steps;
  straight.run([&](const train::IterationLog& l) { straight_steps.push_back(l.env_steps); });
  auto half = cfg;
  half.iterations = 2;
  half.run_dir = dir + "/half";
  PlaneEnv first_env(16);
  train::Runner first(half, a_cfg, first_env, plane_library());
  first.run([](const train::IterationLog&) {});
  PlaneEnv resumed_env(16);
  auto rest = cfg;
  rest.run_dir = dir + "/rest";
  train::Runner resumed(rest, a_cfg, resumed_env, plane_library());
  resumed.load(half.run_dir + "/checkpoint");
  CHECK(resumed.iteration() == 2);
  CHECK(resumed.trainer().actor.step == first.trainer().actor.step);
  resumed.run([&](const train::IterationLog& l) { resumed_steps.push_back(l.env_steps); });
  CHECK(resumed.iteration() == 4);
  // the step count continues too
  REQUIRE(resumed_steps.size() == 2);
  CHECK(resumed_steps == std::vector<std::int64_t>(straight_steps.begin() + 2, straight_steps.end()));
  CHECK(resumed.trainer().actor.step == straight.trainer().actor.step);
  CHECK(resumed.trainer().actor.action_history == straight.trainer().actor.action_history);
  CHECK(resumed.model().arena.values() == straight.model().arena.values());
  CHECK(resumed.model().amp_arena.values() == straight.model().amp_arena.values());
  std::filesystem::remove_all(dir);
}

}  // namespace

TEST_CASE("a resumed run continues exactly: 4 iterations = 2 + resume + 2",
          "[train][resume][threads]") {
  check_resume_is_exact("wmloco_train_resume", small_agent(agent::Method::wmloco));
}

TEST_CASE("a slower world model (rssm.interval 5) resumes exactly too: the phase continues",
          "[train][resume][interval][threads]") {
  // 24 steps per rollout: the resume at iteration 2 falls at phase 48 % 5 = 3, with episodes
  // (horizon 30) restarting mid-interval
  auto a_cfg = small_agent(agent::Method::wmloco);
  a_cfg.world_model.interval = 5;
  check_resume_is_exact("wmloco_train_resume_5", a_cfg);
}

TEST_CASE("a time budget ends the run with a checkpoint, and the ETA counts the budget down",
          "[train][budget]") {
  train::Config cfg;
  cfg.iterations = 1000;
  cfg.time_budget_s = 1e-6;  // spent by the first iteration
  cfg.run_dir = (std::filesystem::temp_directory_path() / "wmloco_train_budget").string();
  std::filesystem::remove_all(cfg.run_dir);
  PlaneEnv env(8);
  train::Runner runner(cfg, small_agent(agent::Method::ppo), env, plane_library());
  std::vector<train::IterationLog> logs;
  runner.run([&](const train::IterationLog& l) { logs.push_back(l); });
  REQUIRE(logs.size() == 1);
  // 999 iterations are left, but the budget is spent: nothing remains to wait for
  CHECK(logs[0].eta_s == 0);
  CHECK(agent::holds_checkpoint(cfg.run_dir + "/checkpoint"));
  std::filesystem::remove_all(cfg.run_dir);
}

TEST_CASE("deterministic mode: the same seed gives the same weights on 1 and 2 GEMM threads",
          "[train][deterministic][threads]") {
  // WM-LOCO with a wide actor and one minibatch of 64 envs × 24 steps: weight gradients with an
  // inner dimension of 1 536 samples, which Eigen's threaded GEMM blocks by its thread count
  auto a_cfg = small_agent(agent::Method::wmloco);
  a_cfg.actor.expert_hidden = {256, 256};
  a_cfg.critic.expert_hidden = {256, 256};
  a_cfg.ppo.mini_batches = 1;
  auto weights = [&](int threads, bool deterministic) {
    train::Config cfg;
    cfg.iterations = 2;
    cfg.save_interval = 100;
    cfg.gemm_threads = threads;
    cfg.deterministic = deterministic;
    cfg.run_dir = (std::filesystem::temp_directory_path() / "wmloco_train_deterministic").string();
    std::filesystem::remove_all(cfg.run_dir);
    PlaneEnv env(64);
    train::Runner runner(cfg, a_cfg, env, plane_library());
    runner.run([](const train::IterationLog&) {});
    std::filesystem::remove_all(cfg.run_dir);
    return std::make_pair(runner.model().arena.values(), runner.model().amp_arena.values());
  };
  const auto one = weights(1, true), two = weights(2, true);
  CHECK(two.first == one.first);
  CHECK(two.second == one.second);
  const auto plain1 = weights(1, false), plain2 = weights(2, false);
  if (plain1 == plain2)
    WARN("Eigen's threaded GEMM gave the same weights on 1 and 2 threads here: nothing to compare");
}

TEST_CASE("a corrupt or missing latest checkpoint falls back to the previous one, exactly",
          "[train][resume][threads]") {
  namespace fs = std::filesystem;
  const auto a_cfg = small_agent(agent::Method::ppo);
  const auto dir = (fs::temp_directory_path() / "wmloco_train_fallback").string();
  fs::remove_all(dir);
  train::Config cfg;
  cfg.iterations = 4;
  cfg.save_interval = 2;
  cfg.run_dir = dir + "/straight";
  PlaneEnv straight_env(16);
  train::Runner straight(cfg, a_cfg, straight_env, plane_library());
  straight.run([](const train::IterationLog&) {});
  // a run that saved at 2 and 4: checkpoint/ is iteration 4, checkpoint.prev/ iteration 2
  auto saved_twice = cfg;
  saved_twice.run_dir = dir + "/run";
  PlaneEnv run_env(16);
  train::Runner run(saved_twice, a_cfg, run_env, plane_library());
  run.run([](const train::IterationLog&) {});
  const std::string latest = saved_twice.run_dir + "/checkpoint";
  REQUIRE(fs::exists(latest + ".prev/state.json"));
  CHECK_FALSE(fs::exists(latest + ".tmp"));

  const auto resume_from = [&](std::int64_t expect_iteration) {
    PlaneEnv env(16);
    auto rest = cfg;
    rest.run_dir = dir + "/rest";
    train::Runner resumed(rest, a_cfg, env, plane_library());
    const std::string restored = resumed.load(latest);
    CHECK(resumed.iteration() == expect_iteration);
    resumed.run([](const train::IterationLog&) {});
    CHECK(resumed.model().arena.values() == straight.model().arena.values());
    return restored;
  };
  SECTION("one flipped bit in the latest tensors") {
    std::string bytes = core::read_file(latest + "/tensors.bin");
    bytes[bytes.size() / 2] = static_cast<char>(bytes[bytes.size() / 2] ^ 4);
    core::write_file_atomic(latest + "/tensors.bin", bytes);
    CHECK(resume_from(2) == latest + ".prev");
  }
  SECTION("an edited state.json") {
    std::string text = core::read_file(latest + "/state.json");
    text.replace(text.find("\"iteration\": 4"), 14, "\"iteration\": 3");
    core::write_file_atomic(latest + "/state.json", text);
    CHECK(resume_from(2) == latest + ".prev");
  }
  SECTION("killed between the two renames: no checkpoint/, only checkpoint.prev/") {
    fs::remove_all(latest);
    CHECK(resume_from(2) == latest + ".prev");
  }
  SECTION("an intact latest checkpoint is the one restored") {
    CHECK(resume_from(4) == latest);
  }
  SECTION("both damaged: the error names the latest's file") {
    for (const std::string& d : {latest, latest + ".prev"}) {
      std::string bytes = core::read_file(d + "/plane_env.bin");
      bytes[20] = static_cast<char>(bytes[20] ^ 1);
      core::write_file_atomic(d + "/plane_env.bin", bytes);
    }
    PlaneEnv env(16);
    train::Runner resumed(cfg, a_cfg, env, plane_library());
    CHECK_THROWS_WITH(resumed.load(latest),
                      Catch::Contains("checkpoint.prev/plane_env.bin") &&
                          Catch::Contains("does not match its checksum"));
  }
  fs::remove_all(dir);
}

TEST_CASE("the runner trains both methods from the same code and logs every term",
          "[train][learning]") {
  for (auto method : {agent::Method::ppo, agent::Method::wmloco}) {
    train::Config cfg;
    cfg.iterations = 40;
    cfg.run_dir = (std::filesystem::temp_directory_path() / "wmloco_train_learn").string();
    PlaneEnv env(32);
    train::Runner runner(cfg, small_agent(method), env, plane_library());
    std::vector<train::IterationLog> logs;
    runner.run([&](const train::IterationLog& l) { logs.push_back(l); });
    REQUIRE(logs.size() == 40);
    const double early = logs[2].mean_return, late = logs.back().mean_return;
    INFO(agent::name_of(method) << ": mean return " << early << " -> " << late);
    // standing still returns 30·E‖x₀‖² = −20 per episode (the initial noisy policy −30…−40);
    // both methods reach −1.4…−1.5 here in 40 iterations
    CHECK(late > -5.0);
    CHECK(late > early + 10);
    CHECK(logs.back().term_names == std::vector<std::string>{"distance"});
    if (method == agent::Method::wmloco) CHECK(logs.back().update.wm_depth > 0);
    const auto block = train::console_block(logs.back(), runner.steps_per_iteration(), "x");
    CHECK(block.find("Learning iteration 40/40") != std::string::npos);
    CHECK(block.find("Episode_Reward/distance:") != std::string::npos);
    CHECK(train::csv_row(logs.back()).find(',') != std::string::npos);
    std::filesystem::remove_all(cfg.run_dir);
  }
}
