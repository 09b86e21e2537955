// Parity with PyTorch 1.13: fixtures written by tools/torch_reference/make_nn_fixtures.py
// (inputs drawn in float32, reference evaluated in float64). Our float results must agree
// element-wise within |ours − ref| ≤ 1e-5 · max(|ref|, 0.1 · max|ref over the tensor|): 1e-5
// relative, with an absolute floor at a tenth of the tensor's scale for near-zero entries.
#include <catch2/catch.hpp>

#include <fstream>
#include <map>
#include <sstream>
#include <string>

#include <wmloco/autodiff/elementwise.hpp>
#include <wmloco/autodiff/reduce.hpp>
#include <wmloco/nn.hpp>

using namespace wmloco;
namespace ad = wmloco::autodiff;

namespace {
using Fixture = std::map<std::string, MatX<double>>;

Fixture load_fixture(const std::string& name) {
  const std::string path = std::string(WMLOCO_SOURCE_DIR) + "/tests/nn/data/" + name;
  std::ifstream f(path);
  REQUIRE(f.good());
  Fixture out;
  std::string line;
  while (std::getline(f, line)) {
    if (line.empty() || line[0] == '#') continue;
    std::istringstream head(line);
    std::string tag, tensor;
    Index rows = 0, cols = 0;
    head >> tag >> tensor >> rows >> cols;
    REQUIRE(tag == "tensor");
    MatX<double> m(rows, cols);
    REQUIRE(std::getline(f, line));
    std::istringstream values(line);
    for (Index i = 0; i < m.size(); ++i) REQUIRE(values >> m.data()[i]);
    out[tensor] = m;
  }
  return out;
}

const MatX<double>& get(const Fixture& fx, const std::string& name) {
  const auto it = fx.find(name);
  INFO("fixture tensor " << name);
  REQUIRE(it != fx.end());
  return it->second;
}

// every tensor of the arena takes the fixture's value of the same name and shape
void set_weights(nn::ParamArena<float>& arena, const Fixture& fx) {
  for (const auto& e : arena.entries()) {
    const auto& m = get(fx, e.name);
    INFO("tensor " << e.name);
    REQUIRE(m.rows() == e.rows);
    REQUIRE(m.cols() == e.cols);
    arena.value(arena.find(e.name)) = m.cast<float>();
  }
}

template <class A>
void require_close(const std::string& what, const A& ours_expr, const MatX<double>& ref) {
  const MatX<double> ours = ours_expr.template cast<double>();
  INFO(what);
  REQUIRE(ours.rows() == ref.rows());
  REQUIRE(ours.cols() == ref.cols());
  const double floor = 0.1 * ref.cwiseAbs().maxCoeff();
  double worst = 0;
  for (Index i = 0; i < ref.size(); ++i) {
    const double tol = 1e-5 * std::max(std::abs(ref.data()[i]), floor);
    worst = std::max(worst, std::abs(ours.data()[i] - ref.data()[i]) / tol);
  }
  INFO("worst error / tolerance " << worst);
  CHECK(worst <= 1.0);
}

// loss = Σ y ⊙ seed, backward, then every weight gradient against "d.<name>"
void check_backward(ad::Tape<float>& t, nn::ParamArena<float>& arena, const Fixture& fx,
                    ad::Var y, const MatX<float>& seed) {
  arena.zero_grad();
  t.backward(ad::sum(t, ad::mul(t, y, t.view(seed))));
  for (const auto& e : arena.entries())
    require_close("d." + e.name, arena.grad(arena.find(e.name)), get(fx, "d." + e.name));
}
}  // namespace

TEST_CASE("parity: Linear", "[nn][parity]") {
  const auto fx = load_fixture("linear.txt");
  core::Rng rng(1);
  nn::ParamArena<float> a;
  const auto l = nn::make_linear(a, "l", {.in = 5, .out = 4}, rng);
  set_weights(a, fx);
  ad::Tape<float> t;
  const auto x = t.input(get(fx, "x").cast<float>());
  const auto y = nn::forward(t, a, l, x);
  require_close("y", t.value(y), get(fx, "y"));
  check_backward(t, a, fx, y, get(fx, "seed").cast<float>());
  require_close("dx", t.grad(x), get(fx, "dx"));
}

