#include <catch2/catch.hpp>

#include <filesystem>
#include <fstream>
#include <string>

#include <wmloco/train/log.hpp>
#include <wmloco/train/plot.hpp>

using namespace wmloco;

namespace {

long count_colour(const core::Image& img, core::Rgb c) {
  long n = 0;
  for (int y = 0; y < img.height; ++y)
    for (int x = 0; x < img.width; ++x) {
      const auto p = img.get(x, y);
      n += p.r == c.r && p.g == c.g && p.b == c.b;
    }
  return n;
}

constexpr core::Rgb first{31, 119, 180}, second{214, 39, 40};

}  // namespace

TEST_CASE("line charts draw each series in its own colour over a shared range", "[train][plot]") {
  const std::vector<double> x{0, 1, 2, 3};
  const auto one = train::line_chart("ONE", x, {0, 1, 4, 9});
  CHECK(count_colour(one, first) > 100);
  CHECK(count_colour(one, second) == 0);
  const auto two = train::line_chart(
      "TWO", std::vector<train::Series>{{"A", x, {0, 1, 4, 9}}, {"B", {0, 3}, {9, 0}}});
  CHECK(count_colour(two, first) > 100);
  CHECK(count_colour(two, second) > 100);
  // the shared y range: series B starts at the top-left of the plot area (y = 9 is the max)
  const int left = 90, top = 40;
  bool near_corner = false;
  for (int dy = -2; dy <= 2; ++dy)
    for (int dx = -2; dx <= 2; ++dx) {
      const auto p = two.get(left + dx, top + dy);
      near_corner = near_corner || (p.r == second.r && p.g == second.g && p.b == second.b);
    }
  CHECK(near_corner);
}

TEST_CASE("CSV logs read back by column; bad cells name their line and column",
          "[train][log]") {
  const auto path = (std::filesystem::temp_directory_path() / "wmloco_log_test.csv").string();
  std::ofstream(path) << "iteration,mean_return\n1,0.5\n2,-1e-3\n";
  const auto t = train::read_csv(path);
  CHECK(t.column("iteration") == std::vector<double>{1, 2});
  CHECK(t.column("mean_return") == std::vector<double>{0.5, -1e-3});
  CHECK_THROWS_WITH(t.column("kl"), Catch::Contains("no column 'kl'") &&
                                        Catch::Contains("iteration, mean_return"));
  std::ofstream(path) << "iteration,mean_return\n1,0.5\n2,abc\n";
  CHECK_THROWS_WITH(train::read_csv(path), Catch::Contains(":3: column 'mean_return'") &&
                                               Catch::Contains("'abc'"));
  std::ofstream(path) << "iteration,mean_return\n1\n";
  CHECK_THROWS_WITH(train::read_csv(path), Catch::Contains(":2: 1 cells, the header has 2"));
}
