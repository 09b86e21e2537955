// Data-parallel training under MPI (run by CTest as `mpirun -np 2 wmloco_mpi_training MODE`):
//   parity  K ranks × N/K envs make the same first update as one process × N envs (float
//           tolerance: only the order of the sums differs), for WM-LOCO (with AMP) and PPO
//   resume  a K-rank run saved after one iteration and resumed continues bit for bit; the same
//           checkpoint resumed by one process keeps the weights exactly and restarts episodes
// Prints one line per check; exits non-zero when one fails (every rank: MPI_Abort).
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <string>

#include <wmloco/core/state_file.hpp>
#include <wmloco/dist/mpi.hpp>
#include <wmloco/train.hpp>

using namespace wmloco;

namespace {

// point masses on a line pulled to a commanded target; every random draw of global env e comes
// from its own stream, so the envs are the same whichever rank steps them
class LineEnv {
 public:
  using Scalar = float;
  LineEnv(Index first, Index count) : first_(first), n_(count), x_(2, count), age_(count) {
    spec_.proprio = spec_.proprio_frame = 3;
    spec_.history = 1;
    spec_.command = 1;
    spec_.depth = 16;  // a 4 × 4 "image" that brightens with the distance to the target
    spec_.depth_height = spec_.depth_width = 4;
    spec_.amp_state = 2;
    spec_.action = 1;
    spec_.control_dt = 0.05;
    spec_.robot_mass = 1;
    for (Index e = 0; e < n_; ++e) rngs_.push_back(core::Rng(7).split(std::uint64_t(first_ + e)));
  }
  Index num_envs() const { return n_; }
  env::ObservationSpec spec() const { return spec_; }
  void reset_all(env::Observations<float>& obs) {
    for (Index e = 0; e < n_; ++e) reset(e);
    observe(obs);
  }
  void step(const MatX<float>& a, env::Observations<float>& obs, env::StepInfo<float>& info) {
    info.reward.resize(n_);
    info.terminated.assign(std::size_t(n_), 0);
    info.truncated.assign(std::size_t(n_), 0);
    info.reason.assign(std::size_t(n_), env::Termination::none);
    info.amp_transition.resize(4, n_);
    info.term_names = {"distance"};
    info.episode_term_sums = MatX<float>::Zero(1, n_);
    info.terrain_level = RowVecX<float>::Zero(n_);
    for (Index e = 0; e < n_; ++e) {
      info.amp_transition.col(e).head(2) = x_.col(e);
      x_(1, e) = 0.8f * x_(1, e) + 0.3f * std::clamp(a(0, e), -1.0f, 1.0f);
      x_(0, e) += 0.2f * x_(1, e);
      info.amp_transition.col(e).tail(2) = x_.col(e);
      info.reward(e) = -std::abs(x_(0, e) - target_(e));
      info.episode_term_sums(0, e) = info.reward(e);
      // episodes of different lengths per env, so that some end inside a short rollout
      if (++age_[std::size_t(e)] >= 5 + (first_ + e) % 4) {
        info.truncated[std::size_t(e)] = 1;
        info.reason[std::size_t(e)] = env::Termination::time_out;
        reset(e);
      }
    }
    observe(obs);
  }
  void save_state(const std::string& dir, const env::Observations<float>&) {
    core::StateWriter w;
    fields(w);
    w.save(dir + "/line_env.bin");
  }
  void load_state(const std::string& dir, env::Observations<float>& obs) {
    core::StateReader r(dir + "/line_env.bin");
    fields(r);
    r.finish();
    observe(obs);
  }

