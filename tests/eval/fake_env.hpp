#pragma once
// a scripted env::Env for the evaluator's tests: each env plays a list of constructed episodes
// (the last one repeats), each step's measurements written by the script

#include <algorithm>
#include <functional>
#include <stdexcept>
#include <utility>
#include <vector>

#include <wmloco/env/interface.hpp>
#include <wmloco/eval/episode.hpp>

namespace wmloco::test {

/// One constructed episode: `steps` steps, ended with `end` at the last (time_out = truncated),
/// step k's measurements set by `shape(k, sample)` after the defaults (episode time (k+1)·dt,
/// goal 10 m ahead).
struct Script {
  int steps = 1;
  env::Termination end = env::Termination::time_out;
  std::function<void(int, eval::StepSample&)> shape = [](int, eval::StepSample&) {};
};

template <Scalar S>
class FakeEnvT {
 public:
  using Scalar = S;
  static constexpr double dt = 0.02, mass = 35.0;

  explicit FakeEnvT(std::vector<std::vector<Script>> scripts) : scripts_(std::move(scripts)) {
    spec_.action = 2;
    spec_.proprio = 3;
    spec_.control_dt = dt;
    spec_.robot_mass = mass;
  }

  Index num_envs() const { return Index(scripts_.size()); }
  env::ObservationSpec spec() const { return spec_; }

  void reset_all(env::Observations<S>& obs) {
    obs = env::Observations<S>::zeros(spec_, num_envs());
    episode_.assign(scripts_.size(), 0);
    step_.assign(scripts_.size(), 0);
    ++resets;
  }

  void step(const MatX<S>& actions, env::Observations<S>& obs,
            env::StepInfo<S>& info) {
    const Index n = num_envs();
    if (actions.cols() != n) throw std::logic_error("FakeEnv: actions must have N columns");
    resize(info, n);
    for (Index j = 0; j < n; ++j) {
      const auto u = std::size_t(j);
      const auto& list = scripts_[u];
      const Script& sc = list[std::min(episode_[u], list.size() - 1)];
      eval::StepSample s;
      s.episode_time = double(step_[u] + 1) * dt;
      s.goal_distance = -10;
      sc.shape(step_[u], s);
      info.base_position.col(j) << s.base_x, s.base_y, 0.8;
      info.goal_distance(0, j) = s.goal_distance;
      info.episode_time(0, j) = s.episode_time;
      info.foot_contact.col(j) << s.contact[0], s.contact[1];
      info.foot_position.col(j) << s.foot_x[0], s.foot_y[0], 0, s.foot_x[1], s.foot_y[1], 0;
      info.mechanical_power(0, j) = s.mechanical_power;
      info.pelvis_acceleration(0, j) = s.pelvis_acceleration;
      info.action_rate(0, j) = s.action_rate;
      info.torque_ratio(0, j) = s.torque_ratio;
      info.velocity_error(0, j) = s.velocity_error;
      info.illegal_foot_points.col(j) << s.illegal_foot_points[0], s.illegal_foot_points[1];
      const bool ended = step_[u] + 1 == sc.steps;
      info.terminated[u] = ended && sc.end != env::Termination::time_out;
      info.truncated[u] = ended && sc.end == env::Termination::time_out;
      info.reason[u] = ended ? sc.end : env::Termination::none;
      if (ended) {
        ++episode_[u];
        step_[u] = 0;
      } else {
        ++step_[u];
      }
    }
    obs.command.setZero();
    ++steps;
  }

  long steps = 0;
  int resets = 0;

 private:
  static void resize(env::StepInfo<S>& info, Index n) {
    info.reward = RowVecX<S>::Zero(n);
    info.terminated.assign(std::size_t(n), 0);
    info.truncated.assign(std::size_t(n), 0);
    info.reason.assign(std::size_t(n), env::Termination::none);
    info.base_position = MatX<S>::Zero(3, n);
    info.goal_distance = RowVecX<S>::Zero(n);
    info.episode_time = RowVecX<S>::Zero(n);
    info.foot_contact = MatX<S>::Zero(2, n);
    info.foot_position = MatX<S>::Zero(6, n);
    info.mechanical_power = RowVecX<S>::Zero(n);
    info.pelvis_acceleration = RowVecX<S>::Zero(n);
    info.action_rate = RowVecX<S>::Zero(n);
    info.torque_ratio = RowVecX<S>::Zero(n);
    info.velocity_error = RowVecX<S>::Zero(n);
    info.illegal_foot_points = MatX<S>::Zero(2, n);
  }

  std::vector<std::vector<Script>> scripts_;
  env::ObservationSpec spec_;
  std::vector<std::size_t> episode_;
  std::vector<int> step_;
};

using FakeEnv = FakeEnvT<double>;

/// Zero actions; records every reset call.
template <Scalar S>
struct ZeroPolicyT {
  void act(const env::Observations<S>& obs, MatX<S>& actions) {
    actions.setZero(2, obs.command.cols());
    ++acts;
  }
  void reset(const std::vector<Index>& envs) { resets.push_back(envs); }
  long acts = 0;
  std::vector<std::vector<Index>> resets;
};

using ZeroPolicy = ZeroPolicyT<double>;

static_assert(env::Env<FakeEnv> && env::Env<FakeEnvT<float>>);
static_assert(env::Policy<ZeroPolicy, double> && env::Policy<ZeroPolicyT<float>, float>);

/// An episode moving toward the goal at `speed` [m/s] from 10 m before it, ending at `steps`.
inline Script walk(int steps, env::Termination end, double speed) {
  return {steps, end, [speed](int, eval::StepSample& s) {
            s.base_x = speed * s.episode_time;
            s.goal_distance = s.base_x - 10;
          }};
}

}  // namespace wmloco::test
