#include <cstdint>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <string>
#include <vector>

#include <catch2/catch.hpp>

#include <wmloco/core/image.hpp>

using namespace wmloco;
using core::Image;
using core::Rgb;
using Bytes = std::vector<std::uint8_t>;

namespace {

Bytes bytes_of(const std::string& s) { return Bytes(s.begin(), s.end()); }

std::uint32_t be32(const Bytes& b, std::size_t at) {
  return (std::uint32_t(b[at]) << 24) | (std::uint32_t(b[at + 1]) << 16) |
         (std::uint32_t(b[at + 2]) << 8) | std::uint32_t(b[at + 3]);
}

// bitwise CRC-32, written independently of the table-driven one under test
std::uint32_t crc32_bitwise(const Bytes& data, std::size_t begin, std::size_t end) {
  std::uint32_t crc = 0xFFFFFFFFu;
  for (std::size_t i = begin; i < end; ++i) {
    crc ^= data[i];
    for (int k = 0; k < 8; ++k) crc = (crc >> 1) ^ (0xEDB88320u & (0u - (crc & 1u)));
  }
  return ~crc;
}

struct Decoded {
  std::uint32_t width = 0, height = 0;
  int colour_type = -1, bit_depth = 0;
  Bytes pixels;  // unfiltered, row-major
};

// an inflater for stored (BTYPE 00) and fixed-Huffman (BTYPE 01) deflate blocks, decoding the
// fixed code by its canonical construction (RFC 1951 §3.2.2) rather than the encoder's table;
// dynamic blocks fail a REQUIRE. `pos` is the zlib stream's start, left after the last block.
struct BitReader {
  const Bytes& in;
  std::size_t byte;
  int bit = 0;
  unsigned get(int n) {  // n bits, LSB first
    unsigned v = 0;
    for (int i = 0; i < n; ++i) {
      REQUIRE(byte < in.size());
      v |= unsigned((in[byte] >> bit) & 1) << i;
      if (++bit == 8) {
        bit = 0;
        ++byte;
      }
    }
    return v;
  }
};

Bytes inflate(const Bytes& z, std::size_t& pos) {
  // fixed code lengths → canonical codes: (length, code) → symbol
  std::vector<int> lit_len(288);
  for (int i = 0; i < 288; ++i) lit_len[std::size_t(i)] = i < 144 ? 8 : i < 256 ? 9 : i < 280 ? 7 : 8;
  auto canonical = [](const std::vector<int>& lengths) {
    std::vector<std::vector<int>> by_length(16);
    int code = 0;
    std::vector<int> first(16, 0);  // the first code of each length
    for (int len = 1; len < 16; ++len) {
      code = (code + int(by_length[std::size_t(len - 1)].size())) << 1;
      for (std::size_t s = 0; s < lengths.size(); ++s)
        if (lengths[s] == len) by_length[std::size_t(len)].push_back(int(s));
      first[std::size_t(len)] = code;
    }
    return std::make_pair(first, by_length);
  };
  const auto [lit_first, lit_syms] = canonical(lit_len);
  const auto [dist_first, dist_syms] = canonical(std::vector<int>(30, 5));
  auto decode_symbol = [](BitReader& r, const std::vector<int>& first,
                          const std::vector<std::vector<int>>& syms) {
    int code = 0;
    for (int len = 1; len < 16; ++len) {
      code = (code << 1) | int(r.get(1));  // Huffman codes arrive MSB first
      const int index = code - first[std::size_t(len)];
      if (index >= 0 && index < int(syms[std::size_t(len)].size()))
        return syms[std::size_t(len)][std::size_t(index)];
    }
    FAIL("invalid Huffman code");
    return -1;
  };
  REQUIRE(z.size() >= pos + 6);
  CHECK((z[pos] & 0x0F) == 8);
  CHECK(((z[pos] << 8) | z[pos + 1]) % 31 == 0);
  CHECK((z[pos + 1] & 0x20) == 0);
  BitReader r{z, pos + 2};
  Bytes out;
  bool final_block = false;
  while (!final_block) {
    final_block = r.get(1);
    const unsigned type = r.get(2);
    if (type == 0) {
      if (r.bit) {
        r.bit = 0;
        ++r.byte;
      }
      REQUIRE(r.byte + 4 <= z.size());
      const unsigned len = z[r.byte] | (z[r.byte + 1] << 8);
      const unsigned nlen = z[r.byte + 2] | (z[r.byte + 3] << 8);
      REQUIRE((len ^ 0xFFFFu) == nlen);
      r.byte += 4;
      REQUIRE(r.byte + len <= z.size());
      out.insert(out.end(), z.begin() + long(r.byte), z.begin() + long(r.byte + len));
      r.byte += len;
      continue;
    }
    REQUIRE(type == 1);
    while (true) {
      const int sym = decode_symbol(r, lit_first, lit_syms);
      if (sym < 256) {
        out.push_back(std::uint8_t(sym));
        continue;
      }
      if (sym == 256) break;
      // lengths and distances from their defining rules: extra bits grow every 4 codes
      const int lc = sym - 257;
      REQUIRE(lc < 29);
      int length = 3;
      for (int c = 0; c < lc; ++c) length += 1 << (c < 8 ? 0 : (c - 4) / 4);
      const int lextra = lc < 8 || lc == 28 ? 0 : (lc - 4) / 4;
      if (lc == 28) length = 258;
      length += int(r.get(lextra));
      const int dc = decode_symbol(r, dist_first, dist_syms);
      REQUIRE(dc < 30);
      int distance = 1;
      for (int c = 0; c < dc; ++c) distance += 1 << (c < 4 ? 0 : (c - 2) / 2);
      distance += int(r.get(dc < 4 ? 0 : (dc - 2) / 2));
      REQUIRE(distance <= int(out.size()));
      for (int k = 0; k < length; ++k) out.push_back(out[out.size() - std::size_t(distance)]);
    }
  }
  if (r.bit) ++r.byte;
  pos = r.byte;
  return out;
}

// a PNG reader for what the writer may emit: chunk CRCs verified, deflate through `inflate`,
// filter type 0 only; anything else fails a REQUIRE
Decoded decode(const Bytes& png) {
  const Bytes signature = {0x89, 'P', 'N', 'G', '\r', '\n', 0x1A, '\n'};
  REQUIRE(png.size() > 8);
  REQUIRE(Bytes(png.begin(), png.begin() + 8) == signature);
  Decoded d;
  Bytes idat;
  std::size_t pos = 8;
  bool ended = false;
  std::vector<std::string> order;
  while (pos < png.size()) {
    REQUIRE(pos + 12 <= png.size());
    const std::uint32_t len = be32(png, pos);
    const std::string type(png.begin() + long(pos) + 4, png.begin() + long(pos) + 8);
    REQUIRE(pos + 12 + len <= png.size());
    CHECK(be32(png, pos + 8 + len) == crc32_bitwise(png, pos + 4, pos + 8 + len));
    order.push_back(type);
    const std::size_t body = pos + 8;
    if (type == "IHDR") {
      REQUIRE(len == 13);
      d.width = be32(png, body);
      d.height = be32(png, body + 4);
      d.bit_depth = png[body + 8];
      d.colour_type = png[body + 9];
      CHECK(png[body + 10] == 0);
      CHECK(png[body + 11] == 0);
      CHECK(png[body + 12] == 0);
    } else if (type == "IDAT") {
      idat.insert(idat.end(), png.begin() + long(body), png.begin() + long(body + len));
    } else if (type == "IEND") {
      ended = true;
    }
    pos += 12 + len;
  }
  REQUIRE(ended);
  REQUIRE(order.front() == "IHDR");
  REQUIRE(order.back() == "IEND");
  std::size_t p = 0;
  const Bytes raw = inflate(idat, p);
  REQUIRE(p + 4 == idat.size());
  // Adler-32 from its definition, independently of the writer's
  std::uint64_t a = 1, b = 0;
  for (auto byte : raw) {
    a = (a + byte) % 65521;
    b = (b + a) % 65521;
  }
  CHECK(be32(idat, p) == std::uint32_t((b << 16) | a));
  const int channels = d.colour_type == 2 ? 3 : 1;
  const std::size_t row = std::size_t(d.width) * channels;
  REQUIRE(raw.size() == (row + 1) * d.height);
  for (std::uint32_t y = 0; y < d.height; ++y) {
    REQUIRE(raw[y * (row + 1)] == 0);
    d.pixels.insert(d.pixels.end(), raw.begin() + long(y * (row + 1) + 1),
                    raw.begin() + long((y + 1) * (row + 1)));
  }
  return d;
}

}  // namespace

