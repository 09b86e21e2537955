// The tape-free forwards must not touch the heap once their workspace exists. This file
// interposes glibc's malloc (which Eigen and operator new both reach) with a counting one.
#include <catch2/catch.hpp>

#include <atomic>
#include <cmath>
#include <cstddef>

#include <wmloco/nn.hpp>

// Not under AddressSanitizer: it owns malloc, and calls it while it initialises, before this
// file's counter is reachable (the binary would crash before main).
#if defined(__GLIBC__) && !defined(__SANITIZE_ADDRESS__)

namespace {
std::atomic<long> allocations{0};
}  // namespace

extern "C" void* __libc_malloc(std::size_t n);
extern "C" void* malloc(std::size_t n) {
  allocations.fetch_add(1, std::memory_order_relaxed);
  return __libc_malloc(n);
}

using namespace wmloco;

TEST_CASE("inference forwards allocate nothing at batch 1 and 4", "[nn][inference]") {
  core::Rng rng(1);
  nn::ParamArena<float> a;
  const auto mlp = nn::make_mlp(a, "mlp", {.in = 12, .hidden = {32, 16}, .out = 6,
                                           .layer_norm = true}, rng);
  const auto gru = nn::make_gru(a, "gru", {.input = 12, .deter = 64}, rng);
  const auto enc = nn::make_conv_encoder(a, "enc", {}, rng);
  const auto dec = nn::make_conv_decoder(a, "dec", {.in = 12}, rng);
  const auto moe = nn::make_moe(a, "moe", {.in = 12, .out = 6, .experts = 4,
                                           .expert_hidden = {32, 16}}, rng);
  auto ws_mlp = nn::make_workspace<float>(mlp, 4);
  auto ws_gru = nn::make_workspace<float>(gru, 4);
  auto ws_enc = nn::make_workspace<float>(enc, 4);
  auto ws_dec = nn::make_workspace<float>(dec, 4);
  auto ws_moe = nn::make_workspace<float>(moe, 4);
  const MatX<float> x = MatX<float>::Random(12, 4), h = MatX<float>::Random(64, 4);
  const MatX<float> img = MatX<float>::Random(18 * 32, 4);
  MatX<float> y(6, 4), h_next(64, 4), x_norm(12, 4);
  nn::Normalizer<float> norm(12);
  norm.update(x);
  // Eigen's multithreaded GEMM (OpenMP) allocates per product; inference runs single-threaded
  const int threads = Eigen::nbThreads();
  Eigen::setNbThreads(1);
  for (const Index batch : {Index(1), Index(4)}) {
    const long before = allocations.load();
    norm.apply(x.leftCols(batch), x_norm.leftCols(batch));
    nn::forward(a, mlp, x.leftCols(batch), y.leftCols(batch), ws_mlp);
    nn::forward(a, gru, x.leftCols(batch), h.leftCols(batch), h_next.leftCols(batch), ws_gru);
    const float e = nn::forward(a, enc, img.leftCols(batch), ws_enc)(0, 0);
    const float d = nn::forward(a, dec, x.leftCols(batch), ws_dec)(0, 0);
    nn::forward(a, moe, x.leftCols(batch), y.leftCols(batch), ws_moe);
    CHECK(allocations.load() - before == 0);
    CHECK(std::isfinite(e + d + y(0, 0) + h_next(0, 0) + x_norm(0, 0)));
  }
  Eigen::setNbThreads(threads);
}

// Eigen's GEMM takes its packing buffers from the heap above 128 KB
// (EIGEN_STACK_ALLOCATION_LIMIT), which the large conv products of a training step reach;
// everything of ours (tape blocks and nodes, op scratch, Adam) is reused, so steady-state steps
// make only those few allocations, fewer than the first step (which also grows the tape).
TEST_CASE("a training step stops allocating once the tape has grown", "[nn][inference]") {
  namespace ad = wmloco::autodiff;
  core::Rng rng(2);
  nn::ParamArena<float> a;
  const auto enc = nn::make_conv_encoder(a, "enc", {}, rng);
  const auto gru = nn::make_gru(a, "gru", {.input = enc.embed_dim(), .deter = 32}, rng);
  const auto moe = nn::make_moe(a, "moe", {.in = 32, .out = 4, .experts = 2,
                                           .expert_hidden = {16}}, rng);
  const auto pi = nn::make_diag_gaussian(a, "pi", {.dim = 4});
  auto adam = nn::make_adam_state(a);
  const MatX<float> img = MatX<float>::Random(18 * 32, 8), h = MatX<float>::Random(32, 8);
  const MatX<float> act = MatX<float>::Random(4, 8);
  ad::Tape<float> t;
  const int threads = Eigen::nbThreads();
  Eigen::setNbThreads(1);
  long counts[3] = {0, 0, 0};
  for (int step = 0; step < 3; ++step) {
    const long before = allocations.load();
    const auto m = t.mark();
    a.zero_grad();
    const auto hn = nn::forward(t, a, gru, nn::forward(t, a, enc, t.view(img)), t.view(h));
    const auto lp = nn::log_prob(t, a, pi, nn::forward(t, a, moe, hn), t.view(act));
    t.backward(ad::neg(t, ad::add(t, ad::mean(t, lp), nn::entropy(t, a, pi))));
    nn::clip_grad_norm(a, 1.0f);
    nn::adam_step({}, adam, a);
    t.rewind(m);
    counts[step] = allocations.load() - before;
  }
  Eigen::setNbThreads(threads);
  CHECK(counts[0] > counts[1]);
  CHECK(counts[1] == counts[2]);
  CHECK(counts[1] <= 4);  // one per GEMM with packed panels above the stack limit
}

#endif  // __GLIBC__ && !__SANITIZE_ADDRESS__
