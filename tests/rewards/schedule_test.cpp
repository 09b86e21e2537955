#include <catch2/catch.hpp>

#include <cstdio>
#include <filesystem>
#include <fstream>
#include <limits>
#include <optional>
#include <string>
#include <vector>

#include <wmloco/rewards/schedule.hpp>

using namespace wmloco;
using namespace wmloco::rewards;

namespace {

struct Row {
  const char* term;
  std::optional<double> stairs;  // nullopt: "—"
  std::optional<double> stones;
};
constexpr std::nullopt_t absent = std::nullopt;

// WM-LOCO Appendix B, Table reward-terms, row by row
const std::vector<Row> paper_table = {
    {"tracking_lin_vel", 3.0, 3.0},
    {"tracking_ang_vel", 3.0, 3.0},
    {"heading_error", -1.0, -1.0},
    {"no_progress", -2.0, -2.0},
    {"alive", 0.5, 0.5},
    {"stand_still_legacy", 0.0, -0.7},
    {"stand_still_pose_exp", 1.5, absent},
    {"stand_still_pose_l2", -1.0, absent},
    {"feet_contact_without_command", 0.4, absent},
    {"action_rate_standing_exp", 0.0, -0.15},
    {"action_rate_walking_l2", -0.005, -0.005},
    {"stair_boundary", -0.05, -0.05},
    {"riser_penetration", -0.5, absent},
    {"stair_tread_sequence", 0.5, absent},
    {"stone_top_contact", absent, 4.0},
    {"pillar_contact", absent, -3.0},
    {"gait_force_phase", absent, 0.5},
    {"gait_speed_phase", absent, 0.5},
    {"gait_support_force_phase", absent, 0.3},
    {"feet_air_time", 0.5, 0.5},
    {"foot_slide", -0.4, -0.4},
    {"foot_flat_orientation", -0.4, -0.4},
    {"foot_on_plane", -0.1, -0.1},
    {"feet_close_xy", 0.4, 0.0},
    {"stance_width", absent, -1.0},
    {"feet_too_near", absent, -2.0},
    {"hip_deviation", -0.5, -0.5},
    {"ang_vel_xy_l2", -0.05, -0.05},
    {"flat_orientation_l2", -3.0, -3.0},
    {"pelvis_orientation_l2", -3.0, -3.0},
    {"lin_vel_z_l2", absent, -2.0},
    {"joint_torque_l2", -1.5e-7, -1.5e-7},
    {"joint_acc_l2", -1.25e-7, -1.25e-7},
    {"joint_vel_l2", -1e-4, -1e-4},
    {"mechanical_energy", -5e-5, -5e-5},
    {"upper_body_freeze", -0.004, -0.004},
    {"joint_pos_limits", -1.0, -1.0},
    {"joint_vel_limits", -1.0, -1.0},
    {"torque_limits", -0.01, -0.01},
    {"undesired_contacts", -1.0, -1.0},
    {"body_force_soft_cap", absent, -3e-3},
    {"termination", absent, -10.0},
};

void check_column(const Schedule& s, std::optional<double> Row::*column) {
  std::size_t present = 0;
  for (const Row& row : paper_table) {
    INFO(s.label << ": " << row.term);
    const ScheduleEntry* e = s.find(row.term);
    const auto expected = row.*column;
    REQUIRE((e != nullptr) == expected.has_value());
    if (e) {
      CHECK(e->weight == *expected);  // the paper's decimal, exactly
      ++present;
    }
  }
  CHECK(s.entries.size() == present);
}

}  // namespace

TEST_CASE("the term list is the paper's 42 rows, in order, then unitree's G1 gait terms",
          "[rewards][schedule]") {
  REQUIRE(paper_table.size() == 42);
  REQUIRE(num_paper_terms == 42);
  for (std::size_t i = 0; i < num_paper_terms; ++i) CHECK(term_names[i] == paper_table[i].term);
  CHECK(term_index("termination") == 41);
  REQUIRE(num_terms == 46);
  CHECK(term_names[42] == "base_height_l2");
  CHECK(term_names[45] == "contact_no_vel");
  CHECK(term_index("nope") == -1);
}

TEST_CASE("the built-in schedules carry exactly the paper's weights", "[rewards][schedule]") {
  check_column(stairs_schedule(), &Row::stairs);
  check_column(stones_schedule(), &Row::stones);
  check_column(builtin_schedule("stairs"), &Row::stairs);
  CHECK_THROWS_AS(builtin_schedule("gaps"), Error);
}

TEST_CASE("the flat schedule is unitree_rl_gym's G1 reward scales", "[rewards][schedule]") {
  // legged_gym/envs/g1/g1_config.py `rewards.scales`, beside our name for each term
  const std::vector<std::pair<std::string, double>> unitree = {
      {"tracking_lin_vel", 1.0},     {"tracking_ang_vel", 0.5},  {"lin_vel_z_l2", -2.0},
      {"ang_vel_xy_l2", -0.05},      {"flat_orientation_l2", -1.0},
      {"base_height_l2", -10.0},     {"joint_acc_l2", -2.5e-7},  {"joint_vel_l2", -1e-3},
      {"action_rate_walking_l2", -0.01}, {"joint_pos_limits", -5.0}, {"alive", 0.15},
      {"hip_deviation", -1.0},       {"contact_no_vel", -0.2},   {"feet_swing_height", -20.0},
      {"gait_contact", 0.18}};
  const Schedule s = builtin_schedule("flat");
  CHECK(s.entries.size() == unitree.size());
  for (const auto& [name, w] : unitree) {
    INFO(name);
    REQUIRE(s.find(name) != nullptr);
    CHECK(s.find(name)->weight == w);
  }
}

