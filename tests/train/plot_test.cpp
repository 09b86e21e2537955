#include <cmath>
#include <filesystem>
#include <fstream>
#include <string>

#include <catch2/catch.hpp>

#include <wmloco/train/log.hpp>
#include <wmloco/train/plot.hpp>

using namespace wmloco;

namespace {

long count_colour(const core::Image& img, core::Rgb c) {
  long n = 0;
  for (int y = 0; y < img.height; ++y)
    for (int x = 0; x < img.width; ++x) n += img.get(x, y) == c;
  return n;
}

// the rows of columns [x0, x1] holding colour c: first and last (-1 when none)
std::pair<int, int> rows_of(const core::Image& img, int x0, core::Rgb c, int x1 = -1) {
  int first = -1, last = -1;
  for (int x = x0; x <= std::max(x0, x1); ++x)
    for (int y = 0; y < img.height; ++y)
      if (img.get(x, y) == c) {
        first = first < 0 ? y : std::min(first, y);
        last = std::max(last, y);
      }
  return {first, last};
}

constexpr core::Rgb first{31, 119, 180}, second{214, 39, 40}, grid{225, 225, 225},
    white{255, 255, 255}, text{20, 20, 20};
const core::Rgb first_tint = train::detail::tint(first);

// the plot area of a 640 × 360 chart: y in [48, 320], x from the y axis (found in the image: it
// depends on the widest tick label) to 624
constexpr int right = 624, top = 48, bottom = 320;
int left_of(const core::Image& img) {
  for (int x = 0; x < img.width; ++x)
    if (img.get(x, (top + bottom) / 2) == core::Rgb{60, 60, 60}) return x;
  FAIL("no y axis");
  return -1;
}
// the row of value v on an axis from y0 to y1
int row_of(double v, double y0, double y1) {
  return bottom - int(std::lround((v - y0) / (y1 - y0) * (bottom - top)));
}

}  // namespace

TEST_CASE("nice ticks are round, evenly spaced and cover the range", "[train][plot]") {
  const std::pair<double, double> ranges[] = {{0, 8.675e6}, {-3.2, 17.9}, {0.0012, 0.0087},
                                              {21.1, 21.1}, {0, 0},       {-950, -20},
                                              {0, 1},       {1e-7, 3e-7}};
  for (const auto& [lo, hi] : ranges) {
    CAPTURE(lo, hi);
    const auto t = train::nice_ticks(lo, hi);
    REQUIRE(t.size() >= 3);
    CHECK(t.size() <= 9);
    CHECK(t.front() <= lo);
    CHECK(t.back() >= hi);
    const double step = t[1] - t[0];
    // 1, 2 or 5 times a power of ten
    const double mantissa = step / std::pow(10.0, std::floor(std::log10(step) + 1e-9));
    CHECK((std::abs(mantissa - 1) < 1e-6 || std::abs(mantissa - 2) < 1e-6 ||
           std::abs(mantissa - 5) < 1e-6));
    for (std::size_t k = 0; k < t.size(); ++k) {
      CHECK(std::abs(t[k] / step - std::round(t[k] / step)) < 1e-6);  // a multiple of the step
      if (k > 0) CHECK(std::abs(t[k] - t[k - 1] - step) < 1e-9 * std::max(1.0, std::abs(step)));
    }
    if (lo < hi) {  // tight: the range starts within the first interval and ends within the last
      CHECK(lo < t[1]);
      CHECK(hi > t[t.size() - 2]);
    } else {  // an empty range widened around its value
      CHECK(t.front() < lo);
      CHECK(t.back() > hi);
    }
  }
  CHECK(train::nice_ticks(0, 10) == std::vector<double>{0, 2, 4, 6, 8, 10});
  CHECK_THROWS_WITH(train::nice_ticks(2, 1), Catch::Contains("lo <= hi, got 2, 1"));
}

TEST_CASE("tick labels use K and M and the decimals of the step", "[train][plot]") {
  using V = std::vector<std::string>;
  CHECK(train::tick_labels({0, 2e6, 4e6, 6e6, 8e6, 1e7}) == V{"0", "2M", "4M", "6M", "8M", "10M"});
  CHECK(train::tick_labels({0, 5e5, 1e6, 1.5e6}) == V{"0", "0.5M", "1M", "1.5M"});
  CHECK(train::tick_labels({0, 20000, 40000}) == V{"0", "20K", "40K"});
  CHECK(train::tick_labels({0, 250, 500, 750, 1000}) == V{"0", "250", "500", "750", "1000"});
  CHECK(train::tick_labels({-0.04, -0.02, 0, 0.02}) == V{"-0.04", "-0.02", "0", "0.02"});
  CHECK(train::tick_labels({0.1, 0.2, 0.30000000000000004}) == V{"0.1", "0.2", "0.3"});
  CHECK(train::format_value(920.22) == "920");
  CHECK(train::format_value(-1123.4) == "-1123");
  CHECK(train::format_value(3e-5) == "3e-05");
  CHECK(train::format_value(8675328) == "8.68M");
}

