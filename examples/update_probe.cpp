// What moves the policy in one update. Trains --warmup iterations with the run's configuration
// (as train would), collects one rollout, then, from that same state, runs the update several
// ways and measures the KL of the updated policy to the collection policy over the whole
// rollout:
//   - as configured, without the value loss, without the entropy bonus, without the world-model
//     loss (WM-LOCO), and at fixed learning rates (the adaptive schedule off);
//   - per parameter group: the configured update's change applied to one group's tensors only
//     (a first-order split of the KL between the encoders, the actor's layers and the log-std).
// Prints Markdown tables; nothing is written.
//
//   update_probe [--config FILE|NAME] [--set key=value ...] [--warmup K] [--seed S]
//                [--threads T] [--smoke]      (--set init_from=RUN_DIR|NAME: a trained policy)
#include <cstdio>
#include <filesystem>
#include <functional>
#include <iostream>
#include <map>
#include <string>
#include <vector>

#include <unistd.h>

#include "common/setup.hpp"

using namespace wmloco;

namespace {

constexpr const char* usage =
    "update_probe: the KL one update causes, split by loss and by parameter group\n"
    "  --config FILE|NAME  --set key=value  --warmup K  --seed S  --threads T  --smoke";

// a tensor's group: its layer, i.e. its name without the last part ("actor.e0.l1.w" →
// "actor.e0.l1")
std::string group_of(const std::string& name) {
  const std::size_t dot = name.rfind('.');
  return dot == std::string::npos ? name : name.substr(0, dot);
}

int run(int argc, char** argv) {
  auto c = examples::default_config();
  auto s = examples::make_settings(c);
  int warmup = 20;
  s.add("probe.warmup", warmup, "training iterations before the probed update");
  std::vector<std::string> switches;
  const bool go = examples::parse_command_line(
      argc, argv, s,
      {{"--warmup", "probe.warmup"}, {"--seed", "seed"}, {"--threads", "env.threads"}}, switches,
      {"--smoke"}, usage);
  if (!go) return 0;
  if (examples::has(switches, "--smoke")) {
    examples::apply_smoke_sizes(s);
    warmup = 1;
  }
  examples::resolve_terrain(c);
  Eigen::setNbThreads(1);
  train::Config tc = c.train;
  if (tc.gemm_threads == 0) tc.gemm_threads = c.env.threads;
  examples::ReferenceRig rig(c, c.env);
  train::Runner runner(tc, c.agent, rig.task, examples::load_motion(c));
  if (!c.init_from.empty()) {  // probe a trained policy (its run directory or a shipped name)
    agent::warm_start(examples::source_model(c.init_from), runner.model());
    std::printf("initialised from %s\n", c.init_from.c_str());
  }
  for (int k = 0; k < warmup; ++k) {
    const auto log = runner.step();
    std::printf("warm-up %d/%d: return %.3f, length %.0f, lr %.2e, KL %.4f, std %.3f\n", k + 1,
                warmup, log.mean_return, log.mean_episode_length, log.update.learning_rate,
                log.update.kl, log.update.action_std);
  }
  runner.collect();
  const auto& rollout = runner.rollout();
  const auto* expert = c.agent.use_amp ? &runner.expert() : nullptr;
  const double dt = rig.task.spec().control_dt;
  autodiff::Tape<float> tape;
  // every variant starts from this state: the model and its optimiser, via a checkpoint
  // (a trainer owns a tape and is not copied)
  // one scratch directory per process: two probes side by side must not restore each other's
  const std::string saved =
      examples::fresh_smoke_dir("update_probe_" + std::to_string(::getpid()));
  agent::save_checkpoint(saved, runner.model(), runner.trainer());
  const auto base_model = runner.model();
  const Index envs = rig.task.num_envs();
  auto restore = [&](agent::Model<float>& m) {
    auto tr = agent::make_trainer(m, envs);
    agent::load_checkpoint(saved, m, tr);
    return tr;
  };

  struct Variant {
    std::string name;
    std::function<void(agent::Config&, agent::Trainer<float>&)> change;
  };
  const double lr0 = runner.trainer().adam.lr;
  std::vector<Variant> variants = {
      {"as configured", [](agent::Config&, agent::Trainer<float>&) {}},
      {"no value loss",
       [](agent::Config& a, agent::Trainer<float>&) { a.ppo.value_loss_coef = 0; }},
      {"no entropy bonus",
       [](agent::Config& a, agent::Trainer<float>&) { a.ppo.entropy_coef = 0; }},
  };
  if (base_model.cfg.has_world_model())
    variants.push_back({"no world-model loss", [](agent::Config& a, agent::Trainer<float>&) {
                          a.world_model_coef = 0;
                        }});
  for (const double lr : {1e-5, 1e-4, 3e-4, 1e-3})
    variants.push_back({"fixed lr " + std::to_string(lr).substr(0, 7),
                        [lr](agent::Config& a, agent::Trainer<float>& tr) {
                          a.ppo.schedule_adaptive = false;
                          tr.adam.lr = lr;
                        }});

  std::printf("\nthe update from iteration %lld's rollout (lr before it %.2e)\n\n",
              static_cast<long long>(runner.trainer().iteration), lr0);
  std::printf(
      "| update | KL after it | mean minibatch KL | lr after it | action std |\n"
      "|---|---|---|---|---|\n");
  agent::Model<float> configured = base_model;
  for (const auto& v : variants) {
    auto m = base_model;
    auto tr = restore(m);
    v.change(m.cfg, tr);
    const auto u = agent::update(m, tr, runner.rollout(), expert, dt);
    std::printf("| %s | %.5f | %.5f | %.2e | %.4f |\n", v.name.c_str(),
                agent::rollout_kl(m, rollout, tape), u.kl, u.learning_rate, u.action_std);
    if (v.name == "as configured") configured = m;
  }

  // the configured update's change, one group of tensors at a time
  std::map<std::string, std::vector<std::size_t>> groups;
  const auto& entries = base_model.arena.entries();
  for (std::size_t i = 0; i < entries.size(); ++i) groups[group_of(entries[i].name)].push_back(i);
  std::printf("\n| tensors moved (the configured update) | KL | parameters |\n|---|---|---|\n");
  for (const auto& [group, members] : groups) {
    auto m = base_model;
    Index count = 0;
    for (const std::size_t i : members) {
      const auto p = m.arena.param(Index(i));
      m.arena.value(p) = configured.arena.value(p);
      count += p.rows * p.cols;
    }
    std::printf("| %s | %.5f | %lld |\n", group.c_str(), agent::rollout_kl(m, rollout, tape),
                static_cast<long long>(count));
  }
  std::filesystem::remove_all(saved);
  return 0;
}

}  // namespace

int main(int argc, char** argv) { return examples::guarded_main("update_probe", argc, argv, run); }
