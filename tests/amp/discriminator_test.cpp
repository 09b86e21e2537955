#include <catch2/catch.hpp>

#include "support/fixture.hpp"
#include <wmloco/amp.hpp>
#include <wmloco/nn/adam.hpp>

using namespace wmloco;
namespace ad = wmloco::autodiff;

namespace {
template <class S>
amp::Discriminator<S> fixture_discriminator(nn::ParamArena<S>& arena, const test::Fixture& f) {
  core::Rng rng(0);
  auto d = amp::make_discriminator(amp::DiscriminatorConfig{3, {8, 5}}, arena, "amp", rng);
  for (std::size_t i = 0; i < d.net.linears.size(); ++i) {
    arena.value(d.net.linears[i].w) = test::get(f, "w" + std::to_string(i)).cast<S>();
    arena.value(d.net.linears[i].b) = test::get(f, "b" + std::to_string(i)).cast<S>();
  }
  return d;
}
double rel_err(const MatX<double>& a, const MatX<double>& b) {
  return (a - b).cwiseAbs().maxCoeff() / std::max(1e-6, b.cwiseAbs().maxCoeff());
}
}  // namespace

TEST_CASE("the LSGAN loss with gradient penalty matches PyTorch's double backward",
          "[amp][discriminator]") {
  const auto f = test::load_fixture("tests/amp/data/amp_loss.txt");
  nn::ParamArena<float> arena;
  const auto d = fixture_discriminator(arena, f);
  ad::Tape<float> t;
  const auto expert = t.constant(test::get(f, "expert").cast<float>());
  const auto policy = t.constant(test::get(f, "policy").cast<float>());
  const auto out = amp::forward(t, arena, d, expert, true);
  CHECK(rel_err(MatX<float>(t.value(out.input_gradient)).cast<double>(),
                test::get(f, "input_gradient")) < 1e-4);
  const auto l = amp::discriminator_loss(t, arena, d, expert, policy);
  arena.zero_grad();
  t.backward(l.total);
  CHECK(t.scalar(l.expert) == Approx(test::get(f, "expert_loss")(0, 0)).epsilon(1e-4));
  CHECK(t.scalar(l.policy) == Approx(test::get(f, "policy_loss")(0, 0)).epsilon(1e-4));
  CHECK(t.scalar(l.gradient_penalty) == Approx(test::get(f, "grad_pen")(0, 0)).epsilon(1e-4));
  CHECK(t.scalar(l.total) == Approx(test::get(f, "loss")(0, 0)).epsilon(1e-4));
  for (std::size_t i = 0; i < d.net.linears.size(); ++i) {
    INFO("layer " << i);
    CHECK(rel_err(MatX<float>(arena.grad(d.net.linears[i].w)).cast<double>(),
                  test::get(f, "dw" + std::to_string(i))) < 1e-4);
    CHECK(rel_err(MatX<float>(arena.grad(d.net.linears[i].b)).cast<double>(),
                  test::get(f, "db" + std::to_string(i))) < 1e-4);
  }
}

TEST_CASE("the input gradient of the discriminator matches central differences",
          "[amp][discriminator]") {
  nn::ParamArena<double> arena;
  core::Rng rng(3);
  const auto d = amp::make_discriminator(amp::DiscriminatorConfig{4, {16, 8}}, arena, "amp", rng);
  MatX<double> x(8, 5);
  rng.fill_normal(x);
  ad::Tape<double> t;
  const MatX<double> g = t.value(amp::forward(t, arena, d, t.constant(x), true).input_gradient);
  auto score = [&](const MatX<double>& at) {
    t.clear();
    return MatX<double>(t.value(amp::forward(t, arena, d, t.constant(at), false).score));
  };
  for (Index i = 0; i < x.rows(); ++i) {
    MatX<double> up = x, down = x;
    up.row(i).array() += 1e-6;
    down.row(i).array() -= 1e-6;
    const MatX<double> numeric = (score(up) - score(down)) / 2e-6;
    CHECK((numeric.row(0) - g.row(i)).cwiseAbs().maxCoeff() < 1e-6);
  }
}

