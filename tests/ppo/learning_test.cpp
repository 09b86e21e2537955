#include <algorithm>
#include <cmath>

#include <catch2/catch.hpp>

#include <wmloco/nn/adam.hpp>
#include <wmloco/nn/gaussian.hpp>
#include <wmloco/nn/mlp.hpp>
#include <wmloco/ppo.hpp>

using namespace wmloco;
namespace ad = wmloco::autodiff;

namespace {

// a point mass on a line that must come to rest at the origin: state (x, v), action = force
struct PointMass {
  static constexpr double dt = 0.1;
  static constexpr int horizon = 40;
  MatX<float> state;  // [2 × N]
  std::vector<int> age;
  core::Rng rng;
  explicit PointMass(Index n, std::uint64_t seed)
      : state(2, n), age(static_cast<std::size_t>(n)), rng(seed) {
    for (Index e = 0; e < n; ++e) reset(e);
  }
  void reset(Index e) {
    state(0, e) = rng.uniform(-1.0f, 1.0f);
    state(1, e) = 0;
    age[static_cast<std::size_t>(e)] = 0;
  }
  // returns the reward; sets done on the time limit
  float step(Index e, float action, bool& time_out) {
    const float a = std::clamp(action, -1.0f, 1.0f);
    state(1, e) += float(dt) * a;
    state(0, e) += float(dt) * state(1, e);
    const float x = state(0, e), v = state(1, e);
    const float r = -(x * x + 0.1f * v * v + 0.01f * a * a);
    time_out = ++age[static_cast<std::size_t>(e)] >= horizon;
    return r;
  }
};

}  // namespace

TEST_CASE("PPO learns to bring a point mass to rest at the origin", "[ppo][learning]") {
  // measured for seeds 1–5 (init, env, sampling): the mean reward per step goes from −0.31…−0.67
  // (the initial policy) to −0.050…−0.065 after 150 iterations; doing nothing scores ≈ −0.33
  const Index N = 64;
  ppo::Config cfg;
  cfg.steps_per_env = 24;
  cfg.mini_batches = 4;
  cfg.learning_rate = 3e-3;
  nn::ParamArena<float> arena;
  core::Rng init(1);
  const auto actor = nn::make_mlp(arena, "actor", nn::MlpConfig{2, {32, 32}, 1}, init);
  const auto critic = nn::make_mlp(arena, "critic", nn::MlpConfig{2, {32, 32}, 1}, init);
  const auto dist = nn::make_diag_gaussian(arena, "std", nn::GaussianConfig{1, 0.5});
  auto adam_state = nn::make_adam_state(arena);
  nn::AdamConfig adam;
  adam.lr = cfg.learning_rate;
  auto actor_ws = nn::make_workspace<float>(actor, N);
  auto critic_ws = nn::make_workspace<float>(critic, N);
  PointMass env(N, 2);
  ppo::Storage<float> st(cfg.steps_per_env, N, {2}, 1);
  core::Rng rng(3);
  ad::Tape<float> t;
  auto mean_reward = [&](bool train) {
    for (Index k = 0; k < cfg.steps_per_env; ++k) {
      auto obs = st.observation_block(0, k);
      obs = env.state;
      auto mean = st.block(st.action_mean, k, N);
      nn::forward(arena, actor, obs, mean, actor_ws);
      MatX<float> value(1, N);
      nn::forward(arena, critic, obs, value, critic_ws);
      st.values.row(k) = value;
      auto a = st.action_block(k);
      nn::sample(arena, dist, mean, a, rng);
      st.block(st.action_std, k, N).setConstant(std::exp(arena.value(dist.log_std)(0, 0)));
      RowVecX<float> lp(N);
      nn::log_prob(arena, dist, mean, a, lp);
      st.log_probs.row(k) = lp;
      for (Index e = 0; e < N; ++e) {
        bool time_out = false;
        st.rewards(k, e) = env.step(e, a(0, e), time_out);
        st.dones(k, e) = st.time_outs(k, e) = time_out;
        if (time_out) env.reset(e);
      }
    }
    const double mean_r = st.rewards.cast<double>().mean();
    if (!train) return mean_r;
    MatX<float> last(1, N);
    nn::forward(arena, critic, env.state, last, critic_ws);
    ppo::bootstrap_time_outs(0.99f, st.rewards, st.values, st.time_outs);
    ppo::compute_gae(0.99f, 0.95f, true, st.rewards, st.dones, st.values, last, st.returns,
                     st.advantages);
    for (Index epoch = 0; epoch < cfg.learning_epochs; ++epoch)
      for (const auto& pick : ppo::env_minibatches(N, cfg.mini_batches, rng)) {
        const Index B = static_cast<Index>(pick.size()), cols = cfg.steps_per_env * B;
        MatX<float> obs(2, cols), act(1, cols), old_lp(1, cols), adv(1, cols), ret(1, cols),
            old_v(1, cols), old_mean(1, cols), old_std(1, cols);
        for (Index k = 0; k < cfg.steps_per_env; ++k)
          for (Index j = 0; j < B; ++j) {
            const Index e = pick[static_cast<std::size_t>(j)], c = k * B + j, src = k * N + e;
            obs.col(c) = st.observations[0].col(src);
            act(0, c) = st.actions(0, src);
            old_mean(0, c) = st.action_mean(0, src);
            old_std(0, c) = st.action_std(0, src);
            old_lp(0, c) = st.log_probs(k, e);
            adv(0, c) = st.advantages(k, e);
            ret(0, c) = st.returns(k, e);
            old_v(0, c) = st.values(k, e);
          }
        t.clear();
        const auto x = t.view(obs);
        const auto mean = nn::forward(t, arena, actor, x);
        const auto terms = ppo::ppo_loss(
            cfg, t, nn::log_prob(t, arena, dist, mean, t.view(act)),
            nn::forward(t, arena, critic, x), nn::entropy(t, arena, dist),
            ppo::LossTargets<float>{t.view(old_lp), t.view(adv), t.view(ret), t.view(old_v)});
        const MatX<float> new_mean = t.value(mean);
        const MatX<float> new_std =
            MatX<float>::Constant(1, cols, std::exp(arena.value(dist.log_std)(0, 0)));
        adam.lr = ppo::adapt_learning_rate(
            cfg, adam.lr, ppo::mean_gaussian_kl(old_mean, old_std, new_mean, new_std));
        arena.zero_grad();
        t.backward(terms.total);
        nn::clip_grad_norm(arena, float(cfg.max_grad_norm));
        nn::adam_step(adam, adam_state, arena);
      }
    return mean_r;
  };
  const double first = mean_reward(true);
  for (int it = 0; it < 150; ++it) mean_reward(true);
  double last = 0;
  for (int k = 0; k < 5; ++k) last += mean_reward(false) / 5;
  INFO("mean reward per step " << first << " -> " << last);
  CHECK(first < -0.15);
  CHECK(last > -0.08);
}
