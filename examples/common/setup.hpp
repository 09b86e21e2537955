#pragma once
// What the example programs share: one configuration (agent, env, run) with every field
// reachable as a named setting, the G1 on the chosen simulator (the reference stepper, or MuJoCo
// when the program is built with it), the locomotion task, the run's model, and the command line
// (common/command_line.hpp).
#include <algorithm>
#include <cstdlib>
#include <memory>
#include <string>
#include <type_traits>
#include <vector>

#include <wmloco/wmloco.hpp>

#include "agent_settings.hpp"
#include "command_line.hpp"
#ifdef WMLOCO_HAVE_MUJOCO
#include "../mujoco/mujoco_sim.hpp"
#endif

namespace wmloco::examples {

/// Everything a run is made of.
struct RunConfig {
  ::wmloco::agent::Config agent{};
  ::wmloco::env::Config env{};
  ::wmloco::train::Config train{};
  std::string terrain = "stairs";  ///< stairs | gap | stones | mixed | flat
  std::string backend = "reference";
  std::string model = "models/unitree_g1/g1_12dof.xml";  ///< found by core::data_file
  std::string motion =
      "";                ///< a wmloco-motion v1 CSV for the AMP prior; empty: the procedural walk
  int sim_threads = 0;  ///< 0: the same as env.threads
  /// a trained run (directory or shipped policy's name) a new run starts from; empty: fresh
  std::string init_from;
  /// `train`: validate every K iterations (0: never): the Easy tier (flat: the flat protocol) on
  /// draws of another seed than the held-out ones reported at the end, the best kept in best/
  std::int64_t validate_every = 0;
};

/// The defaults: the paper's settings scaled to a 2-core CPU (documented in README.md).
/// rsl_rl's 4096 envs × 24 steps in 4 minibatches give every Adam step 24 576 samples; at 64 envs
/// in 4 the step had 384, its gradient was mostly noise, and the KL-adaptive rate sat at its
/// floor while the action std could not fall. 256 envs in one minibatch give 6 144 samples a
/// step, where the rate settles at 2e-4 … 7e-4 (docs/results/flat/README.md, "What pins the
/// rate").
inline RunConfig default_config() {
  RunConfig c;
  c.env.num_envs = 256;
  c.env.threads = 2;
  c.agent.ppo.mini_batches = 1;
  c.train.iterations = 1500;
  return c;
}

/// Registers every setting of `c` (keys are what --set and config files use).
inline train::Settings make_settings(RunConfig& c) {
  train::Settings s;
  add_agent_settings(s, c.agent);
  add_choice(s, "terrain", {"stairs", "gap", "stones", "mixed", "flat"}, c.terrain,
             "training terrain: a flat column and the class's column (mixed: all classes; "
             "flat: flat ground only, the flat reward schedule)");
  add_choice(s, "backend", {"reference", "mujoco"}, c.backend,
             "the simulator (mujoco: in programs built with MuJoCo)");
  s.add("model", c.model, "the G1 12-DoF MJCF file");
  s.add("motion", c.motion, "AMP motion clip (wmloco-motion v1 CSV); empty: procedural walk");
  s.add("init_from", c.init_from,
        "start a new run from a trained one's weights (agent::warm_start): a run directory or a "
        "shipped policy's name; empty: fresh weights");
  auto& e = c.env;
  s.add("env.num_envs", e.num_envs, "N parallel envs");
  s.add("env.threads", e.threads, "worker threads (sensors, rewards, physics)");
  s.add("env.sim_threads", c.sim_threads, "physics threads (0: env.threads)");
  s.add("train.gemm_threads", c.train.gemm_threads,
        "Eigen GEMM threads of the agent in collection and update (0: env.threads)");
  s.add("train.deterministic", c.train.deterministic,
        "bit-identical weights on any thread count (fixed blocks of single-threaded GEMMs)");
  s.add("env.seed", e.seed, "root of the envs' random streams");
  s.add("env.schedule", e.schedule, "reward schedule: stairs or stones (set by terrain)");
  s.add("env.episode_length", e.termination.episode_length, "training time limit [s]");
  s.add("env.command.vx_lo", e.command.vx_lo, "forward command range low [m/s]");
  s.add("env.command.vx_hi", e.command.vx_hi, "forward command range high [m/s]");
  s.add("env.command.standing_share", e.command.standing_share, "share of standing commands");
  s.add("env.command.vy_lo", e.command.vy_lo, "lateral command range low [m/s]");
  s.add("env.command.vy_hi", e.command.vy_hi, "lateral command range high [m/s]");
  s.add("env.command.yaw_lo", e.command.yaw_lo, "yaw-rate command range low [rad/s]");
  s.add("env.command.yaw_hi", e.command.yaw_hi, "yaw-rate command range high [rad/s]");
  s.add("env.command.heading_command", e.command.heading_command,
        "yaw rate steers towards the goal heading (false: yaw rate drawn from its range)");
  s.add("env.command.resampling_time", e.command.resampling_time, "s between command draws");
  s.add("env.obs.gait_phase", e.obs.gait_phase, "sin/cos of the gait clock in the proprio frame");
  s.add("env.blind", e.blind, "no depth camera (no rendering, no depth encoder)");
  s.add("env.only_positive_rewards", e.only_positive_rewards,
        "clip each step's reward total at 0 (legged_gym only_positive_rewards)");
  s.add("env.termination.goal_line", e.termination.goal_line,
        "end an episode when the base crosses the tile's goal line");
  s.add("env.init_pose_scale_lo", e.robot.init_pose_scale_lo,
        "reset pose q0 scaled by U(lo, hi) (legged_gym 0.5-1.5; 1-1: exactly q0)");
  s.add("env.init_pose_scale_hi", e.robot.init_pose_scale_hi, "see env.init_pose_scale_lo");
  s.add("env.randomization.friction", e.randomization.friction, "friction randomisation");
  s.add("env.randomization.added_mass", e.randomization.added_mass, "added base mass");
  s.add("env.randomization.push", e.randomization.push, "random pushes");
  s.add("env.terrain.rows", e.terrain.world.levels.num_rows, "curriculum levels (grid rows)");
  s.add("env.terrain.riser_base", e.terrain.world.levels.riser_base,
        "training stairs: riser at difficulty 0 [m] (paper 0.08; evaluation tiers keep the paper's)");
  s.add("env.terrain.riser_slope", e.terrain.world.levels.riser_slope,
        "training stairs: riser per unit difficulty [m] (paper 0.12)");
  s.add("env.terrain.max_init_level", e.terrain.curriculum.max_init_level,
        "curriculum: initial levels uniform in [0, this]");
  s.add("env.terrain.tile_size_x", e.terrain.world.tile.size_x, "tile length along travel [m]");
  s.add("env.terrain.tile_size_y", e.terrain.world.tile.size_y, "tile width [m]");
  s.add("env.terrain.spawn_margin", e.terrain.world.tile.spawn_margin,
        "spawn this far from a tile's edges and obstacle [m]");
  s.add("train.iterations", c.train.iterations, "iterations of the run");
  s.add("train.save_interval", c.train.save_interval, "checkpoint every K iterations");
  s.add("train.run_dir", c.train.run_dir, "run directory (logs, curves, checkpoint)");
  s.add("train.time_budget_s", c.train.time_budget_s, "stop after this wall time (0: none)");
  s.add("train.validate_every", c.validate_every,
        "validate every K iterations on other draws than the final evaluation's (0: never)");
  s.add_prefix(
      "rewards.", [&e](const std::string& kv) { e.reward_overrides.push_back(kv); },
      "reward weight override, <w> or none (rewards.<term>=<w|none>)");
  return s;
}

/// The sizes of every example's --smoke run: a few envs, two iterations of four steps, small
/// networks — seconds, not minutes.
inline void apply_smoke_sizes(train::Settings& s) {
  for (const char* kv :
       {"env.num_envs=4", "env.threads=1", "train.iterations=2", "ppo.steps_per_env=4",
        "ppo.mini_batches=2", "ppo.learning_epochs=1", "rssm.deter=32", "rssm.hidden=32",
        "rssm.decoder_hidden=32", "actor.expert_hidden=32", "critic.expert_hidden=32",
        "amp.hidden=32", "env.terrain.rows=2"})
    s.apply(kv);
}

/// Applies the terrain choice to the env configuration (grid columns and reward schedule).
inline void resolve_terrain(RunConfig& c) {
  using terrain::TerrainClass;
  auto& cols = c.env.terrain.world.columns;
  if (c.terrain == "stairs") cols = {TerrainClass::flat, TerrainClass::stairs};
  if (c.terrain == "gap") cols = {TerrainClass::flat, TerrainClass::gap};
  if (c.terrain == "stones") cols = {TerrainClass::flat, TerrainClass::stones};
  if (c.terrain == "mixed")
    cols = {TerrainClass::flat, TerrainClass::stairs, TerrainClass::gap, TerrainClass::stones};
  if (c.terrain == "flat") cols = {TerrainClass::flat};
  c.env.schedule = c.terrain == "flat" ? "flat" : c.terrain == "stones" ? "stones" : "stairs";
  auto& cur = c.env.terrain.curriculum;
  cur.num_levels = c.env.terrain.world.levels.num_rows;
  cur.max_init_level = std::min(cur.max_init_level, cur.num_levels - 1);
}

/// The class a run is evaluated on: its training terrain's (mixed and flat: stairs).
inline terrain::TerrainClass eval_class(const std::string& run_terrain) {
  if (run_terrain == "gap") return terrain::TerrainClass::gap;
  if (run_terrain == "stones") return terrain::TerrainClass::stones;
  return terrain::TerrainClass::stairs;
}

/// The G1 as the reference stepper wants it.
inline const sim::G1& load_robot(const std::string& path) {
  static std::unique_ptr<sim::G1> robot;
  if (!robot) {
    sim::G1Config g;
    g.mjcf_path = path;
    g.body_collisions = true;
    robot = std::make_unique<sim::G1>(sim::load_g1(g));
  }
  return *robot;
}

/// Physics threads: env.sim_threads, or the envs' worker threads when it is 0; never more than
/// the envs, which are what the threads share out.
inline int sim_threads(const RunConfig& c, const env::Config& e) {
  const int threads = c.sim_threads > 0 ? c.sim_threads : e.threads;
  return static_cast<int>(std::min<Index>(threads, std::max<Index>(e.num_envs, 1)));
}

/// The simulator of type `Sim` for the envs of `e`: the G1 of `c.model`, 4 physics steps of
/// 5 ms per control step. One overload per backend; `Rig` picks it by the tag.
inline sim::ReferenceSim make_sim(std::type_identity<sim::ReferenceSim>, const RunConfig& c,
                                  const env::Config& e) {
  return sim::ReferenceSim(load_robot(c.model),
                           sim::ReferenceSimConfig{e.num_envs, 4, sim_threads(c, e)});
}
#ifdef WMLOCO_HAVE_MUJOCO
inline mujoco_example::MujocoSim make_sim(std::type_identity<mujoco_example::MujocoSim>,
                                          const RunConfig& c, const env::Config& e) {
  mujoco_example::MujocoSimConfig m;
  m.mjcf_path = core::data_file(c.model);
  m.num_envs = e.num_envs;
  m.decimation = 4;
  m.threads = sim_threads(c, e);
  return mujoco_example::MujocoSim(m);  // not movable: returned as a prvalue, built in place
}
#endif

/// A simulator and the locomotion task over it, for the envs of `e`.
template <class Sim>
struct Rig {
  Sim sim;
  env::LocomotionTask<Sim, float> task;
  Rig(const RunConfig& c, const env::Config& e)
      : sim(make_sim(std::type_identity<Sim>{}, c, e)), task(e, sim) {}
};
using ReferenceRig = Rig<sim::ReferenceSim>;

/// Calls `f(std::type_identity<Sim>{})` with the simulator `c.backend` names, so that one code
/// path, templated on the simulator, serves every backend. MuJoCo is there only in programs
/// built with it (examples/mujoco.cmake).
template <class F>
auto with_backend(const RunConfig& c, F&& f) {
#ifdef WMLOCO_HAVE_MUJOCO
  if (c.backend == "mujoco") return f(std::type_identity<mujoco_example::MujocoSim>{});
#else
  WMLOCO_REQUIRE(c.backend != "mujoco",
                 "backend 'mujoco': built without MuJoCo; install libmujoco-dev and reconfigure");
#endif
  return f(std::type_identity<sim::ReferenceSim>{});
}

/// The model of a run: the architecture of `c.agent` with the input sizes of the env's `spec`,
/// and the weights and normalisers of `checkpoint` (freshly initialised when it is empty): a
/// training checkpoint or an inference-only policy (agent::save_policy). The trainer is only a
/// vessel for the checkpoint's optimiser state, sized by the training envs.
inline agent::Model<float> run_model(const RunConfig& c, const env::ObservationSpec& spec,
                                     const std::string& checkpoint) {
  auto a = c.agent;
  a.inputs = train::agent_inputs(spec, c.agent.inputs);
  auto model = agent::make_model<float>(a);
  if (!checkpoint.empty() && agent::holds_policy(checkpoint)) {
    agent::load_policy(checkpoint, model);
  } else if (!checkpoint.empty()) {
    auto trainer = agent::make_trainer(model, c.env.num_envs);
    agent::load_checkpoint(checkpoint, model, trainer);
  }
  return model;
}

/// The trained model a new run starts from (`RunConfig::init_from`): a run directory or a
/// shipped policy's name, built with that run's own configuration and the input sizes of its
/// own env (made once, with one env, for its observation spec).
inline agent::Model<float> source_model(const std::string& dir_or_name) {
  const std::string dir =
      std::filesystem::is_directory(dir_or_name) ? dir_or_name
                                                 : pretrained_dir(dir_or_name, "--init-from");
  auto c = default_config();
  auto s = make_settings(c);
  s.load_file(run_config_file(dir));
  resolve_terrain(c);
  env::Config e = c.env;
  e.num_envs = 1;
  e.threads = 1;
  const Rig<sim::ReferenceSim> rig(c, e);
  return run_model(c, rig.task.spec(), dir + "/checkpoint");
}

/// Saves a freshly initialised model of `c` as `checkpoint`: --smoke runs go through the
/// checkpoint's save/load path without training.
inline void save_fresh_checkpoint(const RunConfig& c, const env::ObservationSpec& spec,
                                  const std::string& checkpoint) {
  auto model = run_model(c, spec, "");
  auto trainer = agent::make_trainer(model, c.env.num_envs);
  agent::save_checkpoint(checkpoint, model, trainer);
}

/// One robot as deployment runs it, one thread for everything (the robot's computer runs the loop
/// alone): the flat protocol's env for a flat-ground policy, else an Easy tile of the evaluation
/// configuration, of the class the run trained on (`eval_class`).
inline env::Config deployment_config(const RunConfig& c) {
  env::Config e = c.terrain == "flat"
                      ? env::flat_evaluation_config(c.env, c.env.seed)
                      : env::evaluation_config(terrain::Tier::easy, eval_class(c.terrain), c.env,
                                               c.env.seed);
  e.num_envs = 1;
  e.threads = 1;
  return e;
}

/// The flat protocol (`env::flat_evaluation_config`, `eval::flat_protocol`) for `model` on the
/// simulator `Sim`, with `envs` parallel envs, its episodes drawn from `seed` (the run's seed:
/// the held-out draws `evaluate` reports; training's validation uses another).
template <class Sim>
eval::FlatSummary evaluate_flat(const RunConfig& c, agent::Model<float>& model,
                                const eval::ProtocolConfig& protocol, Index envs,
                                std::uint64_t seed) {
  env::Config e = env::flat_evaluation_config(c.env, seed);
  e.seed = seed;
  e.num_envs = envs;
  if (protocol.smoke) e.termination.episode_length = protocol.time_limit_s;
  Rig<Sim> rig(c, e);
  train::AgentPolicy<float> policy(model, e.num_envs);
  return eval::summarize_flat(eval::run_protocol(protocol, rig.task, policy));
}

/// One (terrain class, tier) setting of the paper's protocol for `model` on the simulator `Sim`,
/// with `envs` parallel envs, on the evaluation terrain and episode draws of `seed` (as above).
template <class Sim>
eval::CellSummary evaluate_tier(const RunConfig& c, agent::Model<float>& model,
                                terrain::TerrainClass cls, terrain::Tier tier,
                                const eval::ProtocolConfig& protocol, Index envs,
                                std::uint64_t seed) {
  env::Config e = env::evaluation_config(tier, cls, c.env, seed);
  e.seed = seed;
  e.num_envs = envs;
  if (protocol.smoke) e.termination.episode_length = protocol.time_limit_s;
  Rig<Sim> rig(c, e);
  train::AgentPolicy<float> policy(model, e.num_envs);
  return eval::evaluate_setting({c.agent.method, cls, tier}, protocol, rig.task, policy);
}

/// The AMP prior's motion library.
inline amp::MotionLibrary load_motion(const RunConfig& c) {
  return amp::make_library(
      {c.motion.empty() ? amp::make_walking_clip() : amp::load_motion_csv(c.motion)});
}

}  // namespace wmloco::examples
