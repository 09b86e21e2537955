// Evaluates a trained run with the paper's protocol (Section 3): for each requested terrain and
// tier, held-out terrain seeds, no pushes, no randomisation, >= 50 episodes of 45 s each, with the
// deterministic inference-only policy. Writes Table main and Table stairs-gait (Markdown + CSV)
// into DIR/eval/ (or --out) and prints them beside the paper's numbers. Runs on the run's
// simulator (backend), or the one --backend names. --pretrained evaluates a shipped policy.
//
//   evaluate --run-dir DIR | --pretrained NAME [--terrain stairs|gap|stones|all|flat]
//            [--tier easy|medium|hard|all] [--episodes 50] [--envs N]
//            [--backend reference|mujoco] [--out DIR] [--config FILE] [--set key=value ...]
//            [--smoke]
#include <algorithm>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <type_traits>

#include "common/setup.hpp"

using namespace wmloco;

namespace {

constexpr const char* usage =
    "evaluate: the paper's evaluation protocol on a trained run's checkpoint\n"
    "  --run-dir DIR | --pretrained NAME (models/pretrained/<name>)  --out DIR\n"
    "  --terrain stairs|gap|stones|all|flat  --tier easy|medium|hard|all\n"
    "  --episodes N (>= 50)  --envs N  --backend reference|mujoco (mujoco: when built with it)\n"
    "  --config FILE  --set key=value  --smoke";

std::vector<terrain::TerrainClass> classes_of(const std::string& v) {
  if (v == "stairs") return {terrain::TerrainClass::stairs};
  if (v == "gap") return {terrain::TerrainClass::gap};
  if (v == "stones") return {terrain::TerrainClass::stones};
  return {eval::all_terrains.begin(), eval::all_terrains.end()};
}
std::vector<terrain::Tier> tiers_of(const std::string& v) {
  if (v == "easy") return {terrain::Tier::easy};
  if (v == "medium") return {terrain::Tier::medium};
  if (v == "hard") return {terrain::Tier::hard};
  return {eval::all_tiers.begin(), eval::all_tiers.end()};
}

void write(const std::string& path, const std::string& text) {
  std::ofstream f(path, std::ios::trunc);
  WMLOCO_REQUIRE(f.good(), "cannot open '", path, "' for writing");
  f << text;
  WMLOCO_REQUIRE(f.good(), "writing '", path, "' failed");
}

// The run's model, sized by one env of the evaluation env `one` (a smoke run first saves a
// fresh checkpoint to evaluate).
template <class Sim>
agent::Model<float> model_for(const examples::RunConfig& c, env::Config one,
                              const std::string& checkpoint, bool smoke) {
  one.num_envs = 1;  // only for the observation sizes
  examples::Rig<Sim> probe(c, one);
  if (smoke) examples::save_fresh_checkpoint(c, probe.task.spec(), checkpoint);
  return examples::run_model(c, probe.task.spec(), checkpoint);
}

// one code path for every simulator: the run's model on each (terrain, tier) setting
template <class Sim>
std::vector<eval::CellSummary> evaluate_cells(const examples::RunConfig& c,
                                              const eval::ProtocolConfig& protocol,
                                              const std::vector<terrain::TerrainClass>& classes,
                                              const std::vector<terrain::Tier>& tiers, Index envs,
                                              const std::string& checkpoint, bool smoke) {
  const auto method = c.agent.method;
  auto model = model_for<Sim>(
      c, env::evaluation_config(tiers.front(), classes.front(), c.env, c.env.seed), checkpoint,
      smoke);
  std::cout << "evaluate: " << agent::name_of(method) << " from " << checkpoint << " on "
            << c.backend << ", " << protocol.episodes << " episodes of " << protocol.time_limit_s
            << " s per setting, held-out terrain, no pushes, no randomisation\n";
  const Index n = envs > 0 ? envs : std::min<Index>(c.env.num_envs, protocol.episodes);
  std::vector<eval::CellSummary> cells;
  for (const auto cls : classes)
    for (const auto tier : tiers) {
      cells.push_back(examples::evaluate_tier<Sim>(c, model, cls, tier, protocol, n, c.env.seed));
      const auto& cell = cells.back();
      std::cout << "  " << eval::label_of(cls) << " / " << eval::label_of(tier) << ": "
                << cell.successes << "/" << cell.episodes << " successes (" << cell.success_pct()
                << " %, paper " << eval::paper::success_pct(method, cls, tier) << " %)\n"
                << std::flush;
    }
  return cells;
}

int run(int argc, char** argv) {
  auto c = examples::default_config();
  auto s = examples::make_settings(c);
  std::string terrain_choice = "run", tier_choice = "all";
  int episodes = 50;
  Index envs = 0;
  examples::add_choice(s, "eval.terrain", {"run", "stairs", "gap", "stones", "all", "flat"},
                       terrain_choice,
                       "terrain classes to evaluate; run: the run's training terrain (mixed: all; "
                       "flat: the flat-ground protocol)");
  examples::add_choice(s, "eval.tier", {"easy", "medium", "hard", "all"}, tier_choice,
                       "tiers to evaluate");
  s.add("eval.episodes", episodes, "episodes kept per (terrain, tier); the paper: >= 50");
  s.add("eval.envs", envs, "parallel eval envs (0: min(env.num_envs, episodes))");
  eval::ProtocolConfig protocol;
  s.add("eval.illegal_min_points", protocol.illegal_min_points,
        "foot points in risers / gaps / off stone tops (both feet) that make a step illegal");
  s.add("eval.illegal_needs_contact", protocol.illegal_needs_contact,
        "count a foot's illegal points only while it is in contact");

  std::string pretrained;
  s.add("eval.pretrained", pretrained,
        "a shipped policy (models/pretrained/<name>) instead of a run");
  std::string out_dir;
  s.add("eval.out", out_dir,
        "output directory (empty: DIR/eval; with --pretrained: eval_<name>/ here)");

  const auto source = examples::load_run_config(argc, argv, s);
  std::vector<std::string> switches;
  const bool go = examples::parse_command_line(argc, argv, s,
                                               {{"--run-dir", "train.run_dir"},
                                                {"--pretrained", "eval.pretrained"},
                                                {"--out", "eval.out"},
                                                {"--terrain", "eval.terrain"},
                                                {"--tier", "eval.tier"},
                                                {"--episodes", "eval.episodes"},
                                                {"--envs", "eval.envs"},
                                                {"--backend", "backend"}},
                                               switches, {"--smoke"}, usage);
  if (!go) return 0;
  const bool smoke = examples::has(switches, "--smoke");
  WMLOCO_REQUIRE(smoke || !source.dir.empty(),
                 "--run-dir DIR (the directory train wrote: config.cfg and checkpoint/) or "
                 "--pretrained NAME is required");
  const bool flat_run = c.terrain == "flat";
  examples::check_pretrained(source, c.terrain, c.backend);
  WMLOCO_REQUIRE(!flat_run || terrain_choice == "run" || terrain_choice == "flat", "--terrain ",
                 terrain_choice,
                 ": the policy was trained with terrain = flat "
                 "(blind, no depth camera); evaluate it with --terrain flat");
  WMLOCO_REQUIRE(envs >= 0, "eval.envs must be >= 0, got ", envs);

  protocol.episodes = episodes;
  std::string dir = source.dir;
  if (out_dir.empty())
    out_dir = source.pretrained.empty() ? dir + "/eval" : "eval_" + source.pretrained;
  if (smoke) {  // seconds: a tiny untrained model through the save/load path, 2 short episodes
    examples::apply_smoke_sizes(s);
    terrain_choice = "stairs";
    tier_choice = "easy";
    protocol.smoke = true;
    protocol.episodes = 2;
    protocol.time_limit_s = 1.0;
    envs = 2;
    dir = examples::fresh_smoke_dir("evaluate_" + c.backend);  // one per backend: ctest -j
    out_dir = dir + "/eval";
  }
  eval::validate(protocol);
  examples::resolve_terrain(c);
  Eigen::setNbThreads(1);  // batch inference beside the env's pool (see train.cpp)
  const std::string checkpoint = dir + "/checkpoint";
  const auto classes = classes_of(
      terrain_choice == "run" ? (c.terrain == "mixed" ? "all" : c.terrain) : terrain_choice);
  const auto tiers = tiers_of(tier_choice);

  WMLOCO_REQUIRE(smoke || agent::holds_checkpoint(checkpoint) || agent::holds_policy(checkpoint),
                 "no checkpoint in '", checkpoint,
                 "' (train writes it every train.save_interval iterations; deploy --export-policy "
                 "an inference-only policy)");
  if (flat_run || terrain_choice == "flat") {
    eval::ProtocolConfig flat = eval::flat_protocol();
    flat.episodes = protocol.episodes;
    flat.smoke = protocol.smoke;
    if (smoke) flat.time_limit_s = protocol.time_limit_s;
    const Index n = envs > 0 ? envs : std::min<Index>(c.env.num_envs, flat.episodes);
    const auto summary = examples::with_backend(c, [&]<class Sim>(std::type_identity<Sim>) {
      auto model =
          model_for<Sim>(c, env::flat_evaluation_config(c.env, c.env.seed), checkpoint, smoke);
      std::cout << "evaluate: " << agent::name_of(c.agent.method) << " from " << checkpoint
                << " on " << c.backend << ", the flat protocol: " << flat.episodes
                << " episodes of " << flat.time_limit_s << " s\n";
      return examples::evaluate_flat<Sim>(c, model, flat, n, c.env.seed);
    });
    const std::string& out = out_dir;
    std::filesystem::create_directories(out);
    const auto md = eval::flat_table_markdown(summary, "flat, " + c.backend);
    write(out + "/flat_" + c.backend + ".md", md);
    std::cout << "\n"
              << md << "\nflat bars (no-fall >= " << eval::flat_no_fall_bar_pct
              << " %, velocity error <= " << eval::flat_velocity_error_bar_m_s
              << " m/s): " << (eval::flat_bars_met(summary) ? "met" : "not met")
              << "\nwritten: " << out << "/flat_" << c.backend << ".md\n";
    if (smoke) std::filesystem::remove_all(dir);
    return 0;
  }
  const auto cells = examples::with_backend(c, [&]<class Sim>(std::type_identity<Sim>) {
    return evaluate_cells<Sim>(c, protocol, classes, tiers, envs, checkpoint, smoke);
  });

  const std::string& out = out_dir;
  std::filesystem::create_directories(out);
  const auto main_md = eval::main_table_markdown(cells);
  const auto gait_md = eval::gait_table_markdown(cells);
  write(out + "/main.md", main_md);
  write(out + "/main.csv", eval::main_table_csv(cells));
  write(out + "/stairs_gait.md", gait_md);
  write(out + "/stairs_gait.csv", eval::gait_table_csv(cells));
  write(out + "/episodes.csv", eval::episodes_csv(cells));
  std::cout << "\nTable main (ours beside the paper's)\n\n"
            << main_md << "\nTable stairs-gait (ours beside the paper's)\n\n"
            << gait_md << "\nwritten: " << out
            << "/{main,stairs_gait}.{md,csv} and episodes.csv (one row per episode)\n";
  if (smoke) std::filesystem::remove_all(dir);
  return 0;
}

}  // namespace

int main(int argc, char** argv) { return examples::guarded_main("evaluate", argc, argv, run); }
