#pragma once
/// \file Reward schedules as data: (term name → weight) for every term present. A "0" row of
/// the paper's table is present with weight 0 (evaluated and logged, contributes nothing); a "—"
/// row is absent (neither evaluated nor logged). The two built-in schedules carry the weights of
/// WM-LOCO Appendix B exactly; overrides change or remove terms without recompiling.

#include <cmath>
#include <cstdlib>
#include <fstream>
#include <sstream>
#include <string>
#include <string_view>
#include <utility>
#include <vector>

#include <wmloco/core/check.hpp>
#include <wmloco/core/json.hpp>
#include <wmloco/rewards/terms.hpp>

namespace wmloco::rewards {

/// One present term and its weight (the unit of the term's value⁻¹, so w·r is a reward).
struct ScheduleEntry {
  std::string name;  ///< a name from `term_names`
  double weight = 0;  ///< w_i; finite
};

/// A set of present terms with weights, kept in the table's order.
/// \invariant every name is in `term_names`, appears once, and every weight is finite.
struct Schedule {
  std::string label;                 ///< "stairs", "stones" or a user label
  std::vector<ScheduleEntry> entries;  ///< present terms, table order

  /// The entry of `name`, or nullptr when the term is absent.
  const ScheduleEntry* find(std::string_view name) const {
    for (const auto& e : entries)
      if (e.name == name) return &e;
    return nullptr;
  }
  bool contains(std::string_view name) const { return find(name) != nullptr; }
};

/// "a, b, c": every valid term name, for error messages.
inline std::string valid_term_names() {
  std::string out;
  for (const auto n : term_names) {
    if (!out.empty()) out += ", ";
    out += n;
  }
  return out;
}

/// Throws `wmloco::Error` listing the valid names when `name` is not a term.
inline void require_term_name(std::string_view name) {
  WMLOCO_REQUIRE(term_index(name) >= 0, "unknown reward term '", name,
                 "'; valid terms: ", valid_term_names());
}

/// Sets the weight of `name` (adding the term when absent, in table order).
inline void set_weight(Schedule& schedule, std::string_view name, double weight) {
  require_term_name(name);
  WMLOCO_REQUIRE(std::isfinite(weight), "reward term '", name, "': weight must be finite, got ",
                 weight);
  for (auto& e : schedule.entries)
    if (e.name == name) {
      e.weight = weight;
      return;
    }
  const int idx = term_index(name);
  auto at = schedule.entries.begin();
  while (at != schedule.entries.end() && term_index(at->name) < idx) ++at;
  schedule.entries.insert(at, ScheduleEntry{std::string(name), weight});
}

/// Removes `name` from the schedule (a "—" row); removing an absent term is allowed.
inline void remove_term(Schedule& schedule, std::string_view name) {
  require_term_name(name);
  std::erase_if(schedule.entries, [&](const ScheduleEntry& e) { return e.name == name; });
}

/// The gap+stairs schedule of WM-LOCO Table reward-terms ("Stairs" column).
inline Schedule stairs_schedule() {
  return {"stairs",
          {{"tracking_lin_vel", 3.0},
           {"tracking_ang_vel", 3.0},
           {"heading_error", -1.0},
           {"no_progress", -2.0},
           {"alive", 0.5},
           {"stand_still_legacy", 0.0},
           {"stand_still_pose_exp", 1.5},
           {"stand_still_pose_l2", -1.0},
           {"feet_contact_without_command", 0.4},
           {"action_rate_standing_exp", 0.0},
           {"action_rate_walking_l2", -0.005},
           {"stair_boundary", -0.05},
           {"riser_penetration", -0.5},
           {"stair_tread_sequence", 0.5},
           {"feet_air_time", 0.5},
           {"foot_slide", -0.4},
           {"foot_flat_orientation", -0.4},
           {"foot_on_plane", -0.1},
           {"feet_close_xy", 0.4},
           {"hip_deviation", -0.5},
           {"ang_vel_xy_l2", -0.05},
           {"flat_orientation_l2", -3.0},
           {"pelvis_orientation_l2", -3.0},
           {"joint_torque_l2", -1.5e-7},
           {"joint_acc_l2", -1.25e-7},
           {"joint_vel_l2", -1e-4},
           {"mechanical_energy", -5e-5},
           {"upper_body_freeze", -0.004},
           {"joint_pos_limits", -1.0},
           {"joint_vel_limits", -1.0},
           {"torque_limits", -0.01},
           {"undesired_contacts", -1.0}}};
}

/// The stepping-stone schedule of WM-LOCO Table reward-terms ("Stones" column).
inline Schedule stones_schedule() {
  return {"stones",
          {{"tracking_lin_vel", 3.0},
           {"tracking_ang_vel", 3.0},
           {"heading_error", -1.0},
           {"no_progress", -2.0},
           {"alive", 0.5},
           {"stand_still_legacy", -0.7},
           {"action_rate_standing_exp", -0.15},
           {"action_rate_walking_l2", -0.005},
           {"stair_boundary", -0.05},
           {"stone_top_contact", 4.0},
           {"pillar_contact", -3.0},
           {"gait_force_phase", 0.5},
           {"gait_speed_phase", 0.5},
           {"gait_support_force_phase", 0.3},
           {"feet_air_time", 0.5},
           {"foot_slide", -0.4},
           {"foot_flat_orientation", -0.4},
           {"foot_on_plane", -0.1},
           {"feet_close_xy", 0.0},
           {"stance_width", -1.0},
           {"feet_too_near", -2.0},
           {"hip_deviation", -0.5},
           {"ang_vel_xy_l2", -0.05},
           {"flat_orientation_l2", -3.0},
           {"pelvis_orientation_l2", -3.0},
           {"lin_vel_z_l2", -2.0},
           {"joint_torque_l2", -1.5e-7},
           {"joint_acc_l2", -1.25e-7},
           {"joint_vel_l2", -1e-4},
           {"mechanical_energy", -5e-5},
           {"upper_body_freeze", -0.004},
           {"joint_pos_limits", -1.0},
           {"joint_vel_limits", -1.0},
           {"torque_limits", -0.01},
           {"undesired_contacts", -1.0},
           {"body_force_soft_cap", -3e-3},
           {"termination", -10.0}}};
}

/// Flat-ground walking: unitree_rl_gym's G1 `rewards.scales` (legged_gym/envs/g1/g1_config.py),
/// term for term: tracking_lin_vel, tracking_ang_vel, lin_vel_z, ang_vel_xy, orientation,
/// base_height, dof_acc, dof_vel, action_rate, dof_pos_limits, alive, hip_pos, contact_no_vel,
/// feet_swing_height, contact. Its zero-weight rows (feet_air_time, collision) are absent.
inline Schedule flat_schedule() {
  return {"flat",
          {{"tracking_lin_vel", 1.0},
           {"tracking_ang_vel", 0.5},
           {"alive", 0.15},
           {"action_rate_walking_l2", -0.01},
           {"hip_deviation", -1.0},
           {"ang_vel_xy_l2", -0.05},
           {"flat_orientation_l2", -1.0},
           {"lin_vel_z_l2", -2.0},
           {"joint_acc_l2", -2.5e-7},
           {"joint_vel_l2", -1e-3},
           {"joint_pos_limits", -5.0},
           {"base_height_l2", -10.0},
           {"gait_contact", 0.18},
           {"feet_swing_height", -20.0},
           {"contact_no_vel", -0.2}}};
}

/// The built-in schedule called `label` ("stairs", "stones" or "flat").
inline Schedule builtin_schedule(std::string_view label) {
  if (label == "stairs") return stairs_schedule();
  if (label == "stones") return stones_schedule();
  if (label == "flat") return flat_schedule();
  WMLOCO_REQUIRE(false, "unknown reward schedule '", label, "'; valid: stairs, stones, flat");
  return {};
}

namespace detail {

inline std::string_view trim(std::string_view s) {
  const auto b = s.find_first_not_of(" \t\r\n");
  if (b == std::string_view::npos) return {};
  const auto e = s.find_last_not_of(" \t\r\n");
  return s.substr(b, e - b + 1);
}

/// Applies `value` ("none" removes; otherwise a number) to term `name`.
inline void apply_value(Schedule& schedule, std::string_view name, std::string_view value) {
  require_term_name(name);
  if (value == "none") {
    remove_term(schedule, name);
    return;
  }
  const std::string text(value);
  char* end = nullptr;
  const double w = std::strtod(text.c_str(), &end);
  WMLOCO_REQUIRE(!text.empty() && end == text.c_str() + text.size(), "reward term '", name,
                 "': weight must be a number or 'none', got '", value, "'");
  set_weight(schedule, name, w);
}

}  // namespace detail

/// Applies one override `rewards.<term>=<weight>` or `rewards.<term>=none` (spaces allowed
/// around `=`). A number sets the weight (adding an absent term), `none` removes the term.
/// Throws `wmloco::Error` on a malformed string, an unknown term (listing the valid names) or a
/// non-finite weight (naming the term).
inline void apply_override(Schedule& schedule, std::string_view assignment) {
  const auto eq = assignment.find('=');
  WMLOCO_REQUIRE(eq != std::string_view::npos, "reward override must read rewards.<term>=<weight"
                 "|none>, got '", assignment, "'");
  const std::string_view key = detail::trim(assignment.substr(0, eq));
  constexpr std::string_view prefix = "rewards.";
  WMLOCO_REQUIRE(key.substr(0, prefix.size()) == prefix, "reward override key must start with "
                 "'rewards.', got '", key, "'");
  detail::apply_value(schedule, key.substr(prefix.size()), detail::trim(assignment.substr(eq + 1)));
}

/// Applies a config text of `key = value` lines: blank lines and `#` comments are skipped, keys
/// starting with `rewards.` are overrides as in `apply_override`, other keys belong to other
/// modules and are ignored. A line without `=` is an error naming its line number.
inline void apply_config_text(Schedule& schedule, std::string_view text) {
  std::istringstream lines{std::string(text)};
  std::string line;
  int number = 0;
  while (std::getline(lines, line)) {
    ++number;
    std::string_view s = line;
    s = detail::trim(s.substr(0, s.find('#')));
    if (s.empty()) continue;
    WMLOCO_REQUIRE(s.find('=') != std::string_view::npos, "reward config line ", number,
                   ": expected key = value, got '", s, "'");
    if (detail::trim(s.substr(0, s.find('='))).substr(0, 8) != "rewards.") continue;
    apply_override(schedule, s);
  }
}

/// Applies a JSON config: the object member "rewards" maps term names to a number (the weight)
/// or to null / "none" (remove), e.g. `{"rewards": {"tracking_lin_vel": 2.5, "alive": null}}`.
/// Other members are ignored. A document without "rewards" changes nothing.
inline void apply_config_json(Schedule& schedule, const core::Json& doc) {
  const core::Json* rewards = doc.find("rewards");
  if (rewards == nullptr) return;
  for (const auto& [name, value] : rewards->as_object("rewards")) {
    require_term_name(name);
    if (value.is_null() || (value.is_string() && value.as_string() == "none")) {
      remove_term(schedule, name);
    } else {
      set_weight(schedule, name, value.as_number("rewards." + name));
    }
  }
}

/// Applies a config file: JSON when the name ends in ".json", else `key = value` lines.
inline void apply_config_file(Schedule& schedule, const std::string& path) {
  std::ifstream file(path);
  WMLOCO_REQUIRE(file.good(), "cannot open reward config file '", path, "'");
  std::stringstream buffer;
  buffer << file.rdbuf();
  const bool json = path.size() >= 5 && path.compare(path.size() - 5, 5, ".json") == 0;
  if (json) {
    apply_config_json(schedule, core::Json::parse(buffer.str()));
  } else {
    apply_config_text(schedule, buffer.str());
  }
}

}  // namespace wmloco::rewards
