#pragma once
/// \file 8-bit images and a dependency-free PNG writer, for looking at what the code sees:
/// depth images, top-down terrain views, learning curves, galleries, rollouts (animated PNG).
///
/// The encoder writes 8-bit grayscale (colour type 0) or RGB (colour type 2), one IDAT chunk
/// holding a zlib stream of one fixed-Huffman deflate block with LZ77 matches, filter type 0 on
/// every scanline: a small, dependency-free compressor that shrinks the flat-colour plots and
/// views this library makes 10–100×. CTest `core.png_decodes_with_python_zlib` decodes what it
/// writes with Python's zlib and compares every sample. Also here: a colormap for scalar fields, nearest-neighbour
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

namespace detail {

/// Deflate's bit order (RFC 1951 §3.1.1): values LSB first, Huffman codes MSB first.
struct BitWriter {
  std::vector<std::uint8_t>& out;
  std::uint32_t acc = 0;
  int bits = 0;
  void put(std::uint32_t value, int n) {
    acc |= value << bits;
    bits += n;
    for (; bits >= 8; bits -= 8, acc >>= 8) out.push_back(static_cast<std::uint8_t>(acc));
  }
  void put_code(std::uint32_t code, int n) {
    std::uint32_t reversed = 0;
    for (int i = 0; i < n; ++i) reversed |= ((code >> i) & 1u) << (n - 1 - i);
    put(reversed, n);
  }
  void flush() {
    if (bits > 0) out.push_back(static_cast<std::uint8_t>(acc));
    acc = 0;
    bits = 0;
  }
};

// the fixed literal/length code (RFC 1951 §3.2.6)
inline void put_fixed_symbol(BitWriter& w, int symbol) {
  if (symbol < 144) return w.put_code(0x30 + symbol, 8);
  if (symbol < 256) return w.put_code(0x190 + symbol - 144, 9);
  if (symbol < 280) return w.put_code(symbol - 256, 7);
  w.put_code(0xC0 + symbol - 280, 8);
}

inline void put_fixed_match(BitWriter& w, int length, int distance) {
  static constexpr int length_base[29] = {3,  4,  5,  6,  7,  8,  9,  10, 11,  13,
                                          15, 17, 19, 23, 27, 31, 35, 43, 51,  59,
                                          67, 83, 99, 115, 131, 163, 195, 227, 258};
  static constexpr int length_extra[29] = {0, 0, 0, 0, 0, 0, 0, 0, 1, 1, 1, 1, 2, 2, 2,
                                           2, 3, 3, 3, 3, 4, 4, 4, 4, 5, 5, 5, 5, 0};
  static constexpr int distance_base[30] = {1,    2,    3,    4,    5,    7,     9,     13,
                                            17,   25,   33,   49,   65,   97,    129,   193,
                                            257,  385,  513,  769,  1025, 1537,  2049,  3073,
                                            4097, 6145, 8193, 12289, 16385, 24577};
  int c = 28;
  while (length_base[c] > length) --c;
  put_fixed_symbol(w, 257 + c);
  w.put(static_cast<std::uint32_t>(length - length_base[c]), length_extra[c]);
  int d = 29;
  while (distance_base[d] > distance) --d;
  w.put_code(static_cast<std::uint32_t>(d), 5);
  w.put(static_cast<std::uint32_t>(distance - distance_base[d]), d < 4 ? 0 : d / 2 - 1);
}

}  // namespace detail

