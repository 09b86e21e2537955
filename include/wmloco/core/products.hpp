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
#include <utility>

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

/// dst = a·b, or dst += a·b with `Accumulate`; `dst` must not alias `a` or `b`.
template <bool Accumulate = false, class Dst, class A, class B>
void gemm(Dst&& dst, const A& a, const B& b) {
  auto run = [&](auto&& d, const auto& x, const auto& y) {
    if constexpr (Accumulate)
      d.noalias() += x * y;
    else
      d.noalias() = x * y;
  };
  const int threads = detail::deterministic_threads.load(std::memory_order_relaxed);
  const Index rows = dst.rows(), cols = dst.cols();
  const bool by_cols = cols >= rows;
  const Index blocks = ((by_cols ? cols : rows) + deterministic_block - 1) / deterministic_block;
  if (threads == 0 || blocks <= 1) {
    run(dst, a, b);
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
      run(dst.middleCols(first, n), a, b.middleCols(first, n));
    } else {
      const Index n = std::min(deterministic_block, rows - first);
      run(dst.middleRows(first, n), a.middleRows(first, n), b);
    }
  }
}

/// dst += a·b (see `gemm`).
template <class Dst, class A, class B>
void gemm_add(Dst&& dst, const A& a, const B& b) {
  gemm<true>(std::forward<Dst>(dst), a, b);
}

}  // namespace wmloco::core
