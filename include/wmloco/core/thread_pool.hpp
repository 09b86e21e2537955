#pragma once
/// \file A fixed pool of worker threads for batched work over envs or samples.
///
/// `parallel_for(n, fn)` cuts [0, n) into one contiguous range per thread, in thread order, and
/// calls `fn(begin, end, thread)`. The cut depends only on n and the thread count, and the caller
/// runs range 0 itself, so a pool of one thread runs inline with no synchronisation. Work that
/// draws random numbers takes them from per-item streams (`Rng::split(item)`), which makes
/// results independent of the thread count. Dispatch allocates nothing.

#include <condition_variable>
#include <exception>
#include <mutex>
#include <thread>
#include <vector>

#include <wmloco/core/check.hpp>
#include <wmloco/core/eigen.hpp>

namespace wmloco::core {

class ThreadPool {
 public:
  /// \param threads total threads including the caller (≥ 1)
  explicit ThreadPool(int threads = 1) : threads_(threads) {
    WMLOCO_REQUIRE(threads >= 1, "ThreadPool: threads must be >= 1, got ", threads);
    workers_.reserve(static_cast<std::size_t>(threads - 1));
    for (int t = 1; t < threads; ++t) workers_.emplace_back([this, t] { work(t); });
  }
  ThreadPool(const ThreadPool&) = delete;
  ThreadPool& operator=(const ThreadPool&) = delete;
  ~ThreadPool() {
    {
      std::lock_guard lock(mutex_);
      stop_ = true;
    }
    wake_.notify_all();
    for (auto& w : workers_) w.join();
  }

  int size() const { return threads_; }

  /// The range of items of thread t when n items are cut over `threads` threads.
  static std::pair<Index, Index> range(Index n, int threads, int t) {
    const Index base = n / threads, extra = n % threads;
    const Index begin = t * base + std::min<Index>(t, extra);
    return {begin, begin + base + (t < extra ? 1 : 0)};
  }

  /// Runs fn(begin, end, thread) over a static cut of [0, n); returns when all are done. An
  /// exception thrown by any range is rethrown here (the first one, by thread order).
  template <class Fn>
  void parallel_for(Index n, Fn&& fn) {
    if (n <= 0) return;
    if (threads_ == 1 || n == 1) {
      fn(Index(0), n, 0);
      return;
    }
    auto call = [](void* ctx, Index b, Index e, int t) { (*static_cast<Fn*>(ctx))(b, e, t); };
    {
      std::lock_guard lock(mutex_);
      task_ = {call, static_cast<void*>(&fn), n};
      pending_ = threads_ - 1;
      errors_.assign(static_cast<std::size_t>(threads_), nullptr);
      ++generation_;
    }
    wake_.notify_all();
    run_range(0);
    std::unique_lock lock(mutex_);
    done_.wait(lock, [this] { return pending_ == 0; });
    for (auto& e : errors_)
      if (e) std::rethrow_exception(e);
  }

 private:
  struct Task {
    void (*call)(void*, Index, Index, int) = nullptr;
    void* ctx = nullptr;
    Index n = 0;
  };

  void run_range(int t) {
    const auto [b, e] = range(task_.n, threads_, t);
    if (b >= e) return;
    try {
      task_.call(task_.ctx, b, e, t);
    } catch (...) {
      errors_[static_cast<std::size_t>(t)] = std::current_exception();
    }
  }

  void work(int t) {
    std::size_t seen = 0;
    while (true) {
      {
        std::unique_lock lock(mutex_);
        wake_.wait(lock, [&] { return stop_ || generation_ != seen; });
        if (stop_) return;
        seen = generation_;
      }
      run_range(t);
      {
        std::lock_guard lock(mutex_);
        if (--pending_ == 0) done_.notify_one();
      }
    }
  }

  int threads_;
  std::vector<std::thread> workers_;
  std::mutex mutex_;
  std::condition_variable wake_, done_;
  Task task_;
  std::vector<std::exception_ptr> errors_;
  std::size_t generation_ = 0;
  int pending_ = 0;
  bool stop_ = false;
};

}  // namespace wmloco::core
