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
#include <cstdint>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <iomanip>
#include <iostream>
#include <sstream>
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
    {"kl", "KL OF THE UPDATE (NATS)", [](const train::IterationLog& l) { return l.update.kl; }},
    {"learning_rate", "LEARNING RATE",
     [](const train::IterationLog& l) { return l.update.learning_rate; }},
    {"action_std", "ACTION STD", [](const train::IterationLog& l) { return l.update.action_std; }},
    {"wm_proprio_mse", "PROPRIO MSE",
     [](const train::IterationLog& l) { return l.update.wm_proprio; }},
    {"wm_depth_mse", "DEPTH MSE", [](const train::IterationLog& l) { return l.update.wm_depth; }},
    {"wm_reward_mse", "REWARD MSE",
     [](const train::IterationLog& l) { return l.update.wm_reward; }},
    {"wm_kl", "KL (NATS)", [](const train::IterationLog& l) { return l.update.wm_kl; }},
    {"amp_loss", "DISCRIMINATOR LOSS",
     [](const train::IterationLog& l) { return l.update.amp_total; }},
};

// The protocol of the evaluation after training and of validation during it: the flat one on
// flat ground, else the paper's; 50 episodes (a smoke run: 2 of 1 s).
eval::ProtocolConfig protocol_of(const examples::RunConfig& c, bool smoke) {
  eval::ProtocolConfig p = c.terrain == "flat" ? eval::flat_protocol() : eval::ProtocolConfig{};
  p.smoke = smoke;
  p.episodes = smoke ? 2 : 50;
  if (smoke) p.time_limit_s = 1.0;
  return p;
}

// Validation every train.validate_every iterations: the final evaluation's protocol on the draws
// of another seed (the run's seed + 2^32), so that choosing a checkpoint by it leaves the figure
// reported on the held-out draws of the run's seed unbiased. One row of validation.csv each;
// the best so far (successes; flat: no-fall, then the lower tracking error) is kept as an
// inference-only policy in best/ (`evaluate --run-dir DIR/best`), with best/validation.txt.
template <class Sim>
class Validator {
 public:
  Validator(const examples::RunConfig& c, const train::Settings& s, bool smoke)
      : c_(c), s_(s), protocol_(protocol_of(c, smoke)),
        seed_(c.env.seed + (std::uint64_t(1) << 32)), dir_(c.train.run_dir) {
    std::ifstream in(dir_ + "/best/validation.txt");
    in >> best_iteration_ >> best_score_;
  }

  void operator()(agent::Model<float>& model, const train::IterationLog& l) {
    const Index envs = std::min<Index>(c_.env.num_envs, protocol_.episodes);
    const bool flat = c_.terrain == "flat";
    double score = 0;
    std::ostringstream row;
    row << std::fixed << std::setprecision(1) << l.iteration << "," << l.env_steps << ",";
    if (flat) {
      const auto f = examples::evaluate_flat<Sim>(c_, model, protocol_, envs, seed_);
      score = f.no_fall_pct() - f.velocity_error_mean;
      row << f.episodes << "," << f.no_fall_pct() << "," << 100 * f.wilson.lo << ","
          << 100 * f.wilson.hi << "," << std::setprecision(4) << f.velocity_error_mean << "\n";
      std::printf("validation at %lld: no-fall %.0f %%, tracking error %.3f m/s\n",
                  static_cast<long long>(l.iteration), f.no_fall_pct(), f.velocity_error_mean);
    } else {
      const auto cls = examples::eval_class(c_.terrain);
      const auto cell = examples::evaluate_tier<Sim>(c_, model, cls, terrain::Tier::easy,
                                                     protocol_, envs, seed_);
      score = cell.success_pct();
      row << cell.episodes << "," << cell.success_pct() << "," << 100 * cell.wilson.lo << ","
          << 100 * cell.wilson.hi;
      for (const auto o : eval::all_outcomes)
        if (o != eval::Outcome::success) row << "," << cell.count(o);
      row << "\n";
      std::printf("validation at %lld: Easy %d/%d successes\n",
                  static_cast<long long>(l.iteration), cell.successes, cell.episodes);
    }
    const std::string csv = dir_ + "/validation.csv";
    const bool fresh = !std::filesystem::exists(csv);
    std::ofstream out(csv, std::ios::app);
    if (fresh) out << header(flat);
    out << row.str() << std::flush;
    WMLOCO_REQUIRE(out.good(), "writing '", csv, "' failed");
    if (best_iteration_ < 0 || score > best_score_) keep_best(model, l.iteration, score);
  }

