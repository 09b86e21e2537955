#pragma once
/// \file Runs a policy in a batched env until the protocol's episodes are decided.
///
/// Collection rule (independent of thread timing and of episode length): episode i of the kept
/// set, i in [0, episodes), is episode number ⌊i / N⌋ of env i mod N, where an env's episodes
/// are numbered from 0 after `reset_all`. Envs step in lock-step, each restarts and contributes
/// episodes, and the run ends when every kept episode is decided. Keeping the earliest-finished
/// episodes instead would over-represent short episodes (early falls), so finish order is never
/// used. With held-out seeds and per-env RNG streams in the env, the records are reproducible.

#include <cmath>
#include <vector>

#include <wmloco/core/check.hpp>
#include <wmloco/env/interface.hpp>
#include <wmloco/eval/episode.hpp>
#include <wmloco/eval/protocol.hpp>
#include <wmloco/eval/report.hpp>

namespace wmloco::eval {

/// How many kept episodes env j contributes when `episodes` are kept over n envs.
inline Index episodes_of_env(Index episodes, Index n, Index j) {
  return episodes / n + (j < episodes % n ? 1 : 0);
}

/// Runs `policy` in `env` under `cfg` and returns the kept episodes, record i being episode
/// ⌊i / N⌋ of env i mod N. Calls `env.reset_all` and `policy.reset(all envs)` first, then
/// `policy.reset(ended envs)` after every step that ended episodes.
/// \pre the env is configured for evaluation (tier row, held-out seeds, no pushes, no domain
///      randomisation) and its episode limit is ≥ `cfg.time_limit_s`
/// \throws wmloco::Error for a bad config, a bad spec, measurement shapes that do not match
///      N, an env time limit shorter than the protocol's, or more than `max_steps` steps
template <env::Env E, class P>
  requires env::Policy<P, typename E::Scalar>
std::vector<EpisodeRecord> run_protocol(const ProtocolConfig& cfg, E& environment, P& policy) {
  using S = typename E::Scalar;
  validate(cfg);
  const Index n = environment.num_envs();
  const env::ObservationSpec spec = environment.spec();
  WMLOCO_REQUIRE(n >= 1, "eval: num_envs must be >= 1, got ", n);
  WMLOCO_REQUIRE(spec.control_dt > 0, "eval: spec.control_dt must be > 0, got ",
                 spec.control_dt);
  WMLOCO_REQUIRE(spec.action >= 1, "eval: spec.action must be >= 1, got ", spec.action);
  const Index count = cfg.episodes;
  const long max_steps =
      cfg.max_steps > 0
          ? cfg.max_steps
          : long(episodes_of_env(count, n, 0) + 1) *
                long(std::ceil(2 * cfg.time_limit_s / spec.control_dt) + 1);

  auto obs = env::Observations<S>::zeros(spec, n);
  MatX<S> actions = MatX<S>::Zero(spec.action, n);
  env::StepInfo<S> info;
  std::vector<EpisodeRecord> records(static_cast<std::size_t>(count));
  std::vector<EpisodeTracker> trackers(static_cast<std::size_t>(n));
  std::vector<Index> ordinal(static_cast<std::size_t>(n), 0);
  std::vector<Index> ended;
  ended.reserve(static_cast<std::size_t>(n));
  for (Index j = 0; j < n; ++j) ended.push_back(j);

  environment.reset_all(obs);
  policy.reset(ended);
  Index remaining = count;
  for (long step = 0; remaining > 0; ++step) {
    WMLOCO_REQUIRE(step < max_steps, "eval: ", remaining, " episodes undecided after max_steps = ",
                   max_steps, " env steps");
    policy.act(obs, actions);
    environment.step(actions, obs, info);
    WMLOCO_REQUIRE(info.goal_distance.cols() == n && info.episode_time.cols() == n &&
                       info.base_position.cols() == n && info.foot_contact.cols() == n &&
                       info.foot_position.rows() == 6 && info.foot_position.cols() == n &&
                       info.mechanical_power.cols() == n &&
                       info.pelvis_acceleration.cols() == n && info.action_rate.cols() == n &&
                       info.torque_ratio.cols() == n && info.illegal_foot_points.cols() == n &&
                       Index(info.terminated.size()) == n && Index(info.truncated.size()) == n &&
                       Index(info.reason.size()) == n,
                   "eval: StepInfo measurements must have one column per env (N = ", n,
                   "); goal_distance has ", info.goal_distance.cols());
    ended.clear();
    for (Index j = 0; j < n; ++j) {
      const auto u = static_cast<std::size_t>(j);
      const StepSample s = sample_of(info, j);
      EpisodeTracker& tr = trackers[u];
      if (ordinal[u] < episodes_of_env(count, n, j) && tr.observe(cfg, spec.control_dt,
                                                                    spec.robot_mass, s)) {
        WMLOCO_REQUIRE(!tr.truncated_early(), "eval: env ", j,
                       " ended an episode by time_out (or with no reason) at t = ",
                       s.episode_time,
                       " s, before the protocol's time_limit_s = ", cfg.time_limit_s,
                       " s: configure the env's episode length >= the protocol's");
        EpisodeRecord& r = records[static_cast<std::size_t>(ordinal[u] * n + j)];
        r = tr.record();
        r.env = j;
        r.ordinal = ordinal[u];
        --remaining;
      }
      if (s.ended) {
        ++ordinal[u];
        tr.begin();
        ended.push_back(j);
      }
    }
    if (!ended.empty() && remaining > 0) policy.reset(ended);
  }
  return records;
}

/// Runs one setting and summarises it: `summarize(key, run_protocol(cfg, env, policy))`.
template <env::Env E, class P>
  requires env::Policy<P, typename E::Scalar>
CellSummary evaluate_setting(const CellKey& key, const ProtocolConfig& cfg, E& environment,
                             P& policy) {
  return summarize(key, run_protocol(cfg, environment, policy));
}

}  // namespace wmloco::eval
