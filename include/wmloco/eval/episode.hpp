#pragma once
/// \file Classification of one episode from its per-step measurements, and its stair gait
/// metrics. `EpisodeTracker` sees the steps of one env's current episode in order and decides
/// the outcome at the first step where it is known (see `docs/evaluation.md`, "Rules").

#include <algorithm>
#include <cmath>
#include <limits>

#include <wmloco/core/check.hpp>
#include <wmloco/env/interface.hpp>
#include <wmloco/eval/protocol.hpp>

namespace wmloco::eval {

/// Standard gravity for the energy normalisation [m/s²].
inline constexpr double gravity = 9.81;

/// One env's measurements of one step, read from `env::StepInfo` column j.
struct StepSample {
  double base_x = 0, base_y = 0;   ///< base position in the world [m]
  double goal_distance = 0;        ///< signed distance of the CoM past the goal line [m]
  double episode_time = 0;         ///< time since the episode's start, after this step [s]
  double contact[2] = {0, 0};      ///< foot contact (left, right), 0/1
  double foot_x[2] = {0, 0};       ///< foot world x (left, right) [m]
  double foot_y[2] = {0, 0};       ///< foot world y (left, right) [m]
  double mechanical_power = 0;     ///< Σ_j |τ_j·q̇_j| [W]
  double pelvis_acceleration = 0;  ///< [m/s²]
  double action_rate = 0;          ///< ‖a_t − a_{t−1}‖
  double torque_ratio = 0;         ///< mean_j |τ_j| / τ_max,j
  double velocity_error = std::numeric_limits<double>::quiet_NaN();  ///< ‖c_xy − v_xy‖ [m/s]
  double illegal_foot_points[2] = {0, 0};  ///< per foot (left, right): points in risers, gaps
                                          ///< or off stone tops
  bool ended = false;              ///< terminated or truncated at this step
  env::Termination reason = env::Termination::none;  ///< the env's reason when ended
};

/// Copies column j of a step's measurements into a sample.
template <Scalar S>
StepSample sample_of(const env::StepInfo<S>& info, Index j) {
  StepSample s;
  s.base_x = double(info.base_position(0, j));
  s.base_y = double(info.base_position(1, j));
  s.goal_distance = double(info.goal_distance(0, j));
  s.episode_time = double(info.episode_time(0, j));
  for (int f = 0; f < 2; ++f) {
    s.contact[f] = double(info.foot_contact(f, j));
    s.foot_x[f] = double(info.foot_position(3 * f, j));
    s.foot_y[f] = double(info.foot_position(3 * f + 1, j));
  }
  s.mechanical_power = double(info.mechanical_power(0, j));
  s.pelvis_acceleration = double(info.pelvis_acceleration(0, j));
  s.action_rate = double(info.action_rate(0, j));
  s.torque_ratio = double(info.torque_ratio(0, j));
  if (info.velocity_error.size() > j) s.velocity_error = double(info.velocity_error(0, j));
  for (int f = 0; f < 2; ++f) s.illegal_foot_points[f] = double(info.illegal_foot_points(f, j));
  const auto u = static_cast<std::size_t>(j);
  s.ended = info.terminated[u] != 0 || info.truncated[u] != 0;
  s.reason = info.reason[u];
  return s;
}

/// Follows one env's episode step by step and decides its outcome.
///
/// Rules, applied at each step until the outcome is decided (later steps are ignored):
/// 1. Steps after `time_limit_s + time_tolerance_s` never count: the first such step decides a
///    time-out (rule 4) as of the limit.
/// 2. Success overrides everything: the first step with `goal_distance >= 0` (or the env's
///    `goal_reached`) within the limit is a success, whatever happened before it.
/// 3. Illegal foothold comes first among failures: a step whose two feet together have
///    `illegal_foot_points >= illegal_min_points` (with `illegal_needs_contact`, only feet in
///    contact count) (when `detect_illegal_foothold`) marks the episode; if it later fails
///    in any way (fall, stuck, time-out) it is an `illegal_foothold` failure, because a foot in
///    a riser, off a stone or in the gap is what causes the fall that follows.
/// 4. Otherwise the env's reason decides: fall → fall, stuck → stuck, illegal_foothold →
///    illegal_foothold, blow_up → blow_up; a time-out (or the protocol's own limit) is `stuck`
///    when the goal distance has not grown by `stuck_progress_m` in the last `stuck_window_s`
///    seconds, else `slow`.
class EpisodeTracker {
 public:
  /// Starts a new episode.
  void begin() { *this = EpisodeTracker{}; }

  bool decided() const { return decided_; }
  /// True when the env ended the episode by its own time limit before the protocol's.
  bool truncated_early() const { return truncated_early_; }
  const EpisodeRecord& record() const { return rec_; }

