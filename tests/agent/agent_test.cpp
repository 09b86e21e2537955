#include <algorithm>
#include <cmath>
#include <filesystem>
#include <fstream>

#include <catch2/catch.hpp>

#include <wmloco/agent.hpp>

using namespace wmloco;
namespace ad = wmloco::autodiff;

namespace {

agent::Config tiny(agent::Method method) {
  agent::Config c;
  c.method = method;
  c.inputs.proprio = 8;
  c.inputs.proprio_frame = 4;
  c.inputs.action = 2;
  c.inputs.amp_state = 3;
  c.inputs.privileged = 2;
  c.inputs.depth.height = 8;
  c.inputs.depth.width = 8;
  c.inputs.depth.stage_channels = {4};
  c.proprio_encoder_hidden = {16};
  c.proprio_embed = 8;
  c.world_model.deter = 16;
  c.world_model.hidden = 16;
  c.world_model.stoch = 4;
  c.world_model.decoder_hidden = {16};
  c.world_model.feature_hidden = {8};
  c.world_model.feature = 4;
  c.actor.expert_hidden = {16};
  c.actor.experts = 2;
  c.critic.expert_hidden = {16};
  c.critic.experts = 2;
  c.amp.hidden = {16};
  c.ppo.steps_per_env = 3;
  c.ppo.learning_epochs = 1;
  c.ppo.mini_batches = 1;
  return c;
}

// a 3-dimensional AMP state: the procedural walk's first rows
amp::MotionLibrary small_library() {
  amp::MotionLibrary small;
  small.state_size = 3;
  small.fps = {50};
  small.states = {amp::make_library({amp::make_walking_clip()}).states[0].topRows(3)};
  return small;
}

struct FakeObs {
  MatX<float> proprio, depth, command, privileged, frame, amp;
  FakeObs(const agent::Config& c, Index n, core::Rng& rng)
      : proprio(c.inputs.proprio, n),
        depth(64, n),
        command(3, n),
        privileged(2, n),
        frame(c.inputs.proprio_frame, n),
        amp(2 * c.inputs.amp_state, n) {
    rng.fill_normal(proprio);
    rng.fill_uniform(depth, 0.0f, 1.0f);
    rng.fill_normal(command);
    rng.fill_normal(privileged);
    rng.fill_normal(frame);
    rng.fill_normal(amp);
  }
  agent::ObservationView<float> view() const {
    auto m = [](const MatX<float>& x) { return ConstMatMap<float>(x.data(), x.rows(), x.cols()); };
    return {m(proprio), m(depth), m(command), m(privileged)};
  }
};

// (step, env) pairs: the env's episode ends at that step of the rollout
using Ends = std::vector<std::pair<Index, Index>>;

// collects a full rollout of random observations with episode ends (default: env 0 at step 1)
template <class M, class T>
void collect(M& model, T& trainer, agent::Rollout<float>& r, Index n, core::Rng& rng,
             const Ends& ends = {{1, 0}}) {
  MatX<float> actions(model.cfg.inputs.action, n);
  for (Index t = 0; t < r.storage.steps; ++t) {
    FakeObs o(model.cfg, n, rng);
    agent::act(model, trainer, r, t, o.view(), actions);
    std::vector<std::uint8_t> term(static_cast<std::size_t>(n), 0), trunc = term;
    for (const auto& [step, env] : ends)
      if (step == t) (env % 2 == 0 ? term : trunc)[static_cast<std::size_t>(env)] = 1;
    MatX<float> reward(1, n);
    rng.fill_normal(reward);
    agent::record(model, trainer, r, t, o.frame, o.amp, reward, term, trunc);
  }
  FakeObs next(model.cfg, n, rng);
  agent::compute_returns(model, trainer, r, next.view());
}

agent::Batch<float> whole_rollout(const agent::Rollout<float>& r) {
  const auto& st = r.storage;
  agent::Batch<float> b;
  b.steps = st.steps;
  b.envs = st.envs;
  b.phase = r.phase;
  b.proprio = st.observations[agent::g_proprio];
  b.proprio_frame = st.observations[agent::g_proprio_frame];
  b.depth = st.observations[agent::g_depth];
  b.command = st.observations[agent::g_command];
  b.privileged = st.observations[agent::g_privileged];
  b.prev_actions = st.observations[agent::g_prev_action];
  b.wm_noise = st.observations[agent::g_wm_noise];
  b.wm_reward = st.observations[agent::g_wm_reward];
  b.wm_starts = st.observations[agent::g_wm_start];
  b.actions = st.actions;
  b.starts.resize(1, st.steps * st.envs);
  for (Index t = 0; t < st.steps; ++t)
    b.starts.middleCols(t * st.envs, st.envs) = st.episode_starts.row(t);
  b.initial_deter = r.initial_deter;
  b.initial_stoch = r.initial_stoch;
  return b;
}

}  // namespace

