#pragma once
/// \file CRC-32C (Castagnoli, the iSCSI / ext4 / Btrfs checksum): every file the library writes
/// and reads back carries one, so a flipped bit is a refused load, not silently corrupt weights.
///
/// Binary formats store the CRC of each record beside it (nn/serialize.hpp, core/state_file.hpp),
/// which lets a mismatch name the tensor or field. Text files (run configs, `state.json`) carry a
/// seal: a marker `crc32c:XXXXXXXX` whose hex digits are the CRC of the whole text with those
/// eight digits read as `00000000` (`seal_text` / `verify_text`); a text without a marker (a
/// config written by hand, a file from before seals) is accepted as it is.

#include <array>
#include <cstddef>
#include <cstdint>
#include <string>
#include <string_view>

#include <wmloco/core/check.hpp>

namespace wmloco::core {

namespace detail {

/// Slicing-by-8 tables of the reflected polynomial 0x82F63B78.
inline constexpr auto crc32c_tables = [] {
  std::array<std::array<std::uint32_t, 256>, 8> t{};
  for (std::uint32_t i = 0; i < 256; ++i) {
    std::uint32_t c = i;
    for (int k = 0; k < 8; ++k) c = (c >> 1) ^ (0x82F63B78u & (0u - (c & 1u)));
    t[0][i] = c;
  }
  for (std::size_t i = 0; i < 256; ++i)
    for (std::size_t s = 1; s < 8; ++s) t[s][i] = (t[s - 1][i] >> 8) ^ t[0][t[s - 1][i] & 0xFF];
  return t;
}();

}  // namespace detail

/// CRC-32C of `n` bytes, continuing from `crc` (the CRC of the bytes before; 0 to start).
inline std::uint32_t crc32c(const void* data, std::size_t n, std::uint32_t crc = 0) {
  const auto& t = detail::crc32c_tables;
  const auto* p = static_cast<const unsigned char*>(data);
  std::uint32_t c = ~crc;
  for (; n >= 8; n -= 8, p += 8) {
    const std::uint32_t lo = c ^ (std::uint32_t(p[0]) | std::uint32_t(p[1]) << 8 |
                                  std::uint32_t(p[2]) << 16 | std::uint32_t(p[3]) << 24);
    c = t[7][lo & 0xFF] ^ t[6][(lo >> 8) & 0xFF] ^ t[5][(lo >> 16) & 0xFF] ^ t[4][lo >> 24] ^
        t[3][p[4]] ^ t[2][p[5]] ^ t[1][p[6]] ^ t[0][p[7]];
  }
  for (; n > 0; --n, ++p) c = (c >> 8) ^ t[0][(c ^ *p) & 0xFF];
  return ~c;
}

inline std::uint32_t crc32c(std::string_view bytes, std::uint32_t crc = 0) {
  return crc32c(bytes.data(), bytes.size(), crc);
}

/// Eight lower-case hex digits.
inline std::string hex8(std::uint32_t v) {
  static constexpr char digits[] = "0123456789abcdef";
  std::string s(8, '0');
  for (int i = 7; i >= 0; --i, v >>= 4) s[static_cast<std::size_t>(i)] = digits[v & 0xF];
  return s;
}

/// The marker of a sealed text, followed by eight hex digits.
inline constexpr std::string_view seal_marker = "crc32c:";
/// What a writer puts where the seal goes; `seal_text` fills it in.
inline constexpr std::string_view seal_placeholder = "crc32c:00000000";

namespace detail {
inline std::size_t seal_position(std::string_view text) {
  const std::size_t at = text.rfind(seal_marker);
  if (at == std::string_view::npos || at + seal_marker.size() + 8 > text.size())
    return std::string_view::npos;
  return at + seal_marker.size();
}
}  // namespace detail

/// Fills in the last `seal_placeholder` of `text` with the text's CRC-32C.
inline void seal_text(std::string& text) {
  const std::size_t at = detail::seal_position(text);
  WMLOCO_REQUIRE(at != std::string::npos && text.compare(at, 8, "00000000") == 0,
                 "seal_text: the text has no '", seal_placeholder, "' to fill in");
  text.replace(at, 8, hex8(crc32c(text)));
}

/// Whether `text` carried a seal (a text without one is accepted unverified); throws
/// `wmloco::Error` naming `path` when the seal does not match the text. `what_if_edited` is
/// what to tell a user who changed the file on purpose.
inline bool verify_text(std::string_view text, std::string_view path,
                        std::string_view what_if_edited = "") {
  const std::size_t at = detail::seal_position(text);
  if (at == std::string_view::npos) return false;
  std::string zeroed(text);
  const std::string stored = zeroed.substr(at, 8);
  zeroed.replace(at, 8, "00000000");
  const std::string computed = hex8(crc32c(zeroed));
  WMLOCO_REQUIRE(stored == computed, "'", path, "' does not match its checksum (stored ",
                 stored, ", computed ", computed, "): the file was corrupted or changed after it "
                 "was written", what_if_edited.empty() ? "" : "; ", what_if_edited);
  return true;
}

}  // namespace wmloco::core
