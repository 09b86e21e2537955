// Evaluates a trained run with the paper's protocol (Section 3): for each requested terrain and
// tier, held-out terrain seeds, no pushes, no randomisation, >= 50 episodes of 45 s each, with the
// deterministic inference-only policy. Writes Table main and Table stairs-gait (Markdown + CSV)
// into DIR/eval/ and prints them beside the paper's numbers.
//
//   evaluate --run-dir DIR [--terrain stairs|gap|stones|all] [--tier easy|medium|hard|all]
//            [--episodes 50] [--envs N] [--config FILE] [--set key=value ...] [--smoke]
#include <algorithm>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <optional>

#include "common/setup.hpp"

using namespace wmloco;

namespace {

constexpr const char* usage =
    "evaluate: the paper's evaluation protocol on a trained run's checkpoint\n"
    "  --run-dir DIR  --terrain stairs|gap|stones|all  --tier easy|medium|hard|all\n"
    "  --episodes N (>= 50)  --envs N  --config FILE  --set key=value  --smoke";

terrain::Tier env_tier(eval::Tier t) {
  switch (t) {
    case eval::Tier::medium: return terrain::Tier::medium;
    case eval::Tier::hard: return terrain::Tier::hard;
    default: return terrain::Tier::easy;
  }
}

std::vector<eval::TerrainClass> classes_of(const std::string& v) {
  if (v == "stairs") return {eval::TerrainClass::stairs};
  if (v == "gap") return {eval::TerrainClass::gap};
  if (v == "stones") return {eval::TerrainClass::stepping_stones};
  return {eval::all_terrains.begin(), eval::all_terrains.end()};
}
std::vector<eval::Tier> tiers_of(const std::string& v) {
  if (v == "easy") return {eval::Tier::easy};
  if (v == "medium") return {eval::Tier::medium};
  if (v == "hard") return {eval::Tier::hard};
  return {eval::all_tiers.begin(), eval::all_tiers.end()};
}

// the model the run trained, with the checkpoint's weights and normalisers; the trainer is only
// a vessel for the checkpoint's optimiser state, sized by the training env count
agent::Model<float> load_model(const examples::RunConfig& c, const env::ObservationSpec& spec,
                               const std::string& checkpoint) {
  auto a = c.agent;
  a.inputs = train::agent_inputs(spec, c.agent.inputs);
  auto model = agent::make_model<float>(a);
  auto trainer = agent::make_trainer(model, c.env.num_envs);
  agent::load_checkpoint(checkpoint, model, trainer);
  return model;
}

void write(const std::string& path, const std::string& text) {
  std::ofstream f(path, std::ios::trunc);
  WMLOCO_REQUIRE(f.good(), "cannot open '", path, "' for writing");
  f << text;
  WMLOCO_REQUIRE(f.good(), "writing '", path, "' failed");
}

int run(int argc, char** argv) {
  auto c = examples::default_config();
  auto s = examples::make_settings(c);
  std::string terrain_choice = "run", tier_choice = "all";
  int episodes = 50;
  Index envs = 0;
  s.add_choice("eval.terrain", {"run", "stairs", "gap", "stones", "all"},
               [&](const std::string& v) { terrain_choice = v; }, [&] { return terrain_choice; },
               "terrain classes to evaluate; run: the run's training terrain (mixed: all)");
  s.add_choice("eval.tier", {"easy", "medium", "hard", "all"},
               [&](const std::string& v) { tier_choice = v; }, [&] { return tier_choice; },
               "tiers to evaluate");
  s.add("eval.episodes", episodes, "episodes kept per (terrain, tier); the paper: >= 50");
  s.add("eval.envs", envs, "parallel eval envs (0: min(env.num_envs, episodes))");

  // the run's resolved configuration comes first, so the command line can override it
  std::string run_dir;
  bool has_config = false, smoke = false;
  for (int i = 1; i < argc; ++i) {
    const std::string arg = argv[i];
    if (arg == "--run-dir" && i + 1 < argc) run_dir = argv[i + 1];
    has_config = has_config || arg == "--config";
    smoke = smoke || arg == "--smoke";
  }
  if (!smoke && !has_config && !run_dir.empty()) {
    WMLOCO_REQUIRE(std::filesystem::is_directory(run_dir), "run directory '", run_dir,
                   "' does not exist");
    const std::string cfg = run_dir + "/config.cfg";
    WMLOCO_REQUIRE(std::filesystem::exists(cfg), "no '", cfg, "' (written by train): pass "
                   "--config FILE with the run's settings");
    s.load_file(cfg);
  }
  std::vector<std::string> switches;
  const bool go = examples::parse_command_line(
      argc, argv, s,
      {{"--run-dir", "train.run_dir"}, {"--terrain", "eval.terrain"}, {"--tier", "eval.tier"},
       {"--episodes", "eval.episodes"}, {"--envs", "eval.envs"}},
      switches, {"--smoke"}, usage);
  if (!go) return 0;
  WMLOCO_REQUIRE(smoke || !run_dir.empty() || has_config, "--run-dir DIR is required "
                 "(the directory train wrote: config.cfg and checkpoint/)");
  WMLOCO_REQUIRE(envs >= 0, "eval.envs must be >= 0, got ", envs);

  eval::ProtocolConfig protocol;
  protocol.episodes = episodes;
  std::string dir = c.train.run_dir;
  if (smoke) {  // seconds: a tiny untrained model through the save/load path, 2 short episodes
    examples::apply_smoke_sizes(s);
    terrain_choice = "stairs";
    tier_choice = "easy";
    protocol.smoke = true;
    protocol.episodes = 2;
    protocol.time_limit_s = 1.0;
    envs = 2;
    dir = (std::filesystem::temp_directory_path() / "wmloco_evaluate_smoke").string();
    std::filesystem::remove_all(dir);
  }
  eval::validate(protocol);
  examples::resolve_terrain(c);
  Eigen::setNbThreads(c.gemm_threads);
  const std::string checkpoint = dir + "/checkpoint";
  const auto method =
      c.agent.method == agent::Method::ppo ? eval::Method::ppo : eval::Method::wm_loco;
  const auto classes = classes_of(terrain_choice == "run"
                                      ? (c.terrain == "mixed" ? "all" : c.terrain)
                                      : terrain_choice);
  const auto tiers = tiers_of(tier_choice);

  WMLOCO_REQUIRE(smoke || std::filesystem::exists(checkpoint + "/state.json"), "no checkpoint in '",
                 checkpoint, "' (train writes it every train.save_interval iterations)");
  std::optional<agent::Model<float>> model;
  std::vector<eval::CellSummary> cells;
  for (const auto cls : classes)
    for (const auto tier : tiers) {
      env::Config e =
          env::evaluation_config(env_tier(tier), examples::env_class(cls), c.env, c.env.seed);
      e.num_envs = envs > 0 ? envs : std::min<Index>(c.env.num_envs, protocol.episodes);
      if (smoke) e.termination.episode_length = protocol.time_limit_s;
      examples::ReferenceRig rig(c, e);
      if (!model) {
        if (smoke) {
          auto a = c.agent;
          a.inputs = train::agent_inputs(rig.task.spec(), c.agent.inputs);
          auto fresh = agent::make_model<float>(a);
          auto trainer = agent::make_trainer(fresh, c.env.num_envs);
          agent::save_checkpoint(checkpoint, fresh, trainer);
        }
        model = load_model(c, rig.task.spec(), checkpoint);
        std::cout << "evaluate: " << agent::name_of(c.agent.method) << " from " << checkpoint
                  << ", " << protocol.episodes << " episodes of " << protocol.time_limit_s
                  << " s per setting, held-out terrain, no pushes, no randomisation\n";
      }
      train::AgentPolicy<float> policy(*model, e.num_envs);
      cells.push_back(eval::evaluate_setting({method, cls, tier}, protocol, rig.task, policy));
      const auto& cell = cells.back();
      std::cout << "  " << eval::name_of(cls) << " / " << eval::name_of(tier) << ": "
                << cell.successes << "/" << cell.episodes << " successes ("
                << cell.success_pct() << " %, paper "
                << eval::paper::success_pct(method, cls, tier) << " %)\n"
                << std::flush;
    }

  const std::string out = dir + "/eval";
  std::filesystem::create_directories(out);
  const auto main_md = eval::main_table_markdown(cells);
  const auto gait_md = eval::gait_table_markdown(cells);
  write(out + "/main.md", main_md);
  write(out + "/main.csv", eval::main_table_csv(cells));
  write(out + "/stairs_gait.md", gait_md);
  write(out + "/stairs_gait.csv", eval::gait_table_csv(cells));
  std::cout << "\nTable main (ours beside the paper's)\n\n" << main_md
            << "\nTable stairs-gait (ours beside the paper's)\n\n" << gait_md << "\nwritten: "
            << out << "/{main,stairs_gait}.{md,csv}\n";
  if (smoke) std::filesystem::remove_all(dir);
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
  try {
    return run(argc, argv);
  } catch (const wmloco::Error& e) {
    std::cerr << "evaluate: " << e.what() << "\n";
    return 2;
  }
}