/// The zlib stream (RFC 1950) of `data`: one deflate block with the fixed Huffman code (RFC 1951
/// BTYPE 01) and greedy LZ77 matches (3-byte hash chains, 32 KiB window, 32 candidates). Plots
/// and terrain views are mostly flat colour, which this shrinks 10–100×; no dependency.
inline std::vector<std::uint8_t> zlib_compress(const std::vector<std::uint8_t>& data) {
  constexpr int window = 1 << 15, min_match = 3, max_match = 258, max_candidates = 32;
  constexpr int hash_bits = 15;
  std::vector<std::uint8_t> out{0x78, 0x01};  // deflate, 32 KiB window; 0x7801 % 31 == 0
  detail::BitWriter w{out};
  w.put(1, 1);  // BFINAL
  w.put(1, 2);  // BTYPE = 01, fixed Huffman
  const int n = static_cast<int>(data.size());
  std::vector<int> head(1 << hash_bits, -1), prev(window, -1);
  auto hash = [&](int i) {
    const std::uint32_t v = std::uint32_t(data[std::size_t(i)]) << 16 |
                            std::uint32_t(data[std::size_t(i) + 1]) << 8 | data[std::size_t(i) + 2];
    return static_cast<int>((v * 2654435761u) >> (32 - hash_bits));
  };
  auto insert = [&](int i) {
    if (i + min_match > n) return;
    const int h = hash(i);
    prev[static_cast<std::size_t>(i & (window - 1))] = head[static_cast<std::size_t>(h)];
    head[static_cast<std::size_t>(h)] = i;
  };
  for (int i = 0; i < n;) {
    int best = 0, best_distance = 0;
    if (i + min_match <= n) {
      const int limit = std::min(max_match, n - i);
      int candidate = head[static_cast<std::size_t>(hash(i))];
      for (int k = 0; k < max_candidates && candidate >= 0 && i - candidate <= window - 1; ++k) {
        int len = 0;
        while (len < limit && data[std::size_t(candidate + len)] == data[std::size_t(i + len)])
          ++len;
        if (len > best) {
          best = len;
          best_distance = i - candidate;
          if (len == limit) break;
        }
        const int older = prev[static_cast<std::size_t>(candidate & (window - 1))];
        if (older >= candidate) break;  // the slot was reused by a newer position
        candidate = older;
      }
    }
    if (best >= min_match) {
      detail::put_fixed_match(w, best, best_distance);
      for (int k = 0; k < best; ++k) insert(i + k);
      i += best;
    } else {
      detail::put_fixed_symbol(w, data[static_cast<std::size_t>(i)]);
      insert(i);
      ++i;
    }
  }
  detail::put_fixed_symbol(w, 256);  // end of block
  w.flush();
  detail::put_be32(out, adler32(data.data(), data.size()));
  return out;
}

namespace detail {

inline void check_png_image(const Image& image, const char* who) {
  WMLOCO_REQUIRE(image.width > 0 && image.height > 0, who, ": empty image ", image.width, " × ",
                 image.height);
  WMLOCO_REQUIRE(image.channels == 1 || image.channels == 3, who, ": channels must be 1 or 3, got ",
                 image.channels);
  const std::size_t row = static_cast<std::size_t>(image.width) * image.channels;
  WMLOCO_REQUIRE(image.pixels.size() == row * image.height, who, ": pixels.size() is ",
                 image.pixels.size(), ", expected ", row * image.height);
}

// the zlib stream of the image's scanlines, each with filter type 0 (None)
inline std::vector<std::uint8_t> png_image_data(const Image& image) {
  const std::size_t row = static_cast<std::size_t>(image.width) * image.channels;
  std::vector<std::uint8_t> raw;
  raw.reserve((row + 1) * image.height);
  for (int y = 0; y < image.height; ++y) {
    raw.push_back(0);
    const auto* p = image.pixels.data() + row * y;
    raw.insert(raw.end(), p, p + row);
  }
  return zlib_compress(raw);
}

// appends one chunk: length, type, body, CRC of type and body
inline void put_png_chunk(std::vector<std::uint8_t>& out, const char* type,
                          const std::vector<std::uint8_t>& body) {
  put_be32(out, static_cast<std::uint32_t>(body.size()));
  const std::size_t start = out.size();
  out.insert(out.end(), type, type + 4);
  out.insert(out.end(), body.begin(), body.end());
  put_be32(out, crc32(out.data() + start, out.size() - start));
}

// the signature and the IHDR chunk of an 8-bit gray or RGB, non-interlaced image
inline std::vector<std::uint8_t> png_header(const Image& image) {
  std::vector<std::uint8_t> out = {0x89, 'P', 'N', 'G', '\r', '\n', 0x1A, '\n'};
  std::vector<std::uint8_t> ihdr;
  put_be32(ihdr, static_cast<std::uint32_t>(image.width));
  put_be32(ihdr, static_cast<std::uint32_t>(image.height));
  // bit depth 8, colour type 0 (gray) or 2 (RGB), deflate, adaptive filtering, no interlace
  ihdr.insert(ihdr.end(), {8, static_cast<std::uint8_t>(image.channels == 3 ? 2 : 0), 0, 0, 0});
  put_png_chunk(out, "IHDR", ihdr);
  return out;
}

}  // namespace detail

