// Trains the library's PPO agent on a control benchmark — Gymnasium's Pendulum-v1, or (built
// with MuJoCo) a MuJoCo v4 task — with CleanRL's MuJoCo PPO configuration by default, through
// the same agent, update and runner as the G1. Writes the resolved configuration, a CSV log, PNG
// curves, the checkpoint and result.json (the return CleanRL reports: the mean of the last 10
// finished training episodes; and the deterministic policy's return on fresh episodes).
//
//   gym_train [--task NAME] [--seed S] [--steps N] [--envs N] [--threads T] [--run-dir DIR]
//             [--config FILE] [--set key=value ...] [--resume] [--smoke]
#include <sys/resource.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <csignal>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <string>
#include <type_traits>
#include <vector>

#include <wmloco/agent.hpp>
#include <wmloco/core/json.hpp>
#include <wmloco/train/plot.hpp>
#include <wmloco/train/policy.hpp>
#include <wmloco/train/runner.hpp>

#include "common/agent_settings.hpp"
#include "common/command_line.hpp"
#include "common/run_dir.hpp"
#include "gym/cleanrl.hpp"
#include "gym/pendulum.hpp"
#include "gym/task.hpp"
#ifdef WMLOCO_HAVE_MUJOCO
#include "gym/mujoco_tasks.hpp"
#endif

using namespace wmloco;