 private:
  template <class Archive>
  void fields(Archive& a) {
    a.field("x", x_);
    a.field("target", target_);
    a.field("age", age_);
    a.field("rngs", rngs_);
  }
  void reset(Index e) {
    auto& r = rngs_[std::size_t(e)];
    x_(0, e) = r.uniform(-1.0f, 1.0f);
    x_(1, e) = 0;
    target_(e) = r.uniform(-0.5f, 0.5f);
    age_[std::size_t(e)] = 0;
  }
  void observe(env::Observations<float>& obs) const {
    obs = env::Observations<float>::zeros(spec_, n_);
    obs.proprio.topRows(2) = x_;
    obs.proprio.row(2) = target_;
    obs.proprio_frame = obs.proprio;
    obs.command.row(0) = target_;
    obs.amp_state = x_;
    for (Index e = 0; e < n_; ++e)
      obs.depth.col(e).setConstant(std::min(1.0f, std::abs(x_(0, e) - target_(e))));
  }
  Index first_, n_;
  env::ObservationSpec spec_;
  MatX<float> x_;
  RowVecX<float> target_ = RowVecX<float>::Zero(n_);
  std::vector<int> age_;
  std::vector<core::Rng> rngs_;
};

agent::Config small_agent(agent::Method method) {
  agent::Config c;
  c.method = method;
  c.inputs.depth.stage_channels = {4};
  c.proprio_encoder_hidden = {16};
  c.proprio_embed = 8;
  c.world_model.deter = 16;
  c.world_model.hidden = 16;
  c.world_model.stoch = 4;
  c.world_model.decoder_hidden = {16};
  c.world_model.feature_hidden = {16};
  c.world_model.feature = 8;
  c.actor.expert_hidden = {16, 16};
  c.critic.expert_hidden = {16, 16};
  c.amp.hidden = {16};
  c.amp.state = 2;
  c.ppo.steps_per_env = 8;
  c.ppo.mini_batches = 2;
  c.ppo.learning_epochs = 2;
  c.ppo.learning_rate = 3e-3;
  return c;
}

amp::MotionLibrary line_library() {
  amp::MotionLibrary lib;
  lib.state_size = 2;
  lib.fps = {20};
  MatX<double> states(2, 40);
  for (Index f = 0; f < 40; ++f) states.col(f) << std::exp(-0.1 * double(f)), -0.1;
  lib.states = {states};
  return lib;
}

constexpr Index all_envs = 8;
int failures = 0;

void check(const core::Communicator& comm, bool ok, const std::string& what) {
  if (comm.rank() == 0) std::printf("%s: %s\n", ok ? "ok" : "FAILED", what.c_str());
  failures += ok ? 0 : 1;
}

struct Run {
  LineEnv env;
  train::Runner<LineEnv> runner;
  Run(const agent::Config& a, const train::Config& t, const core::Communicator& comm, Index first,
      Index count)
      : env(first, count), runner(t, a, env, line_library(), comm) {}
};

train::Config train_config(const std::string& dir) {
  train::Config t;
  t.iterations = 3;
  t.run_dir = dir;
  return t;
}

double relative_difference(const VecX<float>& a, const VecX<float>& b) {
  return double((a - b).cwiseAbs().maxCoeff()) / double(b.cwiseAbs().maxCoeff());
}

void parity(const core::Communicator& comm, agent::Method method, const std::string& dir) {
  const auto a = small_agent(method);
  const Index n = all_envs / comm.size();
  Run ranks(a, train_config(dir), comm, comm.rank() * n, n);
  const VecX<float> before = ranks.runner.model().arena.values();
  const auto log = ranks.runner.step();
  if (comm.rank() != 0) return;
  Run one(a, train_config(dir), core::single_process(), 0, all_envs);
  const auto reference = one.runner.step();
  const auto& w = ranks.runner.model().arena.values();
  const auto& w1 = one.runner.model().arena.values();
  const double moved = relative_difference(w1, before), diff = relative_difference(w, w1);
  const std::string name = agent::name_of(method);
  std::printf("  %s: update moved the weights by %.3g (relative), ranks vs one process %.3g\n",
              name.c_str(), moved, diff);
  check(comm, moved > 1e-3, name + ": the first update changes the weights");
  check(comm, diff < 1e-4 * moved, name + ": " + std::to_string(comm.size()) + " ranks x " +
                                       std::to_string(n) + " envs give one process's update");
  check(comm, std::abs(log.update.kl - reference.update.kl) <= 1e-4 * reference.update.kl,
        name + ": the same KL");
  check(comm,
        std::abs(log.update.value - reference.update.value) <= 1e-4 * reference.update.value,
        name + ": the same value loss");
  check(comm,
        log.episodes == reference.episodes &&
            std::abs(log.mean_return - reference.mean_return) <=
                1e-9 * std::abs(reference.mean_return),
        name + ": the same episodes (" + std::to_string(log.episodes) + ") and mean return");
  const auto& mu = ranks.runner.model().proprio_normalizer.mean;
  check(comm, (mu - one.runner.model().proprio_normalizer.mean).cwiseAbs().maxCoeff() < 1e-5f,
        name + ": the same observation normaliser");
  if (method == agent::Method::wmloco)
    check(comm,
          relative_difference(ranks.runner.model().amp_arena.values(),
                              one.runner.model().amp_arena.values()) < 1e-4,
          name + ": the same AMP discriminator");
}

// ppo.balanced_ranks: minibatches with as many envs of each rank; the ranks stay in step
void balanced(const core::Communicator& comm, const std::string& dir) {
  auto a = small_agent(agent::Method::wmloco);
  a.ppo.balanced_ranks = true;
  const Index n = all_envs / comm.size();
  Run ranks(a, train_config(dir), comm, comm.rank() * n, n);
  const VecX<float> before = ranks.runner.model().arena.values();
  ranks.runner.step();
  const auto& w = ranks.runner.model().arena.values();
  const auto crc = core::crc32c(w.data(), std::size_t(w.size()) * sizeof(float));
  const auto all = comm.allgather(std::uint64_t(crc));
  check(comm, std::all_of(all.begin(), all.end(), [&](auto h) { return h == all[0]; }) &&
                  relative_difference(w, before) > 1e-3,
        "balanced_ranks: the update moves the weights and every rank holds the same");
}

void resume(const core::Communicator& comm, const std::string& dir) {
  const auto a = small_agent(agent::Method::wmloco);
  const Index n = all_envs / comm.size();
  auto t = train_config(dir);
  Run straight(a, t, comm, comm.rank() * n, n);
  for (int i = 0; i < 3; ++i) straight.runner.step();
  Run first(a, t, comm, comm.rank() * n, n);
  first.runner.step();
  first.runner.save(dir + "/checkpoint");
  Run resumed(a, t, comm, comm.rank() * n, n);
  resumed.runner.load(dir + "/checkpoint");
  resumed.runner.step();
  resumed.runner.step();
  const bool same = resumed.runner.model().arena.values() == straight.runner.model().arena.values();
  check(comm, comm.sum(same ? 0.0 : 1.0) == 0,
        std::to_string(comm.size()) + "-rank resume continues bit for bit");
  if (comm.rank() == 0) {  // the checkpoint by one process with every env
    Run one(a, t, core::single_process(), 0, all_envs);
    one.runner.load(dir + "/checkpoint");
    check(comm, one.runner.model().arena.values() == first.runner.model().arena.values() &&
                    one.runner.trainer().adam_state.m == first.runner.trainer().adam_state.m,
          "one process resumes the K-rank checkpoint with its weights and optimiser exact");
    check(comm, one.runner.trainer().start.isOnes(), "... and restarts every episode");
  }
}

}  // namespace

int main(int argc, char** argv) {
  const dist::MpiCommunicator world(argc, argv);
  try {
    const std::string mode = argc > 1 ? argv[1] : "";
    WMLOCO_REQUIRE(mode == "parity" || mode == "resume", "usage: ", argv[0], " parity|resume");
    const auto dir = std::filesystem::temp_directory_path() / ("wmloco_mpi_" + mode);
    if (world.rank() == 0) {
      std::filesystem::remove_all(dir);
      std::filesystem::create_directories(dir);
    }
    world.barrier();
    if (mode == "parity") {
      parity(world, agent::Method::wmloco, dir.string());
      parity(world, agent::Method::ppo, dir.string());
      balanced(world, dir.string());
    } else {
      resume(world, dir.string());
    }
    world.barrier();
    if (world.rank() == 0) std::filesystem::remove_all(dir);
  } catch (const std::exception& e) {
    world.abort_after("wmloco_mpi_training", e);
  }
  if (failures > 0) MPI_Abort(MPI_COMM_WORLD, 1);
  return 0;
}
