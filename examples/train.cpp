// Trains WM-LOCO (or the PPO baseline) on the reference stepper or on MuJoCo (when built with
// it), then evaluates the policy at the Easy tier with the paper's protocol on the same
// simulator. Everything lands in the run directory: the resolved configuration, a CSV log, PNG
// learning curves, the checkpoint and the evaluation tables; --resume continues a run with its
// saved configuration.
//
//   train [--method wmloco|ppo] [--terrain stairs|gap|stones|mixed|flat] [--envs N] [--threads T]
//         [--iterations K] [--seed S] [--run-dir DIR] [--time-budget SECONDS]
//         [--backend reference|mujoco] [--config FILE] [--set key=value ...] [--resume]
//         [--init-from DIR|NAME] [--no-eval] [--smoke]
//
// Data parallel under MPI (when built with it): `mpirun -np K train …` runs one training on K
// processes, each stepping env.num_envs / K envs; rank 0 writes the run directory and evaluates
// (docs/distributed.md).
#include <atomic>
#include <csignal>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <unistd.h>

#include "common/run_dir.hpp"
#include "common/setup.hpp"
#if WMLOCO_HAVE_MPI
#include <wmloco/dist/mpi.hpp>
#endif

using namespace wmloco;

namespace {

std::atomic<bool> g_stop{false};
extern "C" void on_sigint(int) { g_stop = true; }

constexpr const char* usage =
    "train: WM-LOCO / PPO training, then the Easy-tier evaluation on the same simulator\n"
    "  --method wmloco|ppo  --terrain stairs|gap|stones|mixed|flat  --envs N  --threads T\n"
    "  --iterations K  --seed S  --run-dir DIR  --time-budget SECONDS\n"
    "  --backend reference|mujoco (mujoco: when built with MuJoCo)\n"
    "  --config FILE|NAME (NAME: examples/configs/NAME.cfg, e.g. flat)  --set key=value\n"
    "  --init-from DIR|NAME (start from a trained run or shipped policy: agent::warm_start)\n"
    "  --no-eval  --smoke\n"
    "  --resume (continues DIR with its config.cfg; the command line overrides it)";

// the curves the README promises, from the logged history
const std::vector<examples::Curve> curves = {
    {"mean_return", "RETURN", [](const train::IterationLog& l) { return l.mean_return; }},
    {"mean_episode_length", "EPISODE LENGTH (CONTROL STEPS)",
     [](const train::IterationLog& l) { return l.mean_episode_length; }},
    {"mean_terrain_level", "TERRAIN LEVEL (ROW)",
     [](const train::IterationLog& l) { return l.mean_terrain_level; }},
    {"loss_surrogate", "SURROGATE LOSS",
     [](const train::IterationLog& l) { return l.update.surrogate; }},
    {"loss_value", "VALUE LOSS", [](const train::IterationLog& l) { return l.update.value; }},
    {"entropy", "ENTROPY (NATS)", [](const train::IterationLog& l) { return l.update.entropy; }},
    {"wm_proprio_mse", "PROPRIO MSE",
     [](const train::IterationLog& l) { return l.update.wm_proprio; }},
    {"wm_depth_mse", "DEPTH MSE", [](const train::IterationLog& l) { return l.update.wm_depth; }},
    {"wm_reward_mse", "REWARD MSE",
     [](const train::IterationLog& l) { return l.update.wm_reward; }},
    {"wm_kl", "KL (NATS)", [](const train::IterationLog& l) { return l.update.wm_kl; }},
    {"amp_loss", "DISCRIMINATOR LOSS",
     [](const train::IterationLog& l) { return l.update.amp_total; }},
};

// one code path for every simulator: the run directory, training, the Easy-tier evaluation
template <class Sim>
int train_and_evaluate(const examples::RunConfig& c, const train::Settings& s, bool smoke,
                       bool resume, bool evaluate, const core::Communicator& comm) {
  const std::string dir = c.train.run_dir;
  const bool lead = comm.rank() == 0;  // the rank that writes the run directory and reports
  if (lead) examples::open_run_dir(dir, resume, s);
  comm.barrier();

  // GEMMs outside the agent on one thread: OpenMP workers would compete with the env's pool;
  // the runner gives the agent's own GEMMs train.gemm_threads (0: as many as the env)
  Eigen::setNbThreads(1);
  train::Config tc = c.train;
  if (tc.gemm_threads == 0) tc.gemm_threads = c.env.threads;
  // this rank's envs: env.num_envs / K of them, envs [rank·N/K, (rank + 1)·N/K) of the batch
  env::Config shard = c.env;
  shard.num_envs /= comm.size();
  shard.first_env = shard.num_envs * comm.rank();
  shard.total_envs = c.env.num_envs;
  examples::Rig<Sim> rig(c, shard);
  train::Runner runner(tc, c.agent, rig.task, examples::load_motion(c), comm);
  if (resume && lead) {
    examples::resume_run(runner, dir);
  } else if (resume) {
    runner.load(dir + "/checkpoint");
  } else if (!c.init_from.empty()) {
    agent::warm_start(examples::source_model(c.init_from), runner.model());
    if (lead)
      std::cout << "initialised from " << c.init_from
                << ": the policy starts as its source's, the new pathways' inputs at zero weight\n";
  }
  std::signal(SIGINT, on_sigint);
  const bool tty = isatty(STDOUT_FILENO);
  std::ofstream csv;
  if (lead) csv.open(dir + "/log.csv", resume ? std::ios::app : std::ios::trunc);
  std::vector<train::IterationLog> logs;
  if (lead)
    std::cout << "wmloco train: " << agent::name_of(c.agent.method) << " on '" << c.terrain
              << "' (" << c.backend << "), " << c.env.num_envs << " envs"
              << (comm.single() ? "" : " on " + std::to_string(comm.size()) + " ranks") << ", "
              << c.env.threads << " threads" << (comm.single() ? "" : " each") << ", "
              << c.train.iterations << " iterations, run directory " << dir << "\n";
  runner.run(
      [&](const train::IterationLog& l) {
        if (logs.empty() && !resume) csv << train::csv_header(l.term_names);
        csv << train::csv_row(l) << std::flush;
        logs.push_back(l);
        const bool block = tty || l.iteration % 10 == 0 || l.iteration == c.train.iterations;
        if (block)
          std::cout << train::console_block(l, runner.steps_per_iteration(),
                                            agent::name_of(c.agent.method));
        else
          std::printf("it %lld/%lld  return %.2f  length %.0f  level %.2f  %.0f steps/s  ETA %s\n",
                      static_cast<long long>(l.iteration),
                      static_cast<long long>(l.total_iterations), l.mean_return,
                      l.mean_episode_length, l.mean_terrain_level,
                      double(runner.steps_per_iteration()) / (l.collection_s + l.learning_s),
                      train::format_duration(l.eta_s).c_str());
        std::fflush(stdout);
      },
      &g_stop);
  if (!lead) return 0;  // the other ranks' work ends with training
  examples::write_curves(dir, logs, curves, false);
  if (g_stop) std::cout << "interrupted: checkpoint written\n";

  if (evaluate && c.terrain == "flat") {
    eval::ProtocolConfig protocol = eval::flat_protocol();
    protocol.smoke = smoke;
    protocol.episodes = smoke ? 2 : 50;
    if (smoke) protocol.time_limit_s = 1.0;
    std::cout << "evaluating on flat ground (" << protocol.episodes << " episodes of "
              << protocol.time_limit_s << " s, commands forward 0.3-1.0 m/s, lateral +-0.3, "
              << "yaw +-0.5, no pushes, no randomisation)...\n";
    const auto flat = examples::evaluate_flat<Sim>(
        c, runner.model(), protocol, std::min<Index>(c.env.num_envs, protocol.episodes));
    const auto table = eval::flat_table_markdown(flat, "flat, " + c.backend);
    std::ofstream(dir + "/eval_flat.md") << table;
    std::cout << table << "\n";
  } else if (evaluate) {
    const auto cls = examples::eval_class(c.terrain);
    env::Config e = env::evaluation_config(terrain::Tier::easy, cls, c.env, c.env.seed);
    e.num_envs = smoke ? 2 : std::min<Index>(c.env.num_envs, 50);
    eval::ProtocolConfig protocol;
    protocol.smoke = smoke;
    protocol.episodes = smoke ? 2 : 50;
    if (smoke) protocol.time_limit_s = e.termination.episode_length = 1.0;
    examples::Rig<Sim> eval_rig(c, e);
    train::AgentPolicy<float> policy(runner.model(), e.num_envs);
    std::cout << "evaluating at the Easy tier (" << protocol.episodes << " episodes, held-out "
              << "terrain, no pushes, no randomisation, " << protocol.time_limit_s << " s)...\n";
    const auto cell =
        eval::evaluate_setting({c.agent.method, cls, terrain::Tier::easy}, protocol, eval_rig.task,
                               policy);
    const auto table = eval::main_table_markdown({cell});
    std::ofstream(dir + "/eval_easy.md") << table << "\n" << eval::gait_table_markdown({cell});
    std::ofstream(dir + "/eval_easy.csv") << eval::main_table_csv({cell});
    std::ofstream(dir + "/eval_easy_episodes.csv") << eval::episodes_csv({cell});
    std::cout << table << "\n";
  }
  std::cout << "run directory: " << dir << "\n  config.cfg      resolved configuration\n"
            << "  log.csv         one row per iteration\n  curves/*.png    learning curves\n"
            << "  checkpoint/     resume with: train --run-dir " << dir << " --resume\n"
            << (!evaluate              ? ""
                : c.terrain == "flat" ? "  eval_flat.md    the flat-ground evaluation\n"
                                      : "  eval_easy.md    the Easy-tier evaluation (.csv and "
                                        "_episodes.csv beside it)\n");
  if (smoke) std::filesystem::remove_all(dir);
  return 0;
}

int run(int argc, char** argv, const core::Communicator& comm) {
  auto c = examples::default_config();
  auto s = examples::make_settings(c);
  // a resumed run continues with its own configuration (backend included) unless overridden
  if (examples::on_command_line(argc, argv, "--resume")) examples::load_run_config(argc, argv, s);
  std::vector<std::string> switches;
  const bool go =
      examples::parse_command_line(argc, argv, s,
                                   {{"--method", "method"},
                                    {"--terrain", "terrain"},
                                    {"--envs", "env.num_envs"},
                                    {"--threads", "env.threads"},
                                    {"--iterations", "train.iterations"},
                                    {"--seed", "seed"},
                                    {"--run-dir", "train.run_dir"},
                                    {"--time-budget", "train.time_budget_s"},
                                    {"--backend", "backend"},
                                    {"--init-from", "init_from"}},
                                   switches, {"--resume", "--no-eval", "--smoke"}, usage);
  if (!go) return 0;
  const bool smoke = examples::has(switches, "--smoke"),
             resume = examples::has(switches, "--resume");
  if (smoke) {  // seconds, not minutes: tiny everything, a temporary run directory per backend
    examples::apply_smoke_sizes(s);
    c.train.run_dir =
        examples::fresh_smoke_dir("train_" + c.backend + "_" + c.terrain, comm.rank() == 0);
  }
  WMLOCO_REQUIRE(c.env.num_envs % comm.size() == 0, "env.num_envs = ", c.env.num_envs,
                 " does not divide into the ", comm.size(), " ranks of this run (mpirun -np ",
                 comm.size(), "): choose a multiple of ", comm.size());
  examples::resolve_terrain(c);
  return examples::with_backend(c, [&]<class Sim>(std::type_identity<Sim>) {
    return train_and_evaluate<Sim>(c, s, smoke, resume, !examples::has(switches, "--no-eval"),
                                   comm);
  });
}

}  // namespace

int main(int argc, char** argv) {
#if WMLOCO_HAVE_MPI
  if (dist::launched_by_mpi()) {
    const dist::MpiCommunicator world(argc, argv);
    try {
      return run(argc, argv, world);
    } catch (const std::exception& e) {
      world.abort_after("train", e);  // every rank stops; the last checkpoint stays as it was
    }
  }
#endif
  return examples::guarded_main("train", argc, argv, [](int n, char** v) {
    return run(n, v, core::single_process());
  });
}