TEST_CASE("crc32 and adler32 match their published check values", "[core][image]") {
  const Bytes digits = bytes_of("123456789");
  CHECK(core::crc32(digits.data(), digits.size()) == 0xCBF43926u);
  const Bytes wiki = bytes_of("Wikipedia");
  CHECK(core::adler32(wiki.data(), wiki.size()) == 0x11E60398u);
  // continuing over two halves equals one pass
  const std::uint32_t first = core::crc32(digits.data(), 4);
  CHECK(core::crc32(digits.data() + 4, 5, first) == 0xCBF43926u);
  // long input: the deferred modulo of adler32 agrees with the per-byte definition
  Bytes big(200000);
  for (std::size_t i = 0; i < big.size(); ++i) big[i] = std::uint8_t(255 - (i * 7919) % 256);
  std::uint64_t a = 1, b = 0;
  for (auto byte : big) {
    a = (a + byte) % 65521;
    b = (b + a) % 65521;
  }
  CHECK(core::adler32(big.data(), big.size()) == std::uint32_t((b << 16) | a));
}

TEST_CASE("a gray PNG decodes back to its pixels", "[core][image]") {
  Image im = Image::blank(7, 5, 1);
  for (int y = 0; y < 5; ++y)
    for (int x = 0; x < 7; ++x) im.at(x, y)[0] = std::uint8_t(x * 30 + y * 3);
  const Decoded d = decode(core::encode_png(im));
  CHECK(d.width == 7);
  CHECK(d.height == 5);
  CHECK(d.bit_depth == 8);
  CHECK(d.colour_type == 0);
  CHECK(d.pixels == im.pixels);
}