TEST_CASE("the style reward is scale·max(0, 1 − ¼(D − 1)²) and training separates the data",
          "[amp][discriminator]") {
  nn::ParamArena<float> arena;
  core::Rng rng(5);
  auto cfg = amp::DiscriminatorConfig{2, {32, 32}};
  cfg.reward_scale = 2.0;
  cfg.gradient_penalty = 0.1;  // λ = 10 keeps D too smooth to split these clouds in 400 steps
  auto d = amp::make_discriminator(cfg, arena, "amp", rng);
  d.normalizer = nn::Normalizer<float>(2);  // identity statistics: mean 0, var 1
  d.normalizer.eps = 0;
  // expert pairs move forward (s′ = s + 0.5), policy pairs move backward
  auto pairs = [&](float step, Index n) {
    MatX<float> p(4, n);
    for (Index b = 0; b < n; ++b) {
      const float a = rng.normal<float>(), c = rng.normal<float>();
      p.col(b) << a, c, a + step, c + step;
    }
    return p;
  };
  auto adam = nn::make_adam_state(arena);
  nn::AdamConfig opt;
  opt.lr = 1e-3;
  ad::Tape<float> t;
  double first = 0, last = 0;
  for (int it = 0; it < 400; ++it) {
    t.clear();
    const auto l = amp::discriminator_loss(t, arena, d, t.constant(pairs(0.5f, 64)),
                                           t.constant(pairs(-0.5f, 64)));
    arena.zero_grad();
    t.backward(l.total);
    nn::adam_step(opt, adam, arena);
    (it == 0 ? first : last) = t.scalar(l.total);
  }
  INFO("loss " << first << " -> " << last);
  CHECK(last < 0.5 * first);
  auto ws = nn::make_workspace<float>(d.net, 64);
  MatX<float> r_expert(1, 64), r_policy(1, 64);
  amp::style_reward(arena, d, pairs(0.5f, 64), r_expert, ws);
  amp::style_reward(arena, d, pairs(-0.5f, 64), r_policy, ws);
  CHECK(r_expert.mean() > 0.8f * 2.0f);
  CHECK(r_policy.mean() < 0.2f * 2.0f);
  CHECK(r_policy.minCoeff() >= 0.0f);
  CHECK(r_expert.maxCoeff() <= 2.0f);
}

TEST_CASE("expert pairs interpolate the clip at the control period", "[amp][expert]") {
  // joints moving at constant velocities b_j at 30 fps (not the control rate): interpolation
  // between frames is exact, so the second half must equal the first advanced by b·dt
  amp::MotionClip clip = amp::make_walking_clip();
  clip.fps = 30;
  VecX<double> b(12);
  for (Index j = 0; j < 12; ++j) b(j) = 0.1 * double(j + 1);
  for (Index f = 0; f < clip.frames(); ++f) {
    clip.root_position.col(f) << 0.5 * double(f) / clip.fps, 0, 0.78;
    clip.joint_position.col(f) = b * (double(f) / clip.fps);
  }
  const auto lib = amp::make_library({clip});
  REQUIRE(lib.state_size == 30);
  core::Rng rng(1);
  MatX<double> pairs(60, 200);
  amp::sample_pairs(lib, 0.02, pairs, rng);
  for (Index k = 0; k < pairs.cols(); ++k) {
    CHECK((pairs.col(k).segment(30, 12) - pairs.col(k).head(12) - 0.02 * b).norm() < 1e-9);
    CHECK((pairs.col(k).segment(18, 12) - b).norm() < 1e-9);  // joint velocity
    CHECK(pairs(12, k) == Approx(0.5));                       // base forward speed
  }
  // the sampled times spread over the clip
  CHECK(pairs.row(0).minCoeff() < 0.2 * b(0) * clip.duration());
  CHECK(pairs.row(0).maxCoeff() > 0.8 * b(0) * clip.duration());
  CHECK_THROWS_AS(amp::sample_pairs(lib, 10.0, pairs, rng), Error);
}
