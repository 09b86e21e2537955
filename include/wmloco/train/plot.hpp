#pragma once
/// \file Learning curves as PNG: one line chart per metric, drawn with core/image.hpp and a
/// 3 × 5 pixel font (upper-case letters, digits and a few signs), scaled up for legibility.
/// A chart has round ("nice") ticks with grid lines and K / M labels, axis labels, each series'
/// moving average over its raw points, and the series that share a label (the seeds of one
/// method) as their mean line in a mean ± std band.

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <iterator>
#include <limits>
#include <string>
#include <vector>

#include <wmloco/core/check.hpp>
#include <wmloco/core/image.hpp>

namespace wmloco::train {

namespace detail {

/// 15-bit glyphs, row-major from the top, 3 bits a row (bit 2 = left column).
inline std::uint16_t glyph(char c) {
  static constexpr struct {
    char c;
    std::uint16_t bits;
  } table[] = {
      {'0', 0b111101101101111}, {'1', 0b010110010010111}, {'2', 0b111001111100111},
      {'3', 0b111001111001111}, {'4', 0b101101111001001}, {'5', 0b111100111001111},
      {'6', 0b111100111101111}, {'7', 0b111001001001001}, {'8', 0b111101111101111},
      {'9', 0b111101111001111}, {'.', 0b000000000000010}, {'-', 0b000000111000000},
      {'+', 0b000010111010000}, {'_', 0b000000000000111}, {'/', 0b001001010100100},
      {':', 0b000010000010000}, {'(', 0b001010010010001}, {')', 0b100010010010100},
      {',', 0b000000000010100}, {'=', 0b000111000111000}, {'%', 0b101001010100101},
      {'A', 0b010101111101101}, {'B', 0b110101110101110}, {'C', 0b011100100100011},
      {'D', 0b110101101101110}, {'E', 0b111100110100111}, {'F', 0b111100110100100},
      {'G', 0b011100101101011}, {'H', 0b101101111101101}, {'I', 0b111010010010111},
      {'J', 0b001001001101010}, {'K', 0b101101110101101}, {'L', 0b100100100100111},
      {'M', 0b101111111101101}, {'N', 0b110101101101101}, {'O', 0b010101101101010},
      {'P', 0b110101110100100}, {'Q', 0b010101101110011}, {'R', 0b110101110101101},
      {'S', 0b011100010001110}, {'T', 0b111010010010010}, {'U', 0b101101101101111},
      {'V', 0b101101101101010}, {'W', 0b101101111111101}, {'X', 0b101101010101101},
      {'Y', 0b101101010010010}, {'Z', 0b111001010100111},
  };
  const char u = (c >= 'a' && c <= 'z') ? char(c - 'a' + 'A') : c;
  for (const auto& g : table)
    if (g.c == u) return g.bits;
  return 0;
}

}  // namespace detail

/// Draws `text` with its top-left corner at (x, y), each font pixel `scale` pixels wide.
inline void draw_text(core::Image& img, int x, int y, const std::string& text, core::Rgb colour,
                      int scale = 2) {
  for (char c : text) {
    const auto bits = detail::glyph(c);
    for (int r = 0; r < 5; ++r)
      for (int col = 0; col < 3; ++col)
        if (bits & (1u << (14 - (r * 3 + col))))
          for (int dy = 0; dy < scale; ++dy)
            for (int dx = 0; dx < scale; ++dx) {
              const int px = x + col * scale + dx, py = y + r * scale + dy;
              if (img.inside(px, py)) img.set(px, py, colour);
            }
    x += 4 * scale;
  }
}

/// Round tick values covering [lo, hi]: a step of 1, 2 or 5 × 10^k giving about `target`
/// intervals, from the last multiple of the step at or below `lo` to the first at or above `hi`
/// (a chart's axis spans exactly its ticks). An empty range is widened to one step around it.
inline std::vector<double> nice_ticks(double lo, double hi, int target = 5) {
  WMLOCO_REQUIRE(std::isfinite(lo) && std::isfinite(hi) && lo <= hi,
                 "nice_ticks: needs finite lo <= hi, got ", lo, ", ", hi);
  WMLOCO_REQUIRE(target >= 1, "nice_ticks: target must be >= 1, got ", target);
  if (hi - lo < 1e-12 * std::max(1.0, std::abs(lo))) {
    const double half = lo == 0 ? 1.0 : 0.5 * std::abs(lo);
    lo -= half;
    hi += half;
  }
  const double rough = (hi - lo) / target;
  const double decade = std::pow(10.0, std::floor(std::log10(rough)));
  double step = 10 * decade;
  for (const double m : {1.0, 2.0, 5.0})
    if (m * decade >= rough * 0.75) {  // the first of 1, 2, 5 not far below the rough step
      step = m * decade;
      break;
    }
  const auto first = static_cast<long long>(std::floor(lo / step + 1e-9));
  const auto last = static_cast<long long>(std::ceil(hi / step - 1e-9));
  std::vector<double> ticks;
  for (long long k = first; k <= last; ++k) ticks.push_back(double(k) * step);
  return ticks;
}

/// The labels of evenly spaced `ticks`: in thousands (K) or millions (M) when the largest
/// reaches 10 000 or 1 000 000, with the decimals the step needs, trailing zeros dropped
/// ("0", "2.5M", "5M"; "0.02", "0.04").
inline std::vector<std::string> tick_labels(const std::vector<double>& ticks) {
  double largest = 0;
  for (double t : ticks) largest = std::max(largest, std::abs(t));
  const double unit = largest >= 1e6 ? 1e6 : largest >= 1e4 ? 1e3 : 1;
  const char* suffix = unit == 1e6 ? "M" : unit == 1e3 ? "K" : "";
  const double step = ticks.size() > 1 ? (ticks[1] - ticks[0]) / unit : 1;
  const int decimals = std::clamp(int(std::ceil(-std::log10(step) - 1e-9)), 0, 9);
  std::vector<std::string> out;
  for (double t : ticks) {
    char b[48];
    std::snprintf(b, sizeof b, "%.*f", decimals, t / unit);
    std::string v = b;
    if (v.find('.') != std::string::npos) {
      v.erase(v.find_last_not_of('0') + 1);
      if (v.back() == '.') v.pop_back();
    }
    if (v == "-0") v = "0";
    out.push_back(v == "0" ? v : v + suffix);
  }
  return out;
}

/// A value for a legend: 3 significant digits (whole numbers below 10 000), with K / M above.
inline std::string format_value(double v) {
  char b[32];
  const double a = std::abs(v);
  if (a >= 1e6)
    std::snprintf(b, sizeof b, "%.3gM", v / 1e6);
  else if (a >= 1e4)
    std::snprintf(b, sizeof b, "%.3gK", v / 1e3);
  else if (a >= 1e3)
    std::snprintf(b, sizeof b, "%.0f", v);
  else
    std::snprintf(b, sizeof b, "%.3g", v);
  return b;
}

/// The centred moving average of `y` over `window` points (truncated at the ends; non-finite
/// points are left out, and a window with none gives NaN). `window` 1 returns `y`.
inline std::vector<double> moving_average(const std::vector<double>& y, int window) {
  WMLOCO_REQUIRE(window >= 1, "moving_average: window must be >= 1, got ", window);
  const long n = long(y.size()), before = (window - 1) / 2, after = window / 2;
  std::vector<double> out(y.size(), std::numeric_limits<double>::quiet_NaN());
  for (long i = 0; i < n; ++i) {
    double sum = 0;
    int count = 0;
    for (long j = std::max(0L, i - before); j <= std::min(n - 1, i + after); ++j)
      if (std::isfinite(y[std::size_t(j)])) {
        sum += y[std::size_t(j)];
        ++count;
      }
    if (count > 0) out[std::size_t(i)] = sum / count;
  }
  return out;
}

/// One line of a chart: y over x (x non-decreasing), and its legend label. Series with the
/// same label are the seeds of one run and are drawn as one mean ± std band.
struct Series {
  std::string label;
  std::vector<double> x, y;
};

/// What a chart shows besides its series.
struct Chart {
  std::string title{};
  std::string x_label{};  ///< with its unit, e.g. "ENV STEPS"
  std::string y_label{};  ///< with its unit, e.g. "EPISODE LENGTH (S)"
  int smooth = 1;         ///< moving-average window [points]; 1: the raw line only
  int width = 640;        ///< [px]
  int height = 360;       ///< [px]
};

namespace detail {

/// `colour` mixed with white: what raw lines and bands are drawn in.
inline core::Rgb tint(core::Rgb c, double share = 0.3) {
  auto mix = [share](std::uint8_t v) {
    return std::uint8_t(std::lround(share * v + (1 - share) * 255));
  };
  return {mix(c.r), mix(c.g), mix(c.b)};
}

/// y of the polyline (x, y) at `at` by linear interpolation; NaN outside its x range or next to
/// a non-finite point.
inline double interpolate(const std::vector<double>& x, const std::vector<double>& y, double at) {
  const auto hi = std::lower_bound(x.begin(), x.end(), at);
  if (hi == x.end()) return std::numeric_limits<double>::quiet_NaN();
  const auto i = std::size_t(hi - x.begin());
  if (x[i] == at) return y[i];
  if (i == 0) return std::numeric_limits<double>::quiet_NaN();
  const double f = (at - x[i - 1]) / (x[i] - x[i - 1]);
  return y[i - 1] + f * (y[i] - y[i - 1]);
}

}  // namespace detail

/// A line chart of `series` on round ticks with grid lines, the title, both axis labels, and
/// each run's label and last (smoothed) value in its colour (top right). A run of one series is
/// its raw line (light) under its `chart.smooth`-point moving average; a run of several
/// (series sharing a label) is the mean of their moving averages in a band of ± their
/// (population) standard deviation, over the x range every one of them covers. Non-finite points
/// are skipped. \return the image (write it with core::write_png)
inline core::Image line_chart(const Chart& chart, const std::vector<Series>& series) {
  static constexpr core::Rgb palette[] = {
      {31, 119, 180}, {214, 39, 40}, {44, 160, 44}, {148, 103, 189}, {255, 127, 14}};
  WMLOCO_REQUIRE(chart.width >= 200 && chart.height >= 120,
                 "line_chart: the chart must be at least 200 × 120 px, got ", chart.width, " × ",
                 chart.height);
  // the runs: series grouped by label, in order of first appearance
  std::vector<std::string> labels;
  std::vector<std::vector<const Series*>> runs;
  for (const auto& s : series) {
    WMLOCO_REQUIRE(std::is_sorted(s.x.begin(), s.x.end()), "line_chart: the x of series '", s.label,
                   "' must be non-decreasing");
    const auto it = std::find(labels.begin(), labels.end(), s.label);
    if (it == labels.end()) {
      labels.push_back(s.label);
      runs.push_back({&s});
    } else {
      runs[std::size_t(it - labels.begin())].push_back(&s);
    }
  }
  // the data range, then the axes on the ticks that cover it
  double x0 = 0, x1 = 1, y0 = 0, y1 = 1;
  bool any = false;
  for (const auto& s : series)
    for (std::size_t i = 0; i < s.x.size() && i < s.y.size(); ++i) {
      if (!std::isfinite(s.x[i]) || !std::isfinite(s.y[i])) continue;
      x0 = any ? std::min(x0, s.x[i]) : s.x[i];
      x1 = any ? std::max(x1, s.x[i]) : s.x[i];
      y0 = any ? std::min(y0, s.y[i]) : s.y[i];
      y1 = any ? std::max(y1, s.y[i]) : s.y[i];
      any = true;
    }
  const auto x_ticks = nice_ticks(x0, x1, 6), y_ticks = nice_ticks(y0, y1, 5);
  const auto x_text = tick_labels(x_ticks), y_text = tick_labels(y_ticks);
  x0 = x_ticks.front();
  x1 = x_ticks.back();
  y0 = y_ticks.front();
  y1 = y_ticks.back();

  auto img = core::Image::filled(chart.width, chart.height, core::Rgb{255, 255, 255});
  const core::Rgb axis{60, 60, 60}, text{20, 20, 20}, grid{225, 225, 225};
  std::size_t widest = 0;
  for (const auto& t : y_text) widest = std::max(widest, t.size());
  const int left = 14 + 8 * int(widest), right = chart.width - 16, top = 48,
            bottom = chart.height - 40;
  auto px = [&](double v) {
    return left + int(std::lround((v - x0) / (x1 - x0) * (right - left)));
  };
  auto py = [&](double v) {
    return bottom - int(std::lround((v - y0) / (y1 - y0) * (bottom - top)));
  };
  draw_text(img, 8, 8, chart.title, text, 3);
  draw_text(img, 8, 28, chart.y_label, text);
  for (std::size_t k = 0; k < y_ticks.size(); ++k) {
    const int y = py(y_ticks[k]);
    core::draw_line(img, left, y, right, y, grid);
    draw_text(img, left - 6 - 8 * int(y_text[k].size()), y - 5, y_text[k], text);
  }
  for (std::size_t k = 0; k < x_ticks.size(); ++k) {
    const int x = px(x_ticks[k]);
    core::draw_line(img, x, top, x, bottom, grid);
    draw_text(img, x - 4 * int(x_text[k].size()), bottom + 6, x_text[k], text);
  }
  draw_text(img, (left + right) / 2 - 4 * int(chart.x_label.size()), bottom + 22, chart.x_label,
            text);

  std::vector<std::string> legends;
  std::vector<core::Rgb> legend_colours;
  for (std::size_t r = 0; r < runs.size(); ++r) {
    const core::Rgb colour = palette[r % std::size(palette)];
    const auto& run = runs[r];
    std::vector<std::vector<double>> smoothed;
    for (const Series* s : run) {
      auto y = s->y;
      y.resize(s->x.size(), std::numeric_limits<double>::quiet_NaN());
      smoothed.push_back(moving_average(y, chart.smooth));
    }
    double last = std::numeric_limits<double>::quiet_NaN();
    if (run.size() == 1) {
      // the raw points (light, when a moving average is drawn over them), then the average
      const Series& s = *run[0];
      for (int pass = chart.smooth > 1 ? 0 : 1; pass < 2; ++pass) {
        const auto& y = pass == 0 ? s.y : smoothed[0];
        int lx = -1, ly = -1;
        for (std::size_t i = 0; i < s.x.size() && i < y.size(); ++i) {
          if (!std::isfinite(s.x[i]) || !std::isfinite(y[i])) continue;
          const int cx = px(s.x[i]), cy = py(y[i]);
          if (lx >= 0)
            core::draw_line(img, lx, ly, cx, cy, pass == 0 ? detail::tint(colour) : colour);
          lx = cx;
          ly = cy;
          last = y[i];
        }
      }
    } else {
      // per pixel column: the seeds' moving averages there, their mean and spread
      std::vector<std::pair<int, int>> mean_points;
      for (int cx = left; cx <= right; ++cx) {
        const double at = x0 + double(cx - left) / (right - left) * (x1 - x0);
        double sum = 0, sum_sq = 0;
        bool covered = true;
        for (std::size_t k = 0; k < run.size() && covered; ++k) {
          const double v = detail::interpolate(run[k]->x, smoothed[k], at);
          covered = std::isfinite(v);
          sum += v;
          sum_sq += v * v;
        }
        if (!covered) continue;
        const double n = double(run.size()), mean = sum / n;
        const double std_dev = std::sqrt(std::max(0.0, sum_sq / n - mean * mean));
        core::draw_line(img, cx, std::max(top, py(mean + std_dev)), cx,
                        std::min(bottom, py(mean - std_dev)), detail::tint(colour));
        mean_points.push_back({cx, py(mean)});
        last = mean;
      }
      for (std::size_t i = 1; i < mean_points.size(); ++i)
        core::draw_line(img, mean_points[i - 1].first, mean_points[i - 1].second,
                        mean_points[i].first, mean_points[i].second, colour);
    }
    if (!std::isfinite(last)) continue;
    std::string legend = labels[r].empty() ? "" : labels[r] + " ";
    if (run.size() > 1) legend += std::to_string(run.size()) + " SEEDS ";
    legends.push_back(legend + "LAST " + format_value(last));
    legend_colours.push_back(colour);
  }
  core::draw_line(img, left, bottom, right, bottom, axis);
  core::draw_line(img, left, top, left, bottom, axis);
  for (std::size_t k = 0; k < legends.size(); ++k)
    draw_text(img, right - 8 * int(legends[k].size()), top + 4 + 14 * int(k), legends[k],
              legend_colours[k]);
  return img;
}

}  // namespace wmloco::train
