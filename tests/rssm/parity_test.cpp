// Parity with PyTorch 1.13: fixtures written by tools/torch_reference/make_rssm_fixtures.py, an
// independent PyTorch model of the same RSSM (weights and inputs float32-exact, reference in
// float64, the posterior noise exported so both sides draw the same latents). Every tensor must
// agree in norm, ‖ours − ref‖ ≤ tol · ‖ref‖: tol 1e-4 in float (the bar; measured
// worst 6e-7) and 1e-12 in double (measured worst 1e-15), where only rounding may separate the
// two implementations.
#include <span>
#include <string>
#include <type_traits>
#include <utility>
#include <vector>

#include <catch2/catch.hpp>

#include "support/fixture.hpp"
#include <wmloco/rssm.hpp>

using namespace wmloco;
namespace ad = wmloco::autodiff;

namespace {

// the sizes of make_rssm_fixtures.py; the depth decoder maps 1 × 1 → 2 × 2 → 5 × 4, the last
// transposed convolution with output padding (1, 0)
rssm::Config parity_config() {
  rssm::Config c;
  c.deter = 12;
  c.stoch = 6;
  c.hidden = 8;
  c.embed = 5;
  c.action = 3;
  c.proprio = 4;
  c.depth.height = 5;
  c.depth.width = 4;
  c.depth.stage_channels = {2, 4};
  c.decoder_hidden = {8};
  c.feature_hidden = {8};
  c.feature = 4;
  return c;
}

template <class S>
constexpr double tolerance = std::is_same_v<S, float> ? 1e-4 : 1e-12;

template <class S, class A>
void require_close(const std::string& what, const A& ours_expr, const MatX<double>& ref) {
  const MatX<double> ours = ours_expr.template cast<double>();
  INFO(what);
  REQUIRE(ours.rows() == ref.rows());
  REQUIRE(ours.cols() == ref.cols());
  const double err = (ours - ref).norm(), scale = ref.norm();
  INFO("|ours - ref| " << err << ", |ref| " << scale);
  CHECK(err <= tolerance<S> * scale);  // a zero reference (the unused feature head) needs zero
}

// the fixture's weights in a fresh arena: the same tensor names and shapes on both sides
template <class S>
rssm::Weights load_weights(const rssm::Config& c, nn::ParamArena<S>& arena) {
  const auto fx = test::load_fixture("tests/rssm/data/weights.txt");
  core::Rng rng(1);
  const auto w = rssm::make_weights(c, arena, "wm", rng);
  REQUIRE(arena.entries().size() == fx.size());
  for (const auto& e : arena.entries()) {
    const auto& m = test::get(fx, e.name);
    INFO("tensor " << e.name);
    REQUIRE(m.rows() == e.rows);
    REQUIRE(m.cols() == e.cols);
    arena.value(arena.find(e.name)) = m.template cast<S>();
  }
  return w;
}

}  // namespace

TEMPLATE_TEST_CASE("parity: one observe step with a reset, the decoders and the feature head",
                   "[rssm][parity]", float, double) {
  using S = TestType;
  const auto c = parity_config();
  nn::ParamArena<S> arena;
  const auto w = load_weights(c, arena);
  const auto fx = test::load_fixture("tests/rssm/data/observe_step.txt");
  const auto in = [&](const char* name) { return MatX<S>(test::get(fx, name).cast<S>()); };
  const auto ref = [&](const char* name) -> const MatX<double>& { return test::get(fx, name); };
  const MatX<S> noise = in("eps"), start = in("start");
  ad::Tape<S> t;
  const auto step = rssm::observe_step(
      c, t, arena, w, {t.constant(in("h_prev")), t.constant(in("z_prev"))},
      t.constant(in("action")), t.constant(in("embed")), t.constant(start), noise);
  const auto close = [&](const char* name, ad::Var v) {
    require_close<S>(name, t.value(v), ref(name));
  };
  const auto stats = [&](ad::Var v, bool std_dev) {
    const auto part = ad::slice_rows(t, v, std_dev ? c.stoch : 0, c.stoch);
    return std_dev ? rssm::gaussian_std(c, t, part) : part;
  };
  close("h", step.state.deter);
  close("z", step.state.stoch);
  close("prior_mean", stats(step.prior, false));
  close("prior_std", stats(step.prior, true));
  close("posterior_mean", stats(step.posterior, false));
  close("posterior_std", stats(step.posterior, true));
  const auto rec = rssm::decode(c, t, arena, w, step.state);
  close("proprio", rec.proprio);
  close("depth", rec.depth);
  close("reward", rec.reward);
  close("feature", rssm::features(c, t, arena, w, step.state.deter));

  // the tape-free step of collection and deployment: reset the starting envs, zero their action
  rssm::State<S> s{in("h_prev"), in("z_prev")};
  MatX<S> action = in("action");
  std::vector<Index> starting;
  for (Index b = 0; b < start.cols(); ++b)
    if (start(0, b) > 0) {
      starting.push_back(b);
      action.col(b).setZero();
    }
  REQUIRE(starting.size() == 1);
  rssm::reset(c, arena, w, s, starting);
  auto ws = rssm::make_workspace<S>(c, w, start.cols());
  rssm::observe(c, arena, w, s, action, in("embed"), noise, false, ws);
  require_close<S>("tape-free h", s.deter, ref("h"));
  require_close<S>("tape-free z", s.stoch, ref("z"));
}

