#pragma once
/// \file Weight files: a small documented binary format, checked on load, written atomically.
///
/// Layout (little-endian, no padding):
///
///     char[8]  magic "WMLOCONN"
///     u32      format version (1)
///     u32      scalar size in bytes (4 = float32, 8 = float64)
///     u64      counter (caller-defined: Adam's step count; 0 for plain weights)
///     u64      tensor count N
///     N ×      { u32 name length L, L bytes of name (UTF-8, no terminator), i64 rows, i64 cols }
///     N ×      rows · cols scalars, column-major, in header order
///
/// `load` checks the magic, the version, the scalar size, the count and every name and shape
/// against the target, and that the file is neither truncated nor longer than announced; any
/// mismatch throws `wmloco::Error` naming the file, the tensor, the expected and the found
/// value. `save` writes "<path>.tmp" and renames it over `path`, so a crash never leaves a
/// half-written file under the real name.

#include <cstdint>
#include <cstring>
#include <string>
#include <vector>

#include <wmloco/core/check.hpp>
#include <wmloco/core/file.hpp>
#include <wmloco/nn/adam.hpp>
#include <wmloco/nn/arena.hpp>

namespace wmloco::nn {

inline constexpr char weights_magic[8] = {'W', 'M', 'L', 'O', 'C', 'O', 'N', 'N'};
inline constexpr std::uint32_t weights_format_version = 1;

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
  }
  for (const auto& t : tensors)
    out.append(reinterpret_cast<const char*>(t.data),
               static_cast<std::size_t>(t.rows * t.cols) * sizeof(S));
  core::write_file_atomic(path, out);
}

/// Reads `path` into the given tensors, checking every name and shape. \return the counter
template <Scalar S>
std::uint64_t load_tensors(const std::string& path, const std::vector<TensorView<S>>& tensors) {
  const std::string bytes = core::read_file(path, "weights file");
  detail::Reader r{bytes, path};
  WMLOCO_REQUIRE(bytes.size() >= sizeof(weights_magic) &&
                     std::memcmp(bytes.data(), weights_magic, sizeof(weights_magic)) == 0,
                 "'", path, "' is not a wmloco weights file (bad magic)");
  r.pos = sizeof(weights_magic);
  const auto version = r.get<std::uint32_t>("version");
  WMLOCO_REQUIRE(version == weights_format_version, "weights file '", path, "': format version ",
                 version, ", expected ", weights_format_version);
  const auto scalar = r.get<std::uint32_t>("scalar size");
  WMLOCO_REQUIRE(scalar == sizeof(S), "weights file '", path, "': scalar size ", scalar,
                 " bytes, expected ", sizeof(S));
  const auto counter = r.get<std::uint64_t>("counter");
  const auto count = r.get<std::uint64_t>("tensor count");
  WMLOCO_REQUIRE(count == tensors.size(), "weights file '", path, "': ", count,
                 " tensors, expected ", tensors.size());
  for (const auto& t : tensors) {
    const auto len = r.get<std::uint32_t>("name length");
    WMLOCO_REQUIRE(r.pos + len <= bytes.size(), "weights file '", path,
                   "' is truncated (in the name of tensor '", t.name, "')");
    const std::string name = bytes.substr(r.pos, len);
    r.pos += len;
    WMLOCO_REQUIRE(name == t.name, "weights file '", path, "': found tensor '", name,
                   "' where '", t.name, "' was expected");
    const auto rows = r.get<std::int64_t>("rows");
    const auto cols = r.get<std::int64_t>("cols");
    WMLOCO_REQUIRE(rows == t.rows && cols == t.cols, "weights file '", path, "': tensor '", name,
                   "' has shape ", rows, "x", cols, ", expected ", t.rows, "x", t.cols);
  }
  std::size_t need = r.pos;
  for (const auto& t : tensors) need += static_cast<std::size_t>(t.rows * t.cols) * sizeof(S);
  WMLOCO_REQUIRE(bytes.size() >= need, "weights file '", path, "' is truncated: ", bytes.size(),
                 " bytes, the header announces ", need);
  WMLOCO_REQUIRE(bytes.size() == need, "weights file '", path, "' has ", bytes.size() - need,
                 " trailing bytes after the announced data");
  for (const auto& t : tensors) {
    const std::size_t n = static_cast<std::size_t>(t.rows * t.cols) * sizeof(S);
    std::memcpy(t.data, bytes.data() + r.pos, n);
    r.pos += n;
  }
  return counter;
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