TEST_CASE("an RGB PNG beyond the 32 KiB window decodes back to its pixels", "[core][image]") {
  // 200 × 120 × 3 + 120 filter bytes = 72120 bytes of scanlines: matches must stay in the
  // window; a noisy half (few matches) and a flat half (long runs, 258-byte matches)
  Image im = Image::blank(200, 120, 3);
  std::uint32_t state = 12345;
  for (std::size_t i = 0; i < im.pixels.size(); ++i) {
    state = state * 1103515245u + 12345u;
    im.pixels[i] = i < im.pixels.size() / 2 ? std::uint8_t(state >> 24) : std::uint8_t(i / 997);
  }
  const Bytes png = core::encode_png(im);
  const Decoded d = decode(png);
  CHECK(d.width == 200);
  CHECK(d.height == 120);
  CHECK(d.colour_type == 2);
  CHECK(d.pixels == im.pixels);
  // the flat half compresses: well under the raw size
  CHECK(png.size() < im.pixels.size() * 3 / 4);
}

TEST_CASE("a flat plot-like image compresses at least 20x", "[core][image]") {
  Image im = Image::filled(640, 360, Rgb{255, 255, 255});
  for (int x = 0; x < 640; ++x) core::draw_line(im, x, 180, x, 180 + (x % 50), Rgb{31, 119, 180});
  const Bytes png = core::encode_png(im);
  CHECK(decode(png).pixels == im.pixels);
  CHECK(png.size() * 20 < im.pixels.size());
}