TEST_CASE("the moving average is centred, skips gaps and keeps straight lines", "[train][plot]") {
  CHECK(train::moving_average({1, 2, 3}, 1) == std::vector<double>{1, 2, 3});
  // a ramp stays a ramp inside; the ends average what the window holds
  const auto ramp = train::moving_average({0, 1, 2, 3, 4, 5, 6}, 3);
  CHECK(ramp == std::vector<double>{0.5, 1, 2, 3, 4, 5, 5.5});
  // an alternating series averages to its mean
  const auto flat = train::moving_average({0, 2, 0, 2, 0, 2, 0, 2}, 4);
  for (std::size_t i = 2; i + 2 < flat.size(); ++i) CHECK(flat[i] == 1);
  const double nan = std::nan("");
  const auto gaps = train::moving_average({1, nan, 3, nan, nan, nan}, 3);
  CHECK(gaps[0] == 1);
  CHECK(gaps[1] == 2);
  CHECK(gaps[2] == 3);
  CHECK(std::isnan(gaps[4]));
  CHECK_THROWS_AS(train::moving_average({1}, 0), Error);
}

TEST_CASE("line charts draw each series in its own colour on a grid over the ticks",
          "[train][plot]") {
  const std::vector<double> x{0, 1, 2, 3};
  // y 0..9 → ticks 0, 2, ..., 10; x 0..3 → ticks 0, 0.5, ..., 3
  const auto two = train::line_chart({.title = "TWO", .x_label = "X", .y_label = "Y"},
                                     {{"A", x, {0, 1, 4, 9}}, {"B", {0, 3}, {9, 0}}});
  CHECK(count_colour(two, first) > 100);
  CHECK(count_colour(two, second) > 100);
  const int left = left_of(two);
  CHECK(left == 30);  // the widest tick label, "10", is two characters
  auto py = [](double v) { return row_of(v, 0, 10); };
  // series B starts at (0, 9): the left edge at y = 9 of the 0..10 axis
  bool near_start = false;
  for (int dy = -1; dy <= 1; ++dy)
    near_start = near_start || two.get(left + 1, py(9) + dy) == second;
  CHECK(near_start);
  // horizontal grid lines at the y ticks, none between them (where no series passes)
  const int free_x = left + 3 * (right - left) / 12 + 1;  // just right of the x tick 0.75
  for (int tick = 2; tick <= 10; tick += 2) CHECK(two.get(free_x + 30, py(tick)) == grid);
  CHECK(two.get(free_x + 30, py(5)) == white);
  // vertical grid lines at the x ticks 0.5, 1, ...: one in every sixth of the width
  for (int k = 1; k < 6; ++k)
    CHECK(two.get(left + int(std::lround(k / 6.0 * (right - left))), py(7)) == grid);
  // the axis labels are drawn: text pixels below the x axis' numbers, and above the plot area
  auto dark_in = [&](int x0, int y0, int x1, int y1) {
    long n = 0;
    for (int yy = y0; yy < y1; ++yy)
      for (int xx = x0; xx < x1; ++xx) n += two.get(xx, yy) == text;
    return n;
  };
  CHECK(dark_in(left, bottom + 20, right, two.height) > 0);
  CHECK(dark_in(0, 26, 40, 38) > 0);
  const auto unlabelled = train::line_chart({.title = "TWO"}, {{"A", x, {0, 1, 4, 9}}});
  long below = 0;
  for (int yy = bottom + 20; yy < unlabelled.height; ++yy)
    for (int xx = 0; xx < unlabelled.width; ++xx) below += unlabelled.get(xx, yy) == text;
  CHECK(below == 0);
  CHECK_THROWS_WITH(train::line_chart({.title = "T"}, {{"A", {1, 0}, {0, 0}}}),
                    Catch::Contains("x of series 'A' must be non-decreasing"));
}

