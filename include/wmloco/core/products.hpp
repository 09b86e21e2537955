#pragma once
/// \file The networks' matrix products, with a deterministic mode (issue #17): results that do
/// not depend on the thread count.
///
/// Eigen's multi-threaded GEMM chooses its blocking of the inner dimension from the thread
/// count, so the same product rounds differently on 1 and 2 threads, and two trainings of one
/// seed drift apart (the simulator and every other stage are bit-identical across threads).
/// Inside a `DeterministicProducts` scope Eigen runs single-threaded, and `gemm` cuts the result
/// into blocks of `deterministic_block` rows or columns — a partition fixed by the result's
/// shape alone, never cutting the inner dimension — and runs the blocks on the scope's threads
/// (OpenMP; in order without it). Each block is the same single-threaded product on any thread
/// count, so every element is too. Products outside `gemm` stay deterministic in the scope;
/// they only lose their threads.

#include <algorithm>
#include <atomic>
#include <type_traits>
#include <utility>

#include <wmloco/core/check.hpp>
#include <wmloco/core/eigen.hpp>

namespace wmloco::core {

/// Rows or columns per block of a deterministic product.
inline constexpr Index deterministic_block = 128;

namespace detail {
/// Threads of the deterministic products; 0: the mode is off.
inline std::atomic<int> deterministic_threads{0};
}  // namespace detail

/// Deterministic products on the current Eigen thread count for a scope (`on` false: nothing
/// changes); restores Eigen's setting after, throw or not. Not for concurrent scopes.
class DeterministicProducts {
 public:
  explicit DeterministicProducts(bool on) : on_(on && detail::deterministic_threads == 0) {
    if (!on_) return;
    saved_ = Eigen::nbThreads();
    detail::deterministic_threads = saved_;
    Eigen::setNbThreads(1);
  }
  ~DeterministicProducts() {
    if (!on_) return;
    Eigen::setNbThreads(saved_);
    detail::deterministic_threads = 0;
  }
  DeterministicProducts(const DeterministicProducts&) = delete;
  DeterministicProducts& operator=(const DeterministicProducts&) = delete;

 private:
  bool on_;
  int saved_ = 1;
};

namespace detail {

template <class S>
using ColumnMajorView = Eigen::Map<const MatX<S>, 0, Eigen::OuterStride<>>;

// A product operand as column-major memory, or the transpose of it: a row-major operand is the
// transpose of the column-major matrix its memory holds.
template <class S>
struct Operand {
  ColumnMajorView<S> memory;
  bool transposed;

  Index rows() const { return transposed ? memory.cols() : memory.rows(); }
  Index cols() const { return transposed ? memory.rows() : memory.cols(); }
  Operand t() const { return {memory, !transposed}; }
  // columns [first, first + n) of the operand: columns of the memory, or rows if transposed
  Operand middle_cols(Index first, Index n) const {
    return transposed ? Operand{slice_rows(first, n), true} : Operand{slice_cols(first, n), false};
  }
  Operand middle_rows(Index first, Index n) const { return t().middle_cols(first, n).t(); }

