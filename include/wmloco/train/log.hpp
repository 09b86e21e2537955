#pragma once
/// \file What one training iteration reports, in the shape of rsl_rl's console block, and its
/// CSV row.

#include <cstdio>
#include <cstdlib>
#include <sstream>
#include <string>
#include <vector>

#include <wmloco/agent/update.hpp>
#include <wmloco/core/file.hpp>

namespace wmloco::train {

struct IterationLog {
  std::int64_t iteration = 0, total_iterations = 0;
  std::int64_t env_steps = 0;  ///< steps of all envs since the start of the run
  double collection_s = 0, learning_s = 0, elapsed_s = 0, eta_s = 0;
  agent::UpdateStats update;
  double mean_return = 0, mean_episode_length = 0;  ///< over the last ≤ 100 ended episodes
  double mean_terrain_level = 0;
  std::int64_t episodes = 0;  ///< episodes ended in this iteration
  std::vector<std::string> term_names;
  std::vector<double> term_means;  ///< mean per-episode sum of each reward term
  std::vector<std::string> reason_names;
  std::vector<std::int64_t> reason_counts;  ///< how this iteration's episodes ended

  double collection_fps(std::int64_t steps) const {
    return collection_s > 0 ? double(steps) / collection_s : 0;
  }
};

inline std::string format_duration(double s) {
  char b[32];
  const long t = static_cast<long>(s);
  std::snprintf(b, sizeof b, "%ldh%02ldm%02lds", t / 3600, (t / 60) % 60, t % 60);
  return b;
}

/// The rsl_rl-style block printed every iteration.
inline std::string console_block(const IterationLog& l, std::int64_t steps_per_iteration,
                                 const std::string& method) {
  std::string out;
  char line[160];
  auto row = [&](const char* key, const char* fmt, double v) {
    char value[64];
    std::snprintf(value, sizeof value, fmt, v);
    std::snprintf(line, sizeof line, "%38s %s\n", key, value);
    out += line;
  };
  const double fps = l.collection_s + l.learning_s > 0
                         ? double(steps_per_iteration) / (l.collection_s + l.learning_s)
                         : 0;
  std::snprintf(line, sizeof line, "%s\n%*s Learning iteration %lld/%lld (%s) %*s\n",
                std::string(80, '#').c_str(), 14, "", static_cast<long long>(l.iteration),
                static_cast<long long>(l.total_iterations), method.c_str(), 14, "");
  out += line;
  std::snprintf(line, sizeof line, "%38s %.0f steps/s (collection %.3fs, learning %.3fs)\n",
                "Computation:", fps, l.collection_s, l.learning_s);
  out += line;
  row("Value function loss:", "%.4f", l.update.value);
  row("Surrogate loss:", "%.4f", l.update.surrogate);
  row("Entropy:", "%.4f", l.update.entropy);
  row("Mean KL:", "%.5f", l.update.kl);
  row("Learning rate:", "%.2e", l.update.learning_rate);
  row("Mean action noise std:", "%.3f", l.update.action_std);
  if (l.update.wm_total != 0) {
    row("World model loss:", "%.5f", l.update.wm_total);
    row("  proprio / depth MSE:", "%.5f", l.update.wm_proprio);
    out.back() = ' ';
    std::snprintf(line, sizeof line, "/ %.5f\n", l.update.wm_depth);
    out += line;
    row("  reward MSE / KL:", "%.5f", l.update.wm_reward);
    out.back() = ' ';
    std::snprintf(line, sizeof line, "/ %.4f\n", l.update.wm_kl);
    out += line;
  }
  if (l.update.amp_total != 0) row("AMP discriminator loss:", "%.4f", l.update.amp_total);
  row("Mean reward (episode return):", "%.3f", l.mean_return);
  row("Mean episode length:", "%.1f", l.mean_episode_length);
  row("Mean terrain level:", "%.2f", l.mean_terrain_level);
  for (std::size_t i = 0; i < l.term_names.size(); ++i) {
    const std::string key = "Episode_Reward/" + l.term_names[i] + ":";
    row(key.c_str(), "%.4f", l.term_means[i]);
  }
  for (std::size_t i = 0; i < l.reason_names.size(); ++i)
    if (l.reason_counts[i] > 0) {
      const std::string key = "Episode_Termination/" + l.reason_names[i] + ":";
      row(key.c_str(), "%.0f", double(l.reason_counts[i]));
    }
  out += std::string(80, '-') + "\n";
  std::snprintf(line, sizeof line, "%38s %lld\n%38s %s\n%38s %s\n",
                "Total timesteps:", static_cast<long long>(l.env_steps),
                "Time elapsed:", format_duration(l.elapsed_s).c_str(),
                "ETA:", format_duration(l.eta_s).c_str());
  out += line;
  return out;
}

/// The CSV columns: fixed ones, then one per reward term.
inline std::string csv_header(const std::vector<std::string>& term_names) {
  std::string h =
      "iteration,env_steps,collection_s,learning_s,mean_return,mean_episode_length,"
      "mean_terrain_level,episodes,surrogate,value,entropy,kl,learning_rate,action_std,"
      "grad_norm,wm_total,wm_proprio,wm_depth,wm_reward,wm_kl,amp_total,amp_expert,amp_policy,"
      "amp_gradient_penalty";
  for (const auto& n : term_names) h += ",reward_" + n;
  return h + "\n";
}

inline std::string csv_row(const IterationLog& l) {
  const auto& u = l.update;
  char b[1024];
  std::snprintf(b, sizeof b,
                "%lld,%lld,%.6g,%.6g,%.6g,%.6g,%.6g,%lld,%.6g,%.6g,%.6g,%.6g,%.6g,%.6g,%.6g,%.6g,"
                "%.6g,%.6g,%.6g,%.6g,%.6g,%.6g,%.6g,%.6g",
                static_cast<long long>(l.iteration), static_cast<long long>(l.env_steps),
                l.collection_s, l.learning_s, l.mean_return, l.mean_episode_length,
                l.mean_terrain_level, static_cast<long long>(l.episodes), u.surrogate, u.value,
                u.entropy, u.kl, u.learning_rate, u.action_std, u.grad_norm, u.wm_total,
                u.wm_proprio, u.wm_depth, u.wm_reward, u.wm_kl, u.amp_total, u.amp_expert,
                u.amp_policy, u.amp_gradient_penalty);
  std::string r = b;
  for (double v : l.term_means) {
    std::snprintf(b, sizeof b, ",%.6g", v);
    r += b;
  }
  return r + "\n";
}

/// A numeric CSV file read back (e.g. a run's log.csv): the header and one column per field.
struct CsvTable {
  std::vector<std::string> header;
  std::vector<std::vector<double>> columns;

