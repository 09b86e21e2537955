// The inference-only agent in a 50 Hz control loop: the path a user copies onto the robot. Here
// the robot is the reference stepper (1 env, the evaluation configuration on an Easy tile of the
// run's terrain class, or the flat protocol's for a flat-ground policy); on hardware the task's
// observations come from the robot's state estimator and depth camera, and the actions go to the
// joint PD controllers. Prints the latency of the policy call and of the whole control step
// (percentiles in µs, share of the 20 ms budget) and the weights. With --export-policy OUT it
// writes what the robot needs instead: the inference-only policy (OUT/checkpoint/policy.*, no
// optimiser state) and the run's configuration without this machine's paths (OUT/config.cfg) —
// a folder that --run-dir, and models/pretrained/ as --pretrained, accept.
//
//   deploy [--run-dir DIR | --pretrained NAME] [--steps 500] [--export-policy OUT]
//   [--config FILE] [--set key=value ...] [--smoke]
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <iostream>

#include "common/setup.hpp"

using namespace wmloco;

namespace {

constexpr const char* usage =
    "deploy: the inference-only policy in a 50 Hz loop on the reference stepper, with latency\n"
    "  --run-dir DIR (a train run; without it: freshly initialised weights)\n"
    "  --pretrained NAME (a shipped policy, models/pretrained/<name>)  --steps N\n"
    "  --export-policy OUT (write the inference-only policy and config.cfg to OUT, then exit)\n"
    "  --config FILE  --set key=value  --smoke";

// nearest-rank percentile of sorted samples
double percentile(const std::vector<double>& sorted, double p) {
  const auto k = static_cast<std::size_t>(std::ceil(p * double(sorted.size())));
  return sorted[std::min(sorted.size() - 1, k > 0 ? k - 1 : 0)];
}

// OUT/checkpoint/policy.* and OUT/config.cfg (deploy's own keys and this machine's paths left out;
// the model path too when it is the bundled G1, which every machine resolves for itself)
void export_policy(const std::string& out, const train::Settings& s, const std::string& model_path,
                   agent::Model<float>& model, const std::string& checkpoint) {
  namespace fs = std::filesystem;
  WMLOCO_REQUIRE(!fs::exists(out) || fs::is_empty(out), "--export-policy ", out,
                 ": exists and is not empty; choose another directory or remove it");
  std::vector<std::string> omit = {"deploy.", "train.run_dir", "init_from"};
  std::error_code ec;
  const auto bundled = core::data_file(examples::default_config().model);
  if (fs::equivalent(core::data_file(model_path), bundled, ec)) omit.push_back("model");
  const auto iterations =
      checkpoint.empty() ? std::int64_t{0}  // fresh weights
                         : agent::trained_iterations(checkpoint, agent::name_of(model.cfg.method));
  agent::save_policy(out + "/checkpoint", model, iterations);
  s.save_file(out + "/config.cfg",
              "configuration of " + (checkpoint.empty() ? std::string("fresh weights") : checkpoint) +
                  " (" + std::to_string(iterations) + " iterations), by deploy --export-policy",
              omit);
  const auto size = fs::file_size(out + "/checkpoint/policy.bin");
  std::cout << "deploy: wrote the inference-only policy to " << out << "/checkpoint ("
            << size << " bytes";
  if (!checkpoint.empty() && fs::exists(checkpoint + "/tensors.bin"))
    std::cout << ", the checkpoint's tensors " << fs::file_size(checkpoint + "/tensors.bin");
  std::cout << ") and " << out << "/config.cfg\n";
}

void print_latency(const char* what, std::vector<double> us, double budget_us) {
  std::sort(us.begin(), us.end());
  std::printf("%-13s p50 %8.0f  p90 %8.0f  p99 %8.0f  max %8.0f µs   p99 = %5.1f %% of %.0f ms\n",
              what, percentile(us, 0.5), percentile(us, 0.9), percentile(us, 0.99), us.back(),
              100 * percentile(us, 0.99) / budget_us, budget_us / 1000);
}

int run(int argc, char** argv) {
  auto c = examples::default_config();
  auto s = examples::make_settings(c);
  long steps = 500;
  s.add("deploy.steps", steps, "control steps to run");

  std::string pretrained, export_dir;
  s.add("deploy.pretrained", pretrained, "a shipped policy (models/pretrained/<name>)");
  s.add("deploy.export_policy", export_dir,
        "write the inference-only policy and the run's config.cfg into this directory, then exit");

  // a run's resolved configuration first (the architecture must match its checkpoint)
  const auto source = examples::load_run_config(argc, argv, s);
  const std::string& run_dir = source.dir;
  std::vector<std::string> switches;
  if (!examples::parse_command_line(argc, argv, s,
                                    {{"--run-dir", "train.run_dir"},
                                     {"--pretrained", "deploy.pretrained"},
                                     {"--steps", "deploy.steps"},
                                     {"--export-policy", "deploy.export_policy"}},
                                    switches, {"--smoke"}, usage))
    return 0;
  examples::check_pretrained(source, c.terrain, "reference");
  const bool smoke = examples::has(switches, "--smoke");
  if (smoke) steps = 50;
  WMLOCO_REQUIRE(steps >= 1, "deploy.steps must be >= 1, got ", steps);

  Eigen::setNbThreads(1);
  examples::ReferenceRig rig(c, examples::deployment_config(c));
  auto& task = rig.task;

  // the model: the run's architecture, its checkpoint's weights (or fresh ones)
  const std::string checkpoint = run_dir.empty() ? "" : run_dir + "/checkpoint";
  auto model = examples::run_model(c, task.spec(), checkpoint);
  if (!export_dir.empty()) {
    export_policy(export_dir, s, c.model, model, checkpoint);
    return 0;
  }
  if (!run_dir.empty()) {
    std::cout << "deploy: weights of " << run_dir << "/checkpoint\n";
  } else {
    std::cout << "deploy: freshly initialised weights (no --run-dir): latency only, the robot "
                 "will not walk\n";
  }
  train::AgentPolicy<float> policy(model, 1);

  // everything the loop touches is allocated here, before the first step
  auto obs = env::Observations<float>::zeros(task.spec(), 1);
  MatX<float> actions = MatX<float>::Zero(task.spec().action, 1);
  env::StepInfo<float> info;
  std::vector<double> policy_us, step_us;
  policy_us.reserve(std::size_t(steps));
  step_us.reserve(std::size_t(steps));
  task.reset_all(obs);
  policy.reset({0});

  using clock = std::chrono::steady_clock;
  const auto us = [](clock::time_point a0, clock::time_point a1) {
    return std::chrono::duration<double, std::micro>(a1 - a0).count();
  };
  long falls = 0, time_outs = 0;
  for (long k = 0; k < steps; ++k) {
    const auto t0 = clock::now();
    policy.act(obs, actions);  // observations -> joint position targets
    const auto t1 = clock::now();
    task.step(actions, obs, info);  // the robot: PD control, physics, sensing, next observations
    const auto t2 = clock::now();
    policy_us.push_back(us(t0, t1));
    step_us.push_back(us(t0, t2));
    if (info.terminated[0] || info.truncated[0]) {  // the env restarted: forget the memory
      policy.reset({0});
      ++(info.terminated[0] ? falls : time_outs);
    }
  }

  const double budget_us = task.spec().control_dt * 1e6;
  Index critic = 0;
  for (const auto& t : model.arena.entries())
    if (t.name.rfind("critic", 0) == 0) critic += t.rows * t.cols;
  const auto bytes = model.arena.size() * Index(sizeof(float));
  std::printf("%ld control steps at %.0f Hz (episode ends: %ld terminated, %ld timed out), %s\n",
              steps, 1 / task.spec().control_dt, falls, time_outs, agent::name_of(c.agent.method));
  print_latency("policy call", policy_us, budget_us);
  print_latency("control step", step_us, budget_us);
  std::printf(
      "weights: %lld bytes (float32), %lld without the critic, which deployment "
      "does not run\n",
      static_cast<long long>(bytes), static_cast<long long>(bytes - critic * Index(sizeof(float))));
  return 0;
}

}  // namespace

int main(int argc, char** argv) { return examples::guarded_main("deploy", argc, argv, run); }
