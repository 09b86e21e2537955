#include <cmath>

#include <catch2/catch.hpp>

#include <wmloco/nn/adam.hpp>
#include <wmloco/rssm.hpp>

using namespace wmloco;
namespace ad = wmloco::autodiff;

namespace {

rssm::Config tiny_config(rssm::Latent latent = rssm::Latent::gaussian) {
  rssm::Config c;
  c.latent = latent;
  c.deter = 6;
  c.stoch = 3;
  c.groups = 2;
  c.classes = 3;
  c.hidden = 5;
  c.embed = 4;
  c.action = 2;
  c.proprio = 3;
  c.depth.height = 4;
  c.depth.width = 4;
  c.depth.stage_channels = {2};
  c.decoder_hidden = {5};
  c.feature_hidden = {4};
  c.feature = 3;
  return c;
}

// a fixed random sequence: T steps of B samples, with an episode start for sample 0 at step 1
template <class S>
struct Sequence {
  Index T = 3, B = 2;
  std::vector<MatX<S>> embeds;
  MatX<S> actions, starts, proprio, depth, reward;
  Sequence(const rssm::Config& c, std::uint64_t seed) {
    core::Rng rng(seed);
    for (Index k = 0; k < T; ++k) {
      MatX<S> e(c.embed, B);
      rng.fill_normal(e);
      embeds.push_back(e);
    }
    actions.resize(c.action_input(), T * B);
    proprio.resize(c.proprio, T * B);
    depth.resize(c.depth_size(), T * B);
    reward.resize(1, T * B);
    rng.fill_normal(actions);
    rng.fill_normal(proprio);
    rng.fill_uniform(depth, S(0), S(1));
    rng.fill_normal(reward);
    starts = MatX<S>::Zero(1, T * B);
    starts(0, 1 * B + 0) = 1;
  }
};

template <class S>
rssm::LossTerms build_loss(const rssm::Config& c, ad::Tape<S>& t, nn::ParamArena<S>& arena,
                           const rssm::Weights& w, const Sequence<S>& seq,
                           std::uint64_t noise_seed) {
  core::Rng rng(noise_seed);
  MatX<S> noise(c.noise_size(), seq.T * seq.B);
  rssm::draw_noise(c, noise, rng);
  std::vector<ad::Var> embeds;
  for (const auto& e : seq.embeds) embeds.push_back(t.constant(e));
  const auto init = rssm::initial_state(c, t, arena, w, seq.B);
  const auto u = rssm::unroll(c, t, arena, w, init, std::span<const ad::Var>(embeds),
                              t.constant(seq.actions), t.constant(seq.starts), noise);
  return rssm::world_model_loss(
      c, t, arena, w, u,
      rssm::Targets{t.constant(seq.proprio), t.constant(seq.depth), t.constant(seq.reward)});
}

// weights drawn N(0, 0.3²) in every tensor (non-zero h₀ and LayerNorm affine too) and a fixed
// sequence
struct RandomModel {
  nn::ParamArena<double> arena;
  rssm::Weights w;
  Sequence<double> seq;
  RandomModel(const rssm::Config& c, std::uint64_t weight_seed, std::uint64_t sequence_seed)
      : w(random_weights(c, arena, weight_seed)), seq(c, sequence_seed) {}
  rssm::LossTerms loss(const rssm::Config& c, ad::Tape<double>& t, std::uint64_t noise_seed) {
    return build_loss(c, t, arena, w, seq, noise_seed);
  }

 private:
  static rssm::Weights random_weights(const rssm::Config& c, nn::ParamArena<double>& arena,
                                      std::uint64_t seed) {
    core::Rng init(seed);
    auto w = rssm::make_weights(c, arena, "wm", init);
    init.fill_normal(arena.values(), 0.3);
    return w;
  }
};

}  // namespace