  /// Feeds one step. \param dt control period [s] \param mass robot mass [kg] (0: energy NaN).
  /// \return true when this step decided the outcome.
  bool observe(const ProtocolConfig& cfg, double dt, double mass, const StepSample& s) {
    if (decided_) return false;
    const double limit = cfg.time_limit_s + cfg.time_tolerance_s;
    if (s.episode_time > limit) {
      decide(classify_time_out(cfg, cfg.time_limit_s), env::Termination::time_out,
             cfg.time_limit_s, dt, mass);
      return true;
    }
    accumulate(s, dt);
    if (steps_ == 1) {
      first_goal_distance_ = s.goal_distance;
      milestone_ = s.goal_distance;
    }
    max_goal_distance_ = std::max(max_goal_distance_, s.goal_distance);
    if (s.goal_distance >= milestone_ + cfg.stuck_progress_m) {
      milestone_ = s.goal_distance;
      milestone_time_ = s.episode_time;
    }
    const bool crossed = !cfg.success_on_survival &&
                         (s.goal_distance >= 0 ||
                          (s.ended && s.reason == env::Termination::goal_reached));
    if (crossed) {
      rec_.crossing_time_s = s.episode_time;
      decide(Outcome::success, s.ended ? s.reason : env::Termination::none, s.episode_time, dt,
             mass);
      return true;
    }
    double illegal[2];
    for (int f = 0; f < 2; ++f)
      illegal[f] = cfg.illegal_needs_contact && !(s.contact[f] > 0) ? 0 : s.illegal_foot_points[f];
    if (cfg.detect_illegal_foothold && illegal[0] + illegal[1] >= cfg.illegal_min_points) {
      if (rec_.illegal_steps == 0) rec_.first_illegal_time_s = s.episode_time;
      ++rec_.illegal_steps;
      for (int f = 0; f < 2; ++f) rec_.illegal_steps_by_foot[f] += illegal[f] > 0;
    }
    if (!s.ended) return false;
    const bool illegal_before = rec_.illegal_steps > 0;
    Outcome o = Outcome::slow;
    switch (s.reason) {
      case env::Termination::fall:
        o = illegal_before ? Outcome::illegal_foothold : Outcome::fall;
        break;
      case env::Termination::stuck:
        o = illegal_before ? Outcome::illegal_foothold : Outcome::stuck;
        break;
      case env::Termination::illegal_foothold: o = Outcome::illegal_foothold; break;
      case env::Termination::blow_up: o = Outcome::blow_up; break;
      default:
        // the env's own limit (or an unlabelled end): shorter than the protocol's is an error
        // the runner reports; at the limit it is a time-out
        if (s.episode_time < cfg.time_limit_s - cfg.time_tolerance_s) truncated_early_ = true;
        o = classify_time_out(cfg, s.episode_time);
        break;
    }
    decide(o, s.reason, s.episode_time, dt, mass);
    return true;
  }

 private:
  Outcome classify_time_out(const ProtocolConfig& cfg, double t_end) const {
    if (cfg.success_on_survival) return Outcome::success;
    if (rec_.illegal_steps > 0) return Outcome::illegal_foothold;
    return t_end - milestone_time_ >= cfg.stuck_window_s ? Outcome::stuck : Outcome::slow;
  }

  // gait sums over the decided segment: touchdowns are contact rising edges; the first sample
  // only sets the previous contact state
  void accumulate(const StepSample& s, double dt) {
    ++steps_;
    if (steps_ == 1) {
      start_x_ = s.base_x;
      start_y_ = s.base_y;
    } else {
      for (int f = 0; f < 2; ++f) {
        if (s.contact[f] >= 0.5 && prev_contact_[f] < 0.5) {
          ++rec_.gait.touchdowns;
          if (has_touchdown_[f]) {
            stride_sum_ += std::hypot(s.foot_x[f] - td_x_[f], s.foot_y[f] - td_y_[f]);
            ++rec_.gait.strides;
          }
          has_touchdown_[f] = true;
          td_x_[f] = s.foot_x[f];
          td_y_[f] = s.foot_y[f];
        }
      }
    }
    for (int f = 0; f < 2; ++f) prev_contact_[f] = s.contact[f];
    end_x_ = s.base_x;
    end_y_ = s.base_y;
    energy_ += s.mechanical_power * dt;
    pelvis_sum_ += s.pelvis_acceleration;
    action_rate_sum_ += s.action_rate;
    torque_ratio_sum_ += s.torque_ratio;
    velocity_error_sum_ += s.velocity_error;
  }

  void decide(Outcome o, env::Termination reason, double t, double dt, double mass) {
    decided_ = true;
    rec_.outcome = o;
    rec_.end_reason = reason;
    rec_.end_time_s = t;
    if (steps_ > 0) rec_.progress_m = max_goal_distance_ - first_goal_distance_;
    GaitEpisode& g = rec_.gait;
    g.distance_m = std::hypot(end_x_ - start_x_, end_y_ - start_y_);
    g.duration_s = double(steps_) * dt;
    if (g.strides > 0) g.stride_length_m = stride_sum_ / g.strides;
    constexpr double min_distance = 1e-6;
    if (g.distance_m > min_distance) {
      g.steps_per_m = g.touchdowns / g.distance_m;
      if (mass > 0) g.normalised_energy = energy_ / (mass * gravity * g.distance_m);
    }
    if (steps_ > 0) {
      g.pelvis_acceleration = pelvis_sum_ / double(steps_);
      g.action_rate = action_rate_sum_ / double(steps_);
      g.torque_ratio = torque_ratio_sum_ / double(steps_);
      rec_.velocity_error_m_s = velocity_error_sum_ / double(steps_);
    }
  }

  EpisodeRecord rec_;
  bool decided_ = false, truncated_early_ = false;
  long steps_ = 0;
  double first_goal_distance_ = 0;
  double max_goal_distance_ = -std::numeric_limits<double>::infinity();
  double milestone_ = 0, milestone_time_ = 0;
  double start_x_ = 0, start_y_ = 0, end_x_ = 0, end_y_ = 0;
  double prev_contact_[2] = {0, 0};
  bool has_touchdown_[2] = {false, false};
  double td_x_[2] = {0, 0}, td_y_[2] = {0, 0};
  double stride_sum_ = 0, energy_ = 0, pelvis_sum_ = 0, action_rate_sum_ = 0;
  double torque_ratio_sum_ = 0, velocity_error_sum_ = 0;
};

}  // namespace wmloco::eval
