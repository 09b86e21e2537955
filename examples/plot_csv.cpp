// A line chart of any numeric CSV's columns (e.g. the soak's rss.csv, or a run's per-iteration
// timings in log.csv): one line per --y column over the --x column, written as a PNG, and each
// column's count, first, last, minimum, maximum and mean printed.
//
// usage: plot_csv --csv FILE --x COLUMN --y COLUMN[,COLUMN...] [--out FILE.png]
//                 [--title T] [--x-label L] [--y-label L] [--smooth K] [--smoke]
// --smoke charts a synthetic two-column file in a temporary directory.

#include <algorithm>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <string>
#include <vector>

#include <wmloco/core/image.hpp>
#include <wmloco/train/log.hpp>
#include <wmloco/train/plot.hpp>

#include "common/command_line.hpp"

using namespace wmloco;

namespace {

constexpr const char* usage =
    "plot_csv: a line chart of a CSV's columns\n"
    "  --csv FILE  --x COLUMN  --y COLUMN[,COLUMN...]  --out FILE.png\n"
    "  --title T  --x-label L  --y-label L  --smooth K  --smoke";

int run(int argc, char** argv) {
  std::string csv, x_column, y_columns, out = "chart.png", title, x_label, y_label;
  int smooth = 1;
  train::Settings s;
  s.add("csv", csv, "the CSV file (a header line, then numbers)");
  s.add("x", x_column, "the column on the x axis (non-decreasing)");
  s.add("y", y_columns, "comma-separated columns, one line each");
  s.add("out", out, "the PNG written");
  s.add("title", title, "the chart's title (default: the y columns)");
  s.add("x_label", x_label, "the x axis label (default: the x column)");
  s.add("y_label", y_label, "the y axis label (default: none)");
  s.add("smooth", smooth, "moving-average window over the rows (1: raw lines only)");
  std::vector<std::string> switches;
  if (!examples::parse_command_line(argc, argv, s,
                                    {{"--csv", "csv"},
                                     {"--x", "x"},
                                     {"--y", "y"},
                                     {"--out", "out"},
                                     {"--title", "title"},
                                     {"--x-label", "x_label"},
                                     {"--y-label", "y_label"},
                                     {"--smooth", "smooth"}},
                                    switches, {"--smoke"}, usage))
    return 0;
  if (examples::has(switches, "--smoke")) {
    const std::string dir = examples::fresh_smoke_dir("plot_csv");
    std::filesystem::create_directories(dir);
    csv = dir + "/samples.csv";
    std::ofstream f(csv);
    f << "minute,rss_mb,other\n";
    for (int i = 0; i < 20; ++i) f << i << "," << 100 + (i % 3) << "," << 50 - i << "\n";
    f.close();
    x_column = "minute";
    y_columns = "rss_mb,other";
    smooth = 3;
    out = dir + "/chart.png";
  }
  WMLOCO_REQUIRE(!csv.empty(), "plot_csv: --csv is required");
  WMLOCO_REQUIRE(!x_column.empty(), "plot_csv: --x is required");
  WMLOCO_REQUIRE(smooth >= 1, "plot_csv: --smooth must be >= 1, got ", smooth);
  const auto columns = examples::split_list(y_columns);
  WMLOCO_REQUIRE(!columns.empty(), "plot_csv: --y needs at least one column");
  const auto table = train::read_csv(csv);
  const auto& x = table.column(x_column);
  WMLOCO_REQUIRE(std::is_sorted(x.begin(), x.end()), "plot_csv: the x column '", x_column,
                 "' of '", csv, "' is not non-decreasing");
  std::vector<train::Series> series;
  std::string joined;
  for (const auto& c : columns) {
    series.push_back({c, x, table.column(c)});
    joined += (joined.empty() ? "" : ", ") + c;
  }
  const auto directory = std::filesystem::path(out).parent_path();
  if (!directory.empty()) std::filesystem::create_directories(directory);
  core::write_png(out, train::line_chart({.title = title.empty() ? joined : title,
                                          .x_label = x_label.empty() ? x_column : x_label,
                                          .y_label = y_label,
                                          .smooth = smooth},
                                         series));
  for (const auto& [label, xs, ys] : series) {
    if (ys.empty()) {
      std::printf("%s: 0 rows\n", label.c_str());
      continue;
    }
    const auto [lo, hi] = std::minmax_element(ys.begin(), ys.end());
    double sum = 0;
    for (double v : ys) sum += v;
    std::printf("%s: %zu rows, first %.6g, last %.6g, min %.6g, max %.6g, mean %.6g\n",
                label.c_str(), ys.size(), ys.front(), ys.back(), *lo, *hi,
                sum / double(ys.size()));
  }
  std::cout << "chart written to " << out << "\n";
  return 0;
}

}  // namespace

int main(int argc, char** argv) { return examples::guarded_main("plot_csv", argc, argv, run); }