TEST_CASE("replaying a rollout on the tape reproduces the policy that collected it",
          "[agent][replay]") {
  // what makes PPO's first ratio 1: same weights, same observations, same world-model noise
  for (auto method : {agent::Method::wmloco, agent::Method::ppo}) {
    auto m = agent::make_model<float>(tiny(method));
    const Index n = 4;
    auto tr = agent::make_trainer(m, n);
    auto r = agent::make_rollout(m, n);
    core::Rng rng(3);
    collect(m, tr, r, n, rng);
    ad::Tape<float> t;
    const auto batch = whole_rollout(r);  // the tape views it: it must outlive the graph
    const auto f = agent::forward(m, t, batch);
    const MatX<float> mean = t.value(f.mean);
    MatX<float> values(1, mean.cols());
    for (Index k = 0; k < r.storage.steps; ++k)
      values.middleCols(k * n, n) = r.storage.values.row(k);
    INFO(agent::name_of(method));
    CHECK((mean - r.storage.action_mean).cwiseAbs().maxCoeff() < 1e-4f);
    CHECK((MatX<float>(t.value(f.value)) - values).cwiseAbs().maxCoeff() < 1e-4f);
  }
}

TEST_CASE("the baseline is WM-LOCO minus the world model, nothing else", "[agent][matched]") {
  const auto w = agent::make_model<float>(tiny(agent::Method::wmloco));
  const auto p = agent::make_model<float>(tiny(agent::Method::ppo));
  std::size_t wm_tensors = 0, shared = 0;
  for (const auto& e : w.arena.entries()) {
    if (e.name.rfind("wm.", 0) == 0) {
      ++wm_tensors;
      continue;
    }
    const auto q = p.arena.find(e.name);
    if (!q.valid()) continue;  // the actor/critic input layers differ by the f_t columns
    ++shared;
    if (q.rows == e.rows && q.cols == e.cols) continue;
    const bool input_layer =
        e.name.find(".gate") != std::string::npos || e.name.find(".l0.w") != std::string::npos;
    INFO(e.name);
    CHECK(input_layer);
  }
  CHECK(wm_tensors > 10);
  CHECK(shared + wm_tensors == w.arena.entries().size());
  CHECK(p.arena.find("wm.gru.w").valid() == false);
  CHECK(w.cfg.actor.in == p.cfg.actor.in + w.cfg.world_model.feature);
}

TEST_CASE("world-model gradients reach the shared encoders; the detach switch stops PPO's",
          "[agent][gradients]") {
  for (bool detach : {false, true}) {
    auto cfg = tiny(agent::Method::wmloco);
    cfg.detach_features = detach;
    auto m = agent::make_model<float>(cfg);
    const Index n = 4;
    auto tr = agent::make_trainer(m, n);
    auto r = agent::make_rollout(m, n);
    core::Rng rng(5);
    collect(m, tr, r, n, rng);
    ad::Tape<float> t;
    const auto batch = whole_rollout(r);  // the tape views it: it must outlive the graph
    const auto f = agent::forward(m, t, batch);
    auto grad_norm = [&](const std::string& prefix) {
      double s = 0;
      for (const auto& e : m.arena.entries())
        if (e.name.rfind(prefix, 0) == 0) s += m.arena.grad(m.arena.find(e.name)).squaredNorm();
      return std::sqrt(s);
    };
    // L_WM alone trains the encoders
    m.arena.zero_grad();
    t.backward(f.world_model_loss);
    CHECK(grad_norm("proprio_encoder.") > 0);
    CHECK(grad_norm("depth_encoder.") > 0);
    CHECK(grad_norm("actor.") == 0);
    // the policy's loss alone reaches the RSSM only without the detach
    t.zero_grad();
    m.arena.zero_grad();
    t.backward(ad::sum(t, f.mean));
    INFO("detach " << detach);
    CHECK(grad_norm("wm.feature_head.") > 0);
    if (detach)
      CHECK(grad_norm("wm.gru.") == 0);
    else
      CHECK(grad_norm("wm.gru.") > 0);
  }
}

TEST_CASE("an update changes the weights, adapts the learning rate and reports every term",
          "[agent][update]") {
  auto m = agent::make_model<float>(tiny(agent::Method::wmloco));
  const Index n = 4;
  auto tr = agent::make_trainer(m, n);
  auto r = agent::make_rollout(m, n);
  core::Rng rng(7);
  collect(m, tr, r, n, rng);
  const auto lib = amp::make_library({amp::make_walking_clip()});
  // the tiny model's AMP state has 3 features; use a library of matching size
  amp::MotionLibrary small;
  small.state_size = 3;
  small.fps = {50};
  small.states = {lib.states[0].topRows(3)};
  const VecX<float> before = m.arena.values();
  const auto s = agent::update(m, tr, r, &small, 0.02);
  CHECK((m.arena.values() - before).norm() > 0);
  CHECK(std::isfinite(s.surrogate));
  CHECK(s.wm_depth > 0);
  CHECK(s.wm_kl >= 0);
  CHECK(s.amp_total > 0);
  CHECK(s.learning_rate > 0);
  CHECK(tr.iteration == 1);
}

