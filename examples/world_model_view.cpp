// The paper's reconstruction figure for a trained WM-LOCO checkpoint. Loads DIR/config.cfg and
// DIR/checkpoint, runs the deterministic policy on an evaluation tile (no randomisation, no
// command resampling) and, at every control tick, decodes the posterior state (h_t, z_t) into
// the depth crop and the proprio frame it was inferred from. Writes into --out (default
// DIR/world_model_view):
//   reconstruction.png: for env 0 at the chosen ticks, ground-truth depth | reconstruction |
//                       absolute error (error colour scale 0 … 0.25, depth 0 … 1, dark is near);
//   mse.csv:            per tick, the median over envs of the depth MSE (on [0, 1] depth) and of
//                       the proprio-group MSEs (q − q0, joint velocity, base angular velocity,
//                       projected gravity, previous action);
//   depth_mse.png, proprio_mse.png: log10 of the depth MSE and of the largest group MSE per tick;
// and prints the paper's reference values beside the measured ones.
//
// usage: world_model_view --run-dir DIR [--ticks 0,25,50,75,99] [--class C] [--tier T]
//                         [--envs 7] [--out DIR] [--config FILE] [--set key=value ...] [--smoke]
// --smoke builds a tiny fresh model (train's --smoke sizes), saves and reloads it from a
// temporary directory and runs 10 ticks with 2 envs.

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <sstream>
#include <string>
#include <vector>

#include "common/setup.hpp"

using namespace wmloco;
using S = float;

