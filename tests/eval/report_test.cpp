#include <catch2/catch.hpp>

#include <algorithm>
#include <string>
#include <vector>

#include <wmloco/eval/report.hpp>

using namespace wmloco;
using namespace wmloco::eval;

namespace {

std::vector<EpisodeRecord> records(int successes, int falls, int stuck, int illegal,
                                   double stride) {
  std::vector<EpisodeRecord> r;
  auto add = [&](Outcome o, int k) {
    for (int i = 0; i < k; ++i) {
      EpisodeRecord e;
      e.outcome = o;
      e.gait.stride_length_m = o == Outcome::success ? stride : 9.0;
      e.gait.steps_per_m = 4.0;
      e.gait.normalised_energy = 1.1;
      e.gait.pelvis_acceleration = 6.0;
      e.gait.action_rate = 2.5;
      e.gait.torque_ratio = 0.6;
      r.push_back(e);
    }
  };
  add(Outcome::success, successes);
  add(Outcome::fall, falls);
  add(Outcome::stuck, stuck);
  add(Outcome::illegal_foothold, illegal);
  return r;
}

bool contains(const std::string& text, const std::string& part) {
  return text.find(part) != std::string::npos;
}

}  // namespace

TEST_CASE("summaries count outcomes and put a Wilson interval on the success rate", "[eval]") {
  const CellSummary c = summarize({Method::wmloco, TerrainClass::stairs, Tier::easy},
                                  records(47, 2, 1, 0, 0.5));
  CHECK(c.episodes == 50);
  CHECK(c.successes == 47);
  CHECK(c.success_pct() == Approx(94.0));
  CHECK(c.count(Outcome::fall) == 2);
  CHECK(c.count(Outcome::stuck) == 1);
  CHECK(c.wilson.lo == Approx(wilson_interval(47, 50).lo));
  CHECK(c.gait.episodes == 47);
  CHECK(c.gait.value(paper::GaitMetric::stride_length) == Approx(0.5));
  CHECK_THROWS_AS(summarize(c.key, {}), Error);
}

TEST_CASE("Table main in Markdown and CSV holds ours and the paper's numbers", "[eval]") {
  const std::vector<CellSummary> cells{
      summarize({Method::wmloco, TerrainClass::stairs, Tier::easy}, records(47, 2, 1, 0, 0.5)),
      summarize({Method::ppo, TerrainClass::stairs, Tier::easy}, records(44, 6, 0, 0, 0.45)),
      summarize({Method::ppo, TerrainClass::stones, Tier::hard},
                records(0, 30, 20, 0, 0.4)),
      summarize({Method::wmloco, TerrainClass::stones, Tier::hard},
                records(40, 1, 0, 9, 0.4)),
  };
  const std::string md = main_table_markdown(cells);
  INFO(md);
  CHECK(contains(md, "| stairs | Easy |"));
  CHECK(contains(md, "94.0 % [83.8, 97.9] (n=50) | paper: 94.2 % | 2 / 1 / 0 / 0 / 0 |"));
  CHECK(contains(md, "88.0 % [76.2, 94.4] (n=50) | paper: 87.0 %"));
  CHECK(contains(md, "0.0 % [0.0, 7.1] (n=50) | paper: 0.0 % | 30 / 20 / 0 / 0 / 0 |"));
  CHECK(contains(md, "paper: 78.2 %"));
  CHECK(contains(md, "| 90 % |"));   // the real-robot stairs column
  CHECK(contains(md, "| 100 % |"));  // the real-robot stepping-stone column
  CHECK_FALSE(contains(md, "| gap |"));
  // stepping-stone failure modes over the tiers next to the paper's aggregates
  CHECK(contains(md, "| PPO (n=50) | 60.0 % (paper: 61.0 %) | 40.0 % (paper: 36.0 %) |"));
  CHECK(contains(md, "| WM-LOCO (n=50) | 2.0 % (paper: 1.9 %) | 0.0 % (paper: —) | "
                     "18.0 % (paper: 23.0 %) |"));

  const std::string csv = main_table_csv(cells);
  INFO(csv);
  CHECK(contains(csv, "method,terrain,tier,episodes,successes,success_pct,wilson_lo_pct"));
  CHECK(contains(csv, "WM-LOCO,stairs,Easy,50,47,94.00,83.78,97.94,94.2,2,1,0,0,0\n"));
  CHECK(contains(csv, "PPO,stepping stones,Hard,50,0,0.00,0.00,7.13,0.0,30,20,0,0,0\n"));
}

TEST_CASE("Table stairs-gait in Markdown and CSV holds ours and the paper's numbers", "[eval]") {
  const std::vector<CellSummary> cells{
      summarize({Method::wmloco, TerrainClass::stairs, Tier::hard}, records(46, 4, 0, 0, 0.55)),
      summarize({Method::ppo, TerrainClass::stairs, Tier::hard}, records(45, 5, 0, 0, 0.41)),
      summarize({Method::ppo, TerrainClass::gap, Tier::hard}, records(0, 50, 0, 0, 0.3)),
  };
  const std::string md = gait_table_markdown(cells);
  INFO(md);
  CHECK(contains(md, "| Stride length ↑ | m | Hard | 0.41 | paper: 0.40 | 0.55 | paper: 0.54 |"));
  CHECK(contains(md, "| Steps per meter ↓ | - | Hard | 4.00 | paper: 5.15 | 4.00 | paper: 4.07 |"));
  CHECK(contains(md, "paper: 1.14"));
  CHECK(contains(md, "paper: 9.89"));
  CHECK(contains(md, "paper: 3.32"));
  CHECK(contains(md, "paper: 0.66"));
  CHECK(contains(md, "WM-LOCO Hard 46;"));
  CHECK_FALSE(contains(md, "| Easy |"));

  const std::string csv = gait_table_csv(cells);
  INFO(csv);
  CHECK(contains(csv, "WM-LOCO,Hard,stride_length,m,46,0.5500,0.54\n"));
  CHECK(contains(csv, "PPO,Hard,pelvis_acceleration,m/s^2,45,6.0000,9.89\n"));
  CHECK_FALSE(contains(csv, "PPO,Hard,stride_length,m,0,"));  // the gap cell is not a stair row
}

