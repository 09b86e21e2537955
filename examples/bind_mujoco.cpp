// The locomotion task on MuJoCo: the same `env::LocomotionTask` code as on the reference
// stepper, over `MujocoSim` (examples/mujoco/mujoco_sim.hpp), which loads the G1 MJCF patched
// for MuJoCo 2.2.2 and the task's terrain exported as MJCF boxes. Holds the default pose (zero
// actions) and prints episode ends and a summary. `--smoke` runs 25 steps of 4 envs.
#include <cstdio>
#include <cstring>

#ifdef WMLOCO_HAVE_MUJOCO
#include <wmloco/env/task.hpp>

#include "mujoco/mujoco_sim.hpp"

using namespace wmloco;

int main(int argc, char** argv) {
  const bool smoke = argc > 1 && std::strcmp(argv[1], "--smoke") == 0;
  const Index n = smoke ? 4 : 64;
  const int steps = smoke ? 25 : 500;
  mujoco_example::MujocoSimConfig sim_cfg;
  sim_cfg.num_envs = n;
  mujoco_example::MujocoSim sim(sim_cfg);
  env::Config cfg;
  cfg.num_envs = n;
  env::LocomotionTask<mujoco_example::MujocoSim> task(cfg, sim);
  std::printf("MuJoCo %s: %zu terrain boxes, %zu bodies, %lld joints, control dt %.3f s\n",
              mj_versionString(), task.world().boxes().size(), sim.body_names().size(),
              static_cast<long long>(sim.num_joints()), task.spec().control_dt);
  env::Observations<float> obs;
  env::StepInfo<float> info;
  task.reset_all(obs);
  const MatX<float> actions = MatX<float>::Zero(task.spec().action, n);
  int ended = 0;
  double reward = 0;
  for (int k = 0; k < steps; ++k) {
    task.step(actions, obs, info);
    reward += info.reward.sum();
    for (Index e = 0; e < n; ++e) {
      if (info.reason[std::size_t(e)] == env::Termination::none) continue;
      ++ended;
      std::printf("step %d env %lld: %s, level %g\n", k, static_cast<long long>(e),
                  env::name_of(info.reason[std::size_t(e)]), info.terrain_level(e));
    }
  }
  std::printf("%d steps x %lld envs: %d episode ends, mean reward per env-step %.4f, "
              "mean base height %.3f m\n",
              steps, static_cast<long long>(n), ended, reward / (double(steps) * double(n)),
              obs.amp_state.rows() > 0 ? sim.base_position().row(2).mean() : 0.0);
  return 0;
}
#else
int main() {
  std::printf("bind_mujoco: built without MuJoCo (not found, or examples/mujoco.cmake not "
              "included); skipped\n");
  return 0;
}
#endif