TEST_CASE("write_png writes the encoded bytes to a file", "[core][image]") {
  const Image im = Image::filled(3, 2, Rgb{10, 20, 30});
  const auto path = std::filesystem::temp_directory_path() / "wmloco_image_test.png";
  core::write_png(path.string(), im);
  std::ifstream in(path, std::ios::binary);
  const Bytes file((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  CHECK(file == core::encode_png(im));
  std::filesystem::remove(path);
  CHECK_THROWS_AS(core::write_png("/nonexistent-dir/x.png", im), Error);
}

TEST_CASE("colormap runs dark to bright and clamps", "[core][image]") {
  CHECK(core::colormap(0.0) == Rgb{68, 1, 84});
  CHECK(core::colormap(1.0) == Rgb{253, 231, 37});
  CHECK(core::colormap(-3.0) == core::colormap(0.0));
  CHECK(core::colormap(7.0) == core::colormap(1.0));
  // halfway between the first two stops
  CHECK(core::colormap(0.0625) == Rgb{70, 23, 103});
  auto luma = [](Rgb c) { return 0.299 * c.r + 0.587 * c.g + 0.114 * c.b; };
  for (int i = 0; i < 20; ++i)
    CHECK(luma(core::colormap(i / 20.0)) < luma(core::colormap((i + 1) / 20.0)));
}

TEST_CASE("rasteriser: lines, dots and upscaling touch the expected pixels", "[core][image]") {
  Image im = Image::blank(10, 10, 1);
  core::draw_line(im, 0, 0, 9, 9, Rgb{255, 255, 255});
  int lit = 0;
  for (int y = 0; y < 10; ++y)
    for (int x = 0; x < 10; ++x) {
      lit += im.at(x, y)[0] != 0;
      if (x == y) CHECK(im.at(x, y)[0] == 255);
    }
  CHECK(lit == 10);
  // a line partly outside is clipped, not an error
  core::draw_line(im, -5, 2, 20, 2, Rgb{255, 255, 255});
  for (int x = 0; x < 10; ++x) CHECK(im.at(x, 2)[0] == 255);
  Image dot = Image::blank(9, 9, 3);
  core::draw_dot(dot, 4, 4, 2, Rgb{1, 2, 3});
  int in_disc = 0;
  for (int y = 0; y < 9; ++y)
    for (int x = 0; x < 9; ++x) in_disc += dot.get(x, y) == Rgb{1, 2, 3};
  CHECK(in_disc == 13);  // lattice points with i² + j² ≤ 4
  const Image big = core::upscale(dot, 3);
  CHECK(big.width == 27);
  CHECK(big.get(14, 14) == Rgb{1, 2, 3});
  CHECK(big.get(0, 0) == Rgb{0, 0, 0});
  CHECK(big.get(3 * 6 + 2, 3 * 4) == Rgb{1, 2, 3});
  CHECK_THROWS_AS(Image::blank(0, 3, 1), Error);
  CHECK_THROWS_AS(Image::blank(3, 3, 2), Error);
}

TEST_CASE("an animated PNG holds every frame, in order, with APNG's control chunks",
          "[core][image]") {
  std::vector<Image> frames;
  for (int f = 0; f < 3; ++f) {
    Image im = Image::blank(9, 4, 3);
    for (int y = 0; y < 4; ++y)
      for (int x = 0; x < 9; ++x) im.set(x, y, Rgb{std::uint8_t(f * 80), std::uint8_t(x * 20), 7});
    frames.push_back(im);
  }
  const Bytes png = core::encode_apng(frames, 1, 25);
  // walk the chunks: CRCs, acTL's frame count, fcTL / fdAT sequence numbers 0, 1, 2, ...
  std::size_t pos = 8;
  std::uint32_t next_sequence = 0, frames_declared = 0;
  std::vector<Bytes> frame_data;  // the zlib stream of each frame
  std::vector<std::string> order;
  while (pos < png.size()) {
    const std::uint32_t len = be32(png, pos);
    const std::string type(png.begin() + long(pos) + 4, png.begin() + long(pos) + 8);
    const std::size_t body = pos + 8;
    CHECK(be32(png, body + len) == crc32_bitwise(png, pos + 4, body + len));
    order.push_back(type);
    if (type == "acTL") {
      frames_declared = be32(png, body);
      CHECK(be32(png, body + 4) == 0);  // loops forever
    } else if (type == "fcTL") {
      CHECK(be32(png, body) == next_sequence++);
      CHECK(be32(png, body + 4) == 9);
      CHECK(be32(png, body + 8) == 4);
      CHECK(((png[body + 20] << 8) | png[body + 21]) == 1);   // delay numerator
      CHECK(((png[body + 22] << 8) | png[body + 23]) == 25);  // delay denominator
      frame_data.emplace_back();
    } else if (type == "IDAT" || type == "fdAT") {
      std::size_t from = body;
      if (type == "fdAT") {
        CHECK(be32(png, body) == next_sequence++);
        from += 4;
      }
      REQUIRE(!frame_data.empty());
      frame_data.back().insert(frame_data.back().end(), png.begin() + long(from),
                               png.begin() + long(body + len));
    }
    pos = body + len + 4;
  }
  CHECK(order.front() == "IHDR");
  CHECK(order[1] == "acTL");
  CHECK(order.back() == "IEND");
  CHECK(frames_declared == 3);
  REQUIRE(frame_data.size() == 3);
  for (std::size_t f = 0; f < 3; ++f) {
    std::size_t p = 0;
    const Bytes raw = inflate(frame_data[f], p);
    Bytes pixels;
    for (int y = 0; y < 4; ++y) {
      REQUIRE(raw[std::size_t(y) * 28] == 0);  // filter None, then 9 × 3 samples
      pixels.insert(pixels.end(), raw.begin() + y * 28 + 1, raw.begin() + (y + 1) * 28);
    }
    CHECK(pixels == frames[f].pixels);
  }
  // frame 0 alone is what a viewer without APNG shows: a valid PNG of the first frame
  CHECK(decode(png).pixels == frames[0].pixels);
  frames[1] = Image::blank(8, 4, 3);
  CHECK_THROWS_WITH(core::encode_apng(frames, 1, 25),
                    Catch::Contains("frame 1 is 8 × 4 × 3, frame 0 is 9 × 4 × 3"));
  CHECK_THROWS_WITH(core::encode_apng({}, 1, 25), Catch::Contains("no frames"));
}