namespace {

constexpr const char* usage =
    "world_model_view: the world model's reconstruction of a trained WM-LOCO run\n"
    "  --run-dir DIR  --ticks 0,25,50,75,99  --class flat|stairs|gap|stones\n"
    "  --tier easy|medium|hard|real  --envs N  --out DIR  --config FILE  --set key=value  --smoke";

// the proprio frame's groups, in the task's layout [q − q0; q̇; ω; g; a_prev]
struct Group {
  const char* name;
  Index offset, size;
};
std::vector<Group> frame_groups(Index frame) {
  const Index j = (frame - 6) / 3;
  WMLOCO_REQUIRE(3 * j + 6 == frame, "proprio frame of ", frame, " rows is not 3·J + 6");
  return {{"joint_pos", 0, j},
          {"joint_vel", j, j},
          {"base_ang_vel", 2 * j, 3},
          {"projected_gravity", 2 * j + 3, 3},
          {"prev_action", 2 * j + 6, j}};
}

double median(std::vector<double> v) {
  std::sort(v.begin(), v.end());
  const std::size_t n = v.size();
  return n % 2 ? v[n / 2] : 0.5 * (v[n / 2 - 1] + v[n / 2]);
}

std::vector<int> parse_ticks(const std::string& list) {
  std::vector<int> out;
  std::stringstream ss(list);
  std::string item;
  while (std::getline(ss, item, ',')) {
    WMLOCO_REQUIRE(!item.empty() && item.find_first_not_of("0123456789") == std::string::npos,
                   "--ticks must be a comma-separated list of non-negative integers, got '", list,
                   "'");
    out.push_back(std::stoi(item));
  }
  WMLOCO_REQUIRE(!out.empty(), "--ticks must not be empty");
  return out;
}

int run(int argc, char** argv) {
  auto c = examples::default_config();
  auto s = examples::make_settings(c);
  std::string out_dir, ticks_arg = "0,25,50,75,99", cls_arg = "run", tier_arg = "easy";
  Index envs = 7;
  s.add("view.ticks", ticks_arg, "ticks shown in reconstruction.png (of 100 run)");
  examples::add_choice(s, "view.class", {"run", "flat", "stairs", "gap", "stones"}, cls_arg,
                       "tile class; run: the run's training terrain (mixed: stairs)");
  examples::add_choice(s, "view.tier", {"easy", "medium", "hard", "real"}, tier_arg, "tile tier");
  s.add("view.envs", envs, "parallel envs (the medians are over them)");
  s.add("view.out", out_dir, "output directory (empty: DIR/world_model_view)");

  // the run's configuration, as train wrote it, then the command line over it
  std::string run_dir = examples::load_run_config(argc, argv, s).dir;
  std::vector<std::string> switches;
  if (!examples::parse_command_line(argc, argv, s,
                                    {{"--run-dir", "train.run_dir"},
                                     {"--ticks", "view.ticks"},
                                     {"--class", "view.class"},
                                     {"--tier", "view.tier"},
                                     {"--envs", "view.envs"},
                                     {"--out", "view.out"}},
                                    switches, {"--smoke"}, usage))
    return 0;
  const bool smoke = examples::has(switches, "--smoke");
  int ticks = 100;
  if (smoke) {  // a fresh tiny model, saved and reloaded below
    examples::apply_smoke_sizes(s);
    run_dir = examples::fresh_smoke_dir("world_model_view");
    ticks = 10;
    envs = 2;
    ticks_arg = "0,4,9";
    out_dir.clear();
  }
  WMLOCO_REQUIRE(!run_dir.empty(), "--run-dir DIR is required (a WM-LOCO run train wrote)");
  WMLOCO_REQUIRE(envs >= 1, "view.envs (--envs) must be >= 1, got ", envs);
  const std::vector<int> shown = parse_ticks(ticks_arg);
  for (int k : shown)
    WMLOCO_REQUIRE(k < ticks, "--ticks: tick ", k, " is beyond the ", ticks, " ticks run");
  if (out_dir.empty()) out_dir = run_dir + "/world_model_view";
  examples::resolve_terrain(c);
  if (c.agent.method == agent::Method::ppo) {
    std::cerr << "world_model_view: the run in '" << run_dir << "' is the PPO baseline, which "
              << "has no world model to reconstruct from; pass a WM-LOCO run\n";
    return 3;
  }

  // the evaluation tile: fixed command for the whole run
  const terrain::TerrainClass cls =
      cls_arg == "run" ? examples::eval_class(c.terrain) : terrain::class_from_name(cls_arg);
  const terrain::Tier tier = terrain::tier_from_name(tier_arg);
  env::Config e = env::evaluation_config(tier, cls, c.env, c.env.seed);
  e.num_envs = envs;
  e.command.resampling_time = e.termination.episode_length + 1;
  examples::ReferenceRig rig(c, e);
  auto& task = rig.task;
  const env::ObservationSpec spec = task.spec();

  // the model, restored exactly as train saved it
  if (smoke) examples::save_fresh_checkpoint(c, spec, run_dir + "/checkpoint");
  auto m = examples::run_model(c, spec, run_dir + "/checkpoint");
  WMLOCO_REQUIRE(m.cfg.has_world_model(), "the checkpoint has no world model");
  const auto groups = frame_groups(spec.proprio_frame);

  auto obs = env::Observations<S>::zeros(spec, envs);
  env::StepInfo<S> info;
  task.reset_all(obs);
  auto state = agent::make_actor_state(m, envs);
  auto ws = agent::make_act_workspace(m, envs);
  MatX<S> actions = MatX<S>::Zero(spec.action, envs), noise, value(0, 0);
  autodiff::Tape<S> tape;

  const auto n_ticks = static_cast<std::size_t>(ticks);
  std::vector<std::vector<double>> depth_mse(n_ticks), group_mse(n_ticks * groups.size());
  std::vector<VecX<S>> truth_at, recon_at;
  for (int k = 0; k < ticks; ++k) {
    auto view = [](const MatX<S>& x) { return ConstMatMap<S>(x.data(), x.rows(), x.cols()); };
    const agent::ObservationView<S> ov{view(obs.proprio), view(obs.depth), view(obs.command),
                                       view(obs.privileged)};
    agent::policy_step(m, state, ov, noise, true, actions, value, ws);

    // the one-step posterior reconstruction from (h_t, z_t) of this observation
    tape.clear();
    const auto rec = rssm::decode(m.cfg.world_model, tape, m.arena, m.world_model,
                                  rssm::TapeState{tape.constant(state.world_model.deter),
                                                  tape.constant(state.world_model.stoch)});
    const MatX<S> d_hat = tape.value(rec.depth), p_hat = tape.value(rec.proprio);
    for (Index j = 0; j < envs; ++j) {
      depth_mse[std::size_t(k)].push_back(double((d_hat.col(j) - obs.depth.col(j)).squaredNorm()) /
                                          double(spec.depth));
      for (std::size_t g = 0; g < groups.size(); ++g) {
        const auto& gr = groups[g];
        const double err = (p_hat.col(j).segment(gr.offset, gr.size) -
                            obs.proprio_frame.col(j).segment(gr.offset, gr.size))
                               .squaredNorm();
        group_mse[std::size_t(k) * groups.size() + g].push_back(err / double(gr.size));
      }
    }
    if (std::find(shown.begin(), shown.end(), k) != shown.end()) {
      truth_at.push_back(obs.depth.col(0));
      recon_at.push_back(d_hat.col(0));
    }

    state.prev_action = actions;
    task.step(actions, obs, info);
    std::vector<Index> done;
    for (Index j = 0; j < envs; ++j)
      if (info.terminated[std::size_t(j)] || info.truncated[std::size_t(j)]) done.push_back(j);
    if (!done.empty()) agent::reset(m, state, std::span<const Index>(done));
  }

  // outputs
  std::filesystem::create_directories(out_dir);
  std::vector<double> tick_axis, depth_med, proprio_max;
  {
    std::ofstream csv(out_dir + "/mse.csv");
    csv << "tick,depth_mse";
    for (const auto& g : groups) csv << "," << g.name << "_mse";
    csv << "\n";
    for (int k = 0; k < ticks; ++k) {
      tick_axis.push_back(k);
      depth_med.push_back(median(depth_mse[std::size_t(k)]));
      csv << k << "," << depth_med.back();
      double worst = 0;
      for (std::size_t g = 0; g < groups.size(); ++g) {
        const double v = median(group_mse[std::size_t(k) * groups.size() + g]);
        worst = std::max(worst, v);
        csv << "," << v;
      }
      proprio_max.push_back(worst);
      csv << "\n";
    }
  }
  auto log10_of = [](std::vector<double> v) {
    for (auto& x : v) x = std::log10(std::max(x, 1e-12));
    return v;
  };
  core::write_png(
      out_dir + "/depth_mse.png",
      train::line_chart(
          {.title = "DEPTH MSE PER TICK", .x_label = "TICK", .y_label = "LOG10 MEDIAN DEPTH MSE"},
          {{"", tick_axis, log10_of(depth_med)}}));
  core::write_png(
      out_dir + "/proprio_mse.png",
      train::line_chart(
          {.title = "PROPRIO MSE PER TICK", .x_label = "TICK", .y_label = "LOG10 MAX GROUP MSE"},
          {{"", tick_axis, log10_of(proprio_max)}}));

  // the figure: one row per shown tick, truth | reconstruction | |error|
  const int w = int(spec.depth_width), h = int(spec.depth_height), scale = 8, pad = 8;
  const int label_w = 90, header = 24, cell_w = w * scale + pad, row_h = h * scale + pad;
  core::Image fig = core::Image::filled(
      label_w + 3 * cell_w + pad, header + int(shown.size()) * row_h + pad, core::Rgb{40, 40, 40});
  const core::Rgb white{255, 255, 255};
  train::draw_text(fig, label_w, 6, "TRUTH", white);
  train::draw_text(fig, label_w + cell_w, 6, "RECONSTRUCTION", white);
  train::draw_text(fig, label_w + 2 * cell_w, 6, "ABS ERROR", white);
  for (std::size_t i = 0; i < shown.size(); ++i) {
    const int y0 = header + int(i) * row_h;
    const VecX<S> recon = recon_at[i].cwiseMax(S(0)).cwiseMin(S(1));
    const VecX<S> err = (recon_at[i] - truth_at[i]).cwiseAbs();
    train::draw_text(fig, pad, y0 + h * scale / 2 - 5, "T " + std::to_string(shown[i]), white);
    core::blit(fig, core::upscale(sensors::depth_image<S>(truth_at[i], w, h), scale), label_w, y0);
    core::blit(fig, core::upscale(sensors::depth_image<S>(recon, w, h), scale), label_w + cell_w,
               y0);
    core::blit(fig, core::upscale(sensors::depth_image<S>(err, w, h, 0, S(0.25)), scale),
               label_w + 2 * cell_w, y0);
  }
  core::write_png(out_dir + "/reconstruction.png", fig);

  // the paper's figure beside ours
  auto med_range = [&](int lo, int hi) {
    std::vector<double> v(depth_med.begin() + std::min(lo, ticks),
                          depth_med.begin() + std::min(hi, ticks));
    return v.empty() ? std::nan("") : median(v);
  };
  const int q = std::max(1, ticks / 4);
  std::printf("world model reconstruction, %s %s tile, %lld envs, %d ticks (median over envs)\n",
              terrain::class_name(cls), terrain::tier_name(tier), static_cast<long long>(envs),
              ticks);
  std::printf("  depth MSE, first tick:        %.3g   (paper ≈ 2.5e-3)\n", depth_med[0]);
  std::printf("  depth MSE, ticks 1..%d median: %.3g   (paper 2e-4 … 7e-4)\n", q,
              med_range(1, q + 1));
  std::printf("  depth MSE, last %d ticks:      %.3g   (paper settles near 1e-4)\n", q,
              med_range(ticks - q, ticks));
  for (std::size_t g = 0; g < groups.size(); ++g) {
    std::vector<double> per_tick;
    for (int k = 0; k < ticks; ++k)
      per_tick.push_back(median(group_mse[std::size_t(k) * groups.size() + g]));
    std::printf("  proprio %-18s median MSE %.3g   (paper < 5e-4)\n", groups[g].name,
                median(per_tick));
  }
  std::printf("wrote %s/{reconstruction.png, mse.csv, depth_mse.png, proprio_mse.png}\n",
              out_dir.c_str());

  if (smoke) {
    for (double v : depth_med) WMLOCO_REQUIRE(std::isfinite(v), "smoke: non-finite depth MSE");
    for (double v : proprio_max) WMLOCO_REQUIRE(std::isfinite(v), "smoke: non-finite proprio MSE");
    WMLOCO_REQUIRE(std::filesystem::file_size(out_dir + "/reconstruction.png") > 1000,
                   "smoke: reconstruction.png too small");
    std::filesystem::remove_all(run_dir);
  }
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
  return examples::guarded_main("world_model_view", argc, argv, run);
}