 private:
  ColumnMajorView<S> slice_cols(Index first, Index n) const {
    return {memory.data() + first * memory.outerStride(), memory.rows(), n,
            Eigen::OuterStride<>(memory.outerStride())};
  }
  ColumnMajorView<S> slice_rows(Index first, Index n) const {
    return {memory.data() + first, n, memory.cols(), Eigen::OuterStride<>(memory.outerStride())};
  }
};

template <class X>
constexpr bool has_unit_inner_stride =
    Eigen::internal::inner_stride_at_compile_time<std::remove_cvref_t<X>>::ret == 1;

template <class X>
Operand<typename std::remove_cvref_t<X>::Scalar> operand(const X& x) {
  const Eigen::OuterStride<> stride(x.outerStride());
  if constexpr (std::remove_cvref_t<X>::IsRowMajor)
    return {{x.data(), x.cols(), x.rows(), stride}, true};
  else
    return {{x.data(), x.rows(), x.cols(), stride}, false};
}

// an operand as it is when it has unit inner stride, else evaluated (Eigen's GEMM would
// evaluate it into a temporary too)
template <class X>
decltype(auto) unit_stride(const X& x) {
  if constexpr (has_unit_inner_stride<X>)
    return (x);
  else
    return MatX<typename X::Scalar>(x);
}

// d = a·b or d += a·b over strided column-major memory: four Eigen products per scalar type
// and mode, whatever the callers' expression types (each distinct type would instantiate
// Eigen's GEMM anew, which is most of the compile time of the files that train a network)
template <bool Accumulate, class S>
void multiply(Eigen::Map<MatX<S>, 0, Eigen::OuterStride<>> d, const Operand<S>& a,
              const Operand<S>& b) {
  auto run = [&](const auto& x, const auto& y) {
    if constexpr (Accumulate)
      d.noalias() += x * y;
    else
      d.noalias() = x * y;
  };
  if (a.transposed) {
    if (b.transposed)
      run(a.memory.transpose(), b.memory.transpose());
    else
      run(a.memory.transpose(), b.memory);
  } else {
    if (b.transposed)
      run(a.memory, b.memory.transpose());
    else
      run(a.memory, b.memory);
  }
}

template <bool Accumulate, class S>
void gemm_dense(S* dst, Index rows, Index cols, Index dst_stride, const Operand<S>& a,
                const Operand<S>& b) {
  using Result = Eigen::Map<MatX<S>, 0, Eigen::OuterStride<>>;
  const Eigen::OuterStride<> stride(dst_stride);
  const int threads = deterministic_threads.load(std::memory_order_relaxed);
  const bool by_cols = cols >= rows;
  const Index blocks = ((by_cols ? cols : rows) + deterministic_block - 1) / deterministic_block;
  if (threads == 0 || blocks <= 1) {
    multiply<Accumulate>(Result(dst, rows, cols, stride), a, b);
    return;
  }
  // blocks of one shape each (the last may be narrower): the same on every thread count
#ifdef _OPENMP
#pragma omp parallel for schedule(static) num_threads(threads)
#endif
  for (Index k = 0; k < blocks; ++k) {
    const Index first = k * deterministic_block;
    if (by_cols) {
      const Index n = std::min(deterministic_block, cols - first);
      multiply<Accumulate>(Result(dst + first * dst_stride, rows, n, stride), a,
                           b.middle_cols(first, n));
    } else {
      const Index n = std::min(deterministic_block, rows - first);
      multiply<Accumulate>(Result(dst + first, n, cols, stride), a.middle_rows(first, n), b);
    }
  }
}

}  // namespace detail

/// dst = a·b, or dst += a·b with `Accumulate`; `dst` must not alias `a` or `b`. Operands of any
/// expression type share one set of Eigen products per scalar type (see `detail::multiply`).
template <bool Accumulate = false, class Dst, class A, class B>
void gemm(Dst&& dst, const A& a, const B& b) {
  using Result = std::remove_cvref_t<Dst>;
  const auto& a_dense = detail::unit_stride(a);
  const auto& b_dense = detail::unit_stride(b);
  const auto x = detail::operand(a_dense);
  const auto y = detail::operand(b_dense);
  if constexpr (!Accumulate && std::is_base_of_v<Eigen::PlainObjectBase<Result>, Result>)
    dst.resize(x.rows(), y.cols());  // as Eigen's assignment of a product would
  WMLOCO_CHECK(x.cols() == y.rows() && dst.rows() == x.rows() && dst.cols() == y.cols(),
               "gemm of ", x.rows(), "×", x.cols(), " by ", y.rows(), "×", y.cols(), " into ",
               dst.rows(), "×", dst.cols());
  if constexpr (!detail::has_unit_inner_stride<Result>) {  // e.g. a row of a column-major matrix
    using Plain = MatX<typename Result::Scalar>;
    Plain result = Accumulate ? Plain(dst) : Plain(dst.rows(), dst.cols());
    detail::gemm_dense<Accumulate>(result.data(), result.rows(), result.cols(), result.rows(), x,
                                   y);
    dst = result;
  } else if constexpr (Result::IsRowMajor) {  // dstᵀ = bᵀ·aᵀ in dst's memory
    detail::gemm_dense<Accumulate>(dst.data(), dst.cols(), dst.rows(), dst.outerStride(), y.t(),
                                   x.t());
  } else {
    detail::gemm_dense<Accumulate>(dst.data(), dst.rows(), dst.cols(), dst.outerStride(), x, y);
  }
}

/// dst += a·b (see `gemm`).
template <class Dst, class A, class B>
void gemm_add(Dst&& dst, const A& a, const B& b) {
  gemm<true>(std::forward<Dst>(dst), a, b);
}

}  // namespace wmloco::core
