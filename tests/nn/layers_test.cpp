#include <catch2/catch.hpp>

#include <wmloco/autodiff/elementwise.hpp>
#include <wmloco/autodiff/reduce.hpp>
#include <wmloco/nn.hpp>

#include "nn/support.hpp"

using namespace wmloco;
namespace ad = wmloco::autodiff;

namespace {
template <Scalar S = double>
MatX<S> random(Index r, Index c, core::Rng& rng, double scale = 1) {
  MatX<S> m(r, c);
  for (Index j = 0; j < c; ++j)
    for (Index i = 0; i < r; ++i) m(i, j) = static_cast<S>(scale * rng.normal());
  return m;
}

// a fixed random linear functional of the output, so every output element matters
ad::Var project(ad::Tape<double>& t, ad::Var y, ad::Var weights) {
  return ad::sum(t, ad::mul(t, y, weights));
}

void require_ok(const ad::GradCheck& r) {
  INFO("input " << r.worst_input << " index " << r.worst_index << ": analytic "
                << r.worst_analytic << " numeric " << r.worst_numeric);
  CHECK(r.ok);
}

// makes the weights less regular than the initialisers (e.g. LayerNorm's γ = 1, β = 0)
template <Scalar S>
void perturb(nn::ParamArena<S>& arena, core::Rng& rng, double scale = 0.3) {
  for (Index i = 0; i < arena.size(); ++i)
    arena.values()(i) += static_cast<S>(scale * rng.normal());
}
}  // namespace

TEST_CASE("arena: tensors tile one flat buffer and reject bad registrations", "[nn][arena]") {
  nn::ParamArena<float> a;
  const auto p = a.add("a.w", 3, 2);
  const auto q = a.add("a.b", 3, 1);
  CHECK(a.size() == 9);
  CHECK(p.offset == 0);
  CHECK(q.offset == 6);
  a.value(q).setConstant(2.f);
  CHECK(a.values().tail(3).sum() == 6.f);
  CHECK(a.find("a.b").offset == 6);
  CHECK_FALSE(a.find("nope").valid());
  CHECK_THROWS_WITH(a.add("a.w", 1, 1), Catch::Contains("'a.w' already exists"));
  CHECK_THROWS_WITH(a.add("c", 0, 1), Catch::Contains("'c' has shape 0x1"));
}

TEST_CASE("Linear, LayerNorm and MLP gradients match central differences", "[nn][grad]") {
  core::Rng rng(1);
  {
    nn::ParamArena<double> a;
    const auto l = nn::make_linear(a, "l", {.in = 4, .out = 3}, rng);
    require_ok(test::check_layer(a, {random(4, 5, rng), random(3, 5, rng)}, [&](auto& t, auto v) {
      return project(t, ad::tanh(t, nn::forward(t, a, l, v[0])), v[1]);
    }));
  }
  {
    nn::ParamArena<double> a;
    const auto l = nn::make_layer_norm(a, "ln", {.features = 6, .eps = 1e-3});
    perturb(a, rng);
    require_ok(test::check_layer(a, {random(6, 3, rng), random(6, 3, rng)}, [&](auto& t, auto v) {
      return project(t, ad::tanh(t, nn::forward(t, a, l, v[0])), v[1]);
    }));
  }
  for (const auto act : {nn::Activation::elu, nn::Activation::relu, nn::Activation::silu,
                         nn::Activation::tanh}) {
    for (const bool ln : {false, true}) {
      nn::ParamArena<double> a;
      const auto m = nn::make_mlp(a, "mlp",
                                  {.in = 3, .hidden = {5, 4}, .out = 2, .activation = act,
                                   .output_activation = nn::Activation::tanh, .layer_norm = ln},
                                  rng);
      perturb(a, rng);
      INFO(nn::name_of(act) << " layer_norm " << ln);
      require_ok(test::check_layer(a, {random(3, 4, rng), random(2, 4, rng)},
                                   [&](auto& t, auto v) {
                                     return project(t, nn::forward(t, a, m, v[0]), v[1]);
                                   }));
    }
  }
}