TEST_CASE("parity: LayerNorm", "[nn][parity]") {
  const auto fx = load_fixture("layer_norm.txt");
  nn::ParamArena<float> a;
  const auto l = nn::make_layer_norm(a, "ln", {.features = 6, .eps = 1e-3});
  set_weights(a, fx);
  ad::Tape<float> t;
  const auto x = t.input(get(fx, "x").cast<float>());
  const auto y = nn::forward(t, a, l, x);
  require_close("y", t.value(y), get(fx, "y"));
  check_backward(t, a, fx, y, get(fx, "seed").cast<float>());
  require_close("dx", t.grad(x), get(fx, "dx"));
}

TEST_CASE("parity: LN-GRU cell", "[nn][parity]") {
  const auto fx = load_fixture("gru.txt");
  core::Rng rng(1);
  nn::ParamArena<float> a;
  const auto g = nn::make_gru(a, "gru", {.input = 5, .deter = 4, .ln_eps = 1e-3}, rng);
  set_weights(a, fx);
  ad::Tape<float> t;
  const auto x = t.input(get(fx, "x").cast<float>());
  const auto h = t.input(get(fx, "h").cast<float>());
  const auto y = nn::forward(t, a, g, x, h);
  require_close("y", t.value(y), get(fx, "y"));
  check_backward(t, a, fx, y, get(fx, "seed").cast<float>());
  require_close("dx", t.grad(x), get(fx, "dx"));
  require_close("dh", t.grad(h), get(fx, "dh"));
}

TEST_CASE("parity: Conv2d and ConvTranspose2d", "[nn][parity]") {
  core::Rng rng(1);
  {
    const auto fx = load_fixture("conv2d.txt");
    nn::ParamArena<float> a;
    const auto c = nn::make_conv2d(
        a, "c",
        {.shape = {.in_channels = 2, .height = 6, .width = 7, .out_channels = 3, .kernel_h = 4,
                   .kernel_w = 4, .stride_h = 2, .stride_w = 2, .padding_h = 1,
                   .padding_w = 1}},
        rng);
    set_weights(a, fx);
    ad::Tape<float> t;
    const auto x = t.input(get(fx, "x").cast<float>());
    const auto y = nn::forward(t, a, c, x);
    require_close("y", t.value(y), get(fx, "y"));
    check_backward(t, a, fx, y, get(fx, "seed").cast<float>());
    require_close("dx", t.grad(x), get(fx, "dx"));
  }
  const auto fx = load_fixture("conv_transpose2d.txt");
  nn::ParamArena<float> a;
  const auto c = nn::make_conv2d(
      a, "ct",
      {.shape = {.in_channels = 3, .height = 3, .width = 4, .out_channels = 2, .kernel_h = 4,
                 .kernel_w = 4, .stride_h = 2, .stride_w = 2, .padding_h = 1, .padding_w = 1,
                 .output_padding_h = 1, .output_padding_w = 0},
       .transposed = true},
      rng);
  set_weights(a, fx);
  ad::Tape<float> t;
  const auto x = t.input(get(fx, "x").cast<float>());
  const auto y = nn::forward(t, a, c, x);
  require_close("y", t.value(y), get(fx, "y"));
  check_backward(t, a, fx, y, get(fx, "seed").cast<float>());
  require_close("dx", t.grad(x), get(fx, "dx"));
}

TEST_CASE("parity: mixture of experts", "[nn][parity]") {
  const auto fx = load_fixture("moe.txt");
  core::Rng rng(1);
  nn::ParamArena<float> a;
  const auto m = nn::make_moe(a, "moe",
                              {.in = 5, .out = 3, .experts = 3, .expert_hidden = {6},
                               .activation = nn::Activation::elu},
                              rng);
  set_weights(a, fx);
  ad::Tape<float> t;
  const auto x = t.input(get(fx, "x").cast<float>());
  const auto y = nn::forward(t, a, m, x);
  require_close("y", t.value(y), get(fx, "y"));
  check_backward(t, a, fx, y, get(fx, "seed").cast<float>());
  require_close("dx", t.grad(x), get(fx, "dx"));
}

TEST_CASE("parity: Adam with weight decay, five steps", "[nn][parity][adam]") {
  const auto fx = load_fixture("adam.txt");
  nn::ParamArena<float> a;
  const auto p = a.add("p", 3, 2);
  a.value(p) = get(fx, "p0").cast<float>();
  auto state = nn::make_adam_state(a);
  const nn::AdamConfig cfg{.lr = 1e-2, .beta1 = 0.9, .beta2 = 0.999, .eps = 1e-8,
                           .weight_decay = 0.01};
  for (const std::string step : {"1", "2", "3", "4", "5"}) {
    a.grad(p) = get(fx, "g" + step).cast<float>();
    nn::adam_step(cfg, state, a);
    require_close("p" + step, a.value(p), get(fx, "p" + step));
  }
}
