#pragma once
/// \file A fixed pool of worker threads for batched work over envs or samples.
///
/// `parallel_for(n, fn)` cuts [0, n) into one contiguous range per thread, in thread order, and
/// calls `fn(begin, end, thread)`; the cut depends only on n and the thread count, so the stages
/// of a step that pass an env's data along find it in the cache of the thread that wrote it.
/// `parallel_for_balanced(n, fn)` hands [0, n) out in smaller chunks to whichever thread is free,
/// for items of unequal cost (an env with more contacts, on harder terrain). The caller takes its
/// share itself, and a pool of one thread runs inline with no synchronisation. `fn` must make each
/// item's result depend on the item alone (scratch indexed by `thread` is fine), and work that
/// draws random numbers takes them from per-item streams (`Rng::split(item)`), which makes results
/// independent of the thread count. Dispatch allocates nothing; idle threads poll briefly before
/// they sleep (`poll_time`).

#include <algorithm>
#include <atomic>
#include <chrono>
#include <condition_variable>
#include <cstdint>
#include <exception>
#include <map>
#include <memory>
#include <mutex>
#include <thread>
#include <type_traits>
#include <utility>
#include <vector>

#include <wmloco/core/check.hpp>
#include <wmloco/core/eigen.hpp>

namespace wmloco::core {

class ThreadPool {
 public:
  /// How long an idle thread polls for the next dispatch (or the caller for the workers to
  /// finish) before it sleeps. Waking a sleeping thread costs ~10 µs, more in a VM, and a task
  /// step dispatches about ten short loops back to back; the poll yields the core each time
  /// round, so a poller gives way to any runnable thread (another pool's, say).
  static constexpr std::chrono::microseconds poll_time{100};

  /// \param threads total threads including the caller (≥ 1)
  explicit ThreadPool(int threads = 1) : threads_(threads) {
    WMLOCO_REQUIRE(threads >= 1, "ThreadPool: threads must be >= 1, got ", threads);
    errors_.resize(static_cast<std::size_t>(threads));
    workers_.reserve(static_cast<std::size_t>(threads - 1));
    for (int t = 1; t < threads; ++t) workers_.emplace_back([this, t] { work(t); });
  }
  ThreadPool(const ThreadPool&) = delete;
  ThreadPool& operator=(const ThreadPool&) = delete;
  ~ThreadPool() {
    stop_.store(true);
    {
      std::lock_guard lock(mutex_);
      wake_.notify_all();
    }
    for (auto& w : workers_) w.join();
  }

  /// The process's pool of `threads` threads, made on first request and kept while anyone
  /// holds it. The task, the simulator and the simulator bindings take theirs from here, so
  /// their workers never compete for the cores.
  static std::shared_ptr<ThreadPool> shared(int threads) {
    static std::mutex registry_mutex;
    static std::map<int, std::weak_ptr<ThreadPool>> registry;
    std::lock_guard lock(registry_mutex);
    std::weak_ptr<ThreadPool>& slot = registry[threads];
    std::shared_ptr<ThreadPool> pool = slot.lock();
    if (!pool) {
      pool = std::make_shared<ThreadPool>(threads);
      slot = pool;
    }
    return pool;
  }

  int size() const { return threads_; }

  /// The range of items of thread t when n items are cut over `threads` threads.
  static std::pair<Index, Index> range(Index n, int threads, int t) {
    const Index base = n / threads, extra = n % threads;
    const Index begin = t * base + std::min<Index>(t, extra);
    return {begin, begin + base + (t < extra ? 1 : 0)};
  }

  /// Chunks per thread `parallel_for_balanced` cuts a dispatch into: enough to even out items of
  /// unequal cost, few enough that taking one (an atomic increment) costs nothing measurable.
  static constexpr Index chunks_per_thread = 16;

  /// Runs fn(begin, end, thread) over the static cut of [0, n) (`range`); returns when all are
  /// done. An exception thrown by any range is rethrown here (the first one, by thread order).
  /// While another thread's call holds the pool, a call runs all of [0, n) inline as thread 0 (so
  /// scratch indexed by thread stays the caller's own); a call from inside a range is an error.
  template <class Fn>
  void parallel_for(Index n, Fn&& fn) {
    dispatch(n, 0, std::forward<Fn>(fn));
  }

