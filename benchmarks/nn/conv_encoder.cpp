// anchors: torch
// The depth encoder (1 × 18 × 32 → 3 × [conv 4×4 stride 2 pad 1, LayerNorm over C×H×W, SiLU],
// channels 16/32/64 → 512) forward + backward at batch 4096 and forward-only inference at
// batch 1: ours against libtorch on the same computation in the same run, 1 thread.
#include <cstdio>
#include <string>

#include <wmloco/autodiff/elementwise.hpp>
#include <wmloco/autodiff/reduce.hpp>
#include <wmloco/nn/conv.hpp>

#include "support/bench.hpp"

#ifdef WMLOCO_HAVE_TORCH
#include <torch/torch.h>
#endif

using namespace wmloco;
namespace ad = wmloco::autodiff;

int main() {
  Eigen::setNbThreads(1);
  core::Rng rng(1);
  nn::ParamArena<float> arena;
  const auto enc = nn::make_conv_encoder(arena, "enc", {}, rng);
  for (const Index batch : {Index(4096), Index(1)}) {
    MatX<float> x = (MatX<float>::Random(18 * 32, batch).array() + 1) * 0.5f;
    MatX<float> seed = MatX<float>::Random(enc.embed_dim(), batch);
    ad::Tape<float> tape;
    auto ws = nn::make_workspace<float>(enc, batch);
    const bool train = batch > 1;
    const double t_ours = bench::seconds_per_call([&] {
      if (train) {
        const auto m = tape.mark();
        arena.zero_grad();
        const auto y = nn::forward(tape, arena, enc, tape.view(x));
        tape.backward(ad::sum(tape, ad::mul(tape, y, tape.view(seed))));
        tape.rewind(m);
      } else {
        bench::keep(nn::forward(arena, enc, x, ws)(0, 0));
      }
    });
    const std::string name = std::string(train ? "encoder_fwd_bwd_b" : "encoder_infer_b") +
                             std::to_string(batch) + "_t1";
#ifdef WMLOCO_HAVE_TORCH
    at::set_num_threads(1);
    torch::manual_seed(1);
    std::vector<torch::Tensor> ws_t, bs_t, gs_t, be_t;
    const int64_t ch[4] = {1, 16, 32, 64}, hs[4] = {18, 9, 4, 2}, wsz[4] = {32, 16, 8, 4};
    for (int i = 0; i < 3; ++i) {
      ws_t.push_back((torch::rand({ch[i + 1], ch[i], 4, 4}) - 0.5).requires_grad_(train));
      bs_t.push_back(torch::zeros({ch[i + 1]}).requires_grad_(train));
      gs_t.push_back(torch::ones({ch[i + 1], hs[i + 1], wsz[i + 1]}).requires_grad_(train));
      be_t.push_back(torch::zeros({ch[i + 1], hs[i + 1], wsz[i + 1]}).requires_grad_(train));
    }
    const auto xt = torch::rand({batch, 1, 18, 32});
    const auto st = torch::rand({batch, 512});
    const double t_torch = bench::seconds_per_call([&] {
      std::unique_ptr<torch::NoGradGuard> guard;
      if (!train) guard = std::make_unique<torch::NoGradGuard>();
      auto y = xt;
      for (int i = 0; i < 3; ++i) {
        y = torch::conv2d(y, ws_t[i], bs_t[i], 2, 1);
        y = torch::silu(torch::layer_norm(y, {ch[i + 1], hs[i + 1], wsz[i + 1]}, gs_t[i],
                                          be_t[i], 1e-3));
      }
      if (train) {
        for (auto& t : ws_t)
          if (t.grad().defined()) t.mutable_grad().zero_();
        (y.reshape({batch, 512}) * st).sum().backward();
      }
      bench::keep(y.data_ptr<float>()[0]);
    });
    bench::report("nn.conv_encoder", name, t_ours, t_torch, "libtorch", "s");
#else
    std::printf("%s: ours %.4g s (libtorch not found: anchor skipped)\n", name.c_str(), t_ours);
#endif
  }
  return 0;
}
