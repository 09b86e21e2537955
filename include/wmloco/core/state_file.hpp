#pragma once
/// \file State files: the complete mutable state of a simulator or a task, so that a resumed
/// run continues bit-exactly. An object lists its state once, in a member
///
///     template <class Archive> void state_fields(Archive& a) { a.field("steps", steps_); ... }
///
/// and the same list serves `StateWriter` (save) and `StateReader` (load). A field is a
/// trivially copyable value, a `std::vector` of them, or a dense Eigen matrix, copied as raw
/// bytes: a state file is meant for the machine that wrote it (as a checkpoint is), not for
/// exchange.
///
/// Layout (no padding, native byte order), format version 2:
///
///     char[8] magic "WMLOCOST", u32 format version (2), u64 field count F,
///     F × { u32 name length, name bytes, u32 element size, i64 rows, i64 cols, data,
///           u32 CRC-32C of the field's bytes before it }
///     u32 CRC-32C of every byte above
///
/// `StateReader` checks the file's checksum first (a corrupt file names the first field whose
/// own checksum fails), then every name, element size and shape against the object it fills, in
/// order, and that no field is missing or left over; a mismatch names the file and the field.
/// Version 1 (the same without the checksums) still loads, unverified.

#include <cstdint>
#include <cstring>
#include <string>
#include <string_view>
#include <type_traits>
#include <utility>
#include <vector>

#include <wmloco/core/check.hpp>
#include <wmloco/core/checksum.hpp>
#include <wmloco/core/eigen.hpp>
#include <wmloco/core/file.hpp>

namespace wmloco::core {

inline constexpr char state_magic[8] = {'W', 'M', 'L', 'O', 'C', 'O', 'S', 'T'};
inline constexpr std::uint32_t state_format_version = 2;

template <class T>
concept StateValue = std::is_trivially_copyable_v<T> && !std::is_pointer_v<T>;

/// Collects fields in memory; `save` writes them atomically.
class StateWriter {
 public:
  template <StateValue T>
  void field(std::string_view name, const T& v) {
    add(name, sizeof(T), 1, 1, &v);
  }
  /// (`resize` matters to the reader only)
  template <StateValue T>
  void field(std::string_view name, const std::vector<T>& v, bool /*resize*/ = false) {
    add(name, sizeof(T), static_cast<std::int64_t>(v.size()), 1, v.data());
  }
  template <class D>
  void field(std::string_view name, const Eigen::PlainObjectBase<D>& m) {
    add(name, sizeof(typename D::Scalar), m.rows(), m.cols(), m.data());
  }

  void save(const std::string& path) const {
    std::string out(state_magic, sizeof(state_magic));
    put(out, state_format_version);
    put(out, count_);
    out += body_;
    put(out, crc32c(out));
    write_file_atomic(path, out);
  }

 private:
  std::string body_;
  std::uint64_t count_ = 0;

  template <class T>
  static void put(std::string& out, T v) {
    char b[sizeof(T)];
    std::memcpy(b, &v, sizeof(T));
    out.append(b, sizeof(T));
  }
  void add(std::string_view name, std::size_t elem, std::int64_t rows, std::int64_t cols,
           const void* data) {
    const std::size_t start = body_.size();
    put(body_, static_cast<std::uint32_t>(name.size()));
    body_ += name;
    put(body_, static_cast<std::uint32_t>(elem));
    put(body_, rows);
    put(body_, cols);
    body_.append(static_cast<const char*>(data), elem * static_cast<std::size_t>(rows * cols));
    put(body_, crc32c(body_.data() + start, body_.size() - start));
    ++count_;
  }
};

/// Reads a state file; each `field` call must match the next field of the file.
/// Resizable containers (`std::vector`, dynamic Eigen) must already have the file's size
/// unless `field` is called with `resize = true` (state whose size is itself state).
class StateReader {
 public:
  explicit StateReader(const std::string& path)
      : StateReader(read_file(path, "state file"), path) {}
  /// Reads the bytes of a state file; `source` names it in errors.
  StateReader(std::string bytes, std::string source)
      : path_(std::move(source)), bytes_(std::move(bytes)) {
    WMLOCO_REQUIRE(bytes_.size() >= sizeof(state_magic) &&
                       std::memcmp(bytes_.data(), state_magic, sizeof(state_magic)) == 0,
                   "'", path_, "' is not a wmloco state file (bad magic)");
    pos_ = sizeof(state_magic);
    const auto version = get<std::uint32_t>("version");
    WMLOCO_REQUIRE(version == 1 || version == state_format_version, "state file '", path_,
                   "': format version ", version, ", expected ", state_format_version);
    checked_ = version >= 2;
    count_ = get<std::uint64_t>("field count");
    if (checked_) verify_checksum();
  }

  template <StateValue T>
  void field(std::string_view name, T& v) {
    read(name, sizeof(T), 1, 1, &v);
  }
  template <StateValue T>
  void field(std::string_view name, std::vector<T>& v, bool resize = false) {
    if (resize) {
      const auto rows = peek_rows(name);
      WMLOCO_REQUIRE(rows >= 0 && static_cast<std::uint64_t>(rows) <= bytes_.size() / sizeof(T),
                     "state file '", path_, "': field '", name, "' announces ", rows,
                     " elements, more than the file holds (corrupt or truncated)");
      v.resize(static_cast<std::size_t>(rows));
    }
    read(name, sizeof(T), static_cast<std::int64_t>(v.size()), 1, v.data());
  }
  template <class D>
  void field(std::string_view name, Eigen::PlainObjectBase<D>& m) {
    read(name, sizeof(typename D::Scalar), m.rows(), m.cols(), m.data());
  }