TEST_CASE("non-finite inputs stop with a diagnosis", "[agent][errors]") {
  auto m = agent::make_model<float>(tiny(agent::Method::wmloco));
  const Index n = 4;
  auto tr = agent::make_trainer(m, n);
  auto r = agent::make_rollout(m, n);
  core::Rng rng(9);
  FakeObs o(m.cfg, n, rng);
  MatX<float> actions(2, n), reward = MatX<float>::Zero(1, n);
  agent::act(m, tr, r, 0, o.view(), actions);
  reward(0, 2) = std::numeric_limits<float>::quiet_NaN();
  std::vector<std::uint8_t> none(static_cast<std::size_t>(n), 0);
  CHECK_THROWS_WITH(agent::record(m, tr, r, 0, o.frame, o.amp, reward, none, none),
                    Catch::Contains("non-finite reward at rollout step 0"));
  // a gradient that overflowed is named, whatever clipping did to the others
  for (const float poison : {std::numeric_limits<float>::infinity(),
                             std::numeric_limits<float>::quiet_NaN()}) {
    m.arena.zero_grad();
    m.arena.grad(m.arena.find("critic.expert1.l0.b"))(3, 0) = poison;
    const float norm = nn::clip_grad_norm(m.arena, 1.0f);
    CHECK_THROWS_WITH(agent::detail::require_finite_gradients(m.arena, norm, 7, 2, 1),
                      Catch::Contains("non-finite gradient of 'critic.expert1.l0.b' at iteration "
                                      "7, epoch 2, minibatch 1"));
  }
  m.arena.zero_grad();
  CHECK_NOTHROW(agent::detail::require_finite_gradients(m.arena, 0.0, 7, 2, 1));
  auto bad = tiny(agent::Method::wmloco);
  bad.world_model.interval = 5;
  CHECK_THROWS_WITH(agent::make_model<float>(bad), Catch::Contains("rssm.interval"));
  bad = tiny(agent::Method::wmloco);
  bad.ppo.gamma = 2;
  CHECK_THROWS_WITH(agent::make_model<float>(bad), Catch::Contains("ppo.gamma"));
}

TEST_CASE("a checkpoint restores the exact training state; another architecture is refused",
          "[agent][checkpoint]") {
  const auto dir = std::filesystem::temp_directory_path() / "wmloco_agent_checkpoint_test";
  std::filesystem::remove_all(dir);
  const auto small = small_library();
  auto run = [&](agent::Model<float>& m, agent::Trainer<float>& tr, int iterations,
                 std::uint64_t data_seed) {
    core::Rng rng(data_seed);
    auto r = agent::make_rollout(m, 4);
    for (int i = 0; i < iterations; ++i) {
      collect(m, tr, r, 4, rng);
      agent::update(m, tr, r, &small, 0.02);
    }
  };
  // two straight iterations vs one, save, load into a fresh model, one more
  auto a = agent::make_model<float>(tiny(agent::Method::wmloco));
  auto ta = agent::make_trainer(a, 4);
  run(a, ta, 1, 10);
  run(a, ta, 1, 11);
  auto b = agent::make_model<float>(tiny(agent::Method::wmloco));
  auto tb = agent::make_trainer(b, 4);
  run(b, tb, 1, 10);
  agent::save_checkpoint(dir.string(), b, tb);
  auto c = agent::make_model<float>(tiny(agent::Method::wmloco));
  auto tc = agent::make_trainer(c, 4);
  agent::load_checkpoint(dir.string(), c, tc);
  run(c, tc, 1, 11);
  CHECK(c.arena.values() == a.arena.values());
  CHECK(c.amp_arena.values() == a.amp_arena.values());
  CHECK(tc.adam.lr == ta.adam.lr);
  CHECK(tc.iteration == 2);
  CHECK(tc.rng.state() == ta.rng.state());
  // the baseline cannot load a WM-LOCO checkpoint; a larger network neither
  auto p = agent::make_model<float>(tiny(agent::Method::ppo));
  auto tp = agent::make_trainer(p, 4);
  CHECK_THROWS_WITH(agent::load_checkpoint(dir.string(), p, tp),
                    Catch::Contains("method 'wmloco'"));
  auto wide_cfg = tiny(agent::Method::wmloco);
  wide_cfg.proprio_embed = 9;
  auto w = agent::make_model<float>(wide_cfg);
  auto tw = agent::make_trainer(w, 4);
  const VecX<float> before = w.arena.values();
  CHECK_THROWS_AS(agent::load_checkpoint(dir.string(), w, tw), Error);
  CHECK(w.arena.values() == before);  // nothing half-loaded
  std::filesystem::remove_all(dir);
}

