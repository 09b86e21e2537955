#pragma once
/// \file 8-bit images and a dependency-free PNG writer, for looking at what the code sees:
/// depth images, top-down terrain views, learning curves, galleries.
///
/// The encoder writes 8-bit grayscale (colour type 0) or RGB (colour type 2), one IDAT chunk
/// holding a zlib stream of "stored" (uncompressed) deflate blocks, filter type 0 on every
/// scanline. Files are therefore about as large as the raw pixels, which is fine for the small
/// images this library makes. Also here: a colormap for scalar fields, nearest-neighbour
/// upscaling, and a line / dot rasteriser for plots and top views.

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>
#include <fstream>
#include <string>
#include <vector>

#include <wmloco/core/check.hpp>

namespace wmloco::core {

/// One RGB colour, 8 bits per channel.
struct Rgb {
  std::uint8_t r = 0, g = 0, b = 0;
  bool operator==(const Rgb&) const = default;
};

/// An 8-bit image, row-major from the top-left corner: the sample of channel c at column x,
/// row y is `pixels[(y·width + x)·channels + c]`. `channels` is 1 (gray) or 3 (RGB).
struct Image {
  int width = 0;
  int height = 0;
  int channels = 1;
  std::vector<std::uint8_t> pixels;

  /// A width × height image of `channels` channels, every sample set to `fill`.
  static Image blank(int width, int height, int channels, std::uint8_t fill = 0) {
    WMLOCO_REQUIRE(width > 0, "Image: width must be > 0, got ", width);
    WMLOCO_REQUIRE(height > 0, "Image: height must be > 0, got ", height);
    WMLOCO_REQUIRE(channels == 1 || channels == 3, "Image: channels must be 1 or 3, got ",
                   channels);
    Image im{width, height, channels, {}};
    im.pixels.assign(static_cast<std::size_t>(width) * height * channels, fill);
    return im;
  }
  /// An RGB image filled with one colour.
  static Image filled(int width, int height, Rgb fill) {
    Image im = blank(width, height, 3);
    for (int y = 0; y < height; ++y)
      for (int x = 0; x < width; ++x) im.set(x, y, fill);
    return im;
  }