  /// The file's format version (a field whose layout changed reads older files its own way).
  std::uint32_t format_version() const { return checked_ ? 2u : 1u; }

  /// Throws unless every field of the file has been read.
  void finish() const {
    WMLOCO_REQUIRE(read_ == count_ && pos_ == bytes_.size(), "state file '", path_, "' has ",
                   count_ - read_, " unread fields (", bytes_.size() - pos_,
                   " bytes): it was written by another configuration");
  }

 private:
  std::string path_, bytes_;
  std::size_t pos_ = 0;
  std::uint64_t count_ = 0, read_ = 0;
  bool checked_ = false;

  /// The file's checksum; on a mismatch, the first field whose own checksum fails is named.
  void verify_checksum() {
    WMLOCO_REQUIRE(bytes_.size() >= pos_ + 4, "state file '", path_, "' is truncated");
    std::uint32_t stored;
    std::memcpy(&stored, bytes_.data() + bytes_.size() - 4, 4);
    bytes_.resize(bytes_.size() - 4);  // the file's checksum is not part of the fields
    const std::uint32_t computed = crc32c(bytes_);
    if (stored == computed) return;
    std::string where = "its header";
    for (std::size_t at = pos_, i = 0; i < count_; ++i) {
      std::uint32_t len, elem;
      std::int64_t rows, cols;
      if (at + 4 > bytes_.size()) break;
      std::memcpy(&len, bytes_.data() + at, 4);
      if (at + 4 + len + 20 > bytes_.size()) break;
      const std::string name = bytes_.substr(at + 4, len);
      std::memcpy(&elem, bytes_.data() + at + 4 + len, 4);
      std::memcpy(&rows, bytes_.data() + at + 8 + len, 8);
      std::memcpy(&cols, bytes_.data() + at + 16 + len, 8);
      const std::string label = name.empty() ? "an unnamed field" : "field '" + name + "'";
      where = label + " (" + std::to_string(i + 1) + " of " + std::to_string(count_) + ")";
      const auto limit = static_cast<std::int64_t>(bytes_.size());
      if (rows < 0 || cols < 0 || elem > bytes_.size() || rows > limit || cols > limit ||
          (cols > 0 && rows > limit / cols))
        break;
      const std::size_t size = 24 + len + elem * static_cast<std::size_t>(rows * cols);
      if (at + size + 4 > bytes_.size()) break;
      std::uint32_t field_crc;
      std::memcpy(&field_crc, bytes_.data() + at + size, 4);
      if (field_crc != crc32c(bytes_.data() + at, size)) break;
      at += size + 4;
      where = "the bytes after " + label;  // (a later field, or the file's end)
    }
    WMLOCO_REQUIRE(false, "state file '", path_, "' does not match its checksum (stored ",
                   hex8(stored), ", computed ", hex8(computed), "; first damage in ", where,
                   "): the file is corrupt");
  }

  template <class T>
  T get(std::string_view what) {
    WMLOCO_REQUIRE(pos_ + sizeof(T) <= bytes_.size(), "state file '", path_,
                   "' is truncated (reading ", what, " at byte ", pos_, ")");
    T v;
    std::memcpy(&v, bytes_.data() + pos_, sizeof(T));
    pos_ += sizeof(T);
    return v;
  }
  std::string next_name(std::string_view expected) {
    WMLOCO_REQUIRE(read_ < count_, "state file '", path_, "' ends before field '", expected,
                   "': it was written by another configuration");
    const auto len = get<std::uint32_t>(expected);
    WMLOCO_REQUIRE(pos_ + len <= bytes_.size(), "state file '", path_,
                   "' is truncated (in the name of field '", expected, "')");
    std::string name = bytes_.substr(pos_, len);
    pos_ += len;
    WMLOCO_REQUIRE(name == expected, "state file '", path_, "': found field '", name,
                   "' where '", expected, "' was expected");
    return name;
  }
  std::int64_t peek_rows(std::string_view name) {
    const std::size_t start = pos_;
    const std::uint64_t read = read_;
    next_name(name);
    get<std::uint32_t>(name);
    const auto rows = get<std::int64_t>(name);
    pos_ = start;
    read_ = read;
    return rows;
  }
  void read(std::string_view name, std::size_t elem, std::int64_t rows, std::int64_t cols,
            void* data) {
    next_name(name);
    const auto e = get<std::uint32_t>(name);
    const auto r = get<std::int64_t>(name);
    const auto c = get<std::int64_t>(name);
    WMLOCO_REQUIRE(e == elem && r == rows && c == cols, "state file '", path_, "': field '",
                   name, "' holds ", r, " x ", c, " elements of ", e, " bytes, expected ", rows,
                   " x ", cols, " of ", elem, ": it was written by another configuration");
    const std::size_t n = elem * static_cast<std::size_t>(rows * cols);
    WMLOCO_REQUIRE(pos_ + n <= bytes_.size(), "state file '", path_,
                   "' is truncated (in the data of field '", name, "')");
    if (n > 0) std::memcpy(data, bytes_.data() + pos_, n);
    pos_ += n;
    if (checked_) get<std::uint32_t>(name);  // the field's checksum, verified with the file's
    ++read_;
  }
};

/// An archive that puts `prefix` before every field name (for nested objects).
template <class Archive>
struct PrefixedArchive {
  Archive& inner;
  std::string prefix;
  template <class... T>
  void field(std::string_view name, T&&... value) {
    inner.field(prefix + std::string(name), std::forward<T>(value)...);
  }
  std::uint32_t format_version() const
    requires requires(const Archive& x) { x.format_version(); }
  {
    return inner.format_version();
  }
};

}  // namespace wmloco::core
