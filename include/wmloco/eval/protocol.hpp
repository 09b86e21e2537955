#pragma once
/// \file The paper's evaluation protocol as data (Section 3): methods, terrain classes, tiers,
/// episode outcomes, the protocol config and the per-episode record. The rules that turn one
/// episode's measurements into an outcome live in `eval/episode.hpp`; `docs/evaluation.md`
/// states them in prose.

#include <array>
#include <cstdint>
#include <limits>

#include <wmloco/agent/method.hpp>
#include <wmloco/core/check.hpp>
#include <wmloco/core/eigen.hpp>
#include <wmloco/env/interface.hpp>
#include <wmloco/terrain/levels.hpp>

namespace wmloco::eval {

// One vocabulary: the methods are the agent's enum (`agent/method.hpp`, the one agent header
// eval may include: it includes nothing) and the terrain classes and tiers are the terrain
// generator's (`terrain/levels.hpp`); eval names them here and adds only what its tables need:
// the evaluated subsets in the paper's order and the paper's display labels.
using agent::Method;
using terrain::TerrainClass;
using terrain::Tier;

/// The paper's tables' methods, terrain classes (one evaluated at a time) and difficulty tiers
/// (fixed rows of the 10-level generator grid, `terrain::tier_row`), in the tables' order.
inline constexpr std::array<Method, 2> all_methods{Method::ppo, Method::wmloco};
inline constexpr std::array<TerrainClass, 3> all_terrains{TerrainClass::stairs,
                                                          TerrainClass::gap, TerrainClass::stones};
inline constexpr std::array<Tier, 3> all_tiers{Tier::easy, Tier::medium, Tier::hard};

/// The paper's labels, as the report tables print them.
inline const char* label_of(Method m) { return m == Method::ppo ? "PPO" : "WM-LOCO"; }

inline const char* label_of(TerrainClass t) {
  switch (t) {
    case TerrainClass::flat: return "flat";
    case TerrainClass::stairs: return "stairs";
    case TerrainClass::gap: return "gap";
    case TerrainClass::stones: return "stepping stones";
  }
  return "unknown";
}

inline const char* label_of(Tier t) {
  switch (t) {
    case Tier::easy: return "Easy";
    case Tier::medium: return "Medium";
    case Tier::hard: return "Hard";
    case Tier::real: return "Real";
  }
  return "unknown";
}

/// How one evaluated episode ended. Only `success` counts toward the success rate; `slow` and
/// `blow_up` are failures outside the paper's three classes, reported so nothing is hidden.
enum class Outcome : std::uint8_t {
  success = 0,       ///< the CoM crossed the goal line within the time limit
  fall,              ///< the env terminated the episode as a fall
  stuck,             ///< no progress: the env's stuck termination, or a time-out without progress
  illegal_foothold,  ///< an illegal foot point preceded the end (or the env ended on one)
  slow,              ///< timed out still making progress, without an illegal foothold
  blow_up,           ///< the simulator flagged the state as unusable
};
inline constexpr int outcome_count = 6;
inline constexpr std::array<Outcome, outcome_count> all_outcomes{
    Outcome::success, Outcome::fall,    Outcome::stuck,
    Outcome::illegal_foothold, Outcome::slow, Outcome::blow_up};

inline const char* name_of(Outcome o) {
  switch (o) {
    case Outcome::success: return "success";
    case Outcome::fall: return "fall";
    case Outcome::stuck: return "stuck";
    case Outcome::illegal_foothold: return "illegal_foothold";
    case Outcome::slow: return "slow";
    case Outcome::blow_up: return "blow_up";
  }
  return "unknown";
}

/// The protocol of one (method, terrain, tier) setting. The env itself (terrain row, held-out
/// seeds, no pushes, no domain randomisation, episode length ≥ `time_limit_s`) is configured by
/// the caller; this config says how many episodes to keep and how to classify them.
struct ProtocolConfig {
  int episodes = 50;          ///< episodes kept (the paper: at least 50)
  bool smoke = false;         ///< allow `episodes < 50` (smoke runs and tests only)
  double time_limit_s = 45;   ///< success iff the CoM crosses the goal line by then [s]
  double time_tolerance_s = 1e-3;  ///< slack on the limit for float episode clocks [s]
  bool detect_illegal_foothold = true;  ///< classify from `illegal_foot_points` measurements
  double illegal_min_points = 1;  ///< foot points in forbidden zones that make a step illegal
  bool illegal_needs_contact = false;  ///< count a foot's points only while it is in contact
                                       ///< (a riser scuffed in swing is then not a foothold)
  double stuck_window_s = 5;      ///< a time-out is `stuck` if no progress in this last window
  double stuck_progress_m = 0.25; ///< progress toward the goal line that resets the window [m]
  long max_steps = 0;  ///< safety bound on env steps (0 = derived from the episodes and limit)
  /// the flat protocol: no goal line; an episode that reaches the time limit without falling
  /// is a success, whatever distance it covered
  bool success_on_survival = false;
};

/// The flat-ground protocol (with `env::flat_evaluation_config`): 50 episodes of 20 s, success
/// = no fall until the limit, no foothold rules.
inline ProtocolConfig flat_protocol() {
  ProtocolConfig p;
  p.time_limit_s = 20;
  p.success_on_survival = true;
  p.detect_illegal_foothold = false;
  return p;
}

/// Throws `wmloco::Error` naming the first field out of range.
inline void validate(const ProtocolConfig& c) {
  WMLOCO_REQUIRE(c.episodes >= 1, "eval: episodes must be >= 1, got ", c.episodes);
  WMLOCO_REQUIRE(c.smoke || c.episodes >= 50,
                 "eval: the protocol needs episodes >= 50 per (method, terrain, tier), got ",
                 c.episodes, " (set smoke = true for a smoke run)");
  WMLOCO_REQUIRE(c.time_limit_s > 0, "eval: time_limit_s must be > 0, got ", c.time_limit_s);
  WMLOCO_REQUIRE(c.time_tolerance_s >= 0, "eval: time_tolerance_s must be >= 0, got ",
                 c.time_tolerance_s);
  WMLOCO_REQUIRE(c.illegal_min_points > 0, "eval: illegal_min_points must be > 0, got ",
                 c.illegal_min_points);
  WMLOCO_REQUIRE(c.stuck_window_s > 0, "eval: stuck_window_s must be > 0, got ",
                 c.stuck_window_s);
  WMLOCO_REQUIRE(c.stuck_progress_m > 0, "eval: stuck_progress_m must be > 0, got ",
                 c.stuck_progress_m);
  WMLOCO_REQUIRE(c.max_steps >= 0, "eval: max_steps must be >= 0, got ", c.max_steps);
}

/// Stair gait metrics of one episode (Appendix E), over the segment from the first step to
/// the step the episode was decided (the goal crossing for a success). NaN when undefined
/// (no stride, no distance, no robot mass).
struct GaitEpisode {
  static constexpr double nan = std::numeric_limits<double>::quiet_NaN();
  double distance_m = 0;            ///< xy displacement of the base over the segment [m]
  double duration_s = 0;            ///< steps in the segment × control dt [s]
  int touchdowns = 0;               ///< foot-contact rising edges, both feet
  int strides = 0;                  ///< consecutive same-foot touchdown pairs
  double stride_length_m = nan;     ///< mean xy distance of a stride [m]
  double steps_per_m = nan;         ///< touchdowns / distance [1/m]
  double normalised_energy = nan;   ///< Σ P·dt / (m·g·distance) [-]
  double pelvis_acceleration = nan; ///< mean of ‖a_pelvis‖ over the steps [m/s²]
  double action_rate = nan;         ///< mean of ‖a_t − a_{t−1}‖ over the steps [-]
  double torque_ratio = nan;        ///< mean of mean_j |τ_j| / τ_max,j over the steps [-]
};

/// One evaluated episode.
struct EpisodeRecord {
  static constexpr double nan = std::numeric_limits<double>::quiet_NaN();
  Index env = 0;      ///< the env (column) that ran it
  Index ordinal = 0;  ///< its index among that env's episodes (0 = the first after reset_all)
  Outcome outcome = Outcome::success;
  env::Termination end_reason = env::Termination::none;  ///< the env's reason, or time_out
                                                         ///< when the protocol's limit cut it
  double end_time_s = nan;             ///< episode time when the outcome was decided [s]
  double crossing_time_s = nan;        ///< first goal crossing within the limit [s] (success)
  double first_illegal_time_s = nan;   ///< first illegal-foothold step [s]
  int illegal_steps = 0;               ///< steps with an illegal foothold before the decision
  int illegal_steps_by_foot[2] = {0, 0};  ///< of those, the steps where the left / right foot
                                          ///< had an illegal point (both may in one step)
  double progress_m = nan;             ///< max goal_distance − first goal_distance [m]
  double velocity_error_m_s = nan;     ///< mean over the steps of ‖c_xy − v_xy‖ [m/s]
  GaitEpisode gait;
};

}  // namespace wmloco::eval