// both loss settings: the defaults, and KL balancing with free nats and unequal scales
TEMPLATE_TEST_CASE("parity: a 16-step unroll with resets, L_WM terms and all gradients",
                   "[rssm][parity]", float, double) {
  using S = TestType;
  const auto fx = test::load_fixture("tests/rssm/data/unroll.txt");
  const auto in = [&](const char* name) { return MatX<S>(test::get(fx, name).cast<S>()); };
  auto plain = parity_config();  // the defaults: β·KL with β = 1, no free nats
  auto balanced = plain;
  balanced.proprio_scale = 0.5;
  balanced.depth_scale = 2.0;
  balanced.reward_scale = 0.3;
  balanced.kl_balancing = true;
  balanced.dyn_scale = 0.5;
  balanced.rep_scale = 0.1;
  balanced.free_nats = 1.0;  // binds for 21 of the 48 samples
  const MatX<S> embed = in("embed"), noise = in("eps");
  const Index n = test::get(fx, "h_init").cols(), steps = embed.cols() / n;
  REQUIRE(steps == 16);
  for (const auto& setting : {std::pair{"plain.", plain}, std::pair{"balanced.", balanced}}) {
    const std::string prefix = setting.first;
    const rssm::Config& c = setting.second;
    nn::ParamArena<S> arena;
    const auto w = load_weights(c, arena);
    ad::Tape<S> t;
    std::vector<ad::Var> embeds;
    for (Index k = 0; k < steps; ++k) embeds.push_back(t.input(embed.middleCols(k * n, n)));
    const auto u = rssm::unroll(
        c, t, arena, w, {t.constant(in("h_init")), t.constant(in("z_init"))},
        std::span<const ad::Var>(embeds), t.constant(in("action")), t.constant(in("start")), noise);
    const auto l =
        rssm::world_model_loss(c, t, arena, w, u,
                               rssm::Targets{t.constant(in("proprio")), t.constant(in("depth")),
                                             t.constant(in("reward"))});
    arena.zero_grad();
    t.backward(l.total);
    const auto close = [&](const std::string& name, const auto& ours) {
      require_close<S>(prefix + name, ours, test::get(fx, prefix + name));
    };
    for (const auto& [name, v] :
         {std::pair{"proprio", l.proprio}, std::pair{"depth", l.depth},
          std::pair{"reward", l.reward}, std::pair{"kl", l.kl}, std::pair{"total", l.total}})
      close(name, t.value(v));
    if (c.kl_balancing) {
      close("kl_dyn", t.value(l.kl_dyn));
      close("kl_rep", t.value(l.kl_rep));
    }
    for (const auto& e : arena.entries()) close("d." + e.name, arena.grad(arena.find(e.name)));
    MatX<S> d_embed(c.embed, steps * n);
    for (Index k = 0; k < steps; ++k)
      d_embed.middleCols(k * n, n) = t.grad(embeds[static_cast<std::size_t>(k)]);
    close("d.embed", d_embed);
  }
}