TEST_CASE("the world-model loss gradient matches central differences in every tensor",
          "[rssm][gradcheck]") {
  for (double free_nats : {0.0, 0.05}) {
    auto c = tiny_config();
    c.free_nats = free_nats;
    RandomModel r(c, 7, 3);
    auto& arena = r.arena;
    ad::Tape<double> t;
    arena.zero_grad();
    t.backward(r.loss(c, t, 11).total);
    const VecX<double> analytic = arena.grads();
    auto loss_at = [&]() {
      t.clear();
      return t.scalar(r.loss(c, t, 11).total);
    };
    // every tensor: its first and last element and a middle one
    for (const auto& e : arena.entries())
      for (Index i : {e.offset, e.offset + e.rows * e.cols / 2, e.offset + e.rows * e.cols - 1}) {
        double& x = arena.values()[i];
        const double keep = x, h = 1e-6;
        x = keep + h;
        const double up = loss_at();
        x = keep - h;
        const double down = loss_at();
        x = keep;
        const double numeric = (up - down) / (2 * h);
        const double err = std::abs(numeric - analytic[i]) / std::max(1.0, std::abs(numeric));
        INFO(e.name << "[" << i - e.offset << "] analytic " << analytic[i] << " numeric "
                    << numeric);
        CHECK(err < 1e-5);
      }
  }
}

TEST_CASE("KL balancing with equal scales has the gradient of the plain β·KL", "[rssm][kl]") {
  // balancing is not the gradient of its own value (the stop-gradients make it a different
  // vector field), so it is checked against the finite-difference-checked plain loss: with
  // dyn = rep = β the two gradients must coincide
  auto plain = tiny_config();
  plain.beta = 0.7;
  auto balanced = plain;
  balanced.kl_balancing = true;
  balanced.dyn_scale = balanced.rep_scale = 0.7;
  RandomModel r(plain, 4, 5);
  ad::Tape<double> t;
  r.arena.zero_grad();
  const auto lp = r.loss(plain, t, 2);
  t.backward(lp.total);
  const VecX<double> g_plain = r.arena.grads();
  const double v_plain = t.scalar(lp.total), kl_plain = t.scalar(lp.kl);
  t.clear();
  r.arena.zero_grad();
  const auto lb = r.loss(balanced, t, 2);
  t.backward(lb.total);
  CHECK((r.arena.grads() - g_plain).cwiseAbs().maxCoeff() < 1e-12);
  CHECK(t.scalar(lb.total) == Approx(v_plain + 0.7 * kl_plain));  // dyn + rep count the KL twice
  CHECK(t.scalar(lb.kl_dyn) == Approx(t.scalar(lb.kl_rep)));
}

TEST_CASE("free nats floor the objective's KL, never the reported one", "[rssm][kl]") {
  auto plain = tiny_config();
  RandomModel r(plain, 5, 3);
  ad::Tape<double> t;
  const auto lp = r.loss(plain, t, 2);
  const double kl = t.scalar(lp.kl);
  CHECK(t.scalar(lp.kl_raw) == kl);
  REQUIRE(kl > 0);
  for (bool balancing : {false, true}) {
    auto floored = plain;
    floored.kl_balancing = balancing;
    floored.free_nats = 1e3 * kl;  // above every sample's KL: the floor binds everywhere
    t.clear();
    const auto lf = r.loss(floored, t, 2);
    CHECK(t.scalar(lf.kl_raw) == Approx(kl).epsilon(1e-12));
    if (!balancing) CHECK(t.scalar(lf.kl) == Approx(floored.free_nats));
    else CHECK(t.scalar(lf.kl_dyn) == Approx(floored.free_nats));
  }
}

TEST_CASE("an episode start resets the state to the learned initial one", "[rssm][reset]") {
  const auto c = tiny_config();
  nn::ParamArena<double> arena;
  core::Rng init(1);
  const auto w = rssm::make_weights(c, arena, "wm", init);
  init.fill_normal(arena.values(), 0.3);
  ad::Tape<double> t;
  MatX<double> e(c.embed, 1), a(c.action_input(), 1), garbage_h(c.deter, 1), garbage_z(c.stoch, 1);
  init.fill_normal(e);
  init.fill_normal(a);
  init.fill_normal(garbage_h, 5.0);
  init.fill_normal(garbage_z, 5.0);
  MatX<double> noise(c.noise_size(), 1);
  init.fill_normal(noise);
  // a start after an arbitrary state …
  const auto after = rssm::observe_step(
      c, t, arena, w, rssm::TapeState{t.constant(garbage_h), t.constant(garbage_z)}, t.constant(a),
      t.constant(e), t.constant(MatX<double>::Ones(1, 1)), noise);
  // … equals the first step of a fresh episode with zero previous action
  const auto fresh = rssm::observe_step(c, t, arena, w, rssm::initial_state(c, t, arena, w, 1),
                                        t.constant(MatX<double>::Zero(c.action_input(), 1)),
                                        t.constant(e), t.constant(MatX<double>::Zero(1, 1)), noise);
  CHECK((MatX<double>(t.value(after.state.deter)) - t.value(fresh.state.deter)).norm() < 1e-12);
  CHECK((MatX<double>(t.value(after.state.stoch)) - t.value(fresh.state.stoch)).norm() < 1e-12);
}