namespace {

std::atomic<bool> g_stop{false};
extern "C" void on_sigint(int) { g_stop = true; }

constexpr const char* usage =
    "gym_train: PPO on Pendulum-v1 or a Gymnasium MuJoCo v4 task (CleanRL's configuration)\n"
    "  --task NAME  --seed S  --steps N (env steps)  --envs N  --threads T  --run-dir DIR\n"
    "  --config FILE  --set key=value  --smoke\n"
    "  --resume (continues DIR with its config.cfg; the command line overrides it)";

struct GymRunConfig {
  agent::Config agent{};
  train::Config train{};
#ifdef WMLOCO_HAVE_MUJOCO
  std::string task = "Hopper-v4";
#else
  std::string task = "Pendulum-v1";  // the one task a build without MuJoCo has
#endif
  std::string model_dir;  ///< the MuJoCo tasks' MJCF folder (empty: the repository's)
  Index num_envs = 1;
  int threads = 1;
  std::int64_t steps = 1'000'000;  ///< env steps of the run (CleanRL's total_timesteps)
  int eval_episodes = 10;          ///< deterministic-policy episodes at the end
  /// a return to time: result.json records the wall time and env steps at which the running
  /// mean return first reached it ("": none)
  std::string target_return;
  bool stop_at_target = false;  ///< end the run there (a time-to-threshold measurement)
};

/// CleanRL's configuration (gym/cleanrl.hpp), its running mean over 10 episodes.
GymRunConfig default_config() {
  GymRunConfig c;
  c.agent = gym::cleanrl_ppo();
  c.train.return_window = 10;
  c.train.run_dir = "runs/gym";
  c.train.gemm_threads = 1;
  return c;
}

train::Settings make_settings(GymRunConfig& c) {
  train::Settings s;
  examples::add_agent_settings(s, c.agent);
  s.add("task", c.task, "Pendulum-v1 or a Gymnasium MuJoCo v4 id (Hopper-v4, ...)");
  s.add("model_dir", c.model_dir, "folder of the MuJoCo tasks' MJCF files (empty: models/gymnasium)");
  s.add("env.num_envs", c.num_envs, "N parallel envs");
  s.add("env.threads", c.threads, "worker threads of the envs");
  s.add("steps", c.steps, "env steps of the run (iterations = steps / (steps_per_env x envs))");
  s.add("eval_episodes", c.eval_episodes, "deterministic-policy episodes at the end");
  s.add("target_return", c.target_return,
        "record when the running mean return first reaches this (empty: none)");
  s.add("stop_at_target", c.stop_at_target, "end the run when target_return is reached");
  s.add("train.save_interval", c.train.save_interval, "checkpoint every K iterations");
  s.add("train.run_dir", c.train.run_dir, "run directory (logs, curves, checkpoint)");
  s.add("train.time_budget_s", c.train.time_budget_s, "stop after this wall time (0: none)");
  s.add("train.return_window", c.train.return_window, "episodes in the running mean return");
  s.add("train.gemm_threads", c.train.gemm_threads, "Eigen GEMM threads of the agent");
  s.add("train.deterministic", c.train.deterministic,
        "bit-identical weights on any thread count (fixed blocks of single-threaded GEMMs)");
  return s;
}

std::vector<std::string> task_ids() {
  std::vector<std::string> ids{"Pendulum-v1"};
#ifdef WMLOCO_HAVE_MUJOCO
  for (const auto& id : gym::mujoco_task_ids()) ids.push_back(id);
#endif
  return ids;
}

/// `n` instances of the task `c.task`, of type `Task` (which `with_task_type` chose).
template <class Task>
std::vector<Task> make_tasks([[maybe_unused]] const GymRunConfig& c, Index n) {
#ifdef WMLOCO_HAVE_MUJOCO
  if constexpr (std::is_same_v<Task, gym::MujocoTask>)
    return gym::make_mujoco_tasks(c.task, n,
                                  c.model_dir.empty() ? gym::default_model_dir() : c.model_dir);
  else
#endif
    return std::vector<Task>(static_cast<std::size_t>(n));
}

/// Calls `f(std::type_identity<Task>{})` with the task type of `c.task`; an unknown task is an
/// error that lists the valid ones.
template <class F>
int with_task_type(const GymRunConfig& c, F&& f) {
  if (c.task == "Pendulum-v1") return f(std::type_identity<gym::Pendulum>{});
#ifdef WMLOCO_HAVE_MUJOCO
  const auto ids = gym::mujoco_task_ids();
  if (std::find(ids.begin(), ids.end(), c.task) != ids.end())
    return f(std::type_identity<gym::MujocoTask>{});
#else
  WMLOCO_REQUIRE(c.task.find("-v4") == std::string::npos, "task '", c.task,
                 "': the MuJoCo tasks need a build with MuJoCo; install libmujoco-dev and "
                 "reconfigure (this build has Pendulum-v1)");
#endif
  std::string valid;
  for (const auto& id : task_ids()) valid += (valid.empty() ? "" : ", ") + id;
  WMLOCO_REQUIRE(false, "unknown task '", c.task, "'; valid tasks: ", valid);
  return 2;
}

const std::vector<examples::Curve> curves = {
    {"mean_return", "RETURN", [](const train::IterationLog& l) { return l.mean_return; }},
    {"mean_episode_length", "EPISODE LENGTH (STEPS)",
     [](const train::IterationLog& l) { return l.mean_episode_length; }},
    {"loss_value", "VALUE LOSS", [](const train::IterationLog& l) { return l.update.value; }},
    {"loss_surrogate", "SURROGATE LOSS",
     [](const train::IterationLog& l) { return l.update.surrogate; }},
    {"kl", "KL (NATS)", [](const train::IterationLog& l) { return l.update.kl; }},
    {"learning_rate", "LEARNING RATE",
     [](const train::IterationLog& l) { return l.update.learning_rate; }},
    {"action_std", "ACTION STD", [](const train::IterationLog& l) { return l.update.action_std; }},
};

/// Mean undiscounted return of the deterministic policy over `episodes` fresh episodes.
template <class Env>
double evaluate_policy(const agent::Model<float>& model, Env& env, int episodes) {
  const Index n = env.num_envs();
  train::AgentPolicy<float> policy(model, n);
  env::Observations<float> obs;
  env::StepInfo<float> info;
  MatX<float> actions;
  env.reset_all(obs);
  std::vector<double> ret(static_cast<std::size_t>(n), 0.0);
  double sum = 0;
  int done = 0;
  while (done < episodes) {
    policy.act(obs, actions);
    env.step(actions, obs, info);
    std::vector<Index> ended;
    for (Index e = 0; e < n; ++e) {
      const auto k = static_cast<std::size_t>(e);
      ret[k] += info.reward(e);
      if (!(info.terminated[k] || info.truncated[k])) continue;
      if (done < episodes) sum += ret[k];
      ++done;
      ret[k] = 0;
      ended.push_back(e);
    }
    policy.reset(ended);
  }
  return sum / episodes;
}

double target_value(const std::string& text) {
  std::size_t used = 0;
  double v = 0;
  try {
    v = std::stod(text, &used);
  } catch (const std::exception&) {
    used = 0;
  }
  WMLOCO_REQUIRE(used == text.size() && std::isfinite(v), "setting 'target_return': '", text,
                 "' is not a number");
  return v;
}

double peak_rss_gb() {
  rusage u{};
  getrusage(RUSAGE_SELF, &u);
  return double(u.ru_maxrss) / (1024.0 * 1024.0);
}

template <class Task>
int train_task(GymRunConfig& c, const train::Settings& s, const std::string& command, bool smoke,
               bool resume) {
  const std::string dir = c.train.run_dir;
  examples::open_run_dir(dir, resume, s);
  Eigen::setNbThreads(1);
  const std::int64_t per_iteration = c.agent.ppo.steps_per_env * c.num_envs;
  c.train.iterations = std::max<std::int64_t>(1, c.steps / per_iteration);
  gym::VecEnv<Task> env(make_tasks<Task>(c, c.num_envs), c.agent.seed, c.threads);
  train::Runner runner(c.train, c.agent, env, amp::MotionLibrary{});
  if (resume) examples::resume_run(runner, dir);
  std::signal(SIGINT, on_sigint);
  std::ofstream csv(dir + "/log.csv", resume ? std::ios::app : std::ios::trunc);
  std::vector<train::IterationLog> logs;
  std::cout << "wmloco gym_train: " << c.task << ", seed " << c.agent.seed << ", " << c.num_envs
            << " envs x " << c.agent.ppo.steps_per_env << " steps, " << c.train.iterations
            << " iterations (" << c.train.iterations * per_iteration << " env steps), run "
            << "directory " << dir << "\n";
  const auto start = std::chrono::steady_clock::now();
  double collection_s = 0, learning_s = 0;
  const bool has_target = !c.target_return.empty();
  const double target = has_target ? target_value(c.target_return) : 0.0;
  double target_s = -1;
  std::int64_t target_steps = -1;
  runner.run(
      [&](const train::IterationLog& l) {
        if (logs.empty() && !resume) csv << train::csv_header(l.term_names);
        csv << train::csv_row(l) << std::flush;
        logs.push_back(l);
        collection_s += l.collection_s;
        learning_s += l.learning_s;
        if (has_target && target_s < 0 && l.episodes > 0 && l.mean_return >= target) {
          target_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
          target_steps = l.env_steps;
          std::printf("target return %.1f reached at %lld env steps, %.3f s\n", target,
                      static_cast<long long>(target_steps), target_s);
          if (c.stop_at_target) g_stop = true;
        }
        if (l.iteration % 10 == 0 || l.iteration == c.train.iterations)
          std::printf("it %lld/%lld  steps %lld  return %.1f  length %.0f  kl %.4f  std %.3f  "
                      "%.0f steps/s  ETA %s\n",
                      static_cast<long long>(l.iteration),
                      static_cast<long long>(l.total_iterations),
                      static_cast<long long>(l.env_steps), l.mean_return, l.mean_episode_length,
                      l.update.kl, l.update.action_std,
                      double(per_iteration) / (l.collection_s + l.learning_s),
                      train::format_duration(l.eta_s).c_str());
        std::fflush(stdout);
      },
      &g_stop);
  const double wall_s =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  examples::write_curves(dir, logs, curves, true);
  if (g_stop && target_s < 0) std::cout << "interrupted: checkpoint written\n";

  // the deterministic policy on fresh episodes of other seeds
  gym::VecEnv<Task> eval_env(make_tasks<Task>(c, c.num_envs), c.agent.seed + 1'000'003,
                             c.threads);
  const int episodes = smoke ? 1 : c.eval_episodes;
  const double deterministic = evaluate_policy(runner.model(), eval_env, episodes);

  const auto& last = logs.empty() ? train::IterationLog{} : logs.back();
  auto j = core::Json::object();
  j.set("task", c.task);
  j.set("seed", static_cast<long long>(c.agent.seed));
  j.set("env_steps", static_cast<long long>(last.env_steps));
  j.set("final_return", last.mean_return);
  j.set("return_window", static_cast<long long>(c.train.return_window));
  j.set("deterministic_return", deterministic);
  j.set("deterministic_episodes", static_cast<long long>(episodes));
  j.set("wall_s", wall_s);
  j.set("collection_s", collection_s);
  j.set("learning_s", learning_s);
  j.set("threads", static_cast<long long>(c.threads));
  j.set("peak_rss_gb", peak_rss_gb());
  if (has_target) {
    j.set("target_return", target);
    j.set("target_wall_s", target_s);  // −1: not reached
    j.set("target_env_steps", static_cast<long long>(target_steps));
  }
  j.set("command", command);
  core::write_file_atomic(dir + "/result.json", j.dump(2) + "\n");
  std::printf("%s seed %llu: return %.1f (mean of the last %zu training episodes) at %lld env "
              "steps, deterministic policy %.1f over %d episodes; %.1f s (collection %.1f s, "
              "learning %.1f s), peak RSS %.2f GB\n",
              c.task.c_str(), static_cast<unsigned long long>(c.agent.seed), last.mean_return,
              c.train.return_window, static_cast<long long>(last.env_steps), deterministic,
              episodes, wall_s, collection_s, learning_s, peak_rss_gb());
  std::cout << "run directory: " << dir << "\n  config.cfg  log.csv  curves/*.png  result.json\n"
            << "  checkpoint/  resume with: gym_train --run-dir " << dir << " --resume\n";
  if (smoke) std::filesystem::remove_all(dir);
  return 0;
}

int run(int argc, char** argv) {
  auto c = default_config();
  auto s = make_settings(c);
  if (examples::on_command_line(argc, argv, "--resume")) examples::load_run_config(argc, argv, s);
  std::vector<std::string> switches;
  const bool go = examples::parse_command_line(argc, argv, s,
                                               {{"--task", "task"},
                                                {"--seed", "seed"},
                                                {"--steps", "steps"},
                                                {"--envs", "env.num_envs"},
                                                {"--threads", "env.threads"},
                                                {"--run-dir", "train.run_dir"}},
                                               switches, {"--resume", "--smoke"}, usage);
  if (!go) return 0;
  const bool smoke = examples::has(switches, "--smoke"),
             resume = examples::has(switches, "--resume");
  if (smoke) {
    for (const char* kv : {"steps=512", "ppo.steps_per_env=128", "ppo.mini_batches=4",
                           "ppo.learning_epochs=2", "env.num_envs=2", "eval_episodes=1"})
      s.apply(kv);
    c.train.run_dir = examples::fresh_smoke_dir("gym_train_" + c.task);
  }
  WMLOCO_REQUIRE(c.num_envs >= 1, "env.num_envs must be >= 1, got ", c.num_envs);
  WMLOCO_REQUIRE(c.threads >= 1, "env.threads must be >= 1, got ", c.threads);
  WMLOCO_REQUIRE(c.steps >= 1, "steps must be >= 1, got ", c.steps);
  WMLOCO_REQUIRE(c.eval_episodes >= 1, "eval_episodes must be >= 1, got ", c.eval_episodes);
  std::string command;
  for (int i = 0; i < argc; ++i) command += (i ? " " : "") + std::string(argv[i]);
  return with_task_type(c, [&]<class Task>(std::type_identity<Task>) {
    return train_task<Task>(c, s, command, smoke, resume);
  });
}

}  // namespace

int main(int argc, char** argv) { return examples::guarded_main("gym_train", argc, argv, run); }