TEST_CASE("an inference-only policy acts as the checkpoint it came from, without its optimiser",
          "[agent][checkpoint][policy]") {
  namespace fs = std::filesystem;
  const auto dir = fs::temp_directory_path() / "wmloco_agent_policy_test";
  fs::remove_all(dir);
  const auto library = small_library();
  auto a = agent::make_model<float>(tiny(agent::Method::wmloco));
  auto ta = agent::make_trainer(a, 4);
  core::Rng rng(21);
  auto r = agent::make_rollout(a, 4);
  collect(a, ta, r, 4, rng);  // the normaliser moves in collection, the weights in the update
  agent::update(a, ta, r, &library, 0.02);
  agent::save_checkpoint((dir / "checkpoint").string(), a, ta);
  const auto policy_dir = (dir / "policy").string();
  agent::save_policy(policy_dir, a, ta.iteration);
  CHECK(agent::holds_policy(policy_dir));
  CHECK_FALSE(agent::holds_policy((dir / "checkpoint").string()));
  // (Adam's two moments alone are twice the weights)
  CHECK(2 * fs::file_size(policy_dir + "/policy.bin") <
        fs::file_size(dir / "checkpoint" / "tensors.bin"));

  // whatever acting reads is in the file: a fresh model loaded from it gives the same actions
  auto b = agent::make_model<float>(tiny(agent::Method::wmloco));
  CHECK(agent::load_policy(policy_dir, b) == 1);
  CHECK(b.proprio_normalizer.count == a.proprio_normalizer.count);
  auto act = [&](const agent::Model<float>& m) {
    auto state = agent::make_actor_state(m, 4);
    auto ws = agent::make_act_workspace(m, 4);
    MatX<float> noise, value(0, 0), actions(m.cfg.inputs.action, 4);
    core::Rng obs_rng(5);
    for (int t = 0; t < 3; ++t) {  // through the recurrent state
      FakeObs o(m.cfg, 4, obs_rng);
      agent::policy_step(m, state, o.view(), noise, true, actions, value, ws);
      state.prev_action = actions;
    }
    return actions;
  };
  const MatX<float> expected = act(a);
  CHECK(act(b) == expected);
  auto fresh = agent::make_model<float>(tiny(agent::Method::wmloco));
  CHECK(act(fresh) != expected);  // (the check above can fail)

  // refused, naming why, with the model untouched: another method, a resume, a flipped byte
  auto p = agent::make_model<float>(tiny(agent::Method::ppo));
  CHECK_THROWS_WITH(agent::load_policy(policy_dir, p), Catch::Contains("method 'wmloco'"));
  auto tb = agent::make_trainer(b, 4);
  CHECK_THROWS_WITH(agent::load_checkpoint(policy_dir, b, tb),
                    Catch::Contains("inference-only policy"));
  {
    std::fstream f(policy_dir + "/policy.bin", std::ios::in | std::ios::out | std::ios::binary);
    f.seekg(-5, std::ios::end);
    char byte = 0;
    f.read(&byte, 1);
    byte = char(byte ^ 0x5a);
    f.seekp(-5, std::ios::end);
    f.write(&byte, 1);
  }
  auto c = agent::make_model<float>(tiny(agent::Method::wmloco));
  const VecX<float> before = c.arena.values();
  CHECK_THROWS_WITH(agent::load_policy(policy_dir, c), Catch::Contains("policy.bin"));
  CHECK(c.arena.values() == before);
  fs::remove_all(dir);
}

// ---- the slower world model (rssm.interval > 1, WMP's reading) ----------------------------------

namespace {

agent::Config slower(Index interval, Index steps) {
  auto c = tiny(agent::Method::wmloco);
  c.world_model.interval = interval;
  c.ppo.steps_per_env = steps;
  return c;
}

}  // namespace

TEST_CASE("interval 5: the tape replays collection across rollouts, with resets mid-interval",
          "[agent][replay][interval]") {
  // T 7 and 12 are no multiples of 5: the second and third rollouts start at phase 2 and 4;
  // the ends fall before, on and after world-model steps, some twice within one interval
  const std::vector<Ends> ends = {{{1, 0}, {3, 1}, {4, 2}},
                                  {{0, 2}, {1, 1}, {2, 0}, {5, 3}, {6, 0}},
                                  {{0, 1}, {2, 3}, {3, 3}, {4, 0}, {6, 2}}};
  const auto library = small_library();
  for (Index steps : {7, 12}) {
    auto m = agent::make_model<float>(slower(5, steps));
    const Index n = 4;
    auto tr = agent::make_trainer(m, n);
    auto r = agent::make_rollout(m, n);
    core::Rng rng(31);
    for (std::size_t i = 0; i < ends.size(); ++i) {
      collect(m, tr, r, n, rng, ends[i]);
      INFO("T " << steps << ", rollout " << i);
      CHECK(r.phase == Index(i) * steps % 5);
      CHECK(tr.actor.step == Index(i + 1) * steps);
      ad::Tape<float> t;
      const auto batch = whole_rollout(r);  // the tape views it: it must outlive the graph
      const auto f = agent::forward(m, t, batch);
      const MatX<float> mean = t.value(f.mean);
      MatX<float> values(1, mean.cols());
      for (Index k = 0; k < steps; ++k) values.middleCols(k * n, n) = r.storage.values.row(k);
      // the same ops in another order: ~1e-8 apart (a stale h₀ after an update: ~1e-4)
      CHECK((mean - r.storage.action_mean).cwiseAbs().maxCoeff() < 1e-6f);
      CHECK((MatX<float>(t.value(f.value)) - values).cwiseAbs().maxCoeff() < 1e-6f);
      CHECK(std::isfinite(t.scalar(f.world_model_loss)));
      CHECK(t.scalar(f.world_model.depth) > 0);
      // L_WM's targets are those of the world-model steps: another frame or reward off them
      // changes nothing, on the first of them it does
      const auto wm_loss = [&](Index step, float shift) {
        auto other = batch;
        other.proprio_frame.middleCols(step * n, n).array() += shift;
        other.wm_reward.middleCols(step * n, n).array() += shift;
        ad::Tape<float> t2;
        const auto g = agent::forward(m, t2, other);
        return std::pair{t2.scalar(g.world_model.proprio), t2.scalar(g.world_model.reward)};
      };
      const Index first_wm = (5 - r.phase) % 5;
      const auto base = wm_loss(0, 0);
      CHECK(wm_loss(first_wm + 1, 3) == base);
      CHECK(wm_loss(first_wm, 3).first != base.first);
      CHECK(wm_loss(first_wm, 3).second != base.second);
      // the policy's loss reaches the transition through the stale features
      m.arena.zero_grad();
      t.backward(ad::sum(t, f.mean));
      CHECK(m.arena.grad(m.arena.find("wm.gru.w")).norm() > 0);
      // an update on it (the next rollout then collects with other weights)
      const auto s = agent::update(m, tr, r, &library, 0.02);
      CHECK(std::isfinite(s.wm_total));
      CHECK(s.wm_kl >= 0);
    }
  }
}

