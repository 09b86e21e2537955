#pragma once
/// \file Whole-file reads and atomic writes. `write_file_atomic` writes "<path>.tmp", flushes it
/// to the disk and renames it over `path`: a crash, a kill -9 or a full disk never leaves a
/// half-written file under the real name, so the last good file survives a failed save.
/// `replace_directory` does the same for a directory of files (a checkpoint), and keeps the
/// directory it replaces as "<dir>.prev" until the next replacement is complete.
/// `data_file` finds the library's data (models/...) from the source tree or an installed prefix.

#include <cerrno>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <string>
#include <string_view>
#include <system_error>

#include <unistd.h>

#include <wmloco/core/check.hpp>

namespace wmloco::core {

/// The bytes of `path`; throws `wmloco::Error` naming `what` and the path when it cannot be read.
inline std::string read_file(const std::string& path, std::string_view what = "file") {
  std::ifstream f(path, std::ios::binary);
  WMLOCO_REQUIRE(f.good(), "cannot open ", what, " '", path, "'");
  return std::string(std::istreambuf_iterator<char>(f), std::istreambuf_iterator<char>());
}

/// The file or directory of the library's data at `relative` (e.g.
/// "models/unitree_g1/g1_12dof.xml"), looked up in order: 1. the working directory (as given);
/// 2. the directory in the environment variable WMLOCO_DATA_DIR; 3. the directory compiled in as
/// the macro WMLOCO_DATA_DIR (the `wmloco::wmloco` target sets it: the source tree, or an
/// installed prefix's share/wmloco). An absolute path is returned as it is. Throws
/// `wmloco::Error` listing every place it looked when none holds it.
inline std::string data_file(const std::string& relative) {
  namespace fs = std::filesystem;
  if (fs::path(relative).is_absolute() || fs::exists(relative)) return relative;
  std::string looked = " '" + (fs::current_path() / relative).string() + "'";
  auto found_in = [&](const char* dir, const char* what) {
    if (dir == nullptr || *dir == '\0') return false;
    const fs::path candidate = fs::path(dir) / relative;
    looked += ", '" + candidate.string() + "' (" + what + ")";
    return fs::exists(candidate);
  };
  if (const char* env = std::getenv("WMLOCO_DATA_DIR"); found_in(env, "$WMLOCO_DATA_DIR"))
    return (fs::path(env) / relative).string();
#ifdef WMLOCO_DATA_DIR
  if (found_in(WMLOCO_DATA_DIR, "compiled-in WMLOCO_DATA_DIR"))
    return (fs::path(WMLOCO_DATA_DIR) / relative).string();
#endif
  WMLOCO_REQUIRE(false, "data file '", relative, "' not found; looked in", looked,
                 " (set WMLOCO_DATA_DIR to the folder holding models/)");
  return {};
}

/// Replaces `path` with `bytes` atomically (temp file, fsync, rename). On failure (e.g. a full
/// disk) the temp file is removed, `path` is untouched, and the error names the file and the
/// system's reason.
inline void write_file_atomic(const std::string& path, std::string_view bytes) {
  const std::string tmp = path + ".tmp";
  std::FILE* f = std::fopen(tmp.c_str(), "wb");
  WMLOCO_REQUIRE(f != nullptr, "cannot open '", tmp, "' for writing: ", std::strerror(errno));
  const bool written = std::fwrite(bytes.data(), 1, bytes.size(), f) == bytes.size() &&
                       std::fflush(f) == 0 && ::fsync(::fileno(f)) == 0;
  const int err = errno;
  const bool closed = std::fclose(f) == 0;
  if (!written || !closed) {
    std::error_code ignored;
    std::filesystem::remove(tmp, ignored);
    WMLOCO_REQUIRE(false, "writing '", path, "' failed (", bytes.size(),
                   " bytes): ", std::strerror(written ? errno : err), "; the previous '", path,
                   "' is unchanged");
  }
  std::error_code ec;
  std::filesystem::rename(tmp, path, ec);
  WMLOCO_REQUIRE(!ec, "cannot rename '", tmp, "' to '", path, "': ", ec.message());
}

/// The directory `replace_directory(dir, …)` keeps as the one before `dir`.
inline std::string previous_directory(const std::string& dir) { return dir + ".prev"; }

/// Replaces the directory `dir` as one unit: `write(tmp)` fills the fresh directory
/// "<dir>.tmp"; then the current `dir` becomes "<dir>.prev" (replacing the older one) and
/// "<dir>.tmp" becomes `dir`. Killed at any moment, this leaves a complete `dir`, or no `dir`
/// and a complete "<dir>.prev". When `write` throws, `dir` is untouched.
template <class Write>
void replace_directory(const std::string& dir, Write&& write) {
  namespace fs = std::filesystem;
  const std::string tmp = dir + ".tmp", prev = previous_directory(dir);
  fs::remove_all(tmp);
  fs::create_directories(tmp);
  try {
    write(tmp);
  } catch (...) {
    std::error_code ignored;
    fs::remove_all(tmp, ignored);
    throw;
  }
  if (fs::exists(dir)) {
    fs::remove_all(prev);
    fs::rename(dir, prev);
  }
  fs::rename(tmp, dir);
}

}  // namespace wmloco::core
