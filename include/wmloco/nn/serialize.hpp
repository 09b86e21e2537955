#pragma once
/// \file Weight files: a small documented binary format, checksummed, checked on load, written
/// atomically.
///
/// Layout (little-endian, no padding), format version 2:
///
///     char[8]  magic "WMLOCONN"
///     u32      format version (2)
///     u32      scalar size in bytes (4 = float32, 8 = float64)
///     u64      counter (caller-defined: Adam's step count; 0 for plain weights)
///     u64      tensor count N
///     N ×      { u32 name length L, L bytes of name (UTF-8, no terminator), i64 rows, i64 cols,
///                u32 CRC-32C of the tensor's data }
///     u32      CRC-32C of every byte above
///     N ×      rows · cols scalars, column-major, in header order
///
/// `load` checks the magic, the version, the header's checksum, the scalar size, the count and
/// every name and shape against the target, each tensor's checksum, and that the file is neither
/// truncated nor longer than announced; any mismatch throws `wmloco::Error` naming the file, the
/// tensor, the expected and the found value, before the target is touched. Version 1 (the same
/// without the checksums, written before they existed) still loads, unverified. `save` writes
/// "<path>.tmp" and renames it over `path`, so a crash never leaves a half-written file under
/// the real name.

#include <cstdint>
#include <cstring>
#include <string>
#include <vector>

#include <wmloco/core/check.hpp>
#include <wmloco/core/checksum.hpp>
#include <wmloco/core/file.hpp>
#include <wmloco/nn/adam.hpp>
#include <wmloco/nn/arena.hpp>