  /// As `parallel_for`, but each thread takes chunks of about n / (chunks_per_thread · threads)
  /// items, in order, until none is left.
  template <class Fn>
  void parallel_for_balanced(Index n, Fn&& fn) {
    dispatch(n, std::max<Index>(1, n / (chunks_per_thread * threads_)), std::forward<Fn>(fn));
  }

 private:
  // grain 0: the static cut; otherwise chunks of `grain` items
  template <class Fn>
  void dispatch(Index n, Index grain, Fn&& fn) {
    WMLOCO_REQUIRE(running_ != this, "ThreadPool::parallel_for: nested call from inside a range");
    if (n <= 0) return;
    if (threads_ == 1 || n == 1 || busy_.exchange(true)) {
      fn(Index(0), n, 0);
      return;
    }
    struct Release {
      std::atomic<bool>& busy;
      ~Release() { busy.store(false); }
    } release{busy_};
    using F = std::remove_reference_t<Fn>;
    auto call = [](void* ctx, Index b, Index e, int t) { (*static_cast<F*>(ctx))(b, e, t); };
    task_ = {call, const_cast<void*>(static_cast<const void*>(&fn)), n, grain};
    next_.store(0);
    std::fill(errors_.begin(), errors_.end(), nullptr);
    pending_.store(threads_ - 1);
    generation_.fetch_add(1);  // publishes the task; every worker finished the previous one
    if (sleepers_.load() > 0) {
      std::lock_guard lock(mutex_);
      wake_.notify_all();
    }
    run(0);
    const auto finished = [this] { return pending_.load() == 0; };
    if (!poll(finished)) {
      std::unique_lock lock(mutex_);
      caller_sleeps_.store(true);
      done_.wait(lock, finished);
      caller_sleeps_.store(false);
    }
    for (auto& e : errors_)
      if (e) std::rethrow_exception(e);
  }

  struct Task {
    void (*call)(void*, Index, Index, int) = nullptr;
    void* ctx = nullptr;
    Index n = 0;
    Index grain = 0;
  };

  // polls `ready` for up to poll_time; false if it never held
  template <class Ready>
  static bool poll(const Ready& ready) {
    const auto until = std::chrono::steady_clock::now() + poll_time;
    for (int i = 1;; ++i) {
      if (ready()) return true;
      if (i % 16 == 0 && std::chrono::steady_clock::now() > until) return false;
      std::this_thread::yield();
    }
  }

  // thread t's share of the task
  void run(int t) {
    running_ = this;
    try {
      if (task_.grain == 0) {
        const auto [b, e] = range(task_.n, threads_, t);
        if (b < e) task_.call(task_.ctx, b, e, t);
      } else {
        for (Index b; (b = next_.fetch_add(task_.grain)) < task_.n;)
          task_.call(task_.ctx, b, std::min(b + task_.grain, task_.n), t);
      }
    } catch (...) {
      errors_[static_cast<std::size_t>(t)] = std::current_exception();
    }
    running_ = nullptr;
  }

  // Sleeping and waking pair sequentially consistent atomics: a thread announces it sleeps
  // (sleepers_, caller_sleeps_) before it rechecks its condition under the mutex, and the
  // other side changes the condition before it reads the announcement, so one of the two
  // always sees the other and no wake-up is lost.
  void work(int t) {
    std::uint64_t seen = 0;
    const auto ready = [&] { return stop_.load() || generation_.load() != seen; };
    while (true) {
      if (!poll(ready)) {
        std::unique_lock lock(mutex_);
        sleepers_.fetch_add(1);
        wake_.wait(lock, ready);
        sleepers_.fetch_sub(1);
      }
      if (stop_.load()) return;
      seen = generation_.load();
      run(t);
      if (pending_.fetch_sub(1) == 1 && caller_sleeps_.load()) {
        std::lock_guard lock(mutex_);
        done_.notify_one();
      }
    }
  }

  int threads_;
  std::vector<std::thread> workers_;
  std::mutex mutex_;
  std::condition_variable wake_, done_;
  Task task_;
  std::vector<std::exception_ptr> errors_;
  std::atomic<std::uint64_t> generation_{0};
  std::atomic<Index> next_{0};  // first item of the next chunk (balanced)
  std::atomic<int> pending_{0};
  std::atomic<int> sleepers_{0};
  std::atomic<bool> caller_sleeps_{false};
  std::atomic<bool> stop_{false};
  std::atomic<bool> busy_{false};
  // the pool whose range runs on this thread, to refuse nested calls
  static inline thread_local const ThreadPool* running_ = nullptr;
};

}  // namespace wmloco::core
