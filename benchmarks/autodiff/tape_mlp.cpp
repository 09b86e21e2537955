// Forward + backward of a dense MLP on the tape against the same network written by hand in Eigen.
//
// Network (float): x [512 × batch] → h = ELU(W1·x + b1) [512] → y = W2·h + b2 [512],
// loss = mean((y − target)²). What one timed call does, on both sides:
//   forward (2 GEMMs, bias, ELU, loss), backward to dW1 db1 dW2 db2 (3 GEMMs: dW2, dh, dW1; no
//   gradient for the input), and for the tape also zeroing the parameter gradients (an
//   optimiser's job, which the hand-written side gets for free by assigning) and mark/rewind.
// The hand-written side preallocates every buffer and fuses nothing beyond what Eigen does.
// Cases: batch 4096 and batch 1, at 1 and 2 Eigen threads. Each figure is the best of three
// alternating medians (bench::seconds_per_call) per side.
#include <Eigen/Core>
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <string>

#include <wmloco/autodiff.hpp>
#include <wmloco/core/rng.hpp>

#include "support/bench.hpp"

namespace {

using namespace wmloco;
namespace ad = wmloco::autodiff;
using S = float;
constexpr Index width = 512;

struct Weights {
  MatX<S> w1, w2, d_w1, d_w2;
  VecX<S> b1, b2, d_b1, d_b2;
};

Weights make_weights(core::Rng& rng) {
  Weights w;
  w.w1.resize(width, width);
  w.w2.resize(width, width);
  rng.fill_normal(w.w1);
  rng.fill_normal(w.w2);
  w.w1 *= S(1) / std::sqrt(S(width));
  w.w2 *= S(1) / std::sqrt(S(width));
  w.b1 = VecX<S>::Constant(width, S(0.01));
  w.b2 = VecX<S>::Constant(width, S(-0.01));
  w.d_w1 = MatX<S>::Zero(width, width);
  w.d_w2 = MatX<S>::Zero(width, width);
  w.d_b1 = VecX<S>::Zero(width);
  w.d_b2 = VecX<S>::Zero(width);
  return w;
}

// the tape version: what a training step builds
struct TapeStep {
  Weights& w;
  const MatX<S>& x;
  const MatX<S>& target;
  ad::Tape<S> tape;
  S loss = 0;

  void operator()() {
    w.d_w1.setZero();
    w.d_w2.setZero();
    w.d_b1.setZero();
    w.d_b2.setZero();
    const auto m = tape.mark();
    auto& t = tape;
    const auto a = ad::linear(t, t.param(w.w1, w.d_w1), t.view(x), t.param(w.b1, w.d_b1));
    const auto h = ad::elu(t, a);
    const auto y = ad::linear(t, t.param(w.w2, w.d_w2), h, t.param(w.b2, w.d_b2));
    const auto l = ad::mse(t, y, t.view(target));
    t.backward(l);
    loss = t.scalar(l);
    t.rewind(m);
  }
};

// the same network by hand, buffers sized once
struct HandStep {
  Weights& w;
  const MatX<S>& x;
  const MatX<S>& target;
  MatX<S> a, h, y, g_y, g_a;
  S loss = 0;

  HandStep(Weights& weights, const MatX<S>& input, const MatX<S>& tgt)
      : w(weights), x(input), target(tgt), a(width, input.cols()), h(width, input.cols()),
        y(width, input.cols()), g_y(width, input.cols()), g_a(width, input.cols()) {}

  void operator()() {
    const S n = static_cast<S>(y.size());
    a.noalias() = w.w1 * x;
    a.colwise() += w.b1;
    h.array() = (a.array() > 0).select(a.array(), a.array().exp() - 1);
    y.noalias() = w.w2 * h;
    y.colwise() += w.b2;
    g_y.array() = y.array() - target.array();
    loss = g_y.squaredNorm() / n;
    g_y *= S(2) / n;
    w.d_w2.noalias() = g_y * h.transpose();
    w.d_b2 = g_y.rowwise().sum();
    g_a.noalias() = w.w2.transpose() * g_y;
    g_a.array() = (a.array() > 0).select(g_a.array(), g_a.array() * (h.array() + 1));
    w.d_w1.noalias() = g_a * x.transpose();
    w.d_b1 = g_a.rowwise().sum();
  }
};

void run_case(Index batch, int threads) {
  Eigen::setNbThreads(threads);
  core::Rng rng(7);
  Weights wt = make_weights(rng), wh = wt;
  MatX<S> x(width, batch), target(width, batch);
  rng.fill_normal(x);
  rng.fill_normal(target);
  TapeStep tape_step{wt, x, target, ad::Tape<S>{}};
  HandStep hand_step(wh, x, target);

  // both sides compute the same gradients before anything is timed
  tape_step();
  hand_step();
  const double err = (wt.d_w1 - wh.d_w1).cwiseAbs().maxCoeff() /
                     std::max(S(1e-12), wh.d_w1.cwiseAbs().maxCoeff());
  if (err > 1e-3 || std::abs(tape_step.loss - hand_step.loss) > 1e-3 * hand_step.loss) {
    std::printf("tape and hand-written disagree (dW1 rel err %g, loss %g vs %g)\n", err,
                tape_step.loss, hand_step.loss);
    std::exit(1);
  }

  // alternate the two sides and keep each one's best median, so load from other processes on
  // a shared machine hits both alike rather than whichever happened to run during a burst
  double ours = 1e30, anchor = 1e30;
  for (int round = 0; round < 3; ++round) {
    ours = std::min(ours, bench::seconds_per_call([&] {
      tape_step();
      bench::keep(tape_step.loss);
    }));
    anchor = std::min(anchor, bench::seconds_per_call([&] {
      hand_step();
      bench::keep(hand_step.loss);
    }));
  }
  bench::report("autodiff_tape_mlp",
                "fwd+bwd 512-512-512 elu mse batch " + std::to_string(batch) + " threads " +
                    std::to_string(threads),
                ours, anchor, "hand_eigen", "s");
}

}  // namespace

int main() {
  for (int threads : {1, 2}) {
    run_case(4096, threads);
    run_case(1, threads);
  }
  return 0;
}
