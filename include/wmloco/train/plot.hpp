#pragma once
/// \file Learning curves as PNG: one line chart per metric, drawn with core/image.hpp and a
/// 3 × 5 pixel font (upper-case letters, digits and a few signs), scaled up for legibility.

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <iterator>
#include <string>
#include <vector>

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
      {':', 0b000010000010000}, {'A', 0b010101111101101}, {'B', 0b110101110101110},
      {'C', 0b011100100100011}, {'D', 0b110101101101110}, {'E', 0b111100110100111},
      {'F', 0b111100110100100}, {'G', 0b011100101101011}, {'H', 0b101101111101101},
      {'I', 0b111010010010111}, {'J', 0b001001001101010}, {'K', 0b101101110101101},
      {'L', 0b100100100100111}, {'M', 0b101111111101101}, {'N', 0b110101101101101},
      {'O', 0b010101101101010}, {'P', 0b110101110100100}, {'Q', 0b010101101110011},
      {'R', 0b110101110101101}, {'S', 0b011100010001110}, {'T', 0b111010010010010},
      {'U', 0b101101101101111}, {'V', 0b101101101101010}, {'W', 0b101101111111101},
      {'X', 0b101101010101101}, {'Y', 0b101101010010010}, {'Z', 0b111001010100111},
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

inline std::string format_tick(double v) {
  char b[32];
  if (v != 0 && (std::abs(v) >= 1e4 || std::abs(v) < 1e-2))
    std::snprintf(b, sizeof b, "%.2e", v);
  else
    std::snprintf(b, sizeof b, "%.3g", v);
  return b;
}

/// One line of a chart: y over x, and its legend label.
struct Series {
  std::string label;
  std::vector<double> x, y;
};

/// A line chart of several series with the title, the axis range, and each series' label and
/// last value in its colour (top right). Non-finite points are skipped.
/// \return the image (write it with core::write_png)
inline core::Image line_chart(const std::string& title, const std::vector<Series>& series,
                              int width = 640, int height = 360) {
  static constexpr core::Rgb palette[] = {
      {31, 119, 180}, {214, 39, 40}, {44, 160, 44}, {148, 103, 189}, {255, 127, 14}};
  auto img = core::Image::filled(width, height, core::Rgb{255, 255, 255});
  const int left = 90, right = width - 20, top = 40, bottom = height - 40;
  const core::Rgb axis{60, 60, 60}, text{20, 20, 20};
  draw_text(img, left, 12, title, text, 3);
  double x0 = 0, x1 = 1, y0 = 0, y1 = 1;
  bool any = false;
  for (const auto& s : series) {
    for (std::size_t i = 0; i < s.x.size() && i < s.y.size(); ++i) {
      if (!std::isfinite(s.x[i]) || !std::isfinite(s.y[i])) continue;
      if (!any) {
        x0 = x1 = s.x[i];
        y0 = y1 = s.y[i];
        any = true;
      }
      x0 = std::min(x0, s.x[i]);
      x1 = std::max(x1, s.x[i]);
      y0 = std::min(y0, s.y[i]);
      y1 = std::max(y1, s.y[i]);
    }
  }
  if (x1 == x0) x1 = x0 + 1;
  if (y1 == y0) {
    y0 -= 0.5;
    y1 += 0.5;
  }
  core::draw_line(img, left, bottom, right, bottom, axis);
  core::draw_line(img, left, top, left, bottom, axis);
  draw_text(img, 4, top, format_tick(y1), text);
  draw_text(img, 4, bottom - 10, format_tick(y0), text);
  draw_text(img, left, bottom + 8, format_tick(x0), text);
  const std::string xe = format_tick(x1);
  draw_text(img, right - 8 * int(xe.size()), bottom + 8, xe, text);
  auto px = [&](double v) {
    return left + int(std::lround((v - x0) / (x1 - x0) * (right - left)));
  };
  auto py = [&](double v) {
    return bottom - int(std::lround((v - y0) / (y1 - y0) * (bottom - top)));
  };
  for (std::size_t k = 0; k < series.size(); ++k) {
    const auto& s = series[k];
    const core::Rgb colour = palette[k % std::size(palette)];
    int lx = -1, ly = -1;
    double last = 0;
    bool drawn = false;
    for (std::size_t i = 0; i < s.x.size() && i < s.y.size(); ++i) {
      if (!std::isfinite(s.x[i]) || !std::isfinite(s.y[i])) continue;
      const int cx = px(s.x[i]), cy = py(s.y[i]);
      if (lx >= 0) core::draw_line(img, lx, ly, cx, cy, colour);
      lx = cx;
      ly = cy;
      last = s.y[i];
      drawn = true;
    }
    if (!drawn) continue;
    const std::string legend = (s.label.empty() ? "" : s.label + " ") + "LAST " + format_tick(last);
    draw_text(img, right - 8 * int(legend.size()), top + 4 + 14 * int(k), legend, colour);
  }
  return img;
}

/// A line chart of one series (see above).
inline core::Image line_chart(const std::string& title, const std::vector<double>& x,
                              const std::vector<double>& y, int width = 640, int height = 360) {
  return line_chart(title, std::vector<Series>{{"", x, y}}, width, height);
}

}  // namespace wmloco::train