  /// The column named `name`; throws naming the file's columns when it has none.
  const std::vector<double>& column(const std::string& name) const {
    for (std::size_t i = 0; i < header.size(); ++i)
      if (header[i] == name) return columns[i];
    std::string known;
    for (const auto& h : header) known += (known.empty() ? "" : ", ") + h;
    WMLOCO_REQUIRE(false, "no column '", name, "' (columns: ", known, ")");
    return columns.front();  // not reached
  }
};

/// Reads a CSV of numbers with a header line; a malformed cell names its line and column.
inline CsvTable read_csv(const std::string& path) {
  std::istringstream in(core::read_file(path, "CSV file"));
  CsvTable t;
  std::string line;
  auto split = [](const std::string& l) {
    std::vector<std::string> cells;
    std::size_t start = 0;
    for (std::size_t i = 0; i <= l.size(); ++i)
      if (i == l.size() || l[i] == ',') {
        cells.push_back(l.substr(start, i - start));
        start = i + 1;
      }
    return cells;
  };
  WMLOCO_REQUIRE(std::getline(in, line), "CSV file '", path, "' is empty");
  t.header = split(line);
  t.columns.resize(t.header.size());
  for (int number = 2; std::getline(in, line); ++number) {
    if (line.empty()) continue;
    const auto cells = split(line);
    WMLOCO_REQUIRE(cells.size() == t.header.size(), path, ":", number, ": ", cells.size(),
                   " cells, the header has ", t.header.size());
    for (std::size_t c = 0; c < cells.size(); ++c) {
      char* end = nullptr;
      const double v = std::strtod(cells[c].c_str(), &end);
      WMLOCO_REQUIRE(!cells[c].empty() && end == cells[c].c_str() + cells[c].size(), path, ":",
                     number, ": column '", t.header[c], "' is not a number: '", cells[c], "'");
      t.columns[c].push_back(v);
    }
  }
  return t;
}

}  // namespace wmloco::train
