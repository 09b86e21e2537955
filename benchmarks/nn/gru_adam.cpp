// anchors: torch
// The LN-GRU cell step (deter 512, input 140) forward + backward at batch 4096 and batch 1, and
// one Adam step over 5 M parameters: ours against libtorch on the same computation, in the
// same run, on 1 and 2 threads (ours: Eigen::setNbThreads; torch: at::set_num_threads).
// The step's loss is Σ h' ⊙ seed; both sides compute the gradients of the weights, x and h.
#include <cstdio>
#include <string>

#include <wmloco/autodiff/elementwise.hpp>
#include <wmloco/autodiff/reduce.hpp>
#include <wmloco/nn/adam.hpp>
#include <wmloco/nn/gru.hpp>

#include "support/bench.hpp"

#ifdef WMLOCO_HAVE_TORCH
#include <torch/torch.h>
#endif

using namespace wmloco;
namespace ad = wmloco::autodiff;

namespace {
constexpr Index input_dim = 140, deter = 512;
constexpr Index adam_params = 5'000'000;

struct OursGru {
  nn::ParamArena<float> arena;
  nn::Gru gru;
  MatX<float> x, h, seed;
  ad::Tape<float> tape;
  explicit OursGru(Index batch) {
    core::Rng rng(1);
    gru = nn::make_gru(arena, "gru", {.input = input_dim, .deter = deter}, rng);
    x = MatX<float>::Random(input_dim, batch);
    h = MatX<float>::Random(deter, batch);
    seed = MatX<float>::Random(deter, batch);
  }
  void step() {
    const auto m = tape.mark();
    arena.zero_grad();
    const auto xv = tape.input(x), hv = tape.input(h);
    const auto y = nn::forward(tape, arena, gru, xv, hv);
    tape.backward(ad::sum(tape, ad::mul(tape, y, tape.view(seed))));
    bench::keep(arena.grads()(0));
    tape.rewind(m);
  }
};

#ifdef WMLOCO_HAVE_TORCH
struct TorchGru {
  torch::Tensor w, gamma, beta, x, h, seed;
  explicit TorchGru(Index batch) {
    torch::manual_seed(1);
    w = (torch::rand({3 * deter, input_dim + deter}) - 0.5).mul_(0.07).requires_grad_(true);
    gamma = torch::ones({3 * deter}).requires_grad_(true);
    beta = torch::zeros({3 * deter}).requires_grad_(true);
    x = torch::rand({batch, input_dim}).requires_grad_(true);
    h = torch::rand({batch, deter}).requires_grad_(true);
    seed = torch::rand({batch, deter});
  }
  void step() {
    for (auto* t : {&w, &gamma, &beta, &x, &h})
      if (t->grad().defined()) t->mutable_grad().zero_();
    const auto pre = torch::linear(torch::cat({x, h}, 1), w);
    const auto parts = torch::layer_norm(pre, {3 * deter}, gamma, beta, 1e-3).split(deter, 1);
    const auto reset = torch::sigmoid(parts[0]);
    const auto cand = torch::tanh(reset * parts[1]);
    const auto update = torch::sigmoid(parts[2] - 1);
    const auto y = update * cand + (1 - update) * h;
    (y * seed).sum().backward();
    bench::keep(w.grad().data_ptr<float>()[0]);
  }
};
#endif

void gru_case(Index batch, int threads) {
  Eigen::setNbThreads(threads);
  OursGru ours(batch);
  const double t_ours = bench::seconds_per_call([&] { ours.step(); });
  const std::string name = "ln_gru_fwd_bwd_b" + std::to_string(batch) + "_t" +
                           std::to_string(threads);
#ifdef WMLOCO_HAVE_TORCH
  at::set_num_threads(threads);
  TorchGru anchor(batch);
  const double t_torch = bench::seconds_per_call([&] { anchor.step(); });
  bench::report("nn.gru_adam", name, t_ours, t_torch, "libtorch", "s");
#else
  std::printf("%s: ours %.4g s (libtorch not found: anchor skipped)\n", name.c_str(), t_ours);
#endif
}

void adam_case(int threads) {
  Eigen::setNbThreads(threads);
  nn::ParamArena<float> arena;
  arena.add("p", adam_params, 1);
  arena.values().setRandom();
  arena.grads().setRandom();
  auto state = nn::make_adam_state(arena);
  const nn::AdamConfig cfg{.lr = 1e-4};
  const double t_ours = bench::seconds_per_call([&] { nn::adam_step(cfg, state, arena); });
  const std::string name = "adam_step_5M_t" + std::to_string(threads);
#ifdef WMLOCO_HAVE_TORCH
  at::set_num_threads(threads);
  auto p = torch::rand({adam_params}).requires_grad_(true);
  p.mutable_grad() = torch::rand({adam_params});
  torch::optim::Adam opt({p}, torch::optim::AdamOptions(1e-4));
  const double t_torch = bench::seconds_per_call([&] { opt.step(); });
  bench::report("nn.gru_adam", name, t_ours, t_torch, "libtorch", "s");
#else
  std::printf("%s: ours %.4g s (libtorch not found: anchor skipped)\n", name.c_str(), t_ours);
#endif
}
}  // namespace

int main() {
  for (const int threads : {1, 2}) {
    gru_case(4096, threads);
    gru_case(1, threads);
    adam_case(threads);
  }
  return 0;
}
