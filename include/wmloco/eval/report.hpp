#pragma once
/// \file Per-setting summaries and the two report tables in the paper's shape: Table main
/// (success % per terrain × tier per method, Wilson 95 % intervals, failure breakdown) and
/// Table stairs-gait, each as Markdown and as CSV, with the paper's numbers beside ours.

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdio>
#include <string>
#include <string_view>
#include <vector>

#include <wmloco/core/check.hpp>
#include <wmloco/eval/paper.hpp>
#include <wmloco/eval/protocol.hpp>
#include <wmloco/eval/wilson.hpp>

namespace wmloco::eval {

/// One (method, terrain, tier) setting.
struct CellKey {
  Method method = Method::wmloco;
  TerrainClass terrain = TerrainClass::stairs;
  Tier tier = Tier::easy;
  bool operator==(const CellKey&) const = default;
};

/// Stair gait metrics of a setting: means over its successful episodes of the per-episode
/// values, each mean skipping episodes where the value is undefined (NaN).
struct GaitSummary {
  int episodes = 0;  ///< successful episodes the means are taken over
  std::array<double, paper::gait_metric_count> mean{};  ///< indexed by `paper::GaitMetric`
  double value(paper::GaitMetric g) const { return mean[std::size_t(g)]; }
};

/// The summary of one setting's episodes.
struct CellSummary {
  CellKey key;
  int episodes = 0, successes = 0;
  std::array<int, outcome_count> counts{};  ///< episodes per `Outcome`
  Interval wilson;                          ///< 95 % Wilson interval on the success rate
  GaitSummary gait;
  std::vector<EpisodeRecord> records;  ///< the episodes summarised, in the runner's order
  double success_pct() const { return 100.0 * successes / episodes; }
  int count(Outcome o) const { return counts[std::size_t(o)]; }
};

/// The per-episode value of a gait metric.
inline double gait_value(const GaitEpisode& g, paper::GaitMetric m) {
  switch (m) {
    case paper::GaitMetric::stride_length: return g.stride_length_m;
    case paper::GaitMetric::steps_per_m: return g.steps_per_m;
    case paper::GaitMetric::normalised_energy: return g.normalised_energy;
    case paper::GaitMetric::pelvis_acceleration: return g.pelvis_acceleration;
    case paper::GaitMetric::action_rate: return g.action_rate;
    case paper::GaitMetric::torque_ratio: return g.torque_ratio;
  }
  return paper::nan;
}

/// Counts outcomes, the Wilson interval and the gait means of one setting.
/// \pre records is not empty
inline CellSummary summarize(const CellKey& key, const std::vector<EpisodeRecord>& records) {
  WMLOCO_REQUIRE(!records.empty(), "eval::summarize: no episodes for ", label_of(key.method),
                 " / ", label_of(key.terrain), " / ", label_of(key.tier));
  CellSummary c;
  c.key = key;
  c.episodes = int(records.size());
  std::array<double, paper::gait_metric_count> sum{};
  std::array<int, paper::gait_metric_count> used{};
  for (const EpisodeRecord& r : records) {
    ++c.counts[std::size_t(r.outcome)];
    if (r.outcome != Outcome::success) continue;
    ++c.gait.episodes;
    for (paper::GaitMetric m : paper::all_gait_metrics) {
      const double v = gait_value(r.gait, m);
      if (!std::isfinite(v)) continue;
      sum[std::size_t(m)] += v;
      ++used[std::size_t(m)];
    }
  }
  c.successes = c.count(Outcome::success);
  c.wilson = wilson_interval(c.successes, c.episodes);
  c.records = records;
  for (std::size_t m = 0; m < sum.size(); ++m)
    c.gait.mean[m] = used[m] > 0 ? sum[m] / used[m] : paper::nan;
  return c;
}

// --- implementation helpers ---
namespace detail {

// appends every part (string or C string) in order: one buffer, no temporaries
template <class... Parts>
void append(std::string& out, const Parts&... parts) {
  (out.append(std::string_view(parts)), ...);
}

inline std::string fixed(double v, int decimals) {
  if (!std::isfinite(v)) return "—";
  char buf[64];
  std::snprintf(buf, sizeof buf, "%.*f", decimals, v);
  return buf;
}

inline std::string csv_number(double v, int decimals) {
  return std::isfinite(v) ? fixed(v, decimals) : std::string();
}

inline const CellSummary* find(const std::vector<CellSummary>& cells, const CellKey& k) {
  for (const CellSummary& c : cells)
    if (c.key == k) return &c;
  return nullptr;
}

inline bool has_row(const std::vector<CellSummary>& cells, TerrainClass t, Tier r) {
  for (Method m : all_methods)
    if (find(cells, {m, t, r})) return true;
  return false;
}

inline constexpr std::array<Outcome, 5> failure_columns{
    Outcome::fall, Outcome::stuck, Outcome::illegal_foothold, Outcome::slow, Outcome::blow_up};

inline std::string ours_cell(const CellSummary* c) {
  if (!c) return "—";
  std::string s;
  append(s, fixed(c->success_pct(), 1), " % [", fixed(100 * c->wilson.lo, 1), ", ",
         fixed(100 * c->wilson.hi, 1), "] (n=", std::to_string(c->episodes), ")");
  return s;
}

inline std::string breakdown(const CellSummary* c) {
  if (!c) return "—";
  std::string s;
  for (Outcome o : failure_columns) append(s, s.empty() ? "" : " / ", std::to_string(c->count(o)));
  return s;
}

}  // namespace detail

/// Table main as Markdown: one row per (terrain, tier) present in `cells`, for each method our
/// success % with its Wilson 95 % interval and n, the paper's %, and the failure counts
/// (fall / stuck / illegal / slow / blow-up); then the real-robot column of the paper, and the
/// stepping-stone failure modes aggregated over the tiers next to the paper's.
inline std::string main_table_markdown(const std::vector<CellSummary>& cells) {
  using detail::append;
  using detail::fixed;
  std::string out =
      "| terrain | tier | PPO ours | PPO paper | PPO failures | WM-LOCO ours | WM-LOCO paper | "
      "WM-LOCO failures | real (paper) |\n|---|---|---|---|---|---|---|---|---|\n";
  for (TerrainClass t : all_terrains)
    for (Tier r : all_tiers) {
      if (!detail::has_row(cells, t, r)) continue;
      append(out, "| ", label_of(t), " | ", label_of(r), " |");
      for (Method m : all_methods) {
        const CellSummary* c = detail::find(cells, {m, t, r});
        append(out, " ", detail::ours_cell(c), " | paper: ", fixed(paper::success_pct(m, t, r), 1),
               " % | ", detail::breakdown(c), " |");
      }
      append(out, " ", fixed(paper::real_success_pct(t), 0), " % |\n");
    }
  out += "\nFailures: fall / stuck / illegal foothold / slow (timed out while progressing) / "
         "blow-up, episode counts. Intervals: Wilson 95 %.\n";

  // stepping stones, failure modes over the tiers as % of all episodes
  bool header = false;
  for (Method m : all_methods) {
    int n = 0;
    std::array<int, outcome_count> k{};
    for (Tier r : all_tiers)
      if (const CellSummary* c = detail::find(cells, {m, TerrainClass::stones, r})) {
        n += c->episodes;
        for (std::size_t o = 0; o < k.size(); ++o) k[o] += c->counts[o];
      }
    if (n == 0) continue;
    if (!header) {
      out += "\n| stepping stones, all tiers | fall | stuck | illegal foothold |\n"
             "|---|---|---|---|\n";
      header = true;
    }
    append(out, "| ", label_of(m), " (n=", std::to_string(n), ") |");
    for (Outcome o : {Outcome::fall, Outcome::stuck, Outcome::illegal_foothold}) {
      const double p = paper::stones_failure_pct(m, o);
      append(out, " ", fixed(100.0 * k[std::size_t(o)] / n, 1), " % (paper: ",
             std::isfinite(p) ? fixed(p, 1) + " %" : std::string("—"), ") |");
    }
    out += "\n";
  }
  return out;
}

/// Table main as CSV, one row per setting in `cells` (percentages in %).
inline std::string main_table_csv(const std::vector<CellSummary>& cells) {
  using detail::append;
  using detail::fixed;
  std::string out =
      "method,terrain,tier,episodes,successes,success_pct,wilson_lo_pct,wilson_hi_pct,"
      "paper_success_pct,fall,stuck,illegal_foothold,slow,blow_up\n";
  for (const CellSummary& c : cells) {
    append(out, label_of(c.key.method), ",", label_of(c.key.terrain), ",", label_of(c.key.tier),
           ",", std::to_string(c.episodes), ",", std::to_string(c.successes), ",",
           fixed(c.success_pct(), 2), ",", fixed(100 * c.wilson.lo, 2), ",",
           fixed(100 * c.wilson.hi, 2), ",",
           fixed(paper::success_pct(c.key.method, c.key.terrain, c.key.tier), 1));
    for (Outcome o : detail::failure_columns) append(out, ",", std::to_string(c.count(o)));
    out += "\n";
  }
  return out;
}

/// Every episode of `cells`, one CSV row each: the setting, the env and its episode ordinal, the
/// outcome and the env's end reason, the times (empty when not reached), the illegal-foothold
/// steps in all and per foot, the progress and the gait values.
inline std::string episodes_csv(const std::vector<CellSummary>& cells) {
  using detail::append;
  using detail::csv_number;
  std::string out =
      "method,terrain,tier,env,ordinal,outcome,end_reason,end_time_s,crossing_time_s,"
      "first_illegal_time_s,illegal_steps,illegal_steps_left,illegal_steps_right,progress_m";
  for (paper::GaitMetric g : paper::all_gait_metrics) append(out, ",", paper::key_of(g));
  out += "\n";
  for (const CellSummary& c : cells)
    for (const EpisodeRecord& r : c.records) {
      append(out, label_of(c.key.method), ",", label_of(c.key.terrain), ",", label_of(c.key.tier),
             ",", std::to_string(r.env), ",", std::to_string(r.ordinal), ",", name_of(r.outcome),
             ",", env::name_of(r.end_reason), ",", csv_number(r.end_time_s, 3), ",",
             csv_number(r.crossing_time_s, 3), ",", csv_number(r.first_illegal_time_s, 3), ",",
             std::to_string(r.illegal_steps), ",", std::to_string(r.illegal_steps_by_foot[0]), ",",
             std::to_string(r.illegal_steps_by_foot[1]), ",", csv_number(r.progress_m, 3));
      for (paper::GaitMetric g : paper::all_gait_metrics)
        append(out, ",", csv_number(gait_value(r.gait, g), 4));
      out += "\n";
    }
  return out;
}

/// Table stairs-gait as Markdown: metric × tier rows for the stairs settings in `cells`, ours
/// and the paper's for each method (ours: mean over successful episodes, n in the last line).
inline std::string gait_table_markdown(const std::vector<CellSummary>& cells) {
  using detail::append;
  using detail::fixed;
  std::string out =
      "| metric | unit | tier | PPO ours | PPO paper | WM-LOCO ours | WM-LOCO paper |\n"
      "|---|---|---|---|---|---|---|\n";
  for (paper::GaitMetric g : paper::all_gait_metrics)
    for (Tier r : all_tiers) {
      if (!detail::has_row(cells, TerrainClass::stairs, r)) continue;
      append(out, "| ", paper::label_of(g), " | ", paper::unit_of(g), " | ", label_of(r), " |");
      for (Method m : all_methods) {
        const CellSummary* c = detail::find(cells, {m, TerrainClass::stairs, r});
        append(out, " ", c ? fixed(c->gait.value(g), 2) : std::string("—"), " | paper: ",
               fixed(paper::gait(m, g, r), 2), " |");
      }
      out += "\n";
    }
  out += "\nOurs: means over the successful episodes of each setting (n:";
  for (Method m : all_methods)
    for (Tier r : all_tiers)
      if (const CellSummary* c = detail::find(cells, {m, TerrainClass::stairs, r}))
        append(out, " ", label_of(m), " ", label_of(r), " ", std::to_string(c->gait.episodes), ";");
  out += ").\n";
  return out;
}

/// Table stairs-gait as CSV: one row per (stairs setting, metric).
inline std::string gait_table_csv(const std::vector<CellSummary>& cells) {
  using detail::append;
  std::string out = "method,tier,metric,unit,episodes,ours,paper\n";
  for (const CellSummary& c : cells) {
    if (c.key.terrain != TerrainClass::stairs) continue;
    for (paper::GaitMetric g : paper::all_gait_metrics)
      append(out, label_of(c.key.method), ",", label_of(c.key.tier), ",", paper::key_of(g), ",",
             paper::unit_of(g), ",", std::to_string(c.gait.episodes), ",",
             detail::csv_number(c.gait.value(g), 4), ",",
             detail::fixed(paper::gait(c.key.method, g, c.key.tier), 2), "\n");
  }
  return out;
}

/// The flat protocol's summary (`ProtocolConfig::success_on_survival`): an episode survives when
/// it reaches the time limit without a fall; velocity tracking is the mean over episodes of
/// each episode's mean ‖c_xy − v_xy‖.
struct FlatSummary {
  int episodes = 0, survived = 0;
  Interval wilson;  ///< 95 % Wilson interval on the no-fall rate
  double velocity_error_mean = paper::nan, velocity_error_std = paper::nan;  ///< [m/s]
  double no_fall_pct() const { return 100.0 * survived / episodes; }
};

/// Summarises flat-protocol episodes. \pre records is not empty
inline FlatSummary summarize_flat(const std::vector<EpisodeRecord>& records) {
  WMLOCO_REQUIRE(!records.empty(), "eval::summarize_flat: no episodes");
  FlatSummary f;
  f.episodes = int(records.size());
  double sum = 0, sq = 0;
  int counted = 0;
  for (const auto& r : records) {
    f.survived += r.outcome == Outcome::success;
    if (!std::isfinite(r.velocity_error_m_s)) continue;
    sum += r.velocity_error_m_s;
    sq += r.velocity_error_m_s * r.velocity_error_m_s;
    ++counted;
  }
  f.wilson = wilson_interval(f.survived, f.episodes);
  if (counted > 0) {
    f.velocity_error_mean = sum / counted;
    f.velocity_error_std = std::sqrt(std::max(0.0, sq / counted - f.velocity_error_mean *
                                                                      f.velocity_error_mean));
  }
  return f;
}

/// The flat protocol's bars: no-fall >= 95 % and a mean tracking error <= 0.15 m/s.
inline constexpr double flat_no_fall_bar_pct = 95, flat_velocity_error_bar_m_s = 0.15;
inline bool flat_bars_met(const FlatSummary& f) {
  return f.no_fall_pct() >= flat_no_fall_bar_pct &&
         f.velocity_error_mean <= flat_velocity_error_bar_m_s;  // false for a NaN error
}

/// The flat protocol's table, with its bars.
inline std::string flat_table_markdown(const FlatSummary& f, std::string_view label) {
  char buf[512];
  std::snprintf(buf, sizeof buf,
                "| %.*s | episodes | no-fall %% [95 %% Wilson] | falls | velocity error [m/s] |\n"
                "|---|---|---|---|---|\n"
                "| ours | %d | %.1f [%.1f, %.1f] | %d | %.3f ± %.3f |\n"
                "| bar | | >= %.0f | | <= %.2f |\n",
                int(label.size()), label.data(), f.episodes, f.no_fall_pct(), 100 * f.wilson.lo,
                100 * f.wilson.hi, f.episodes - f.survived, f.velocity_error_mean,
                f.velocity_error_std, flat_no_fall_bar_pct, flat_velocity_error_bar_m_s);
  return buf;
}

}  // namespace wmloco::eval
