#pragma once
/// \file Collection into a rollout: the rollout storage and the trainer's state (optimisers,
/// recurrent actor state, RNG), acting and recording step by step, then returns and advantages.
/// The update that consumes the rollout is `agent/update.hpp`.

#include <cmath>
#include <cstdint>
#include <vector>

#include <wmloco/agent/agent.hpp>
#include <wmloco/core/communicator.hpp>
#include <wmloco/ppo.hpp>

namespace wmloco::agent {

/// Observation groups of the rollout storage.
enum Group : std::size_t {
  g_proprio,
  g_proprio_frame,
  g_depth,
  g_command,
  g_privileged,
  g_prev_action,
  g_wm_noise,
  g_wm_reward,
  g_amp_transition,
  g_wm_start,  ///< rssm.interval > 1: the actor's wm_pending before the step (else 0 rows)
  g_count
};

/// T steps of N envs, and the world model's state before step 0 (truncated BPTT).
/// Per step t the storage holds the world model's action input (`g_prev_action`: a_{t−1}, or
/// the last rssm.interval actions) and its noise (`g_wm_noise`, zero off the world-model steps).
template <Scalar S>
struct Rollout {
  ppo::Storage<S> storage;
  MatX<S> initial_deter, initial_stoch;  ///< [deter × N], [stoch × N]
  Index phase = 0;  ///< the actor's step counter at step 0, modulo rssm.interval
};

template <Scalar S>
Rollout<S> make_rollout(const Model<S>& m, Index envs) {
  const auto& c = m.cfg;
  const auto& in = c.inputs;
  const Index noise = c.has_world_model() ? c.world_model.noise_size() : 0;
  std::vector<Index> dims(g_count);
  dims[g_proprio] = in.proprio;
  dims[g_proprio_frame] = in.proprio_frame;
  dims[g_depth] = in.depth.channels * in.depth.height * in.depth.width;
  dims[g_command] = in.command;
  dims[g_privileged] = in.privileged;
  const bool slower = c.has_world_model() && c.world_model.interval > 1;
  dims[g_prev_action] = c.has_world_model() ? c.world_model.action_input() : in.action;
  dims[g_wm_noise] = noise;
  dims[g_wm_reward] = 1;
  dims[g_amp_transition] = c.use_amp ? 2 * in.amp_state : 0;
  dims[g_wm_start] = slower ? 1 : 0;
  Rollout<S> r{ppo::Storage<S>(c.ppo.steps_per_env, envs, dims, in.action), {}, {}, 0};
  if (c.has_world_model()) {
    r.initial_deter.resize(c.world_model.deter, envs);
    r.initial_stoch.resize(c.world_model.stoch_size(), envs);
  }
  return r;
}

/// The optimisers' state and everything else a resumed run needs besides the model.
template <Scalar S>
struct Trainer {
  nn::AdamConfig adam;  ///< lr is the current (adapted) learning rate
  nn::AdamState<S> adam_state;
  nn::AdamConfig amp_adam;
  nn::AdamState<S> amp_adam_state;
  ActorState<S> actor;  ///< the envs' recurrent state across iterations
  MatX<S> start;        ///< [1 × N] 1 where the next step starts an episode
  MatX<S> last_reward;  ///< [1 × N] reward of the previous step (WM target)
  core::Rng rng;        ///< minibatch shuffles, action noise, WM noise, expert draws
  std::int64_t iteration = 0;
  autodiff::Tape<S> tape;
  ActWorkspace<S> act_ws;
  nn::MlpWorkspace<S> amp_ws;
  // per-step scratch of act/record, sized once for the N envs
  MatX<S> value;                       ///< [1 × N]
  RowVecX<S> log_prob, reward, style;  ///< [N]; `reward` is the step's total before scaling
  std::vector<Index> ended;            ///< envs whose episode ended this step
  // agent.normalize_rewards only (else empty)
  MatX<S> discounted_return;         ///< [1 × N] running discounted return of each env
  nn::Normalizer<S> return_stats{0};  ///< its running variance (the reward scale)
  // data parallelism: this process's envs of the run's and the collectives over its ranks. The
  // envs of every rank draw from `rng` at their global indices (`draw_shard`), so `rng` stays
  // the same on every rank and the minibatch shuffles it draws are shared.
  const core::Communicator* comm = &core::single_process();
  core::Shard shard;  ///< make_trainer: the one-process shard (all envs)
};

/// Draws this rank's columns of a [rows × all envs] block that one process would draw from
/// `rng` at once, column by column, with `per_column` 32-bit outputs per column: the other
/// ranks' columns are skipped, so env e's draws depend on its global index only.
template <class Draw>
void draw_shard(core::Rng& rng, const core::Shard& shard, std::uint64_t per_column, Draw&& draw) {
  rng.skip(per_column * static_cast<std::uint64_t>(shard.first));
  draw();
  rng.skip(per_column * static_cast<std::uint64_t>(shard.total - shard.first - shard.count));
}

/// The 32-bit outputs of one column of the world model's noise (rssm::draw_noise).
template <Scalar S>
std::uint64_t noise_outputs(const rssm::Config& c) {
  const std::uint64_t per_value = c.latent == rssm::Latent::gaussian ? 4 : (sizeof(S) <= 4 ? 1 : 2);
  return per_value * static_cast<std::uint64_t>(c.noise_size());
}

template <Scalar S>
Trainer<S> make_trainer(const Model<S>& m, Index envs) {
  Trainer<S> tr;
  tr.adam.lr = m.cfg.ppo.learning_rate;
  tr.adam.eps = m.cfg.adam_eps;
  tr.adam_state = nn::make_adam_state(m.arena);
  tr.amp_adam.lr = m.cfg.amp.learning_rate;
  if (m.cfg.use_amp) tr.amp_adam_state = nn::make_adam_state(m.amp_arena);
  tr.actor = make_actor_state(m, envs);
  tr.start = MatX<S>::Ones(1, envs);
  tr.last_reward = MatX<S>::Zero(1, envs);
  tr.rng = core::Rng(m.cfg.seed, 0x7EA1);
  tr.act_ws = make_act_workspace(m, envs);
  if (m.cfg.use_amp) tr.amp_ws = nn::make_workspace<S>(m.discriminator.net, envs);
  tr.value.resize(1, envs);
  tr.log_prob.resize(envs);
  tr.reward.resize(envs);
  tr.style.resize(envs);
  tr.ended.reserve(static_cast<std::size_t>(envs));
  tr.shard = {0, envs, envs};
  if (m.cfg.normalize_rewards) {
    tr.discounted_return = MatX<S>::Zero(1, envs);
    tr.return_stats = nn::Normalizer<S>(1);
  }
  return tr;
}

/// Acts for N envs at step t of the rollout: updates the proprio normaliser, draws the world
/// model's noise, runs the policy, samples actions and records everything step t needs.
/// \param actions [action × N] out: what to send to the env
template <Scalar S>
void act(Model<S>& m, Trainer<S>& tr, Rollout<S>& r, Index t, const ObservationView<S>& obs,
         MatArg<S> actions) {
  auto& st = r.storage;
  const auto& c = m.cfg;
  const Index n = st.envs;
  if (c.normalize_proprio) m.proprio_normalizer.update(obs.proprio, *tr.comm);
  if (t == 0 && c.has_world_model()) {
    // the state before step 0, with this step's resets applied as the unroll will apply them
    r.initial_deter = tr.actor.world_model.deter;
    r.initial_stoch = tr.actor.world_model.stoch;
    r.phase = static_cast<Index>(tr.actor.step % c.world_model.interval);
  }
  auto block = [&](Group g) { return st.observation_block(g, t); };
  if (c.normalize_proprio)
    m.proprio_normalizer.apply(obs.proprio, block(g_proprio));
  else
    block(g_proprio) = obs.proprio;
  block(g_depth) = obs.depth;
  block(g_command) = obs.command;
  if (c.inputs.privileged > 0) block(g_privileged) = obs.privileged;
  block(g_wm_reward) = tr.last_reward;
  st.episode_starts.row(t) = tr.start;
  if (tr.actor.wm_pending.size() > 0) block(g_wm_start) = tr.actor.wm_pending;
  // the noise is drawn on the world-model steps only (every step for interval 1)
  if (world_model_step(m, tr.actor))
    draw_shard(tr.rng, tr.shard, noise_outputs<S>(c.world_model),
               [&] { rssm::draw_noise(c.world_model, block(g_wm_noise), tr.rng); });
  else if (c.has_world_model())
    block(g_wm_noise).setZero();
  auto mean = st.block(st.action_mean, t, n);
  policy_step(m, tr.actor, obs, block(g_wm_noise), false, mean, tr.value, tr.act_ws);
  block(g_prev_action) = world_model_action(m, tr.actor);  // after the history took a_{t−1}
  st.values.row(t) = tr.value;
  auto a = st.action_block(t);
  draw_shard(tr.rng, tr.shard, 4 * static_cast<std::uint64_t>(c.inputs.action),
             [&] { nn::sample(m.arena, m.action_dist, mean, a, tr.rng); });
  const auto log_std = m.arena.value(m.action_dist.log_std);
  st.block(st.action_std, t, n) = log_std.array().exp().matrix().replicate(1, n);
  nn::log_prob(m.arena, m.action_dist, mean, a, tr.log_prob);
  st.log_probs.row(t) = tr.log_prob;
  actions = a;
  tr.actor.prev_action = a;
  tr.start.setZero();
}

/// Records the env's answer to step t: rewards (+ the AMP style reward), episode ends, and the
/// world model's targets; restarts the memory of envs whose episode ended.
/// \param proprio_frame [frame × N] the newest proprio frame of the observation at step t
///        (what the world model reconstructs at t), from the env before its resets
template <Scalar S>
void record(Model<S>& m, Trainer<S>& tr, Rollout<S>& r, Index t, ConstMatArg<S> proprio_frame,
            ConstMatArg<S> amp_transition, ConstMatArg<S> reward,
            const std::vector<std::uint8_t>& terminated,
            const std::vector<std::uint8_t>& truncated) {
  auto& st = r.storage;
  const Index n = st.envs;
  st.observation_block(g_proprio_frame, t) = proprio_frame;
  auto& total = tr.reward;
  total = reward;
  if (m.cfg.use_amp) {
    st.observation_block(g_amp_transition, t) = amp_transition;
    amp::style_reward(m.amp_arena, m.discriminator, amp_transition, tr.style, tr.amp_ws);
    total += tr.style;
  }
  WMLOCO_REQUIRE(total.allFinite(), "non-finite reward at rollout step ", t,
                 " (check the env's reward terms and the AMP state)");
  if (m.cfg.normalize_rewards) {
    // Gymnasium's NormalizeReward: r / σ(discounted return), the return restarting per episode
    const S gamma = static_cast<S>(m.cfg.ppo.gamma), clip = static_cast<S>(m.cfg.reward_clip);
    tr.discounted_return = tr.discounted_return * gamma + total;
    tr.return_stats.update(tr.discounted_return, *tr.comm);
    const S scale = S(1) / std::sqrt(tr.return_stats.var(0) + S(1e-8));
    st.rewards.row(t) = (total * scale).cwiseMax(-clip).cwiseMin(clip);
  } else {
    st.rewards.row(t) = total;
  }
  auto& ended = tr.ended;
  ended.clear();
  for (Index e = 0; e < n; ++e) {
    const bool done =
        terminated[static_cast<std::size_t>(e)] || truncated[static_cast<std::size_t>(e)];
    st.dones(t, e) = done;
    st.time_outs(t, e) =
        truncated[static_cast<std::size_t>(e)] && !terminated[static_cast<std::size_t>(e)];
    tr.last_reward(0, e) = done ? S(0) : total(e);
    if (done) ended.push_back(e);
    if (done && m.cfg.normalize_rewards) tr.discounted_return(0, e) = 0;
  }
  reset(m, tr.actor, ended);
  for (Index e : ended) tr.start(0, e) = 1;
}

/// Returns and advantages after the rollout, from the values of the next observations.
template <Scalar S>
void compute_returns(Model<S>& m, Trainer<S>& tr, Rollout<S>& r, const ObservationView<S>& next) {
  auto& st = r.storage;
  const Index n = st.envs;
  MatX<S> mean(m.cfg.inputs.action, n), last(1, n), noise;
  // V(s_T) from a copy of the recurrent state: the next rollout starts from the real one
  ActorState<S> peek = tr.actor;
  if (m.cfg.has_world_model()) {
    noise = MatX<S>::Zero(m.cfg.world_model.noise_size(), n);
    core::Rng value_rng = tr.rng.split(0x7A1E);
    draw_shard(value_rng, tr.shard, noise_outputs<S>(m.cfg.world_model),
               [&] { rssm::draw_noise(m.cfg.world_model, noise, value_rng); });
  }
  policy_step(m, peek, next, noise, false, mean, last, tr.act_ws);
  const S gamma = static_cast<S>(m.cfg.ppo.gamma), lam = static_cast<S>(m.cfg.ppo.lam);
  ppo::bootstrap_time_outs(gamma, st.rewards, st.values, st.time_outs);
  const auto& p = m.cfg.ppo;
  ppo::compute_gae(gamma, lam, false, st.rewards, st.dones, st.values, last, st.returns,
                   st.advantages);
  // over every rank's advantages (what compute_gae's own normalisation does in one process)
  if (p.normalize_advantages && !p.normalize_advantage_per_mini_batch)
    ppo::normalize(MatRef<S>(st.advantages), *tr.comm);  // (the Ref keeps compute_gae's sum order)
}

}  // namespace wmloco::agent
