#pragma once
/// \file Gymnasium's Pendulum-v1 (classic control) as a `gym::Task`: a unit rod swung up by a
/// torque of at most 2 N·m, θ = 0 upright.
///
///   θ̇' = clip(θ̇ + (3g / 2l · sin θ + 3 / (m l²) · u) · dt, ±8),   θ' = θ + θ̇' · dt
///   r = −(norm(θ)² + 0.1 θ̇² + 0.001 u²)   (of the state before the step)
///   observation (cos θ, sin θ, θ̇); reset θ ~ U(±π), θ̇ ~ U(±1); 200 steps, never terminated
///
/// with g = 10, m = l = 1, dt = 0.05 and norm(θ) the angle wrapped to [−π, π).

#include <algorithm>
#include <cmath>
#include <numbers>
#include <span>

#include "task.hpp"

namespace wmloco::gym {

class Pendulum {
 public:
  static constexpr double max_speed = 8, max_torque = 2, dt = 0.05, g = 10, m = 1, l = 1;

  TaskSpec spec() const {
    TaskSpec s;
    s.name = "Pendulum-v1";
    s.observation = 3;
    s.action = 1;
    s.action_low = VecX<double>::Constant(1, -max_torque);
    s.action_high = VecX<double>::Constant(1, max_torque);
    s.max_episode_steps = 200;
    s.dt = dt;
    return s;
  }

  void reset(core::Rng& rng, std::span<double> observation) {
    theta_ = rng.uniform(-std::numbers::pi, std::numbers::pi);
    theta_dot_ = rng.uniform(-1.0, 1.0);
    observe(observation);
  }

  TaskStep step(std::span<const double> action, std::span<double> observation) {
    const double u = std::clamp(action[0], -max_torque, max_torque);
    const double angle = wrap(theta_);
    const double cost = angle * angle + 0.1 * theta_dot_ * theta_dot_ + 0.001 * u * u;
    theta_dot_ += (3 * g / (2 * l) * std::sin(theta_) + 3.0 / (m * l * l) * u) * dt;
    theta_dot_ = std::clamp(theta_dot_, -max_speed, max_speed);
    theta_ += theta_dot_ * dt;
    observe(observation);
    return {-cost, false};
  }

  /// The angle wrapped to [−π, π), as Gymnasium's angle_normalize ((x + π) mod 2π − π).
  static double wrap(double x) {
    const double two_pi = 2 * std::numbers::pi;
    double r = std::fmod(x + std::numbers::pi, two_pi);
    if (r < 0) r += two_pi;
    return r - std::numbers::pi;
  }

  double theta() const { return theta_; }
  double theta_dot() const { return theta_dot_; }
  void set_state(double theta, double theta_dot) {
    theta_ = theta;
    theta_dot_ = theta_dot;
  }

  template <class Archive>
  void state_fields(Archive& a) {
    a.field("theta", theta_);
    a.field("theta_dot", theta_dot_);
  }

 private:
  void observe(std::span<double> o) const {
    o[0] = std::cos(theta_);
    o[1] = std::sin(theta_);
    o[2] = theta_dot_;
  }

  double theta_ = 0, theta_dot_ = 0;
};

}  // namespace wmloco::gym