TEST_CASE("interval 5 when deployed: the world model steps every 5th control step",
          "[agent][interval]") {
  auto m = agent::make_model<float>(slower(5, 12));
  const Index n = 2, a = m.cfg.inputs.action;
  auto s = agent::make_actor_state(m, n);
  auto ws = agent::make_act_workspace(m, n);
  MatX<float> mean(a, n), value(0, 0), noise;
  core::Rng rng(41);
  const VecX<float> h_init = m.arena.value(m.world_model.initial).col(0).array().tanh().matrix();
  std::vector<MatX<float>> deter, taken;
  for (Index k = 0; k < 12; ++k) {
    if (k == 7) agent::reset(m, s, std::vector<Index>{1});  // env 1 restarts before step 7
    FakeObs o(m.cfg, n, rng);
    CHECK(agent::world_model_step(m, s) == (k % 5 == 0));
    agent::policy_step(m, s, o.view(), noise, true, mean, value, ws);
    s.prev_action = mean;
    deter.push_back(s.world_model.deter);
    taken.push_back(mean);
    if (k == 10) {
      // the action input of step 10: a_5 … a_9, with env 1's actions before its reset forgotten
      for (Index i = 0; i < 5; ++i) {
        CHECK(s.action_history.block(i * a, 0, a, 1) == taken[std::size_t(5 + i)].col(0));
        if (i < 2)
          CHECK(s.action_history.block(i * a, 1, a, 1).isZero());
        else
          CHECK(s.action_history.block(i * a, 1, a, 1) == taken[std::size_t(5 + i)].col(1));
      }
    }
  }
  CHECK(s.step == 12);
  for (Index k = 1; k < 12; ++k) {
    INFO("step " << k);
    const auto& now = deter[std::size_t(k)];
    const auto& before = deter[std::size_t(k - 1)];
    if (k % 5 == 0) {
      CHECK((now - before).cwiseAbs().maxCoeff() > 0);
    } else {
      CHECK(now.col(0) == before.col(0));
      if (k >= 7 && k < 10) CHECK(now.col(1) == h_init);  // restarted: the initial state
      if (k < 7 || k >= 10) CHECK(now.col(1) == before.col(1));
    }
  }
}

TEST_CASE("interval 5: a checkpoint restores the phase, the action history and pending starts",
          "[agent][checkpoint][interval]") {
  const auto dir = std::filesystem::temp_directory_path() / "wmloco_agent_interval_checkpoint";
  std::filesystem::remove_all(dir);
  const auto library = small_library();
  const auto cfg = slower(5, 7);
  auto run = [&](agent::Model<float>& m, agent::Trainer<float>& tr, std::uint64_t data_seed,
                 const Ends& ends) {
    core::Rng rng(data_seed);
    auto r = agent::make_rollout(m, 4);
    collect(m, tr, r, 4, rng, ends);
    agent::update(m, tr, r, &library, 0.02);
  };
  // the first rollout ends with envs 1 and 2 restarted mid-interval (pending at the save)
  const Ends first = {{1, 0}, {6, 1}, {5, 2}}, second = {{2, 3}};
  auto a = agent::make_model<float>(cfg);
  auto ta = agent::make_trainer(a, 4);
  run(a, ta, 10, first);
  run(a, ta, 11, second);
  auto b = agent::make_model<float>(cfg);
  auto tb = agent::make_trainer(b, 4);
  run(b, tb, 10, first);
  CHECK(tb.actor.wm_pending(0, 1) == 1);
  CHECK(tb.actor.wm_pending(0, 2) == 1);
  CHECK(tb.actor.wm_pending(0, 0) == 0);
  agent::save_checkpoint(dir.string(), b, tb);
  auto c = agent::make_model<float>(cfg);
  auto tc = agent::make_trainer(c, 4);
  agent::load_checkpoint(dir.string(), c, tc);
  CHECK(tc.actor.step == 7);
  CHECK(tc.actor.action_history == tb.actor.action_history);
  CHECK(tc.actor.wm_pending == tb.actor.wm_pending);
  run(c, tc, 11, second);
  CHECK(c.arena.values() == a.arena.values());
  CHECK(tc.actor.world_model.deter == ta.actor.world_model.deter);
  CHECK(tc.rng.state() == ta.rng.state());
  // an interval-1 model cannot load it (the world model's action input differs)
  auto one = agent::make_model<float>(slower(1, 7));
  auto t1 = agent::make_trainer(one, 4);
  CHECK_THROWS_AS(agent::load_checkpoint(dir.string(), one, t1), Error);
  std::filesystem::remove_all(dir);
}

