// A downstream program built against the installed package (see CMakeLists.txt beside it): the
// G1 and the shipped flat-ground policy (models/pretrained/g1_flat_ppo), both found by
// core::data_file in the installed prefix's share/wmloco, walk 5 s on the reference stepper.
// Exits 0 only when the robot walked them without a fall.
#include <cmath>
#include <iostream>

#include <wmloco/wmloco.hpp>

using namespace wmloco;

namespace {

int run() {
  // the robot and the task of the policy's config.cfg (examples/configs/flat.cfg): blind, a gait
  // phase in the observation, one 40 m flat tile; the flat protocol's commands, no noise
  sim::G1Config robot;
  robot.body_collisions = true;
  std::cout << "G1 from " << core::data_file(robot.mjcf_path) << "\n";
  const sim::G1 g1 = sim::load_g1(robot);
  env::Config base;
  base.blind = true;
  base.obs.gait_phase = true;
  base.robot.init_pose_scale_lo = 0.5;
  base.robot.init_pose_scale_hi = 1.5;
  base.terrain.world.tile.size_x = 40;
  base.terrain.world.tile.size_y = 40;
  base.terrain.world.tile.spawn_margin = 15;
  env::Config e = env::flat_evaluation_config(base, 1);
  e.num_envs = 1;
  e.threads = 1;
  sim::ReferenceSim sim(g1, sim::ReferenceSimConfig{1, 4, 1});
  env::LocomotionTask<sim::ReferenceSim, float> task(e, sim);

  // the policy's architecture: the PPO baseline, one expert per head, no AMP prior; loading the
  // checkpoint checks every tensor's shape against it
  agent::Config a;
  a.method = agent::Method::ppo;
  a.use_amp = false;
  a.actor.experts = 1;
  a.critic.experts = 1;
  a.inputs = train::agent_inputs(task.spec(), a.inputs);
  auto model = agent::make_model<float>(a);
  // the trainer only holds the checkpoint's optimiser state, sized by its 256 training envs
  auto trainer = agent::make_trainer(model, 256);
  const std::string checkpoint = core::data_file("models/pretrained/g1_flat_ppo/checkpoint");
  std::cout << "policy from " << checkpoint << "\n";
  agent::load_checkpoint(checkpoint, model, trainer);
  train::AgentPolicy<float> policy(model, 1);

  auto obs = env::Observations<float>::zeros(task.spec(), 1);
  MatX<float> actions;
  env::StepInfo<float> info;
  task.reset_all(obs);
  policy.reset({0});
  const long steps = std::lround(5.0 / task.spec().control_dt);
  Vec3<float> start = Vec3<float>::Zero();
  for (long k = 0; k < steps; ++k) {
    policy.act(obs, actions);
    task.step(actions, obs, info);
    if (k == 0) start = info.base_position.col(0);
    if (info.terminated[0]) {
      std::cout << "the G1 fell after " << info.episode_time[0] << " s\n";
      return 1;
    }
  }
  const float travelled = (info.base_position.col(0) - start).head<2>().norm();
  std::cout << "the G1 walked " << steps << " control steps (" << steps * task.spec().control_dt
            << " s) without a fall, " << travelled << " m from where it started\n";
  // commanded 0.3-1.0 m/s forward: a policy that only stands would stay within a few cm
  return travelled > 0.5f ? 0 : 1;
}

}  // namespace

int main() {
  try {
    return run();
  } catch (const std::exception& e) {
    std::cerr << "wmloco consumer: " << e.what() << "\n";
    return 2;
  }
}
