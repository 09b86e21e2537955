// Writes PNGs with core/image.hpp and, beside each, the pixels it was given, for
// png_check.py to decode with Python's zlib and compare: NAME.png and NAME.raw, a text line
// "width height channels frames" then every frame's samples, row-major.
//
// usage: wmloco_png_dump DIR
#include <cstdint>
#include <filesystem>
#include <iostream>
#include <string>
#include <vector>

#include <wmloco/core/image.hpp>
#include <wmloco/train/plot.hpp>

using namespace wmloco;
using core::Image;

namespace {

void dump(const std::string& dir, const std::string& name, const std::vector<Image>& frames,
          const std::vector<std::uint8_t>& png) {
  core::write_bytes(dir + "/" + name + ".png", png);
  const Image& f = frames.front();
  const std::string header = std::to_string(f.width) + " " + std::to_string(f.height) + " " +
                             std::to_string(f.channels) + " " + std::to_string(frames.size()) +
                             "\n";
  std::vector<std::uint8_t> raw(header.begin(), header.end());
  for (const Image& im : frames) raw.insert(raw.end(), im.pixels.begin(), im.pixels.end());
  core::write_bytes(dir + "/" + name + ".raw", raw);
}

}  // namespace

int main(int argc, char** argv) {
  if (argc != 2) {
    std::cerr << "usage: wmloco_png_dump DIR\n";
    return 2;
  }
  const std::string dir = argv[1];
  std::filesystem::create_directories(dir);
  // gray, odd sizes
  Image gray = Image::blank(7, 5, 1);
  for (int y = 0; y < 5; ++y)
    for (int x = 0; x < 7; ++x) gray.at(x, y)[0] = std::uint8_t(x * 37 + y * 11);
  dump(dir, "gray", {gray}, core::encode_png(gray));
  // RGB past the 32 KiB window: a noisy half (literals) and a flat half (long matches)
  Image rgb = Image::blank(200, 120, 3);
  std::uint32_t state = 2026;
  for (std::size_t i = 0; i < rgb.pixels.size(); ++i) {
    state = state * 1103515245u + 12345u;
    rgb.pixels[i] = i < rgb.pixels.size() / 2 ? std::uint8_t(state >> 24) : std::uint8_t(i / 1013);
  }
  dump(dir, "rgb", {rgb}, core::encode_png(rgb));
  // a learning chart: two seeds in a band, one smoothed run, grid and labels
  std::vector<double> x, a, b, c;
  for (int i = 0; i < 300; ++i) {
    x.push_back(6144.0 * i);
    a.push_back(0.05 * i + (i % 7));
    b.push_back(0.04 * i + (i % 5));
    c.push_back(10 + 3 * ((i * 7919) % 13) / 13.0);
  }
  const Image chart = train::line_chart(
      {.title = "MEAN RETURN", .x_label = "ENV STEPS", .y_label = "RETURN", .smooth = 9},
      {{"PPO", x, a}, {"PPO", x, b}, {"WM", x, c}});
  dump(dir, "chart", {chart}, core::encode_png(chart));
  // an animated PNG: every frame
  std::vector<Image> frames;
  for (int f = 0; f < 3; ++f) {
    Image im = Image::blank(9, 4, 3);
    for (int y = 0; y < 4; ++y)
      for (int xx = 0; xx < 9; ++xx)
        im.set(xx, y, core::Rgb{std::uint8_t(f * 80), std::uint8_t(xx * 20), std::uint8_t(y)});
    frames.push_back(im);
  }
  dump(dir, "animated", frames, core::encode_apng(frames, 1, 25));
  std::cout << "wrote gray, rgb, chart, animated to " << dir << "\n";
  return 0;
}