TEST_CASE("the categorical latent is one-hot per group with straight-through gradients",
          "[rssm][categorical]") {
  const auto c = tiny_config(rssm::Latent::categorical);
  ad::Tape<double> t;
  core::Rng rng(9);
  MatX<double> logits(c.stats_size(), 4);
  rng.fill_normal(logits);
  const auto x = t.input(logits);
  MatX<double> uniform(c.noise_size(), 4);
  rssm::draw_noise(c, uniform, rng);
  const auto z = rssm::sample(c, t, x, uniform);
  const MatX<double> zv = t.value(z);
  for (Index b = 0; b < 4; ++b)
    for (Index g = 0; g < c.groups; ++g) {
      CHECK(zv.col(b).segment(g * c.classes, c.classes).sum() == Approx(1.0));
      CHECK(zv.col(b).segment(g * c.classes, c.classes).maxCoeff() == Approx(1.0));
    }
  // straight-through: d z / d logits equals d probs / d logits
  MatX<double> seed(c.stats_size(), 4);
  rng.fill_normal(seed);
  t.backward(z, seed);
  const MatX<double> through = t.grad(x);
  ad::Tape<double> t2;
  const auto x2 = t2.input(logits);
  t2.backward(rssm::categorical_probs(c, t2, x2), seed);
  CHECK((through - MatX<double>(t2.grad(x2))).norm() < 1e-12);
  // KL of identical logits is zero, and positive otherwise
  ad::Tape<double> t3;
  MatX<double> other = logits;
  other(0, 0) += 1.0;
  const MatX<double> same =
      t3.value(rssm::kl_divergence(c, t3, t3.constant(logits), t3.constant(logits)));
  const MatX<double> diff =
      t3.value(rssm::kl_divergence(c, t3, t3.constant(logits), t3.constant(other)));
  CHECK(same.cwiseAbs().maxCoeff() < 1e-12);
  CHECK(diff(0, 0) > 1e-4);
}

