#pragma once
// Binary files written by hand in tests, as their format's documentation describes them
// (independently of the library's writers).
#include <cstdint>
#include <string>

namespace wmloco::test {

/// Appends the bytes of `v` (native byte order, as the library's formats are).
template <class T>
void put(std::string& out, T v) {
  out.append(reinterpret_cast<const char*>(&v), sizeof(v));
}

/// The start of a version-1 state file (before checksums) with one field `name` of `rows`
/// elements of `elem` bytes; the field's data is to follow.
inline std::string v1_state_file(const std::string& name, std::uint32_t elem, std::int64_t rows) {
  std::string out("WMLOCOST", 8);
  put(out, std::uint32_t{1});
  put(out, std::uint64_t{1});
  put(out, static_cast<std::uint32_t>(name.size()));
  out += name;
  put(out, elem);
  put(out, rows);
  put(out, std::int64_t{1});
  return out;
}

}  // namespace wmloco::test