TEST_CASE("the episodes CSV has one row per episode with its record", "[eval]") {
  std::vector<EpisodeRecord> r = records(1, 0, 0, 1, 0.5);
  r[0].env = 3;
  r[0].ordinal = 2;
  r[0].end_reason = env::Termination::goal_reached;
  r[0].end_time_s = 12.5;
  r[0].crossing_time_s = 12.5;
  r[0].progress_m = 6.25;
  r[1].end_reason = env::Termination::fall;
  r[1].end_time_s = 7;
  r[1].first_illegal_time_s = 4;
  r[1].illegal_steps = 5;
  r[1].illegal_steps_by_foot[0] = 4;
  r[1].illegal_steps_by_foot[1] = 2;
  const std::string csv = episodes_csv(
      {summarize({Method::wmloco, TerrainClass::stones, Tier::hard}, r)});
  CHECK(contains(csv, "method,terrain,tier,env,ordinal,outcome,end_reason,end_time_s,"
                      "crossing_time_s,first_illegal_time_s,illegal_steps,illegal_steps_left,"
                      "illegal_steps_right,progress_m,"));
  CHECK(contains(csv, "\nWM-LOCO,stepping stones,Hard,3,2,success,goal_reached,12.500,12.500,,0,"
                      "0,0,6.250,0.5000,4.0000,"));
  CHECK(contains(csv, ",illegal_foothold,fall,7.000,,4.000,5,4,2,,9.0000,"));
  CHECK(std::count(csv.begin(), csv.end(), '\n') == 3);
}

TEST_CASE("the paper's tables are stored as printed in the paper", "[eval]") {
  CHECK(paper::success_pct(Method::wmloco, TerrainClass::stairs, Tier::easy) == 94.2);
  CHECK(paper::success_pct(Method::ppo, TerrainClass::stairs, Tier::hard) == 91.3);
  CHECK(paper::success_pct(Method::wmloco, TerrainClass::gap, Tier::medium) == 100.0);
  CHECK(paper::success_pct(Method::wmloco, TerrainClass::stones, Tier::medium) == 88.3);
  CHECK(paper::gait(Method::ppo, paper::GaitMetric::steps_per_m, Tier::medium) == 5.04);
  CHECK(paper::gait(Method::wmloco, paper::GaitMetric::normalised_energy, Tier::hard) == 1.14);
  CHECK(paper::gait(Method::wmloco, paper::GaitMetric::torque_ratio, Tier::easy) == 0.59);
  CHECK(terrain::tier_row(Tier::easy) == 1);
  CHECK(terrain::tier_row(Tier::medium) == 4);
  CHECK(terrain::tier_row(Tier::hard) == 9);
  CHECK(paper::real_success_pct(TerrainClass::stones) == 100.0);
  // the tables have no flat column and no row for the real course
  CHECK_THROWS_WITH(paper::success_pct(Method::ppo, TerrainClass::flat, Tier::easy),
                    Catch::Contains("no entry for flat"));
  CHECK_THROWS_WITH(paper::gait(Method::ppo, paper::GaitMetric::steps_per_m, Tier::real),
                    Catch::Contains("no entry for Real"));
}

TEST_CASE("the flat summary: no-fall rate with its Wilson interval, mean tracking error",
          "[eval]") {
  std::vector<EpisodeRecord> records(50);
  for (int i = 0; i < 50; ++i) {
    records[std::size_t(i)].outcome = i < 48 ? Outcome::success : Outcome::fall;
    records[std::size_t(i)].velocity_error_m_s = i % 2 == 0 ? 0.1 : 0.2;
  }
  const FlatSummary f = summarize_flat(records);
  CHECK(f.episodes == 50);
  CHECK(f.survived == 48);
  CHECK(f.no_fall_pct() == Approx(96.0));
  const Interval w = wilson_interval(48, 50);
  CHECK(f.wilson.lo == w.lo);
  CHECK(f.wilson.hi == w.hi);
  CHECK(f.velocity_error_mean == Approx(0.15));
  CHECK(f.velocity_error_std == Approx(0.05));
  const std::string md = flat_table_markdown(f, "flat, reference");
  CHECK_THAT(md, Catch::Contains("| ours | 50 | 96.0 ["));
  CHECK_THAT(md, Catch::Contains("| 2 | 0.150 ± 0.050 |"));
  CHECK_THAT(md, Catch::Contains("| bar | | >= 95 | | <= 0.15 |"));
  CHECK_THROWS_AS(summarize_flat({}), Error);
}

TEST_CASE("the flat bars: no-fall >= 95 % and a tracking error <= 0.15 m/s, both needed",
          "[eval]") {
  FlatSummary f;
  f.episodes = 100;
  f.survived = 95;
  f.velocity_error_mean = 0.15;
  CHECK(flat_bars_met(f));
  f.survived = 94;
  CHECK_FALSE(flat_bars_met(f));
  f.survived = 100;
  f.velocity_error_mean = 0.151;
  CHECK_FALSE(flat_bars_met(f));
  f.velocity_error_mean = paper::nan;  // no episode measured the error
  CHECK_FALSE(flat_bars_met(f));
}
