#pragma once
// What the training programs (train, gym_train) do with a run directory: open it (a new one, or
// an existing one with --resume) with the resolved configuration, keep its log in step with the
// checkpoint it resumes, and draw the learning curves of the logged iterations.
#include <algorithm>
#include <cstdint>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <sstream>
#include <string>
#include <utility>
#include <vector>

#include <wmloco/agent/checkpoint.hpp>
#include <wmloco/core/file.hpp>
#include <wmloco/core/image.hpp>
#include <wmloco/train/log.hpp>
#include <wmloco/train/plot.hpp>
#include <wmloco/train/settings.hpp>

namespace wmloco::examples {

/// Refuses an existing `dir` without `resume` and a `dir` without a checkpoint with it, then
/// writes the resolved settings into it (config.cfg; config.resumed.cfg when resuming).
inline void open_run_dir(const std::string& dir, bool resume, const train::Settings& s) {
  if (resume)
    WMLOCO_REQUIRE(agent::holds_checkpoint(dir + "/checkpoint") ||
                       agent::holds_checkpoint(dir + "/checkpoint.prev"),
                   "--resume: no checkpoint in '", dir, "/checkpoint'");
  else
    WMLOCO_REQUIRE(!std::filesystem::exists(dir), "run directory '", dir,
                   "' exists: pass --resume to continue it, or choose another --run-dir");
  std::filesystem::create_directories(dir);
  s.save_file(dir + (resume ? "/config.resumed.cfg" : "/config.cfg"),
              "resolved configuration of this run (load with --config)");
}

/// Drops the rows of the CSV `path` (first column: the iteration) after `iteration`: a resumed
/// run repeats the iterations its last checkpoint did not keep. The header stays.
inline void trim_csv(const std::string& path, std::int64_t iteration) {
  if (!std::filesystem::exists(path)) return;
  std::istringstream in(core::read_file(path, "run CSV"));
  std::string line, kept;
  for (bool header = true; std::getline(in, line); header = false)
    if (header || (!line.empty() && std::stoll(line) <= iteration)) kept += line + "\n";
  core::write_file_atomic(path, kept);
}

/// Continues the run in `dir` from its checkpoint (or the previous one, see `Runner::load`),
/// says which, and cuts its log and validation rows back to the restored iteration.
template <class Runner>
void resume_run(Runner& runner, const std::string& dir) {
  const std::string restored = runner.load(dir + "/checkpoint");
  std::cout << "resumed " << restored << " at iteration " << runner.iteration() << "\n";
  trim_csv(dir + "/log.csv", runner.iteration());
  trim_csv(dir + "/validation.csv", runner.iteration());
}

/// A curve: its file name, its y axis (with the unit) and what it reads from an iteration's log.
struct Curve {
  const char* name;
  const char* y_label;
  double (*get)(const train::IterationLog&);
};

/// dir/curves/<name>.png for each curve, over env steps (or iterations): the raw values under
/// their moving average over 2 % of the iterations.
inline void write_curves(const std::string& dir, const std::vector<train::IterationLog>& logs,
                         const std::vector<Curve>& curves, bool over_env_steps) {
  std::vector<double> x;
  for (const auto& l : logs) x.push_back(double(over_env_steps ? l.env_steps : l.iteration));
  std::filesystem::create_directories(dir + "/curves");
  for (const auto& [name, y_label, get] : curves) {
    std::vector<double> y;
    for (const auto& l : logs) y.push_back(get(l));
    std::string title = name;
    std::replace(title.begin(), title.end(), '_', ' ');
    const train::Chart chart{.title = title,
                             .x_label = over_env_steps ? "ENV STEPS" : "ITERATION",
                             .y_label = y_label,
                             .smooth = std::max(1, int(logs.size() / 50))};
    core::write_png(dir + "/curves/" + name + ".png", train::line_chart(chart, {{"", x, y}}));
  }
}

}  // namespace wmloco::examples