TEST_CASE(
    "the RSSM learns a hidden-phase sequence: reconstruction falls and the prior "
    "catches up with the posterior",
    "[rssm][learning]") {
  // o_t = (sin(ωt + φ), cos(ωt + φ)) with a random phase per sequence: the posterior sees o_t;
  // the prior can predict z_t only if h_t has carried the phase forward
  rssm::Config c;
  c.deter = 32;
  c.hidden = 32;
  c.stoch = 4;
  c.embed = 2;
  c.action = 1;
  c.proprio = 2;
  c.depth.height = 4;
  c.depth.width = 4;
  c.depth.stage_channels = {2};
  c.decoder_hidden = {32};
  c.feature_hidden = {8};
  c.feature = 4;
  nn::ParamArena<float> arena;
  core::Rng rng(2026);
  const auto w = rssm::make_weights(c, arena, "wm", rng);
  auto adam = nn::make_adam_state(arena);
  nn::AdamConfig opt;
  opt.lr = 3e-3;
  const Index T = 16, B = 16;
  const float omega = 0.6f;
  ad::Tape<float> t;
  double prior_mse = 0;
  auto run = [&](bool train, core::Rng& data) {
    MatX<float> obs(2, T * B);
    for (Index b = 0; b < B; ++b) {
      const float phase = data.uniform(0.0f, 6.2831853f);
      for (Index k = 0; k < T; ++k) {
        obs(0, k * B + b) = std::sin(omega * float(k) + phase);
        obs(1, k * B + b) = std::cos(omega * float(k) + phase);
      }
    }
    t.clear();
    std::vector<ad::Var> embeds;
    const auto o = t.constant(obs);
    for (Index k = 0; k < T; ++k) embeds.push_back(ad::slice_cols(t, o, k * B, B));
    MatX<float> starts = MatX<float>::Zero(1, T * B);
    starts.leftCols(B).setOnes();
    MatX<float> noise(c.noise_size(), T * B);
    rssm::draw_noise(c, noise, data);
    const auto u = rssm::unroll(c, t, arena, w, rssm::initial_state(c, t, arena, w, B),
                                std::span<const ad::Var>(embeds),
                                t.constant(MatX<float>::Zero(1, T * B)), t.constant(starts), noise);
    const auto l = rssm::world_model_loss(
        c, t, arena, w, u,
        rssm::Targets{o, t.constant(MatX<float>::Zero(c.depth_size(), T * B)),
                      t.constant(MatX<float>::Zero(1, T * B))});
    if (train) {
      arena.zero_grad();
      t.backward(l.total);
      nn::clip_grad_norm(arena, 100.0f);
      nn::adam_step(opt, adam, arena);
    }
    // open-loop one-step prediction from the prior mean, after a few steps of context
    const auto open_loop = rssm::decode(
        c, t, arena, w, rssm::TapeState{u.deter, ad::slice_rows(t, u.prior, 0, c.stoch)});
    prior_mse = t.scalar(ad::mse(t, ad::slice_cols(t, open_loop.proprio, 4 * B, (T - 4) * B),
                                 ad::slice_cols(t, o, 4 * B, (T - 4) * B)));
    return std::pair{t.scalar(l.proprio), t.scalar(l.kl)};
  };
  core::Rng eval_data(99);
  const auto [mse0, kl0] = run(false, eval_data);
  core::Rng train_data(1);
  for (int it = 0; it < 600; ++it) run(true, train_data);
  core::Rng eval_again(99);
  const auto [mse1, kl1] = run(false, eval_again);
  INFO("proprio MSE " << mse0 << " -> " << mse1 << ", KL " << kl0 << " -> " << kl1
                      << ", open-loop prior MSE " << prior_mse);
  // bounds hold for init seeds 1-4 and 2026 (all land at MSE 0.03-0.05, KL ratio 0.2-0.31);
  // the signal's variance is 0.5 per feature, what a model without memory would score
  CHECK(mse1 < 0.08);
  CHECK(mse1 < 0.15 * mse0);
  CHECK(kl1 < 0.4 * kl0);
  CHECK(prior_mse < 0.1);
}

TEST_CASE("the tape-free observe step equals the tape's for the same noise", "[rssm][inference]") {
  for (auto latent : {rssm::Latent::gaussian, rssm::Latent::categorical}) {
    const auto c = tiny_config(latent);
    nn::ParamArena<float> arena;
    core::Rng init(8);
    const auto w = rssm::make_weights(c, arena, "wm", init);
    init.fill_normal(arena.values(), 0.3f);
    const Index n = 5;
    auto state = rssm::make_state(c, arena, w, n);
    auto ws = rssm::make_workspace<float>(c, w, n);
    ad::Tape<float> t;
    auto tape_state = rssm::initial_state(c, t, arena, w, n);
    for (int step = 0; step < 3; ++step) {
      MatX<float> e(c.embed, n), a(c.action_input(), n), noise(c.noise_size(), n);
      init.fill_normal(e);
      init.fill_normal(a);
      rssm::draw_noise(c, noise, init);
      const auto s = rssm::observe_step(c, t, arena, w, tape_state, t.constant(a), t.constant(e),
                                        t.constant(MatX<float>::Zero(1, n)), noise);
      tape_state = s.state;
      rssm::observe(c, arena, w, state, a, e, noise, false, ws);
      CHECK((state.deter - MatX<float>(t.value(s.state.deter))).cwiseAbs().maxCoeff() < 1e-5f);
      CHECK((state.stoch - MatX<float>(t.value(s.state.stoch))).cwiseAbs().maxCoeff() < 1e-5f);
    }
    MatX<float> f(c.feature, n);
    rssm::features(c, arena, w, state.deter, f, ws);
    const MatX<float> f_tape = t.value(rssm::features(c, t, arena, w, tape_state.deter));
    CHECK((f - f_tape).cwiseAbs().maxCoeff() < 1e-5f);
  }
}