/// The bytes of a PNG file holding `image` (8-bit gray or RGB, non-interlaced).
inline std::vector<std::uint8_t> encode_png(const Image& image) {
  detail::check_png_image(image, "encode_png");
  std::vector<std::uint8_t> out = detail::png_header(image);
  detail::put_png_chunk(out, "IDAT", detail::png_image_data(image));
  detail::put_png_chunk(out, "IEND", {});
  return out;
}

/// The bytes of an animated PNG (APNG) of `frames`, each shown `delay_num` / `delay_den` s,
/// looping; every frame has the first one's size and channels. A viewer without APNG support
/// shows frame 0.
inline std::vector<std::uint8_t> encode_apng(const std::vector<Image>& frames,
                                             std::uint16_t delay_num, std::uint16_t delay_den) {
  WMLOCO_REQUIRE(!frames.empty(), "encode_apng: no frames");
  WMLOCO_REQUIRE(delay_den > 0, "encode_apng: the delay's denominator must be > 0");
  const Image& first = frames.front();
  std::vector<std::uint8_t> out = detail::png_header(first);
  std::vector<std::uint8_t> actl;  // animation control: frame count, plays (0: forever)
  detail::put_be32(actl, static_cast<std::uint32_t>(frames.size()));
  detail::put_be32(actl, 0);
  detail::put_png_chunk(out, "acTL", actl);
  std::uint32_t sequence = 0;  // one sequence over every fcTL and fdAT chunk
  for (std::size_t i = 0; i < frames.size(); ++i) {
    const Image& f = frames[i];
    detail::check_png_image(f, "encode_apng");
    WMLOCO_REQUIRE(
        f.width == first.width && f.height == first.height && f.channels == first.channels,
        "encode_apng: frame ", i, " is ", f.width, " × ", f.height, " × ", f.channels,
        ", frame 0 is ", first.width, " × ", first.height, " × ", first.channels);
    std::vector<std::uint8_t> fctl;
    detail::put_be32(fctl, sequence++);
    detail::put_be32(fctl, static_cast<std::uint32_t>(f.width));
    detail::put_be32(fctl, static_cast<std::uint32_t>(f.height));
    detail::put_be32(fctl, 0);  // x offset
    detail::put_be32(fctl, 0);  // y offset
    // the delay (numerator, denominator: 16 bits each), dispose none, blend source
    fctl.insert(fctl.end(), {static_cast<std::uint8_t>(delay_num >> 8),
                             static_cast<std::uint8_t>(delay_num & 0xFF),
                             static_cast<std::uint8_t>(delay_den >> 8),
                             static_cast<std::uint8_t>(delay_den & 0xFF), 0, 0});
    detail::put_png_chunk(out, "fcTL", fctl);
    std::vector<std::uint8_t> data = detail::png_image_data(f);
    if (i == 0) {
      detail::put_png_chunk(out, "IDAT", data);
    } else {
      std::vector<std::uint8_t> fdat;
      detail::put_be32(fdat, sequence++);
      fdat.insert(fdat.end(), data.begin(), data.end());
      detail::put_png_chunk(out, "fdAT", fdat);
    }
  }
  detail::put_png_chunk(out, "IEND", {});
  return out;
}

/// Writes `bytes` to `path`; throws `wmloco::Error` naming the file when it cannot.
inline void write_bytes(const std::string& path, const std::vector<std::uint8_t>& bytes) {
  std::ofstream file(path, std::ios::binary);
  WMLOCO_REQUIRE(file.good(), "cannot open '", path, "' for writing");
  file.write(reinterpret_cast<const char*>(bytes.data()),
             static_cast<std::streamsize>(bytes.size()));
  WMLOCO_REQUIRE(file.good(), "writing '", path, "' failed");
}

/// Writes `image` as a PNG file; throws `wmloco::Error` when the file cannot be written.
inline void write_png(const std::string& path, const Image& image) {
  write_bytes(path, encode_png(image));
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
