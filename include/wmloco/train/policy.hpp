#pragma once
/// \file A trained agent as an `env::Policy`: the inference-only path (no tape, preallocated
/// workspace, deterministic: the mean action and the posterior mean of the world model, or with
/// `agent.sample_latent_when_acting` a posterior draw as in collection). It is what evaluation
/// runs and what a deployment copies onto the robot.

#include <vector>

#include <wmloco/agent.hpp>
#include <wmloco/core/rng.hpp>
#include <wmloco/env/interface.hpp>

namespace wmloco::train {

template <Scalar S>
class AgentPolicy {
 public:
  /// \param envs the batch the policy acts for (1 on a robot)
  /// \param seed the posterior draws' stream (with `sample_latent_when_acting` only)
  AgentPolicy(const agent::Model<S>& model, Index envs, std::uint64_t seed = 0)
      : model_(model),
        state_(agent::make_actor_state(model, envs)),
        ws_(agent::make_act_workspace(model, envs)),
        value_(0, 0),
        rng_(seed) {}

  /// actions [action × N] = μ(obs): the deterministic policy.
  void act(const env::Observations<S>& obs, MatX<S>& actions) {
    auto m = [](const MatX<S>& x) { return ConstMatMap<S>(x.data(), x.rows(), x.cols()); };
    const agent::ObservationView<S> view{m(obs.proprio), m(obs.depth), m(obs.command),
                                         m(obs.privileged)};
    actions.resize(model_.cfg.inputs.action, obs.proprio.cols());
    const bool sample = model_.cfg.acts_on_latent_draws();
    if (sample) {
      noise_.resize(model_.cfg.world_model.noise_size(), obs.proprio.cols());
      rssm::draw_noise(model_.cfg.world_model, noise_, rng_);
    }
    agent::policy_step(model_, state_, view, noise_, !sample, actions, value_, ws_);
    state_.prev_action = actions;
  }
  /// Forgets the listed envs' memory (their episodes restarted).
  void reset(const std::vector<Index>& envs) { agent::reset(model_, state_, envs); }
  /// The recurrent state after the latest `act` (h, z, the previous action).
  const agent::ActorState<S>& state() const { return state_; }
  /// The posterior draws' noise of the latest `act` (with `sample_latent_when_acting` only).
  const MatX<S>& latent_noise() const { return noise_; }

 private:
  const agent::Model<S>& model_;
  agent::ActorState<S> state_;
  agent::ActWorkspace<S> ws_;
  MatX<S> noise_, value_;
  core::Rng rng_;
};

}  // namespace wmloco::train