 private:
  const examples::RunConfig& c_;
  const train::Settings& s_;
  eval::ProtocolConfig protocol_;
  std::uint64_t seed_;
  std::string dir_;
  std::int64_t best_iteration_ = -1;
  double best_score_ = 0;

  static std::string header(bool flat) {
    if (flat) return "iteration,env_steps,episodes,no_fall_pct,wilson_lo,wilson_hi,velocity_error\n";
    std::string h = "iteration,env_steps,episodes,success_pct,wilson_lo,wilson_hi";
    for (const auto o : eval::all_outcomes)
      if (o != eval::Outcome::success) h += std::string(",") + eval::name_of(o);
    return h + "\n";
  }

  // written beside best/ and renamed over it, so a best/ is always whole
  void keep_best(agent::Model<float>& model, std::int64_t iteration, double score) {
    namespace fs = std::filesystem;
    const std::string tmp = dir_ + "/best.tmp";
    fs::remove_all(tmp);
    agent::save_policy(tmp + "/checkpoint", model, iteration);
    s_.save_file(tmp + "/config.cfg", "configuration of the run's best validated policy");
    core::write_file_atomic(tmp + "/validation.txt",
                            std::to_string(iteration) + " " + std::to_string(score) + "\n");
    fs::remove_all(dir_ + "/best");
    fs::rename(tmp, dir_ + "/best");
    best_iteration_ = iteration;
    best_score_ = score;
  }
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
  Validator<Sim> validate(c, s, smoke);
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
        if (c.validate_every > 0 && l.iteration % c.validate_every == 0)
          validate(runner.model(), l);
      },
      &g_stop);
  if (!lead) return 0;  // the other ranks' work ends with training
  examples::write_curves(dir, logs, curves, false);
  if (g_stop) std::cout << "interrupted: checkpoint written\n";

  const eval::ProtocolConfig protocol = protocol_of(c, smoke);
  const Index eval_envs = std::min<Index>(c.env.num_envs, protocol.episodes);
  if (evaluate && c.terrain == "flat") {
    std::cout << "evaluating on flat ground (" << protocol.episodes << " episodes of "
              << protocol.time_limit_s << " s, commands forward 0.3-1.0 m/s, lateral +-0.3, "
              << "yaw +-0.5, no pushes, no randomisation)...\n";
    const auto flat =
        examples::evaluate_flat<Sim>(c, runner.model(), protocol, eval_envs, c.env.seed);
    const auto table = eval::flat_table_markdown(flat, "flat, " + c.backend);
    std::ofstream(dir + "/eval_flat.md") << table;
    std::cout << table << "\n";
  } else if (evaluate) {
    std::cout << "evaluating at the Easy tier (" << protocol.episodes << " episodes, held-out "
              << "terrain, no pushes, no randomisation, " << protocol.time_limit_s << " s)...\n";
    const auto cell = examples::evaluate_tier<Sim>(c, runner.model(), examples::eval_class(c.terrain),
                                                   terrain::Tier::easy, protocol, eval_envs,
                                                   c.env.seed);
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
                                        "_episodes.csv beside it)\n")
            << (c.validate_every == 0 ? ""
                                      : "  validation.csv  the validations; best/ the best of "
                                        "them (evaluate --run-dir " + dir + "/best)\n");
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
  WMLOCO_REQUIRE(c.validate_every >= 0, "train.validate_every must be >= 0, got ",
                 c.validate_every);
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
