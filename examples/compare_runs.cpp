// Learning curves of several train runs on one chart per metric (the matched WM-LOCO / PPO
// comparison): reads each run's log.csv and writes into --out
//   <metric>.png  one line per run, over env steps (or iterations, or wall-clock minutes): its
//                 --smooth K point moving average over the raw values; runs given the same
//                 label (the seeds of one method) are one mean ± std band;
//   summary.md    per run: iterations, env steps, wall time, first and last value of each metric.
//
// usage: compare_runs --runs DIR1,DIR2[,...] [--labels A,B,...] [--out DIR]
//                     [--x env_steps|iteration|minutes] [--smooth K] [--smoke]
// --smoke writes three synthetic logs into a temporary directory and compares them: two seeds
// of one method (a band) and one of another.

#include <algorithm>
#include <cstdio>
#include <iostream>
#include <filesystem>
#include <fstream>
#include <string>
#include <vector>

#include <wmloco/core/image.hpp>
#include <wmloco/train/log.hpp>
#include <wmloco/train/plot.hpp>

#include "common/command_line.hpp"

using namespace wmloco;

namespace {

constexpr const char* usage =
    "compare_runs: the learning curves of several train runs, one chart per metric\n"
    "  --runs DIR1,DIR2,...  --labels A,B,... (a label repeated: one band)  --out DIR\n"
    "  --x env_steps|iteration|minutes  --smooth K  --smoke";

// the metrics charted: log.csv column, chart title, y axis
struct Metric {
  const char* column;
  const char* title;
  const char* y_label;
};
constexpr Metric metrics[] = {
    {"mean_return", "MEAN RETURN", "RETURN"},
    {"mean_episode_length", "MEAN EPISODE LENGTH", "LENGTH (CONTROL STEPS)"},
    {"mean_terrain_level", "MEAN TERRAIN LEVEL", "LEVEL (ROW)"},
    {"wm_total", "WORLD MODEL LOSS", "LOSS"},
    {"wm_depth", "WORLD MODEL DEPTH MSE", "MSE"},
    {"value", "VALUE LOSS", "LOSS"},
    {"action_std", "ACTION STD", "STD (NORMALISED ACTION)"},
    {"kl", "KL OF THE UPDATE", "KL (NATS)"},
    {"learning_rate", "LEARNING RATE", "LR"},
    {"amp_total", "AMP DISCRIMINATOR LOSS", "LOSS"},
};

// three logs of the shape train writes, for --smoke
void write_smoke_logs(const std::string& dir) {
  for (int run = 0; run < 3; ++run) {
    const std::string d = dir + "/run" + std::to_string(run);
    std::filesystem::create_directories(d);
    std::ofstream f(d + "/log.csv");
    f << "iteration,env_steps,collection_s,learning_s,mean_return,mean_episode_length,"
         "mean_terrain_level,value,action_std\n";
    for (int i = 1; i <= 10; ++i)
      f << i << "," << 1536 * i << ",1,10," << 0.1 * i * (run + 1) << "," << 50 + i << ",0,"
        << 1.0 / i << ",1\n";
  }
}

int run(int argc, char** argv) {
  std::string runs, labels, out_dir = "comparison", x_axis = "env_steps";
  int smooth = 1;
  train::Settings s;
  s.add("runs", runs, "comma-separated run directories (each with a log.csv)");
  s.add("labels", labels, "comma-separated legend labels (default: the directory names)");
  s.add("out", out_dir, "output directory");
  examples::add_choice(s, "x", {"env_steps", "iteration", "minutes"}, x_axis, "the x axis");
  s.add("smooth", smooth, "moving-average window over the logged iterations (1: raw lines only)");
  std::vector<std::string> switches;
  if (!examples::parse_command_line(argc, argv, s,
                                    {{"--runs", "runs"},
                                     {"--labels", "labels"},
                                     {"--out", "out"},
                                     {"--x", "x"},
                                     {"--smooth", "smooth"}},
                                    switches, {"--smoke"}, usage))
    return 0;
  if (examples::has(switches, "--smoke")) {
    const std::string dir = examples::fresh_smoke_dir("compare_runs");
    write_smoke_logs(dir);
    runs = dir + "/run0," + dir + "/run1," + dir + "/run2";
    labels = "A,A,B";
    smooth = 3;
    out_dir = dir + "/out";
  }
  WMLOCO_REQUIRE(smooth >= 1, "compare_runs: --smooth must be >= 1, got ", smooth);
  const auto dirs = examples::split_list(runs);
  WMLOCO_REQUIRE(!dirs.empty(), "compare_runs: --runs needs at least one run directory");
  auto names = examples::split_list(labels);
  WMLOCO_REQUIRE(names.empty() || names.size() == dirs.size(), "compare_runs: ", names.size(),
                 " labels for ", dirs.size(), " runs");
  std::vector<train::CsvTable> logs;
  for (std::size_t i = 0; i < dirs.size(); ++i) {
    logs.push_back(train::read_csv(dirs[i] + "/log.csv"));
    if (names.size() < dirs.size())
      names.push_back(std::filesystem::path(dirs[i]).lexically_normal().filename().string());
  }
  // cumulative wall-clock minutes of collection and learning
  auto minutes_of = [](const train::CsvTable& t) {
    const auto& c = t.column("collection_s");
    const auto& l = t.column("learning_s");
    std::vector<double> minutes(c.size());
    double sum = 0;
    for (std::size_t i = 0; i < c.size(); ++i) minutes[i] = (sum += c[i] + l[i]) / 60;
    return minutes;
  };
  auto x_of = [&](const train::CsvTable& t) {
    return x_axis == "minutes" ? minutes_of(t) : t.column(x_axis);
  };
  std::filesystem::create_directories(out_dir);
  std::string summary = "| run | iterations | env steps | minutes |";
  std::string rule = "|---|---:|---:|---:|";
  std::vector<std::string> charted;
  const std::string x_label = x_axis == "minutes"     ? "WALL TIME (MIN)"
                              : x_axis == "iteration" ? "ITERATION"
                                                      : "ENV STEPS";
  for (const auto& [column, title, y_label] : metrics) {
    std::vector<train::Series> series;
    for (std::size_t i = 0; i < logs.size(); ++i) {
      const auto& h = logs[i].header;
      if (std::find(h.begin(), h.end(), column) == h.end()) continue;
      series.push_back({names[i], x_of(logs[i]), logs[i].column(column)});
    }
    if (series.empty()) continue;
    core::write_png(out_dir + "/" + column + ".png",
                    train::line_chart(
                        {.title = title, .x_label = x_label, .y_label = y_label, .smooth = smooth},
                        series));
    charted.push_back(column);
    summary += std::string(" ") + column + " first → last |";
    rule += "---|";
  }
  summary += "\n" + rule + "\n";
  for (std::size_t i = 0; i < logs.size(); ++i) {
    const auto& t = logs[i];
    const auto& it = t.column("iteration");
    const auto minutes = minutes_of(t);
    char row[256];
    std::snprintf(row, sizeof row, "| %s | %.0f | %.0f | %.1f |", names[i].c_str(),
                  it.empty() ? 0.0 : it.back(),
                  t.column("env_steps").empty() ? 0.0 : t.column("env_steps").back(),
                  minutes.empty() ? 0.0 : minutes.back());
    summary += row;
    for (const auto& column : charted) {
      const auto& h = t.header;
      if (std::find(h.begin(), h.end(), column) == h.end() || t.column(column).empty()) {
        summary += " — |";
        continue;
      }
      const auto& v = t.column(column);
      std::snprintf(row, sizeof row, " %.4g → %.4g |", v.front(), v.back());
      summary += row;
    }
    summary += "\n";
  }
  std::ofstream(out_dir + "/summary.md") << summary;
  std::cout << summary << "charts and summary.md in " << out_dir << "\n";
  return 0;
}

}  // namespace

int main(int argc, char** argv) { return examples::guarded_main("compare_runs", argc, argv, run); }