TEST_CASE("interval 5 needs a world-model step in every rollout", "[agent][errors][interval]") {
  CHECK_THROWS_WITH(agent::make_model<float>(slower(5, 4)),
                    Catch::Contains("rssm.interval (5) must not exceed ppo.steps_per_env (4)"));
  CHECK_NOTHROW(agent::make_model<float>(slower(5, 5)));
  auto bad = slower(1, 4);
  bad.world_model.interval = 0;
  CHECK_THROWS_WITH(agent::make_model<float>(bad), Catch::Contains("rssm.interval must be >= 1"));
  // the baseline has no world model: the option does not concern it
  auto ppo = slower(5, 4);
  ppo.method = agent::Method::ppo;
  CHECK_NOTHROW(agent::make_model<float>(ppo));
}

namespace {

// CleanRL's shape: no shared encoder, no depth, no command, one 16-unit tanh expert per head
agent::Config separate_networks() {
  agent::Config c;
  c.method = agent::Method::ppo;
  c.inputs.proprio = c.inputs.proprio_frame = 5;
  c.inputs.action = 2;
  c.inputs.command = 0;
  c.inputs.depth.height = c.inputs.depth.width = 0;
  c.proprio_embed = 0;
  c.actor = {.in = 0, .out = 0, .experts = 1, .expert_hidden = {16},
             .activation = nn::Activation::tanh};
  c.critic = {.in = 0, .out = 1, .experts = 1, .expert_hidden = {16},
              .activation = nn::Activation::tanh};
  c.orthogonal_init = true;
  c.use_amp = false;
  c.ppo.steps_per_env = 6;
  c.ppo.mini_batches = 3;
  c.ppo.learning_epochs = 2;
  return c;
}

}  // namespace

TEST_CASE("separate networks: the actor and critic read the normalised observation itself",
          "[agent][separate]") {
  const auto c = separate_networks();
  auto m = agent::make_model<float>(c);
  for (const auto& t : nn::tensor_views(m.arena)) {  // nothing but the two heads and the std
    INFO(t.name);
    CHECK((t.name.rfind("actor.", 0) == 0 || t.name.rfind("critic.", 0) == 0 ||
           t.name.rfind("action.", 0) == 0));
  }
  CHECK(m.cfg.actor.in == 5);
  CHECK(m.cfg.critic.in == 5);
  CHECK(m.arena.value(m.actor.experts[0].linears[0].b).isZero());  // orthogonal init
  const Index n = 4;
  core::Rng rng(2);
  MatX<float> proprio(5, n), empty(0, n), mean(2, n), value(1, n);
  rng.fill_normal(proprio);
  m.proprio_normalizer.update(proprio);
  auto s = agent::make_actor_state(m, n);
  auto ws = agent::make_act_workspace(m, n);
  auto v = [](const MatX<float>& x) { return ConstMatMap<float>(x.data(), x.rows(), x.cols()); };
  agent::policy_step(m, s, {v(proprio), v(empty), v(empty), v(empty)}, empty, true, mean, value,
                     ws);
  // independently: tanh MLPs on (x − μ) / (σ + 0.01)
  MatX<float> x(5, n);
  m.proprio_normalizer.apply(proprio, x);
  auto expert = [&](const nn::Mlp& e) {
    const MatX<float> h =
        ((m.arena.value(e.linears[0].w) * x).colwise() + VecX<float>(m.arena.value(e.linears[0].b)))
            .array()
            .tanh()
            .matrix();
    return MatX<float>(
        (m.arena.value(e.linears[1].w) * h).colwise() + VecX<float>(m.arena.value(e.linears[1].b)));
  };
  CHECK(mean.isApprox(expert(m.actor.experts[0]), 1e-5f));
  CHECK(value.isApprox(expert(m.critic.experts[0]), 1e-5f));
}

TEST_CASE("reward normalisation divides by the running std of the discounted return",
          "[agent][separate]") {
  auto c = separate_networks();
  c.normalize_rewards = true;
  c.reward_clip = 3;
  auto m = agent::make_model<float>(c);
  const Index n = 1;
  auto tr = agent::make_trainer(m, n);
  auto r = agent::make_rollout(m, n);
  core::Rng rng(4);
  MatX<float> proprio(5, n), empty(0, n), actions(2, n);
  auto v = [](const MatX<float>& x) { return ConstMatMap<float>(x.data(), x.rows(), x.cols()); };
  const std::vector<float> rewards{1.0f, 2.0f, -0.5f, 4.0f, 0.25f, 100.0f};
  // Gymnasium's NormalizeReward, computed here in double: G ← γG + r, σ² = var of every G seen
  std::vector<double> seen;
  double g = 0;
  for (Index t = 0; t < 6; ++t) {
    rng.fill_normal(proprio);
    agent::act(m, tr, r, t, {v(proprio), v(empty), v(empty), v(empty)}, actions);
    const std::vector<std::uint8_t> done{std::uint8_t(t == 2)}, none{0};
    agent::record(m, tr, r, t, proprio, empty, MatX<float>::Constant(1, 1, rewards[t]), done, none);
    g = 0.99 * g + rewards[t];
    seen.push_back(g);
    double mean = 0, var = 0;
    for (double x : seen) mean += x / double(seen.size());
    for (double x : seen) var += (x - mean) * (x - mean) / double(seen.size());
    const double expected = std::clamp(rewards[t] / std::sqrt(var + 1e-8), -3.0, 3.0);
    INFO("step " << t);
    CHECK(r.storage.rewards(t, 0) == Approx(expected).epsilon(1e-4));
    CHECK(tr.reward(0) == rewards[t]);  // what the runner logs: unscaled
    if (t == 2) g = 0;  // the return restarts with the episode
  }
  CHECK(r.storage.rewards(0, 0) == 3.0f);  // one return seen: σ = 0, the scaled reward clipped
  // an update runs on sample minibatches (6 samples in 3)
  agent::compute_returns(m, tr, r, {v(proprio), v(empty), v(empty), v(empty)});
  const auto before = m.arena.values();
  const auto stats = agent::update(m, tr, r, nullptr, 0.02);
  CHECK(std::isfinite(stats.value));
  CHECK(m.arena.values() != before);
}

