#pragma once
/// \file The joint update over a collected rollout (`agent/collect.hpp`): L_PPO + L_WM as ONE
/// objective (the paper), one Adam step per minibatch with rsl_rl's KL-adaptive learning rate
/// and global-norm clip; the AMP discriminator trained beside it with its own optimiser.

#include <algorithm>
#include <cmath>
#include <span>
#include <sstream>
#include <vector>

#include <wmloco/agent/collect.hpp>
#include <wmloco/amp/expert.hpp>
#include <wmloco/ppo.hpp>

namespace wmloco::agent {

/// What one update did (means over its minibatches).
struct UpdateStats {
  double surrogate = 0, value = 0, entropy = 0, kl = 0, learning_rate = 0, grad_norm = 0;
  double wm_total = 0, wm_proprio = 0, wm_depth = 0, wm_reward = 0;
  double wm_kl = 0;  ///< KL(q‖p) per sample before the free-nats floor (rssm::LossTerms::kl_raw)
  double amp_total = 0, amp_expert = 0, amp_policy = 0, amp_gradient_penalty = 0;
  double action_std = 0;
};

namespace detail {

/// Copies the chosen columns of a [dim × T·N] field: [dim × T·N] → [dim × columns].
template <Scalar S>
void gather(const MatX<S>& from, const std::vector<Index>& columns, MatX<S>& to) {
  const Index rows = from.rows();
  to.resize(rows, static_cast<Index>(columns.size()));
  if (rows == 0) return;  // a group this agent does not use
  // plain copies: Eigen's per-column block assignment costs more than these few scalars
  for (std::size_t i = 0; i < columns.size(); ++i)
    std::copy_n(from.data() + columns[i] * rows, rows, to.data() + Index(i) * rows);
}

/// [T × N] per-step scalars at the chosen columns (column t·N + n is step t of env n), as a row.
template <Scalar S>
void gather_scalars(const MatX<S>& from, const std::vector<Index>& columns, MatX<S>& to) {
  const Index envs = from.cols();
  to.resize(1, static_cast<Index>(columns.size()));
  for (std::size_t i = 0; i < columns.size(); ++i)
    to(0, Index(i)) = from(columns[i] / envs, columns[i] % envs);
}

/// The storage columns of each minibatch of one epoch, over every rank's envs (column t·total + e
/// is step t of global env e). A recurrent agent (the world model) needs whole sequences: a
/// permutation of the envs, each part's columns time-major (step t of the part's envs at
/// [t·B, (t+1)·B)). Without recurrence the samples themselves are shuffled, as rsl_rl's and
/// CleanRL's feed-forward generators do. `per_rank` (ppo.balanced_ranks, K > 1 ranks) shuffles
/// each rank's envs (samples) apart, so that every minibatch takes as many of each rank's: no
/// rank waits for a larger part, but the minibatches are no longer one process's.
template <class Rng>
std::vector<std::vector<Index>> minibatch_columns(bool recurrent, Index steps,
                                                  const core::Shard& shard, Index mini_batches,
                                                  bool per_rank, Rng& rng) {
  const Index group = per_rank ? shard.count : shard.total;  // the envs shuffled together
  std::vector<std::vector<Index>> picks(static_cast<std::size_t>(mini_batches));
  for (Index first = 0; first < shard.total; first += group) {  // every rank's, in rank order
    const auto parts = recurrent ? ppo::env_minibatches(group, mini_batches, rng)
                                 : ppo::sample_minibatches(steps * group, mini_batches, rng);
    for (std::size_t k = 0; k < parts.size(); ++k)
      for (Index u : parts[k])  // an env, or a sample t·group + e
        picks[k].push_back(recurrent ? first + u : u / group * shard.total + first + u % group);
  }
  if (!recurrent) return picks;
  std::vector<std::vector<Index>> out;
  for (const auto& pick : picks) {
    auto& columns = out.emplace_back();
    for (Index t = 0; t < steps; ++t)
      for (Index e : pick) columns.push_back(t * shard.total + e);
  }
  return out;
}

/// This rank's part of a minibatch of the run's storage columns (column t·total + e is step t
/// of global env e): its own columns, renumbered to its storage (t·count + e − first), and
/// their positions in the minibatch, in the order one process holding every env sees them.
inline void local_part(const std::vector<Index>& global, const core::Shard& shard,
                       std::vector<Index>& columns, std::vector<Index>& positions) {
  columns.clear();
  positions.clear();
  for (std::size_t i = 0; i < global.size(); ++i) {
    const Index t = global[i] / shard.total, e = global[i] % shard.total - shard.first;
    if (e < 0 || e >= shard.count) continue;
    columns.push_back(t * shard.count + e);
    positions.push_back(Index(i));
  }
}

/// The minibatch of a rollout's `columns` as the training forward reads it (`minibatch_columns`
/// order: time-major over the part's envs when recurrent).
template <Scalar S>
void gather_batch(const Rollout<S>& r, const std::vector<Index>& columns, bool recurrent,
                  Batch<S>& b) {
  const auto& st = r.storage;
  const Index T = st.steps;
  const Index B = static_cast<Index>(columns.size()) / (recurrent ? T : 1);
  b.steps = recurrent ? T : 1;
  b.envs = B;
  b.phase = r.phase;
  auto g = [&](Group grp, MatX<S>& to) { gather(st.observations[grp], columns, to); };
  g(g_proprio, b.proprio);
  g(g_proprio_frame, b.proprio_frame);
  g(g_depth, b.depth);
  g(g_command, b.command);
  g(g_privileged, b.privileged);
  g(g_prev_action, b.prev_actions);
  g(g_wm_noise, b.wm_noise);
  g(g_wm_reward, b.wm_reward);
  g(g_wm_start, b.wm_starts);
  gather(st.actions, columns, b.actions);
  gather_scalars(st.episode_starts, columns, b.starts);
  if (!recurrent) return;
  b.initial_deter.resize(r.initial_deter.rows(), B);
  b.initial_stoch.resize(r.initial_stoch.rows(), B);
  for (Index j = 0; j < B; ++j) {  // the envs of step 0's columns
    b.initial_deter.col(j) = r.initial_deter.col(columns[static_cast<std::size_t>(j)]);
    b.initial_stoch.col(j) = r.initial_stoch.col(columns[static_cast<std::size_t>(j)]);
  }
}

inline void require_finite(double v, const char* term, std::int64_t iteration, Index epoch,
                           Index minibatch) {
  WMLOCO_REQUIRE(std::isfinite(v), "non-finite ", term, " (", v, ") at iteration ", iteration,
                 ", epoch ", epoch, ", minibatch ", minibatch,
                 ": the update was stopped before touching the weights");
}

/// After `clip_grad_norm` returned `norm`: a non-finite norm stops the update, naming the first
/// tensor whose gradient is not finite (clipping by an infinite norm leaves only those non-zero).
template <Scalar S>
void require_finite_gradients(const nn::ParamArena<S>& arena, double norm,
                              std::int64_t iteration, Index epoch, Index minibatch) {
  if (std::isfinite(norm)) return;
  for (std::size_t i = 0; i < arena.entries().size(); ++i)
    WMLOCO_REQUIRE(arena.grad(arena.param(static_cast<Index>(i))).allFinite(),
                   "non-finite gradient of '", arena.entries()[i].name, "' at iteration ",
                   iteration, ", epoch ", epoch, ", minibatch ", minibatch,
                   ": the update was stopped before its Adam step");
  require_finite(norm, "gradient norm", iteration, epoch, minibatch);
}

}  // namespace detail

/// The joint update over a collected rollout (returns already computed).
/// \param expert the motion library of the AMP prior (required when cfg.use_amp)
/// \param control_dt the env's step [s], the time between the two states of an AMP pair
template <Scalar S>
UpdateStats update(Model<S>& m, Trainer<S>& tr, Rollout<S>& r, const amp::MotionLibrary* expert,
                   double control_dt) {
  namespace ad = autodiff;
  const auto& c = m.cfg;
  const auto& st = r.storage;
  const Index T = st.steps;
  WMLOCO_REQUIRE(!c.use_amp || expert != nullptr, "agent update: AMP is on but no motion library");
  UpdateStats s;
  Batch<S> b;
  MatX<S> old_log_prob, advantages, returns, old_values, old_mean, old_std, amp_policy, amp_expert,
      amp_expert_all;
  std::vector<Index> columns, positions;
  const core::Communicator& comm = *tr.comm;
  Index count = 0;
  auto& t = tr.tape;
  for (Index epoch = 0; epoch < c.ppo.learning_epochs; ++epoch) {
    const bool recurrent = c.has_world_model();
    // the shuffle of every rank's envs together: tr.rng is the same on every rank
    const auto batches = detail::minibatch_columns(recurrent, T, tr.shard, c.ppo.mini_batches,
                                                   c.ppo.balanced_ranks, tr.rng);
    for (std::size_t k = 0; k < batches.size(); ++k) {
      // with K ranks each computes the mean losses of its part of the minibatch; the gradients
      // weighted by the part's share and summed over the ranks are those of the whole minibatch
      detail::local_part(batches[k], tr.shard, columns, positions);
      const double share = double(columns.size()) / double(batches[k].size());
      const bool mine = !columns.empty();
      detail::gather_batch(r, columns, recurrent, b);
      detail::gather(st.action_mean, columns, old_mean);
      detail::gather(st.action_std, columns, old_std);
      detail::gather_scalars(st.log_probs, columns, old_log_prob);
      detail::gather_scalars(st.advantages, columns, advantages);
      detail::gather_scalars(st.returns, columns, returns);
      detail::gather_scalars(st.values, columns, old_values);
      if (c.ppo.normalize_advantages && c.ppo.normalize_advantage_per_mini_batch)
        ppo::normalize(advantages, comm);
      const std::int64_t it = tr.iteration;
      double local_kl = 0;
      m.arena.zero_grad();
      if (mine) {
        t.clear();
        const auto f = forward(m, t, b);
        const auto log_prob = nn::log_prob(t, m.arena, m.action_dist, f.mean, t.view(b.actions));
        const auto entropy = nn::entropy(t, m.arena, m.action_dist);
        const auto terms = ppo::ppo_loss(
            c.ppo, t, log_prob, f.value, entropy,
            ppo::LossTargets<S>{t.view(old_log_prob), t.view(advantages), t.view(returns),
                                t.view(old_values)});
        auto total = terms.total;
        if (c.has_world_model())
          total = ad::add(t, total, ad::scale(t, f.world_model_loss, S(c.world_model_coef)));
        detail::require_finite(t.scalar(terms.surrogate), "PPO surrogate loss", it, epoch,
                               Index(k));
        detail::require_finite(t.scalar(terms.value), "PPO value loss", it, epoch, Index(k));
        if (c.has_world_model()) {
          detail::require_finite(t.scalar(f.world_model.proprio), "world-model proprio loss", it,
                                 epoch, Index(k));
          detail::require_finite(t.scalar(f.world_model.depth), "world-model depth loss", it,
                                 epoch, Index(k));
          detail::require_finite(t.scalar(f.world_model.reward), "world-model reward loss", it,
                                 epoch, Index(k));
          detail::require_finite(t.scalar(f.world_model.kl), "world-model KL", it, epoch,
                                 Index(k));
        }
        // KL of the new policy to the collection policy, for the adaptive learning rate
        const MatX<S> new_mean = t.value(f.mean);
        const MatX<S> new_std = m.arena.value(m.action_dist.log_std)
                                    .array()
                                    .exp()
                                    .matrix()
                                    .replicate(1, new_mean.cols());
        local_kl = ppo::mean_gaussian_kl(old_mean, old_std, new_mean, new_std);
        t.backward(total);
        s.surrogate += share * t.scalar(terms.surrogate);
        s.value += share * t.scalar(terms.value);
        s.entropy += share * t.scalar(terms.entropy);
        if (c.has_world_model()) {
          s.wm_total += share * t.scalar(f.world_model.total);
          s.wm_proprio += share * t.scalar(f.world_model.proprio);
          s.wm_depth += share * t.scalar(f.world_model.depth);
          s.wm_reward += share * t.scalar(f.world_model.reward);
          s.wm_kl += share * t.scalar(f.world_model.kl_raw);  // before free nats
        }
      }
      // the one allreduce of the minibatch: every rank then clips and steps the same gradient
      m.arena.grads() *= static_cast<S>(share);
      comm.allreduce_sum(m.arena.grads());
      const double kl = comm.sum(share * local_kl);
      tr.adam.lr = ppo::adapt_learning_rate(c.ppo, tr.adam.lr, kl);
      const double norm = nn::clip_grad_norm(m.arena, static_cast<S>(c.ppo.max_grad_norm));
      detail::require_finite_gradients(m.arena, norm, it, epoch, Index(k));
      nn::adam_step(tr.adam, tr.adam_state, m.arena);
      s.kl += kl;
      s.grad_norm += norm;
      if (c.use_amp) {
        // the discriminator on this minibatch's transitions against as many expert pairs (every
        // rank draws the whole minibatch's and keeps those at its columns' positions)
        detail::gather(st.observations[g_amp_transition], columns, amp_policy);
        amp_expert_all.resize(amp_policy.rows(), static_cast<Index>(batches[k].size()));
        amp::sample_pairs(*expert, control_dt, amp_expert_all, tr.rng);
        detail::gather(amp_expert_all, positions, amp_expert);
        auto& d = m.discriminator;
        d.normalizer.update(amp_expert_all.topRows(c.amp.state));
        d.normalizer.update(amp_policy.topRows(c.amp.state), comm);
        m.amp_arena.zero_grad();
        if (mine) {
          t.clear();
          const auto l = amp::discriminator_loss(t, m.amp_arena, d,
                                                 t.constant(amp::normalize_pairs(d, amp_expert)),
                                                 t.constant(amp::normalize_pairs(d, amp_policy)));
          detail::require_finite(t.scalar(l.total), "AMP discriminator loss", it, epoch,
                                 Index(k));
          t.backward(l.total);
          s.amp_total += share * t.scalar(l.total);
          s.amp_expert += share * t.scalar(l.expert);
          s.amp_policy += share * t.scalar(l.policy);
          if (l.gradient_penalty.valid())
            s.amp_gradient_penalty += share * t.scalar(l.gradient_penalty);
        }
        m.amp_arena.grads() *= static_cast<S>(share);
        comm.allreduce_sum(m.amp_arena.grads());
        nn::adam_step(tr.amp_adam, tr.amp_adam_state, m.amp_arena);
      }
      ++count;
    }
  }
  // the losses: each rank summed its parts' shares
  double losses[] = {s.surrogate, s.value,      s.entropy,   s.wm_total,   s.wm_proprio,
                     s.wm_depth,  s.wm_reward,  s.wm_kl,     s.amp_total,  s.amp_expert,
                     s.amp_policy, s.amp_gradient_penalty};
  comm.allreduce_sum(std::span<double>(losses));
  std::size_t i = 0;
  for (double* v : {&s.surrogate, &s.value, &s.entropy, &s.wm_total, &s.wm_proprio, &s.wm_depth,
                    &s.wm_reward, &s.wm_kl, &s.amp_total, &s.amp_expert, &s.amp_policy,
                    &s.amp_gradient_penalty})
    *v = losses[i++];
  const double inv = 1.0 / double(count);
  for (double* v : {&s.surrogate, &s.value, &s.entropy, &s.kl, &s.grad_norm, &s.wm_total,
                    &s.wm_proprio, &s.wm_depth, &s.wm_reward, &s.wm_kl, &s.amp_total, &s.amp_expert,
                    &s.amp_policy, &s.amp_gradient_penalty})
    *v *= inv;
  s.learning_rate = tr.adam.lr;
  s.action_std = m.arena.value(m.action_dist.log_std).array().exp().mean();
  ++tr.iteration;
  return s;
}

/// The mean KL, over every sample of a collected rollout, of the policy of `m` to the policy that
/// collected it (the quantity the adaptive learning rate steers), by the training forward.
template <Scalar S>
double rollout_kl(Model<S>& m, const Rollout<S>& r, autodiff::Tape<S>& t) {
  const auto& st = r.storage;
  std::vector<Index> all(static_cast<std::size_t>(st.steps * st.envs));
  for (std::size_t i = 0; i < all.size(); ++i) all[i] = Index(i);
  Batch<S> b;
  detail::gather_batch(r, all, m.cfg.has_world_model(), b);
  t.clear();
  const auto f = forward(m, t, b);
  const MatX<S> mean = t.value(f.mean);
  const MatX<S> std =
      m.arena.value(m.action_dist.log_std).array().exp().matrix().replicate(1, mean.cols());
  return ppo::mean_gaussian_kl(st.action_mean, st.action_std, mean, std);
}

}  // namespace wmloco::agent
