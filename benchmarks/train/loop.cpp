// The full training loop of the default WM-LOCO run (G1 on the reference stepper, flat + stairs
// grid, the example's agent): one iteration = collection of T = 24 steps of N envs (policy
// inference + env step) and the joint update. For N = 64, 256, 1024 on 1 and 2 threads it prints
// collection env-steps/s and update samples/s (samples × epochs / learning time; one epoch is
// timed, the rate of five is the same), the share of the env inside collection, and peak RSS.
// Anchor: the bare env step of the same task (no policy) in the same run, so the ratio is the
// share of collection throughput the policy leaves (1 = inference is free).
//
// The agent's GEMMs (policy forward in collection, the update) run on as many threads as the
// env (train.gemm_threads, the example's default); WMLOCO_GEMM_THREADS=K sets K instead.
//
// usage: wmloco_bench_train_loop [N ...]   (default 64 256 1024)
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <string>
#include <vector>

#include <Eigen/Core>

#include <wmloco/wmloco.hpp>

#include "support/bench.hpp"

using namespace wmloco;

namespace {

long peak_rss_kb() {
  std::ifstream f("/proc/self/status");
  for (std::string line; std::getline(f, line);)
    if (line.rfind("VmHWM:", 0) == 0) return std::atol(line.c_str() + 6);
  return -1;
}

env::Config task_config(Index n, int threads) {
  env::Config c;
  c.num_envs = n;
  c.threads = threads;
  c.terrain.world.columns = {terrain::TerrainClass::flat, terrain::TerrainClass::stairs};
  return c;
}

}  // namespace

int main(int argc, char** argv) {
  const char* gemm = std::getenv("WMLOCO_GEMM_THREADS");
  const int gemm_threads = gemm ? std::atoi(gemm) : 0;
  std::vector<Index> sizes;
  for (int i = 1; i < argc; ++i) sizes.push_back(std::atol(argv[i]));
  if (sizes.empty()) sizes = {64, 256, 1024};
  Eigen::setNbThreads(1);  // GEMMs outside the agent on one thread, as in the train example
  sim::G1Config gc;
  gc.body_collisions = true;
  const sim::G1 g1 = sim::load_g1(gc);
  const auto run_dir = (std::filesystem::temp_directory_path() / "wmloco_bench_loop").string();
  for (const Index n : sizes) {
    for (const int threads : {1, 2}) {
      const env::Config ec = task_config(n, threads);
      sim::ReferenceSim sim(g1, sim::ReferenceSimConfig{n, 4, threads});
      env::LocomotionTask<sim::ReferenceSim, float> task(ec, sim);
      // the anchor: the bare env step under small random actions
      env::Observations<float> obs;
      env::StepInfo<float> info;
      task.reset_all(obs);
      MatX<float> actions(task.spec().action, n);
      core::Rng rng(5);
      for (Index i = 0; i < actions.size(); ++i) actions.data()[i] = 0.2f * rng.normal<float>();
      const double env_s =
          bench::seconds_per_call([&] { task.step(actions, obs, info); }, 3, 0.5);

      agent::Config ac;
      ac.ppo.mini_batches = 4;
      ac.ppo.learning_epochs = 1;
      train::Config tc;
      tc.iterations = 2;
      tc.run_dir = run_dir;
      tc.gemm_threads = gemm_threads > 0 ? gemm_threads : threads;
      train::Runner runner(tc, ac, task, amp::make_library({amp::make_walking_clip()}));
      runner.step();  // warm-up: first-touch of the rollout and optimiser buffers
      const train::IterationLog l = runner.step();
      const double steps = double(runner.steps_per_iteration());
      const double collect = steps / l.collection_s;
      const double samples = steps * double(ac.ppo.learning_epochs) / l.learning_s;
      const std::string name = "N" + std::to_string(n) + "_threads" + std::to_string(threads);
      std::printf("  %-16s collection %8.0f env-steps/s (%.1f s)  update %8.0f samples/s "
                  "(%.1f s/epoch)  iteration %.1f s at 5 epochs  peak RSS %.0f MB\n",
                  name.c_str(), collect, l.collection_s, samples, l.learning_s,
                  l.collection_s + 5 * l.learning_s, double(peak_rss_kb()) / 1024);
      bench::report("train_loop_collection", name, collect, double(n) / env_s, "bare_env_step",
                    "env-steps/s");
      std::printf("{\"benchmark\": \"train_loop_update\", \"case\": \"%s\", \"ours\": %.6g, "
                  "\"unit\": \"samples/s\", \"peak_rss_mb\": %.1f}\n",
                  name.c_str(), samples, double(peak_rss_kb()) / 1024);
      std::fflush(stdout);
    }
  }
  std::filesystem::remove_all(run_dir);
  return 0;
}
