#include <catch2/catch.hpp>

#include <atomic>
#include <stdexcept>
#include <vector>

#include <wmloco/core/rng.hpp>
#include <wmloco/core/thread_pool.hpp>

using namespace wmloco;

TEST_CASE("parallel_for visits every item exactly once", "[core][thread_pool]") {
  for (int threads : {1, 2, 3}) {
    core::ThreadPool pool(threads);
    for (Index n : {0, 1, 5, 1000}) {
      std::vector<int> hits(static_cast<std::size_t>(n), 0);
      pool.parallel_for(n, [&](Index b, Index e, int) {
        for (Index i = b; i < e; ++i) ++hits[static_cast<std::size_t>(i)];
      });
      for (int h : hits) CHECK(h == 1);
    }
  }
}

TEST_CASE("per-item random streams make results independent of the thread count",
          "[core][thread_pool]") {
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

TEST_CASE("an exception in a worker reaches the caller", "[core][thread_pool]") {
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
