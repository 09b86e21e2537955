// anchors: mujoco
// Full environment step of the locomotion task (actions, physics × decimation, read-backs,
// foot points and zones, rewards, terminations and resets, depth, observations) for N = 64 and
// 512 envs on 1 and 2 threads, in env-steps per second, with the share of time per stage. The
// anchor is the same task code on the MuJoCo 2.2.2 binding (examples/mujoco), same run, timed
// in turn with ours; the ratio is the median of the pair-by-pair ratios.
#include <cstdio>
#include <string>

#include "support/bench.hpp"
#include <wmloco/core/rng.hpp>
#include <wmloco/env/task.hpp>
#include <wmloco/sim/reference_sim.hpp>

#ifdef WMLOCO_HAVE_MUJOCO
#include "../../examples/mujoco/mujoco_sim.hpp"
#endif

using namespace wmloco;

namespace {

env::Config task_config(Index n, int threads) {
  env::Config c;
  c.num_envs = n;
  c.threads = threads;
  c.profile = true;
  return c;
}

// one task under small random actions, a step per call
template <class Task>
struct Driver {
  Task& task;
  env::Observations<float> obs;
  env::StepInfo<float> info;
  MatX<float> actions;
  env::Stats before;

  explicit Driver(Task& t) : task(t), actions(t.spec().action, t.num_envs()) {
    task.reset_all(obs);
    core::Rng rng(5);
    for (Index i = 0; i < actions.size(); ++i) actions.data()[i] = 0.2f * rng.normal<float>();
    before = task.stats();
  }
  void operator()() { task.step(actions, obs, info); }
  // the share of time per stage since construction
  void print_shares(const char* label) const {
    const env::Stats& st = task.stats();
    const double parts[] = {st.physics - before.physics, st.sensing - before.sensing,
                            st.rewards - before.rewards, st.resets - before.resets,
                            st.depth - before.depth, st.observations - before.observations};
    double total = 0;
    for (const double p : parts) total += p;
    std::printf("  %-10s N %4lld: physics %4.1f%%  sensing %4.1f%%  rewards %4.1f%%  resets "
                "%4.1f%%  depth %4.1f%%  observations %4.1f%%\n",
                label, static_cast<long long>(task.num_envs()), 100 * parts[0] / total,
                100 * parts[1] / total, 100 * parts[2] / total, 100 * parts[3] / total,
                100 * parts[4] / total, 100 * parts[5] / total);
  }
};

}  // namespace

int main() {
  sim::G1Config gc;
  gc.body_collisions = true;
  const sim::G1 g1 = sim::load_g1(gc);
  for (const Index n : {Index(64), Index(512)}) {
    for (const int threads : {1, 2}) {
      sim::ReferenceSim ref(g1, sim::ReferenceSimConfig{n, 4, threads});
      env::LocomotionTask<sim::ReferenceSim> task(task_config(n, threads), ref);
      Driver ours(task);
      const std::string name = "N" + std::to_string(n) + "_threads" + std::to_string(threads);
#ifdef WMLOCO_HAVE_MUJOCO
      mujoco_example::MujocoSimConfig mc;
      mc.num_envs = n;
      mc.threads = threads;
      mujoco_example::MujocoSim mj(mc);
      env::LocomotionTask<mujoco_example::MujocoSim> mj_task(task_config(n, threads), mj);
      Driver anchor(mj_task);
      // in turn, so the ratio holds while the machine's speed drifts
      const bench::Paired t = bench::paired_seconds_per_call(ours, anchor, 9, 0.2);
      ours.print_shares("reference");
      anchor.print_shares("mujoco");
      bench::report("env_step", name, double(n) / t.a, double(n) / t.b, "mujoco_2.2.2_task",
                    "env-steps/s", t.ratio);
#else
      const double seconds = bench::seconds_per_call(ours, 5, 0.2);
      ours.print_shares("reference");
      std::printf("env_step %s: %.4g env-steps/s; MuJoCo not found, anchor skipped\n",
                  name.c_str(), double(n) / seconds);
#endif
    }
  }
  return 0;
}
