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

// a PNG reader for what the writer may emit: chunk CRCs verified, stored deflate blocks only,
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
  // zlib header: deflate, a multiple of 31, no preset dictionary
  REQUIRE(idat.size() >= 6);
  CHECK((idat[0] & 0x0F) == 8);
  CHECK(((idat[0] << 8) | idat[1]) % 31 == 0);
  CHECK((idat[1] & 0x20) == 0);
  Bytes raw;
  std::size_t p = 2;
  bool final_block = false;
  while (!final_block) {
    REQUIRE(p + 5 <= idat.size());
    final_block = idat[p] & 1;
    REQUIRE(((idat[p] >> 1) & 3) == 0);  // stored
    const unsigned len = idat[p + 1] | (idat[p + 2] << 8);
    const unsigned nlen = idat[p + 3] | (idat[p + 4] << 8);
    REQUIRE((len ^ 0xFFFFu) == nlen);
    p += 5;
    REQUIRE(p + len <= idat.size());
    raw.insert(raw.end(), idat.begin() + long(p), idat.begin() + long(p + len));
    p += len;
  }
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

TEST_CASE("an RGB PNG larger than one stored block decodes back to its pixels", "[core][image]") {
  // 200 × 120 × 3 + 120 filter bytes = 72120 bytes of scanlines: two stored blocks
  Image im = Image::blank(200, 120, 3);
  for (std::size_t i = 0; i < im.pixels.size(); ++i) im.pixels[i] = std::uint8_t(i * 31 % 251);
  const Decoded d = decode(core::encode_png(im));
  CHECK(d.width == 200);
  CHECK(d.height == 120);
  CHECK(d.colour_type == 2);
  CHECK(d.pixels == im.pixels);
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