TEST_CASE("LN-GRU cell gradients (weights, x, h) match central differences", "[nn][grad][gru]") {
  core::Rng rng(2);
  nn::ParamArena<double> a;
  const auto g = nn::make_gru(a, "gru", {.input = 3, .deter = 4}, rng);
  perturb(a, rng);
  // two steps, so the gradient through h is exercised twice; batch 1 takes the rank-1 path
  for (const Index batch : {1, 2}) {
    require_ok(test::check_layer(a,
                                 {random(3, batch, rng), random(4, batch, rng),
                                  random(3, batch, rng), random(4, batch, rng)},
                                 [&](auto& t, auto v) {
                                   const auto h1 = nn::forward(t, a, g, v[0], v[1]);
                                   const auto h2 = nn::forward(t, a, g, v[2], h1);
                                   return project(t, h2, v[3]);
                                 }));
  }
}

TEST_CASE("LN-GRU cell follows the DreamerV3 formulation", "[nn][gru]") {
  core::Rng rng(3);
  nn::ParamArena<double> a;
  const auto g = nn::make_gru(a, "gru", {.input = 2, .deter = 3}, rng);
  perturb(a, rng);
  const MatX<double> x = random(2, 2, rng), h = random(3, 2, rng);
  // independent evaluation of the formulas with Eigen, column by column
  MatX<double> xh(5, 2);
  xh << x, h;
  const MatX<double> pre = a.value(g.w) * xh;
  MatX<double> expect(3, 2);
  for (Index j = 0; j < 2; ++j) {
    const VecX<double> col = pre.col(j);
    const double mu = col.mean();
    const double var = (col.array() - mu).square().mean();
    const VecX<double> n = ((col.array() - mu) / std::sqrt(var + 1e-3)).matrix().cwiseProduct(
                               a.value(g.norm.gamma).col(0)) +
                           a.value(g.norm.beta).col(0);
    for (Index i = 0; i < 3; ++i) {
      const double r = 1 / (1 + std::exp(-n(i)));
      const double c = std::tanh(r * n(3 + i));
      const double u = 1 / (1 + std::exp(-(n(6 + i) - 1)));
      expect(i, j) = u * c + (1 - u) * h(i, j);
    }
  }
  ad::Tape<double> t;
  const auto y = nn::forward(t, a, g, t.constant(x), t.constant(h));
  CHECK((t.value(y) - expect).cwiseAbs().maxCoeff() < 1e-12);
}

TEST_CASE("conv encoder / decoder fit 1 x 18 x 32 and their gradients are right",
          "[nn][grad][conv]") {
  core::Rng rng(4);
  {
    nn::ParamArena<float> a;
    const auto e = nn::make_conv_encoder(a, "enc", {}, rng);
    CHECK(e.embed_dim() == 64 * 2 * 4);
    const auto d = nn::make_conv_decoder(a, "dec", {.in = 40}, rng);
    CHECK(d.out_size() == 18 * 32);
    CHECK(d.deconvs[1].shape.output_padding_h == 1);
    CHECK(d.deconvs[1].shape.output_padding_w == 0);
  }
  // a small geometry keeps the central differences cheap: 1 × 6 × 7 → 3 × 3 → 2 × 2
  const nn::ConvEncoderConfig small{.channels = 1, .height = 6, .width = 7,
                                    .stage_channels = {2, 3}, .kernel = 3, .stride = 2,
                                    .padding = 1};
  nn::ParamArena<double> a;
  const auto e = nn::make_conv_encoder(a, "enc", small, rng);
  const auto d = nn::make_conv_decoder(a, "dec", {.in = 4, .image = small}, rng);
  perturb(a, rng, 0.1);
  REQUIRE(d.out_size() == 6 * 7);
  require_ok(test::check_layer(a, {random(42, 2, rng), random(e.embed_dim(), 2, rng)},
                               [&](auto& t, auto v) {
                                 return project(t, nn::forward(t, a, e, v[0]), v[1]);
                               }));
  require_ok(test::check_layer(a, {random(4, 2, rng), random(42, 2, rng)}, [&](auto& t, auto v) {
    return project(t, nn::forward(t, a, d, v[0]), v[1]);
  }));
}

