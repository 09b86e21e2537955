#pragma once
/// \file Whole-file reads and atomic writes. `write_file_atomic` writes "<path>.tmp" and renames
/// it over `path`: a crash (or a full disk) never leaves a half-written file under the real
/// name, so the last good checkpoint survives a failed save.

#include <filesystem>
#include <fstream>
#include <iterator>
#include <string>
#include <string_view>
#include <system_error>

#include <wmloco/core/check.hpp>

namespace wmloco::core {

/// The bytes of `path`; throws `wmloco::Error` naming `what` and the path when it cannot be read.
inline std::string read_file(const std::string& path, std::string_view what = "file") {
  std::ifstream f(path, std::ios::binary);
  WMLOCO_REQUIRE(f.good(), "cannot open ", what, " '", path, "'");
  return std::string(std::istreambuf_iterator<char>(f), std::istreambuf_iterator<char>());
}

/// Replaces `path` with `bytes` atomically (temp file + rename).
inline void write_file_atomic(const std::string& path, std::string_view bytes) {
  const std::string tmp = path + ".tmp";
  {
    std::ofstream f(tmp, std::ios::binary | std::ios::trunc);
    WMLOCO_REQUIRE(f.good(), "cannot open '", tmp, "' for writing");
    f.write(bytes.data(), static_cast<std::streamsize>(bytes.size()));
    f.flush();
    WMLOCO_REQUIRE(f.good(), "writing '", tmp, "' failed");
  }
  std::error_code ec;
  std::filesystem::rename(tmp, path, ec);
  WMLOCO_REQUIRE(!ec, "cannot rename '", tmp, "' to '", path, "': ", ec.message());
}

}  // namespace wmloco::core