namespace wmloco::nn {

inline constexpr char weights_magic[8] = {'W', 'M', 'L', 'O', 'C', 'O', 'N', 'N'};
inline constexpr std::uint32_t weights_format_version = 2;

/// One tensor of a file: its name, shape and storage (column-major).
template <Scalar S>
struct TensorView {
  std::string name;
  Index rows = 0, cols = 0;
  S* data = nullptr;
};

namespace detail {

template <class T>
void put(std::string& out, T v) {
  char b[sizeof(T)];
  std::memcpy(b, &v, sizeof(T));
  out.append(b, sizeof(T));
}

struct Reader {
  const std::string& bytes;
  const std::string& path;
  std::size_t pos = 0;
  template <class T>
  T get(const char* what) {
    WMLOCO_REQUIRE(pos + sizeof(T) <= bytes.size(), "weights file '", path,
                   "' is truncated (reading ", what, " at byte ", pos, " of ", bytes.size(), ")");
    T v;
    std::memcpy(&v, bytes.data() + pos, sizeof(T));
    pos += sizeof(T);
    return v;
  }
};

}  // namespace detail

/// Writes tensors under `path` atomically (temp file + rename).
template <Scalar S>
void save_tensors(const std::string& path, const std::vector<TensorView<S>>& tensors,
                  std::uint64_t counter = 0) {
  const auto data_bytes = [](const TensorView<S>& t) {
    return static_cast<std::size_t>(t.rows * t.cols) * sizeof(S);
  };
  std::string out(weights_magic, sizeof(weights_magic));
  detail::put(out, weights_format_version);
  detail::put(out, static_cast<std::uint32_t>(sizeof(S)));
  detail::put(out, counter);
  detail::put(out, static_cast<std::uint64_t>(tensors.size()));
  for (const auto& t : tensors) {
    detail::put(out, static_cast<std::uint32_t>(t.name.size()));
    out += t.name;
    detail::put(out, static_cast<std::int64_t>(t.rows));
    detail::put(out, static_cast<std::int64_t>(t.cols));
    detail::put(out, core::crc32c(t.data, data_bytes(t)));
  }
  detail::put(out, core::crc32c(out));
  for (const auto& t : tensors) out.append(reinterpret_cast<const char*>(t.data), data_bytes(t));
  core::write_file_atomic(path, out);
}

/// Reads the bytes of a weights file (`path` names it in errors) into the given tensors,
/// checking every name, shape and checksum; the tensors are written only once the whole file
/// has passed. \return the counter
template <Scalar S>
std::uint64_t read_tensors(const std::string& bytes, const std::string& path,
                           const std::vector<TensorView<S>>& tensors) {
  detail::Reader r{bytes, path};
  WMLOCO_REQUIRE(bytes.size() >= sizeof(weights_magic) &&
                     std::memcmp(bytes.data(), weights_magic, sizeof(weights_magic)) == 0,
                 "'", path, "' is not a wmloco weights file (bad magic)");
  r.pos = sizeof(weights_magic);
  const auto version = r.get<std::uint32_t>("version");
  WMLOCO_REQUIRE(version == 1 || version == weights_format_version, "weights file '", path,
                 "': format version ", version, ", expected ", weights_format_version);
  const bool checked = version >= 2;
  const auto scalar = r.get<std::uint32_t>("scalar size");
  const auto counter = r.get<std::uint64_t>("counter");
  const auto count = r.get<std::uint64_t>("tensor count");
  // the header as written, checked against its checksum before any of it is believed
  struct Entry {
    std::string name;
    std::int64_t rows = 0, cols = 0;
    std::uint32_t crc = 0;
  };
  std::vector<Entry> header;
  const std::size_t most = (bytes.size() - r.pos) / 20;  // an entry takes >= 20 bytes
  WMLOCO_REQUIRE(count <= most, "weights file '", path, "': announces ", count,
                 " tensors, more than its ", bytes.size(), " bytes can hold (corrupt or truncated)");
  for (std::uint64_t i = 0; i < count; ++i) {
    Entry e;
    const auto len = r.get<std::uint32_t>("name length");
    WMLOCO_REQUIRE(r.pos + len <= bytes.size(), "weights file '", path,
                   "' is truncated or corrupt (in the name of tensor ", i, ")");
    e.name = bytes.substr(r.pos, len);
    r.pos += len;
    e.rows = r.get<std::int64_t>("rows");
    e.cols = r.get<std::int64_t>("cols");
    if (checked) e.crc = r.get<std::uint32_t>("tensor checksum");
    header.push_back(std::move(e));
  }
  if (checked) {
    const std::uint32_t computed = core::crc32c(bytes.data(), r.pos);
    const auto stored = r.get<std::uint32_t>("header checksum");
    WMLOCO_REQUIRE(stored == computed, "weights file '", path,
                   "': the header does not match its checksum (stored ", core::hex8(stored),
                   ", computed ", core::hex8(computed), "): the file is corrupt");
  }
  WMLOCO_REQUIRE(scalar == sizeof(S), "weights file '", path, "': scalar size ", scalar,
                 " bytes, expected ", sizeof(S));
  WMLOCO_REQUIRE(count == tensors.size(), "weights file '", path, "': ", count,
                 " tensors, expected ", tensors.size());
  std::size_t need = r.pos;
  for (std::size_t i = 0; i < tensors.size(); ++i) {
    const auto& t = tensors[i];
    const auto& e = header[i];
    WMLOCO_REQUIRE(e.name == t.name, "weights file '", path, "': found tensor '", e.name,
                   "' where '", t.name, "' was expected");
    WMLOCO_REQUIRE(e.rows == t.rows && e.cols == t.cols, "weights file '", path, "': tensor '",
                   e.name, "' has shape ", e.rows, "x", e.cols, ", expected ", t.rows, "x",
                   t.cols);
    need += static_cast<std::size_t>(t.rows * t.cols) * sizeof(S);
  }
  WMLOCO_REQUIRE(bytes.size() >= need, "weights file '", path, "' is truncated: ", bytes.size(),
                 " bytes, the header announces ", need);
  WMLOCO_REQUIRE(bytes.size() == need, "weights file '", path, "' has ", bytes.size() - need,
                 " trailing bytes after the announced data");
  if (checked) {
    std::size_t at = r.pos;
    for (std::size_t i = 0; i < tensors.size(); ++i) {
      const std::size_t n = static_cast<std::size_t>(tensors[i].rows * tensors[i].cols) * sizeof(S);
      const std::uint32_t computed = core::crc32c(bytes.data() + at, n);
      WMLOCO_REQUIRE(computed == header[i].crc, "weights file '", path, "': tensor '",
                     header[i].name, "' does not match its checksum (stored ",
                     core::hex8(header[i].crc), ", computed ", core::hex8(computed),
                     "): the file is corrupt");
      at += n;
    }
  }
  for (const auto& t : tensors) {
    const std::size_t n = static_cast<std::size_t>(t.rows * t.cols) * sizeof(S);
    std::memcpy(t.data, bytes.data() + r.pos, n);
    r.pos += n;
  }
  return counter;
}

/// Reads the weights file `path` into the given tensors (see `read_tensors`). \return the counter
template <Scalar S>
std::uint64_t load_tensors(const std::string& path, const std::vector<TensorView<S>>& tensors) {
  return read_tensors(core::read_file(path, "weights file"), path, tensors);
}

/// The arena's tensors as views of its value buffer.
template <Scalar S>
std::vector<TensorView<S>> tensor_views(ParamArena<S>& arena) {
  std::vector<TensorView<S>> v;
  for (const auto& e : arena.entries())
    v.push_back({e.name, e.rows, e.cols, arena.values().data() + e.offset});
  return v;
}

/// Saves every tensor of the arena (values only).
template <Scalar S>
void save(const std::string& path, ParamArena<S>& arena) {
  save_tensors(path, tensor_views(arena));
}

/// Loads every tensor of the arena, which must have the file's names and shapes.
template <Scalar S>
void load(const std::string& path, ParamArena<S>& arena) {
  load_tensors(path, tensor_views(arena));
}

/// Saves Adam's moments ("adam.m", "adam.v", [size × 1]) with the step as the counter.
template <Scalar S>
void save(const std::string& path, AdamState<S>& state) {
  save_tensors<S>(path,
                  {{"adam.m", state.m.size(), 1, state.m.data()},
                   {"adam.v", state.v.size(), 1, state.v.data()}},
                  static_cast<std::uint64_t>(state.step));
}

/// Loads Adam's state; `state` must already be sized for the arena (`make_adam_state`).
template <Scalar S>
void load(const std::string& path, AdamState<S>& state) {
  state.step = static_cast<std::int64_t>(load_tensors<S>(
      path, {{"adam.m", state.m.size(), 1, state.m.data()},
             {"adam.v", state.v.size(), 1, state.v.data()}}));
}

}  // namespace wmloco::nn
