#pragma once
/// \file Weight initialisers with PyTorch's definitions (`torch.nn.init`), drawing from an
/// explicit `core::Rng&`.
///
/// Fan-in / fan-out follow `torch.nn.init._calculate_fan_in_and_fan_out` for a tensor of
/// PyTorch shape [dim0, dim1, receptive…]: fan_in = dim1 · receptive, fan_out = dim0 · receptive.
/// Our Linear weight [out × in] has fan_in = in; a Conv2d weight stored [Cin·kh·kw × Cout] has
/// fan_in = Cin·kh·kw; a ConvTranspose2d weight [Cout·kh·kw × Cin] has fan_in = Cout·kh·kw
/// (PyTorch's dim1 of [Cin, Cout, kh, kw]).

#include <cmath>
#include <type_traits>

#include <Eigen/QR>

#include <wmloco/core/check.hpp>
#include <wmloco/core/eigen.hpp>
#include <wmloco/core/rng.hpp>

namespace wmloco::nn {

/// Fan-in and fan-out of a tensor (see the file comment).
struct Fans {
  Index fan_in = 1, fan_out = 1;
};

/// U(lo, hi) in every element.
template <class M>
void init_uniform(M&& m, double lo, double hi, core::Rng& rng) {
  using S = typename std::decay_t<M>::Scalar;
  for (Index j = 0; j < m.cols(); ++j)
    for (Index i = 0; i < m.rows(); ++i) m(i, j) = static_cast<S>(rng.uniform(lo, hi));
}

/// N(0, std²) in every element.
template <class M>
void init_normal(M&& m, double stddev, core::Rng& rng) {
  using S = typename std::decay_t<M>::Scalar;
  for (Index j = 0; j < m.cols(); ++j)
    for (Index i = 0; i < m.rows(); ++i) m(i, j) = static_cast<S>(stddev * rng.normal());
}

/// The bound of `kaiming_uniform_(a, mode='fan_in', nonlinearity='leaky_relu')`:
/// √(2 / (1 + a²)) · √(3 / fan_in). With a = √5 (nn.Linear / nn.Conv default) it is 1/√fan_in.
inline double kaiming_uniform_bound(Index fan_in, double a = std::sqrt(5.0)) {
  WMLOCO_REQUIRE(fan_in > 0, "kaiming_uniform: fan_in must be > 0, got ", fan_in);
  return std::sqrt(2.0 / (1.0 + a * a)) * std::sqrt(3.0 / static_cast<double>(fan_in));
}

/// `nn.init.kaiming_uniform_(w, a)`: U(−bound, bound) with `kaiming_uniform_bound`.
template <class M>
void kaiming_uniform(M&& w, Fans fans, core::Rng& rng,
                     double a = std::sqrt(5.0)) {
  const double bound = kaiming_uniform_bound(fans.fan_in, a);
  init_uniform(w, -bound, bound, rng);
}

/// PyTorch's default bias of nn.Linear / nn.Conv*: U(−1/√fan_in, 1/√fan_in).
template <class M>
void default_bias(M&& b, Fans fans, core::Rng& rng) {
  WMLOCO_REQUIRE(fans.fan_in > 0, "default_bias: fan_in must be > 0, got ", fans.fan_in);
  const double bound = 1.0 / std::sqrt(static_cast<double>(fans.fan_in));
  init_uniform(b, -bound, bound, rng);
}

/// `nn.init.xavier_uniform_(w, gain)`: U(±gain·√(6 / (fan_in + fan_out))).
template <class M>
void xavier_uniform(M&& w, Fans fans, core::Rng& rng,
                    double gain = 1.0) {
  const double bound = gain * std::sqrt(6.0 / static_cast<double>(fans.fan_in + fans.fan_out));
  init_uniform(w, -bound, bound, rng);
}

/// `nn.init.xavier_normal_(w, gain)`: N(0, gain² · 2 / (fan_in + fan_out)).
template <class M>
void xavier_normal(M&& w, Fans fans, core::Rng& rng, double gain = 1.0) {
  const double stddev = gain * std::sqrt(2.0 / static_cast<double>(fans.fan_in + fans.fan_out));
  init_normal(w, stddev, rng);
}

/// `nn.init.orthogonal_(w, gain)` on a matrix: the Q of the QR factorisation of a standard
/// normal matrix (of the taller orientation), signs fixed by diag(R), scaled by gain. The
/// result has orthonormal rows or columns (whichever are fewer) times gain.
template <class M>
void orthogonal(M&& w, core::Rng& rng, double gain = 1.0) {
  using S = typename std::decay_t<M>::Scalar;
  const Index rows = w.rows(), cols = w.cols();
  WMLOCO_REQUIRE(rows > 0 && cols > 0, "orthogonal: empty matrix ", rows, "x", cols);
  const bool transpose = rows < cols;
  const Index tall = transpose ? cols : rows, narrow = transpose ? rows : cols;
  MatX<double> a(tall, narrow);
  rng.fill_normal(a);
  Eigen::HouseholderQR<MatX<double>> qr(a);
  MatX<double> q = qr.householderQ() * MatX<double>::Identity(tall, narrow);
  const MatX<double> r = qr.matrixQR().topRows(narrow).template triangularView<Eigen::Upper>();
  for (Index k = 0; k < narrow; ++k)
    if (r(k, k) < 0) q.col(k) = -q.col(k);
  q *= gain;
  if (transpose)
    w = q.transpose().template cast<S>();
  else
    w = q.template cast<S>();
}

}  // namespace wmloco::nn