TEST_CASE("the value loss trains the shared encoders unless value_trains_encoders is off",
          "[agent][gradients]") {
  for (bool trains : {true, false}) {
    auto cfg = tiny(agent::Method::ppo);
    cfg.value_trains_encoders = trains;
    auto m = agent::make_model<float>(cfg);
    const Index n = 4;
    auto tr = agent::make_trainer(m, n);
    auto r = agent::make_rollout(m, n);
    core::Rng rng(8);
    collect(m, tr, r, n, rng);
    ad::Tape<float> t;
    const auto batch = whole_rollout(r);
    const auto f = agent::forward(m, t, batch);
    m.arena.zero_grad();
    t.backward(ad::sum(t, f.value));
    double encoder = 0, critic = 0;
    for (const auto& e : m.arena.entries()) {
      const double g = m.arena.grad(m.arena.find(e.name)).squaredNorm();
      if (e.name.rfind("proprio_encoder.", 0) == 0 || e.name.rfind("depth_encoder.", 0) == 0)
        encoder += g;
      if (e.name.rfind("critic.", 0) == 0) critic += g;
    }
    INFO("value_trains_encoders " << trains);
    CHECK(critic > 0);
    CHECK((encoder > 0) == trains);
  }
}

TEST_CASE("rollout_kl: zero for the policy that collected, the update's drift after it",
          "[agent][kl]") {
  for (auto method : {agent::Method::wmloco, agent::Method::ppo}) {
    auto cfg = tiny(method);
    cfg.use_amp = false;
    auto m = agent::make_model<float>(cfg);
    const Index n = 4;
    auto tr = agent::make_trainer(m, n);
    auto r = agent::make_rollout(m, n);
    core::Rng rng(11);
    collect(m, tr, r, n, rng);
    ad::Tape<float> t;
    INFO(agent::name_of(method));
    // rsl_rl's estimator has log(σ'/σ + 1e-5): its floor at no change is A·log(1 + 1e-5)
    const double floor = double(cfg.inputs.action) * std::log1p(1e-5);
    CHECK(agent::rollout_kl(m, r, t) == Approx(floor).margin(1e-7));
    agent::update(m, tr, r, nullptr, 0.02);
    const double kl = agent::rollout_kl(m, r, t);
    // by hand: the whole rollout through the training forward, against the stored policy
    const auto batch = whole_rollout(r);
    t.clear();
    const auto f = agent::forward(m, t, batch);
    const MatX<float> mean = t.value(f.mean);
    const MatX<float> std =
        m.arena.value(m.action_dist.log_std).array().exp().matrix().replicate(1, mean.cols());
    CHECK(kl > floor + 1e-6);
    CHECK(kl == Approx(ppo::mean_gaussian_kl(r.storage.action_mean, r.storage.action_std, mean,
                                             std)).epsilon(1e-6));
  }
}

// ---- warm start ---------------------------------------------------------------------------------

namespace {

// the blind baseline with arbitrary weights and normaliser statistics: nothing at its initial value
agent::Model<float> blind_source(core::Rng& rng) {
  auto c = tiny(agent::Method::ppo);
  c.inputs.depth.height = c.inputs.depth.width = 0;
  auto m = agent::make_model<float>(c);
  rng.fill_normal(m.arena.values(), 0.3f);
  rng.fill_normal(m.proprio_normalizer.mean);
  rng.fill_uniform(m.proprio_normalizer.var, 0.5f, 2.0f);
  m.proprio_normalizer.count = 100;
  return m;
}

// the deterministic mean and the value of one policy step on fresh memory
std::pair<MatX<float>, MatX<float>> act_once(const agent::Model<float>& m, const FakeObs& o) {
  const Index n = o.proprio.cols();
  auto s = agent::make_actor_state(m, n);
  auto ws = agent::make_act_workspace(m, n);
  MatX<float> mean(m.cfg.inputs.action, n), value(1, n), noise;
  agent::policy_step(m, s, o.view(), noise, true, mean, value, ws);
  return {mean, value};
}

}  // namespace