TEST_CASE("mixture of experts and Gaussian head gradients match central differences",
          "[nn][grad]") {
  core::Rng rng(5);
  {
    nn::ParamArena<double> a;
    const auto m = nn::make_moe(a, "moe", {.in = 3, .out = 2, .experts = 3,
                                           .expert_hidden = {4}},
                                rng);
    perturb(a, rng);
    require_ok(test::check_layer(a, {random(3, 3, rng), random(2, 3, rng)}, [&](auto& t, auto v) {
      return project(t, nn::forward(t, a, m, v[0]), v[1]);
    }));
  }
  nn::ParamArena<double> a;
  const auto g = nn::make_diag_gaussian(a, "pi", {.dim = 3, .init_std = 0.7});
  perturb(a, rng);
  require_ok(test::check_layer(a, {random(3, 4, rng), random(3, 4, rng), random(1, 4, rng)},
                               [&](auto& t, auto v) {
                                 const auto lp = nn::log_prob(t, a, g, v[0], v[1]);
                                 return ad::add(t, project(t, lp, v[2]), nn::entropy(t, a, g));
                               }));
}

TEST_CASE("Gaussian head: log-prob and entropy match the closed forms, samples the moments",
          "[nn][gaussian]") {
  core::Rng rng(6);
  nn::ParamArena<double> a;
  const auto g = nn::make_diag_gaussian(a, "pi", {.dim = 2, .init_std = 0.5});
  a.value(g.log_std)(1, 0) = std::log(2.0);
  MatX<double> mu(2, 1), x(2, 1);
  mu << 0.3, -1.0;
  x << 0.8, 1.0;
  const double pi = 3.14159265358979323846;
  const double expect = -0.5 * (1.0 + 1.0) - std::log(0.5) - std::log(2.0) - std::log(2 * pi);
  ad::Tape<double> t;
  CHECK(t.value(nn::log_prob(t, a, g, t.constant(mu), t.constant(x)))(0, 0) ==
        Approx(expect).epsilon(1e-12));
  CHECK(t.scalar(nn::entropy(t, a, g)) ==
        Approx(std::log(0.5) + std::log(2.0) + (1 + std::log(2 * pi))).epsilon(1e-12));
  MatX<double> means = mu.replicate(1, 20000), samples(2, 20000);
  nn::sample(a, g, means, samples, rng);
  const VecX<double> m = samples.rowwise().mean();
  const VecX<double> sd = ((samples.colwise() - m).array().square().rowwise().mean()).sqrt();
  // 20000 samples: the standard error of the mean is σ/141
  CHECK(m(0) == Approx(0.3).margin(0.02));
  CHECK(m(1) == Approx(-1.0).margin(0.06));
  CHECK(sd(0) == Approx(0.5).epsilon(0.03));
  CHECK(sd(1) == Approx(2.0).epsilon(0.03));
}