  bool inside(int x, int y) const { return x >= 0 && y >= 0 && x < width && y < height; }
  std::uint8_t* at(int x, int y) {
    return pixels.data() + (static_cast<std::size_t>(y) * width + x) * channels;
  }
  const std::uint8_t* at(int x, int y) const {
    return pixels.data() + (static_cast<std::size_t>(y) * width + x) * channels;
  }
  /// Sets pixel (x, y); a gray image takes the colour's luma (ITU-R BT.601 weights).
  void set(int x, int y, Rgb c) {
    WMLOCO_CHECK(inside(x, y), "pixel (", x, ", ", y, ") outside ", width, " × ", height);
    std::uint8_t* p = at(x, y);
    if (channels == 3) {
      p[0] = c.r;
      p[1] = c.g;
      p[2] = c.b;
    } else {
      p[0] = static_cast<std::uint8_t>((299 * c.r + 587 * c.g + 114 * c.b + 500) / 1000);
    }
  }
  Rgb get(int x, int y) const {
    const std::uint8_t* p = at(x, y);
    return channels == 3 ? Rgb{p[0], p[1], p[2]} : Rgb{p[0], p[0], p[0]};
  }
};

namespace detail {

constexpr std::array<std::uint32_t, 256> make_crc_table() {
  std::array<std::uint32_t, 256> table{};
  for (std::uint32_t n = 0; n < 256; ++n) {
    std::uint32_t c = n;
    for (int k = 0; k < 8; ++k) c = (c & 1u) ? 0xEDB88320u ^ (c >> 1) : c >> 1;
    table[n] = c;
  }
  return table;
}
inline constexpr std::array<std::uint32_t, 256> crc_table = make_crc_table();

inline void put_be32(std::vector<std::uint8_t>& out, std::uint32_t v) {
  for (int s = 24; s >= 0; s -= 8) out.push_back(static_cast<std::uint8_t>(v >> s));
}

}  // namespace detail

/// CRC-32 (ISO 3309, reflected polynomial 0xEDB88320) as PNG chunks use it. Pass the previous
/// result as `crc` to continue over several buffers; `crc32("123456789") = 0xCBF43926`.
inline std::uint32_t crc32(const std::uint8_t* data, std::size_t n, std::uint32_t crc = 0) {
  crc = ~crc;
  for (std::size_t i = 0; i < n; ++i) crc = detail::crc_table[(crc ^ data[i]) & 0xFFu] ^ (crc >> 8);
  return ~crc;
}

/// Adler-32 (RFC 1950), the zlib stream checksum; `adler32("Wikipedia") = 0x11E60398`.
inline std::uint32_t adler32(const std::uint8_t* data, std::size_t n, std::uint32_t adler = 1) {
  std::uint32_t a = adler & 0xFFFFu, b = adler >> 16;
  while (n > 0) {
    // 5552 is the largest run whose sums cannot overflow 32 bits before the modulo
    const std::size_t run = std::min<std::size_t>(n, 5552);
    for (std::size_t i = 0; i < run; ++i) {
      a += data[i];
      b += a;
    }
    a %= 65521u;
    b %= 65521u;
    data += run;
    n -= run;
  }
  return (b << 16) | a;
}

/// The zlib stream (RFC 1950) of `data` made of stored deflate blocks (RFC 1951 BTYPE 00,
/// ≤ 65535 bytes each): no compression, exact and fast.
inline std::vector<std::uint8_t> zlib_stored(const std::vector<std::uint8_t>& data) {
  std::vector<std::uint8_t> out;
  out.reserve(data.size() + data.size() / 65535 * 5 + 16);
  out.push_back(0x78);  // CM = 8 (deflate), CINFO = 7 (32 KiB window)
  out.push_back(0x01);  // FLEVEL = 0, no dictionary; 0x7801 is a multiple of 31
  std::size_t pos = 0;
  do {
    const std::size_t len = std::min<std::size_t>(data.size() - pos, 65535);
    const bool last = pos + len == data.size();
    out.push_back(last ? 1 : 0);  // BFINAL, BTYPE = 00
    const auto l = static_cast<std::uint16_t>(len);
    const auto nl = static_cast<std::uint16_t>(~l);
    out.insert(out.end(), {static_cast<std::uint8_t>(l), static_cast<std::uint8_t>(l >> 8),
                           static_cast<std::uint8_t>(nl), static_cast<std::uint8_t>(nl >> 8)});
    out.insert(out.end(), data.begin() + static_cast<std::ptrdiff_t>(pos),
               data.begin() + static_cast<std::ptrdiff_t>(pos + len));
    pos += len;
  } while (pos < data.size());
  detail::put_be32(out, adler32(data.data(), data.size()));
  return out;
}

/// The bytes of a PNG file holding `image` (8-bit gray or RGB, non-interlaced).
inline std::vector<std::uint8_t> encode_png(const Image& image) {
  WMLOCO_REQUIRE(image.width > 0 && image.height > 0, "encode_png: empty image ", image.width,
                 " × ", image.height);
  WMLOCO_REQUIRE(image.channels == 1 || image.channels == 3,
                 "encode_png: channels must be 1 or 3, got ", image.channels);
  const std::size_t row = static_cast<std::size_t>(image.width) * image.channels;
  WMLOCO_REQUIRE(image.pixels.size() == row * image.height, "encode_png: pixels.size() is ",
                 image.pixels.size(), ", expected ", row * image.height);
  std::vector<std::uint8_t> raw;
  raw.reserve((row + 1) * image.height);
  for (int y = 0; y < image.height; ++y) {
    raw.push_back(0);  // filter type 0 (None)
    const auto* p = image.pixels.data() + row * y;
    raw.insert(raw.end(), p, p + row);
  }

  std::vector<std::uint8_t> out = {0x89, 'P', 'N', 'G', '\r', '\n', 0x1A, '\n'};
  auto chunk = [&out](const char* type, const std::vector<std::uint8_t>& body) {
    detail::put_be32(out, static_cast<std::uint32_t>(body.size()));
    const std::size_t start = out.size();
    out.insert(out.end(), type, type + 4);
    out.insert(out.end(), body.begin(), body.end());
    detail::put_be32(out, crc32(out.data() + start, out.size() - start));
  };
  std::vector<std::uint8_t> ihdr;
  detail::put_be32(ihdr, static_cast<std::uint32_t>(image.width));
  detail::put_be32(ihdr, static_cast<std::uint32_t>(image.height));
  // bit depth 8, colour type 0 (gray) or 2 (RGB), deflate, adaptive filtering, no interlace
  ihdr.insert(ihdr.end(), {8, static_cast<std::uint8_t>(image.channels == 3 ? 2 : 0), 0, 0, 0});
  chunk("IHDR", ihdr);
  chunk("IDAT", zlib_stored(raw));
  chunk("IEND", {});
  return out;
}

/// Writes `image` as a PNG file; throws `wmloco::Error` when the file cannot be written.
inline void write_png(const std::string& path, const Image& image) {
  const std::vector<std::uint8_t> bytes = encode_png(image);
  std::ofstream file(path, std::ios::binary);
  WMLOCO_REQUIRE(file.good(), "write_png: cannot open '", path, "' for writing");
  file.write(reinterpret_cast<const char*>(bytes.data()),
             static_cast<std::streamsize>(bytes.size()));
  WMLOCO_REQUIRE(file.good(), "write_png: writing '", path, "' failed");
}

/// A perceptually ordered colormap on t ∈ [0, 1] (clamped; NaN gives magenta): piecewise linear
/// through nine samples of matplotlib's viridis (dark blue → green → yellow). Low values are
/// dark, so near depth / low ground reads dark and far / high reads bright.
inline Rgb colormap(double t) {
  if (std::isnan(t)) return {255, 0, 255};
  static constexpr std::array<std::array<double, 3>, 9> stops = {{{68, 1, 84},
                                                                  {71, 44, 122},
                                                                  {59, 81, 139},
                                                                  {44, 113, 142},
                                                                  {33, 144, 141},
                                                                  {39, 173, 129},
                                                                  {92, 200, 99},
                                                                  {170, 220, 50},
                                                                  {253, 231, 37}}};
  t = std::clamp(t, 0.0, 1.0) * (stops.size() - 1);
  const auto i = std::min<std::size_t>(static_cast<std::size_t>(t), stops.size() - 2);
  const double f = t - static_cast<double>(i);
  auto mix = [&](int c) {
    return static_cast<std::uint8_t>(std::lround(stops[i][c] * (1 - f) + stops[i + 1][c] * f));
  };
  return {mix(0), mix(1), mix(2)};
}

/// Nearest-neighbour upscaling by an integer factor (each pixel becomes factor × factor).
inline Image upscale(const Image& image, int factor) {
  WMLOCO_REQUIRE(factor >= 1, "upscale: factor must be >= 1, got ", factor);
  Image out = Image::blank(image.width * factor, image.height * factor, image.channels);
  for (int y = 0; y < out.height; ++y)
    for (int x = 0; x < out.width; ++x)
      std::copy_n(image.at(x / factor, y / factor), image.channels, out.at(x, y));
  return out;
}

/// Copies `src` into `dst` with its top-left corner at (x0, y0), clipped to `dst`.
inline void blit(Image& dst, const Image& src, int x0, int y0) {
  for (int y = 0; y < src.height; ++y)
    for (int x = 0; x < src.width; ++x)
      if (dst.inside(x0 + x, y0 + y)) dst.set(x0 + x, y0 + y, src.get(x, y));
}

/// Draws the segment from (x0, y0) to (x1, y1) (pixel coordinates, Bresenham), clipped.
inline void draw_line(Image& image, int x0, int y0, int x1, int y1, Rgb colour) {
  const int dx = std::abs(x1 - x0), dy = -std::abs(y1 - y0);
  const int sx = x0 < x1 ? 1 : -1, sy = y0 < y1 ? 1 : -1;
  int err = dx + dy;
  while (true) {
    if (image.inside(x0, y0)) image.set(x0, y0, colour);
    if (x0 == x1 && y0 == y1) return;
    const int e2 = 2 * err;
    if (e2 >= dy) {
      err += dy;
      x0 += sx;
    }
    if (e2 <= dx) {
      err += dx;
      y0 += sy;
    }
  }
}

/// Draws a filled disc of `radius` pixels centred on (x, y), clipped.
inline void draw_dot(Image& image, int x, int y, int radius, Rgb colour) {
  for (int j = -radius; j <= radius; ++j)
    for (int i = -radius; i <= radius; ++i)
      if (i * i + j * j <= radius * radius && image.inside(x + i, y + j))
        image.set(x + i, y + j, colour);
}

/// Draws the outline of the rectangle with corners (x0, y0) and (x1, y1), clipped.
inline void draw_rect(Image& image, int x0, int y0, int x1, int y1, Rgb colour) {
  draw_line(image, x0, y0, x1, y0, colour);
  draw_line(image, x1, y0, x1, y1, colour);
  draw_line(image, x1, y1, x0, y1, colour);
  draw_line(image, x0, y1, x0, y0, colour);
}

}  // namespace wmloco::core