TEST_CASE("warm start: the new model acts as its source, whatever the camera shows",
          "[agent][warm_start]") {
  core::Rng rng(71);
  const auto source = blind_source(rng);
  for (const auto method : {agent::Method::ppo, agent::Method::wmloco}) {
    CAPTURE(agent::name_of(method));
    auto target = agent::make_model<float>(tiny(method));  // 2 experts: the gate is joined too
    agent::warm_start(source, target);
    CHECK(target.proprio_normalizer.mean == source.proprio_normalizer.mean);
    CHECK(target.proprio_normalizer.count == source.proprio_normalizer.count);
    FakeObs o(target.cfg, 5, rng);
    const auto [want_mean, want_value] = act_once(source, o);
    REQUIRE(want_mean.cwiseAbs().maxCoeff() > 0.05f);  // a policy that does something
    for (int image = 0; image < 2; ++image) {
      rng.fill_uniform(o.depth, 0.0f, 1.0f);
      const auto [mean, value] = act_once(target, o);
      CHECK((mean - want_mean).cwiseAbs().maxCoeff() < 1e-5f);
      CHECK((value - want_value).cwiseAbs().maxCoeff() < 1e-5f);
    }
    // the new pathway is alive (fresh weights), only its way into the heads starts closed
    const auto w = target.arena.value(target.arena.find("actor.expert0.l0.w"));
    const Index pe = target.cfg.proprio_features() + target.cfg.inputs.command;
    const Index extra = target.cfg.policy_input() - pe;
    CHECK(w.middleCols(pe, extra).isZero());
    CHECK_FALSE(w.leftCols(pe).isZero());
    CHECK_FALSE(target.arena.value(target.arena.find("depth_encoder.conv0.w")).isZero());
  }
}

TEST_CASE("warm start refuses what cannot be joined, naming it, and changes nothing",
          "[agent][warm_start][errors]") {
  core::Rng rng(72);
  const auto source = blind_source(rng);
  auto refused = [&](agent::Config target_cfg, const std::string& says) {
    auto target = agent::make_model<float>(target_cfg);
    const VecX<float> before = target.arena.values();
    CHECK_THROWS_WITH(agent::warm_start(source, target), Catch::Contains(says));
    CHECK(target.arena.values() == before);
  };
  auto wider = tiny(agent::Method::wmloco);
  wider.actor.expert_hidden = {17};
  refused(wider, "'actor.expert0.l0.w' has 16 outputs in the source, 17 in the new model");
  auto fewer = tiny(agent::Method::wmloco);
  fewer.actor.experts = 1;
  refused(fewer, "'actor.gate.w' has no counterpart in the new model");
  auto more = tiny(agent::Method::wmloco);
  more.critic.experts = 3;
  refused(more, "'critic.gate.w' has 2 outputs in the source, 3 in the new model");
  auto longer = tiny(agent::Method::ppo);
  longer.inputs.proprio = 9;
  refused(longer, "the proprio history has 8 entries in the source, 9");
  auto no_privileged = tiny(agent::Method::ppo);
  no_privileged.inputs.privileged = 0;
  refused(no_privileged, "input block 'privileged' (2 inputs of 'critic.");
  // a source that sees depth cannot start a blind model
  auto seeing = agent::make_model<float>(tiny(agent::Method::ppo));
  auto blind_cfg = tiny(agent::Method::ppo);
  blind_cfg.inputs.depth.height = blind_cfg.inputs.depth.width = 0;
  auto blind = agent::make_model<float>(blind_cfg);
  CHECK_THROWS_WITH(agent::warm_start(seeing, blind), Catch::Contains("depth_encoder"));
}

TEST_CASE("data-parallel minibatches: one process's shuffle, or as many envs of every rank",
          "[agent][dist]") {
  const Index T = 3, envs = 8;
  const core::Shard one{0, envs, envs}, rank1{4, 4, envs};
  for (const bool recurrent : {true, false}) {
    core::Rng a(5), b(5);
    // one process: the plain shuffles of ppo, whatever per_rank says
    const auto plain = agent::detail::minibatch_columns(recurrent, T, one, 2, true, a);
    const auto direct = recurrent ? ppo::env_minibatches(envs, 2, b)
                                  : ppo::sample_minibatches(T * envs, 2, b);
    for (std::size_t k = 0; k < plain.size(); ++k) {
      auto expected = direct[k];
      if (recurrent) {
        expected.clear();
        for (Index t = 0; t < T; ++t)
          for (Index e : direct[k]) expected.push_back(t * envs + e);
      }
      CHECK(plain[k] == expected);
    }
    // two ranks, per_rank: every minibatch holds half of each rank's columns
    core::Rng c(5);
    const auto balanced = agent::detail::minibatch_columns(recurrent, T, rank1, 2, true, c);
    std::vector<Index> all;
    for (const auto& mb : balanced) {
      std::vector<Index> columns, positions;
      agent::detail::local_part(mb, rank1, columns, positions);
      CHECK(columns.size() == mb.size() / 2);
      all.insert(all.end(), mb.begin(), mb.end());
    }
    std::sort(all.begin(), all.end());
    for (std::size_t i = 0; i < all.size(); ++i) CHECK(all[i] == Index(i));  // each column once
  }
}