TEST_CASE("overrides change a weight, add a term and remove one", "[rewards][schedule]") {
  Schedule s = stairs_schedule();
  apply_override(s, "rewards.tracking_lin_vel=2.5");
  CHECK(s.find("tracking_lin_vel")->weight == 2.5);
  apply_override(s, "  rewards.heading_error = none ");
  CHECK_FALSE(s.contains("heading_error"));
  apply_override(s, "rewards.heading_error=none");  // removing an absent term is fine
  apply_override(s, "rewards.termination=-10");     // a stones-only term joins, in table order
  REQUIRE(s.contains("termination"));
  CHECK(s.entries.back().name == "termination");
  apply_override(s, "rewards.lin_vel_z_l2=-2");
  const auto pos = [&](const char* n) {
    for (std::size_t i = 0; i < s.entries.size(); ++i)
      if (s.entries[i].name == n) return i;
    return s.entries.size();
  };
  CHECK(pos("pelvis_orientation_l2") + 1 == pos("lin_vel_z_l2"));
  CHECK(s.entries.size() == stairs_schedule().entries.size() + 1);
}

TEST_CASE("override errors name the problem", "[rewards][schedule]") {
  Schedule s = stones_schedule();
  try {
    apply_override(s, "rewards.tracking_speed=1");
    FAIL("no throw");
  } catch (const Error& e) {
    const std::string msg = e.what();
    CHECK(msg.find("unknown reward term 'tracking_speed'") != std::string::npos);
    for (const auto n : term_names) CHECK(msg.find(std::string(n)) != std::string::npos);
  }
  for (const char* bad : {"rewards.alive=nan", "rewards.alive=inf", "rewards.alive=-inf"}) {
    try {
      apply_override(s, bad);
      FAIL("no throw");
    } catch (const Error& e) {
      CHECK(std::string(e.what()).find("reward term 'alive': weight must be finite") !=
            std::string::npos);
    }
  }
  CHECK_THROWS_WITH(apply_override(s, "rewards.alive=lots"),
                    Catch::Contains("must be a number or 'none'"));
  CHECK_THROWS_WITH(apply_override(s, "rewards.alive"), Catch::Contains("rewards.<term>="));
  CHECK_THROWS_WITH(apply_override(s, "alive=1"), Catch::Contains("must start with 'rewards.'"));
  CHECK_THROWS_WITH(set_weight(s, "alive", std::numeric_limits<double>::quiet_NaN()),
                    Catch::Contains("'alive': weight must be finite"));
  CHECK(s.find("alive")->weight == 0.5);  // failed overrides leave the schedule alone
}

TEST_CASE("config text and JSON apply reward keys and ignore the rest", "[rewards][schedule]") {
  Schedule s = stairs_schedule();
  apply_config_text(s,
                    "# training overrides\n"
                    "ppo.learning_rate = 1e-3\n"
                    "\n"
                    "rewards.alive = 1.0   # more alive\n"
                    "rewards.feet_close_xy = none\n");
  CHECK(s.find("alive")->weight == 1.0);
  CHECK_FALSE(s.contains("feet_close_xy"));
  CHECK_THROWS_WITH(apply_config_text(s, "rewards.alive = 1\nbroken line\n"),
                    Catch::Contains("line 2"));
  CHECK_THROWS_WITH(apply_config_text(s, "rewards.bogus = 1\n"), Catch::Contains("valid terms"));

  Schedule j = stones_schedule();
  apply_config_json(j, core::Json::parse(
                           R"({"ppo": {"lr": 1}, "rewards": {"termination": -5, "alive": null,)"
                           R"( "stance_width": "none"}})"));
  CHECK(j.find("termination")->weight == -5.0);
  CHECK_FALSE(j.contains("alive"));
  CHECK_FALSE(j.contains("stance_width"));
  CHECK_THROWS_WITH(apply_config_json(j, core::Json::parse(R"({"rewards": {"x": 1}})")),
                    Catch::Contains("unknown reward term 'x'"));
  CHECK_THROWS_AS(apply_config_json(j, core::Json::parse(R"({"rewards": {"alive": true}})")),
                  Error);
}

TEST_CASE("config files are read as JSON or key = value by extension", "[rewards][schedule]") {
  const auto dir = std::filesystem::temp_directory_path();
  const std::string txt = (dir / "wmloco_rewards_schedule_test.cfg").string();
  const std::string json = (dir / "wmloco_rewards_schedule_test.json").string();
  std::ofstream(txt) << "rewards.no_progress = -4\n";
  std::ofstream(json) << R"({"rewards": {"no_progress": -3}})";
  Schedule s = stairs_schedule();
  apply_config_file(s, txt);
  CHECK(s.find("no_progress")->weight == -4.0);
  apply_config_file(s, json);
  CHECK(s.find("no_progress")->weight == -3.0);
  std::remove(txt.c_str());
  std::remove(json.c_str());
  CHECK_THROWS_WITH(apply_config_file(s, "no/such/file.cfg"), Catch::Contains("cannot open"));
}