TEST_CASE("the moving average is drawn over the raw line in a lighter tint", "[train][plot]") {
  std::vector<double> x, y;
  for (int i = 0; i <= 100; ++i) {
    x.push_back(i);
    y.push_back(i % 2 == 0 ? 2 : 8);  // raw zig-zag between 2 and 8; its average is 5
  }
  const auto img = train::line_chart(
      {.title = "ZIGZAG", .x_label = "STEP", .y_label = "VALUE", .smooth = 10}, {{"", x, y}});
  // y 2..8 → ticks 2, 3, ..., 8 (step 1); in the middle the average sits at 5
  auto py = [](double v) { return row_of(v, 2, 8); };
  const int mid = (left_of(img) + right) / 2;
  const auto [lo, hi] = rows_of(img, mid, first, mid + 12);
  CHECK(std::abs(lo - py(5)) <= 1);
  CHECK(std::abs(hi - py(5)) <= 1);
  // the raw zig-zag spans 2..8 in the tint (12 columns hold two of its points)
  const auto [raw_top, raw_bottom] = rows_of(img, mid, first_tint, mid + 12);
  CHECK(std::abs(raw_top - py(8)) <= 1);
  CHECK(std::abs(raw_bottom - py(2)) <= 1);
  // without smoothing: the raw line in full colour, no tint
  const auto raw = train::line_chart({.title = "ZIGZAG"}, {{"", x, y}});
  CHECK(count_colour(raw, first_tint) == 0);
  const auto [raw_lo, raw_hi] = rows_of(raw, mid, first, mid + 12);
  CHECK(std::abs(raw_lo - py(8)) <= 1);
  CHECK(std::abs(raw_hi - py(2)) <= 1);
}

TEST_CASE("seeds sharing a label are one mean ± std band between their extremes", "[train][plot]") {
  // three seeds, constant 1, 2 and 3 over x 0..10, plus a single run B at 9: the band of A is
  // 2 ± sqrt(2/3) and its mean line 2
  const std::vector<double> x{0, 5, 10};
  const std::vector<train::Series> s{
      {"A", x, {1, 1, 1}}, {"A", x, {2, 2, 2}}, {"A", x, {3, 3, 3}}, {"B", x, {9, 9, 9}}};
  const auto img = train::line_chart({.title = "SEEDS", .x_label = "STEP", .y_label = "VALUE"}, s);
  auto py = [](double v) { return row_of(v, 0, 10); };  // data 1..9: ticks 0, 2, ..., 10
  const int mid = (left_of(img) + right) / 2;
  const auto [band_top, band_bottom] = rows_of(img, mid, first_tint);
  const double spread = std::sqrt(2.0 / 3);
  CHECK(std::abs(band_top - py(2 + spread)) <= 1);
  CHECK(std::abs(band_bottom - py(2 - spread)) <= 1);
  // the band lies within the seeds' minimum and maximum
  CHECK(band_top >= py(3));
  CHECK(band_bottom <= py(1));
  const auto [mean_top, mean_bottom] = rows_of(img, mid, first);
  CHECK(std::abs(mean_top - py(2)) <= 1);
  CHECK(mean_bottom == mean_top);
  // B alone: a line, no band
  CHECK(rows_of(img, mid, second).first == py(9));
  CHECK(rows_of(img, mid, train::detail::tint(second)).first == -1);
  // two seeds: mean ± population std is exactly their envelope
  const auto pair =
      train::line_chart({.title = "PAIR"}, {{"A", x, {1, 1, 1}}, {"A", x, {3, 3, 3}}});
  auto py3 = [](double v) { return row_of(v, 1, 3); };  // ticks 1, 1.5, ..., 3
  const auto [pair_top, pair_bottom] = rows_of(pair, (left_of(pair) + right) / 2, first_tint);
  CHECK(std::abs(pair_top - py3(3)) <= 1);
  CHECK(std::abs(pair_bottom - py3(1)) <= 1);
  // the band covers only the x range every seed has: a seed ending at 5 ends it there
  const auto partial =
      train::line_chart({.title = "PARTIAL"}, {{"A", x, {1, 1, 1}}, {"A", {0, 5}, {3, 3}}});
  const int partial_left = left_of(partial);
  CHECK(rows_of(partial, partial_left + (right - partial_left) / 4, first_tint).first >= 0);
  CHECK(rows_of(partial, partial_left + 3 * (right - partial_left) / 4, first_tint).first == -1);
}

TEST_CASE("CSV logs read back by column; bad cells name their line and column", "[train][log]") {
  const auto path = (std::filesystem::temp_directory_path() / "wmloco_log_test.csv").string();
  std::ofstream(path) << "iteration,mean_return\n1,0.5\n2,-1e-3\n";
  const auto t = train::read_csv(path);
  CHECK(t.column("iteration") == std::vector<double>{1, 2});
  CHECK(t.column("mean_return") == std::vector<double>{0.5, -1e-3});
  CHECK_THROWS_WITH(t.column("kl"),
                    Catch::Contains("no column 'kl'") && Catch::Contains("iteration, mean_return"));
  std::ofstream(path) << "iteration,mean_return\n1,0.5\n2,abc\n";
  CHECK_THROWS_WITH(train::read_csv(path),
                    Catch::Contains(":3: column 'mean_return'") && Catch::Contains("'abc'"));
  std::ofstream(path) << "iteration,mean_return\n1\n";
  CHECK_THROWS_WITH(train::read_csv(path), Catch::Contains(":2: 1 cells, the header has 2"));
}
