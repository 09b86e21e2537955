#include <atomic>
#include <stdexcept>
#include <thread>
#include <vector>

#include <catch2/catch.hpp>

#include <wmloco/core/rng.hpp>
#include <wmloco/core/thread_pool.hpp>

using namespace wmloco;

TEST_CASE("parallel_for and parallel_for_balanced visit every item exactly once",
          "[core][thread_pool][threads]") {
  for (int threads : {1, 2, 3}) {
    core::ThreadPool pool(threads);
    for (Index n : {0, 1, 5, 1000}) {
      std::vector<int> hits(static_cast<std::size_t>(n), 0), thread_of(hits.size(), -1);
      auto visit = [&](Index b, Index e, int t) {
        for (Index i = b; i < e; ++i) {
          ++hits[static_cast<std::size_t>(i)];
          thread_of[static_cast<std::size_t>(i)] = t;
        }
      };
      pool.parallel_for(n, visit);
      for (int h : hits) CHECK(h == 1);
      // the static cut: thread t has exactly range(n, threads, t)
      for (int t = 0; t < threads; ++t) {
        const auto [b, e] = core::ThreadPool::range(n, threads, t);
        for (Index i = b; i < e; ++i) CHECK(thread_of[static_cast<std::size_t>(i)] == t);
      }
      pool.parallel_for_balanced(n, visit);
      for (int h : hits) CHECK(h == 2);
    }
  }
}

TEST_CASE("per-item random streams make results independent of the thread count",
          "[core][thread_pool][threads]") {
  const core::Rng root(123);
  auto run = [&](int threads) {
    core::ThreadPool pool(threads);
    std::vector<double> out(257);
    pool.parallel_for(257, [&](Index b, Index e, int) {
      for (Index i = b; i < e; ++i) {
        auto rng = root.split(static_cast<std::uint64_t>(i));
        out[static_cast<std::size_t>(i)] = rng.normal();
      }
    });
    return out;
  };
  CHECK(run(1) == run(2));
}

TEST_CASE("an exception in a worker reaches the caller", "[core][thread_pool][threads]") {
  core::ThreadPool pool(2);
  CHECK_THROWS_AS(pool.parallel_for(10,
                                    [](Index b, Index, int) {
                                      if (b > 0) throw std::runtime_error("boom");
                                    }),
                  std::runtime_error);
  // the pool stays usable
  std::atomic<int> count{0};
  pool.parallel_for(10, [&](Index b, Index e, int) { count += static_cast<int>(e - b); });
  CHECK(count == 10);
  CHECK_THROWS_AS(core::ThreadPool(0), Error);
}

TEST_CASE("dispatches reach threads that went to sleep, and the caller sleeps until they finish",
          "[core][thread_pool][threads]") {
  core::ThreadPool pool(3);
  const auto nap = 3 * core::ThreadPool::poll_time;
  std::vector<int> hits(30, 0);
  for (int round = 0; round < 5; ++round) {
    std::this_thread::sleep_for(nap);  // the workers stop polling and sleep
    pool.parallel_for(30, [&](Index b, Index e, int thread) {
      if (thread > 0) std::this_thread::sleep_for(nap);  // the caller, done first, sleeps
      for (Index i = b; i < e; ++i) ++hits[static_cast<std::size_t>(i)];
    });
  }
  for (int h : hits) CHECK(h == 5);
}

TEST_CASE(
    "one shared pool per thread count; a busy pool runs another thread's call inline, a "
    "nested call is refused",
    "[core][thread_pool][threads]") {
  const auto a = core::ThreadPool::shared(2), b = core::ThreadPool::shared(2);
  CHECK(a.get() == b.get());
  CHECK(core::ThreadPool::shared(3).get() != a.get());
  CHECK(core::ThreadPool::shared(3)->size() == 3);

  // two threads dispatch on the same pool at once: every item of both is visited once
  std::vector<int> first(4000, 0), second(4000, 0);
  auto fill = [&](std::vector<int>& hits) {
    for (int round = 0; round < 50; ++round)
      a->parallel_for(static_cast<Index>(hits.size()), [&](Index begin, Index end, int) {
        for (Index i = begin; i < end; ++i) ++hits[static_cast<std::size_t>(i)];
      });
  };
  std::thread other([&] { fill(second); });
  fill(first);
  other.join();
  for (int h : first) CHECK(h == 50);
  for (int h : second) CHECK(h == 50);

  CHECK_THROWS_AS(
      a->parallel_for(4, [&](Index, Index, int) { a->parallel_for(2, [](Index, Index, int) {}); }),
      Error);
}