TEST_CASE("inference forwards give the tape's numbers", "[nn][inference]") {
  core::Rng rng(7);
  nn::ParamArena<float> a;
  const auto mlp = nn::make_mlp(a, "mlp", {.in = 6, .hidden = {8, 5}, .out = 3,
                                           .activation = nn::Activation::silu,
                                           .layer_norm = true}, rng);
  const auto gru = nn::make_gru(a, "gru", {.input = 6, .deter = 7}, rng);
  const auto enc = nn::make_conv_encoder(a, "enc", {}, rng);
  const auto dec = nn::make_conv_decoder(a, "dec", {.in = 6}, rng);
  const auto moe = nn::make_moe(a, "moe", {.in = 6, .out = 3, .experts = 3,
                                           .expert_hidden = {8}}, rng);
  const auto pi = nn::make_diag_gaussian(a, "pi", {.dim = 3});
  perturb(a, rng, 0.05);
  const Index batch = 5;
  const MatX<float> x = random<float>(6, batch, rng), h = random<float>(7, batch, rng);
  MatX<float> img(18 * 32, batch);
  nn::init_uniform(img, 0.0, 1.0, rng);
  ad::Tape<float> t;
  const auto xv = t.view(x);
  const auto y_mlp = nn::forward(t, a, mlp, xv);
  const auto y_gru = nn::forward(t, a, gru, xv, t.view(h));
  const auto y_enc = nn::forward(t, a, enc, t.view(img));
  const auto y_dec = nn::forward(t, a, dec, xv);
  const auto y_moe = nn::forward(t, a, moe, xv);
  const auto y_lp = nn::log_prob(t, a, pi, y_moe, y_mlp);

  // workspaces sized for more samples than used: views of the first columns must work
  auto ws_mlp = nn::make_workspace<float>(mlp, 8);
  auto ws_gru = nn::make_workspace<float>(gru, 8);
  auto ws_enc = nn::make_workspace<float>(enc, 8);
  auto ws_dec = nn::make_workspace<float>(dec, 8);
  auto ws_moe = nn::make_workspace<float>(moe, 8);
  MatX<float> o_mlp(3, batch), o_gru(7, batch), o_moe(3, batch), o_lp(1, batch);
  nn::forward(a, mlp, x, o_mlp, ws_mlp);
  nn::forward(a, gru, x, h, o_gru, ws_gru);
  const MatX<float> o_enc = nn::forward(a, enc, img, ws_enc);
  const MatX<float> o_dec = nn::forward(a, dec, x, ws_dec);
  nn::forward(a, moe, x, o_moe, ws_moe);
  nn::log_prob(a, pi, o_moe, o_mlp, o_lp.row(0));
  auto close = [](const auto& tape_value, const MatX<float>& ours) {
    REQUIRE(tape_value.rows() == ours.rows());
    REQUIRE(tape_value.cols() == ours.cols());
    return (tape_value - ours).cwiseAbs().maxCoeff() <=
           1e-6f * (1 + ours.cwiseAbs().maxCoeff());
  };
  CHECK(close(t.value(y_mlp), o_mlp));
  CHECK(close(t.value(y_gru), o_gru));
  CHECK(close(t.value(y_enc), o_enc));
  CHECK(close(t.value(y_dec), o_dec));
  CHECK(close(t.value(y_moe), o_moe));
  CHECK(close(t.value(y_lp), o_lp));
}

TEST_CASE("a one-expert mixture is its MLP: no gate, the same numbers", "[nn][moe]") {
  core::Rng rng(8);
  nn::ParamArena<double> a;
  const auto moe = nn::make_moe(a, "moe", {.in = 5, .out = 2, .experts = 1, .expert_hidden = {7}}, rng);
  CHECK_FALSE(a.find("moe.gate.w").valid());
  MatX<double> x(5, 3), y(2, 3), y_mlp(2, 3);
  rng.fill_normal(x);
  auto ws = nn::make_workspace<double>(moe, 3);
  nn::forward(a, moe, x, y, ws);
  auto mws = nn::make_workspace<double>(moe.experts.front(), 3);
  nn::forward(a, moe.experts.front(), x, y_mlp, mws);
  CHECK(y == y_mlp);
  autodiff::Tape<double> t;
  CHECK(t.value(nn::forward(t, a, moe, t.constant(x))) == y_mlp);
}

TEST_CASE("orthogonal MLP init: orthonormal layers times their gains, zero biases", "[nn][init]") {
  core::Rng rng(9);
  nn::ParamArena<double> a;
  const auto m = nn::make_mlp(a, "m", {.in = 11, .hidden = {64, 64}, .out = 3}, rng);
  nn::init_orthogonal(a, m, std::sqrt(2.0), 0.01, rng);
  const MatX<double> w0 = a.value(m.linears[0].w);  // 64 × 11: orthonormal columns
  CHECK((w0.transpose() * w0).isApprox(2.0 * MatX<double>::Identity(11, 11), 1e-12));
  const MatX<double> w2 = a.value(m.linears[2].w);  // 3 × 64: orthonormal rows
  CHECK((w2 * w2.transpose()).isApprox(1e-4 * MatX<double>::Identity(3, 3), 1e-12));
  for (const auto& l : m.linears) CHECK(a.value(l.b).isZero());
}
