#pragma once
/// \file A small JSON value (RFC 8259) with a parser and a writer, for terrain files, configs and
/// checkpoint metadata. Objects keep their members in insertion order, so a written file is
/// stable. Numbers are doubles and are written with the shortest text that reads back exactly.
/// Parse errors throw `wmloco::Error` naming the line and column (both from 1).

#include <charconv>
#include <cmath>
#include <cstdint>
#include <string>
#include <string_view>
#include <utility>
#include <variant>
#include <vector>

#include <wmloco/core/check.hpp>

namespace wmloco::core {

/// One JSON value: null, bool, number, string, array or object.
class Json {
 public:
  using Array = std::vector<Json>;
  using Member = std::pair<std::string, Json>;
  using Object = std::vector<Member>;  ///< insertion-ordered; keys are unique
  enum class Kind { null, boolean, number, string, array, object };

  Json() = default;
  Json(std::nullptr_t) {}
  Json(bool b) : v_(b) {}
  Json(double x) : v_(x) {}
  Json(float x) : v_(static_cast<double>(x)) {}
  Json(int x) : v_(static_cast<double>(x)) {}
  Json(long x) : v_(static_cast<double>(x)) {}
  Json(long long x) : v_(static_cast<double>(x)) {}
  Json(unsigned x) : v_(static_cast<double>(x)) {}
  Json(unsigned long x) : v_(static_cast<double>(x)) {}
  Json(const char* s) : v_(std::string(s)) {}
  Json(std::string s) : v_(std::move(s)) {}
  Json(Array a) : v_(std::move(a)) {}
  Json(Object o) : v_(std::move(o)) {}

  static Json array() { return Json(Array{}); }
  static Json object() { return Json(Object{}); }

  Kind kind() const { return static_cast<Kind>(v_.index()); }
  bool is_null() const { return kind() == Kind::null; }
  bool is_bool() const { return kind() == Kind::boolean; }
  bool is_number() const { return kind() == Kind::number; }
  bool is_string() const { return kind() == Kind::string; }
  bool is_array() const { return kind() == Kind::array; }
  bool is_object() const { return kind() == Kind::object; }

  /// The value as a bool / number / string / array / object; throws `Error` naming `what`
  /// (e.g. a field path) when the kind differs.
  bool as_bool(std::string_view what = "value") const { return get<bool>(what, "a bool"); }
  double as_number(std::string_view what = "value") const { return get<double>(what, "a number"); }
  const std::string& as_string(std::string_view what = "value") const {
    return get<std::string>(what, "a string");
  }
  const Array& as_array(std::string_view what = "value") const {
    return get<Array>(what, "an array");
  }
  Array& as_array(std::string_view what = "value") {
    return const_cast<Array&>(std::as_const(*this).as_array(what));
  }
  const Object& as_object(std::string_view what = "value") const {
    return get<Object>(what, "an object");
  }
  /// An integer number; throws when the value is not a number or has a fractional part.
  long long as_int(std::string_view what = "value") const {
    const double x = as_number(what);
    WMLOCO_REQUIRE(std::isfinite(x) && x == std::floor(x) && std::abs(x) < 9.0e15, what,
                   " must be an integer, got ", x);
    return static_cast<long long>(x);
  }

  /// The member `key` of an object, or nullptr when absent.
  const Json* find(std::string_view key) const {
    for (const auto& [k, v] : as_object()) {
      if (k == key) return &v;
    }
    return nullptr;
  }
  /// The member `key` of an object; throws `Error` naming the key when absent.
  const Json& at(std::string_view key) const {
    const Json* v = find(key);
    WMLOCO_REQUIRE(v != nullptr, "missing field \"", key, "\"");
    return *v;
  }
  const Json& at(std::size_t i) const {
    const Array& a = as_array();
    WMLOCO_REQUIRE(i < a.size(), "index ", i, " out of range (size ", a.size(), ")");
    return a[i];
  }
  /// Sets (or replaces) the member `key` of an object; a null value becomes an object first.
  Json& set(std::string key, Json value) {
    if (is_null()) v_ = Object{};
    Object& o = std::get<Object>(check_kind(Kind::object, "value", "an object"));
    for (auto& [k, v] : o) {
      if (k == key) return v = std::move(value);
    }
    o.emplace_back(std::move(key), std::move(value));
    return o.back().second;
  }
  /// Appends to an array; a null value becomes an array first.
  Json& push_back(Json value) {
    if (is_null()) v_ = Array{};
    Array& a = std::get<Array>(check_kind(Kind::array, "value", "an array"));
    a.push_back(std::move(value));
    return a.back();
  }
  std::size_t size() const {
    if (is_array()) return std::get<Array>(v_).size();
    if (is_object()) return std::get<Object>(v_).size();
    return 0;
  }

  bool operator==(const Json&) const = default;

  /// Parses a whole document (surrounding whitespace allowed).
  static Json parse(std::string_view text);

  /// Writes the value; `indent` > 0 pretty-prints with that many spaces per level.
  std::string dump(int indent = 0) const {
    std::string out;
    write(out, indent, 0);
    return out;
  }

 private:
  using Variant = std::variant<std::nullptr_t, bool, double, std::string, Array, Object>;

  static const char* kind_name(Kind k) {
    constexpr const char* names[] = {"null", "a bool", "a number", "a string", "an array",
                                     "an object"};
    return names[static_cast<int>(k)];
  }
  const Variant& check_kind(Kind k, std::string_view what, const char* expected) const {
    WMLOCO_REQUIRE(kind() == k, what, " must be ", expected, ", got ", kind_name(kind()));
    return v_;
  }
  Variant& check_kind(Kind k, std::string_view what, const char* expected) {
    return const_cast<Variant&>(std::as_const(*this).check_kind(k, what, expected));
  }
  template <class T>
  const T& get(std::string_view what, const char* expected) const {
    if (!std::holds_alternative<T>(v_)) {
      core::detail::fail<Error>(WMLOCO_WHERE, what, " must be ", expected, ", got ",
                                kind_name(kind()));
    }
    return std::get<T>(v_);
  }

  static void write_string(std::string& out, const std::string& s) {
    out += '"';
    for (const char c : s) {
      switch (c) {
        case '"': out += "\\\""; break;
        case '\\': out += "\\\\"; break;
        case '\n': out += "\\n"; break;
        case '\r': out += "\\r"; break;
        case '\t': out += "\\t"; break;
        case '\b': out += "\\b"; break;
        case '\f': out += "\\f"; break;
        default:
          if (static_cast<unsigned char>(c) < 0x20) {
            constexpr char hex[] = "0123456789abcdef";
            out += "\\u00";
            out += hex[(c >> 4) & 0xF];
            out += hex[c & 0xF];
          } else {
            out += c;
          }
      }
    }
    out += '"';
  }
  static void newline(std::string& out, int indent, int depth) {
    if (indent <= 0) return;
    out += '\n';
    out.append(static_cast<std::size_t>(indent * depth), ' ');
  }
  void write(std::string& out, int indent, int depth) const {
    switch (kind()) {
      case Kind::null: out += "null"; break;
      case Kind::boolean: out += std::get<bool>(v_) ? "true" : "false"; break;
      case Kind::number: {
        const double x = std::get<double>(v_);
        WMLOCO_REQUIRE(std::isfinite(x), "JSON cannot hold a non-finite number, got ", x);
        char buf[32];
        const auto r = std::to_chars(buf, buf + sizeof buf, x);
        out.append(buf, r.ptr);
        break;
      }
      case Kind::string: write_string(out, std::get<std::string>(v_)); break;
      case Kind::array: {
        const Array& a = std::get<Array>(v_);
        // arrays of scalars stay on one line: boxes and points read as rows
        bool flat = true;
        for (const Json& e : a) flat = flat && !e.is_array() && !e.is_object();
        out += '[';
        for (std::size_t i = 0; i < a.size(); ++i) {
          if (i) out += flat && indent > 0 ? ", " : ",";
          if (!flat) newline(out, indent, depth + 1);
          a[i].write(out, indent, depth + 1);
        }
        if (!flat && !a.empty()) newline(out, indent, depth);
        out += ']';
        break;
      }
      case Kind::object: {
        const Object& o = std::get<Object>(v_);
        out += '{';
        for (std::size_t i = 0; i < o.size(); ++i) {
          if (i) out += ',';
          newline(out, indent, depth + 1);
          write_string(out, o[i].first);
          out += indent > 0 ? ": " : ":";
          o[i].second.write(out, indent, depth + 1);
        }
        if (!o.empty()) newline(out, indent, depth);
        out += '}';
        break;
      }
    }
  }

  Variant v_;
};

/// Recursive-descent parser behind `Json::parse`; tracks the position for error messages.
class JsonParser {
 public:
  explicit JsonParser(std::string_view text) : s_(text) {}

  Json document() {
    skip_space();
    Json v = value(0);
    skip_space();
    if (pos_ != s_.size()) error("unexpected text after the JSON value");
    return v;
  }

 private:
  static constexpr int max_depth = 512;

  [[noreturn]] void error(std::string_view what) const {
    int line = 1, col = 1;
    for (std::size_t i = 0; i < pos_ && i < s_.size(); ++i) {
      if (s_[i] == '\n') {
        ++line;
        col = 1;
      } else {
        ++col;
      }
    }
    core::detail::fail<Error>(WMLOCO_WHERE, "JSON parse error at line ", line, ", column ", col,
                              ": ", what);
  }
  bool at_end() const { return pos_ >= s_.size(); }
  char peek() const { return at_end() ? '\0' : s_[pos_]; }
  void skip_space() {
    while (!at_end() && (s_[pos_] == ' ' || s_[pos_] == '\n' || s_[pos_] == '\t' ||
                         s_[pos_] == '\r'))
      ++pos_;
  }
  void expect(char c) {
    if (peek() != c) error(std::string("expected '") + c + "'");
    ++pos_;
  }
  void literal(std::string_view word) {
    if (s_.substr(pos_, word.size()) != word) error("invalid literal");
    pos_ += word.size();
  }

  Json value(int depth) {
    if (depth > max_depth) error("nesting too deep");
    if (at_end()) error("unexpected end of input");
    switch (peek()) {
      case '{': return object(depth);
      case '[': return array(depth);
      case '"': return Json(string());
      case 't': literal("true"); return Json(true);
      case 'f': literal("false"); return Json(false);
      case 'n': literal("null"); return Json(nullptr);
      default: return Json(number());
    }
  }
  Json object(int depth) {
    expect('{');
    Json::Object o;
    skip_space();
    if (peek() == '}') {
      ++pos_;
      return Json(std::move(o));
    }
    while (true) {
      skip_space();
      if (peek() != '"') error("expected a string key");
      std::string key = string();
      for (const auto& m : o) {
        if (m.first == key) error("duplicate key \"" + key + "\"");
      }
      skip_space();
      expect(':');
      skip_space();
      Json v = value(depth + 1);
      o.emplace_back(std::move(key), std::move(v));
      skip_space();
      if (peek() == ',') {
        ++pos_;
        continue;
      }
      if (peek() == '}') {
        ++pos_;
        return Json(std::move(o));
      }
      error("expected ',' or '}' in an object");
    }
  }
  Json array(int depth) {
    expect('[');
    Json::Array a;
    skip_space();
    if (peek() == ']') {
      ++pos_;
      return Json(std::move(a));
    }
    while (true) {
      skip_space();
      a.push_back(value(depth + 1));
      skip_space();
      if (peek() == ',') {
        ++pos_;
        continue;
      }
      if (peek() == ']') {
        ++pos_;
        return Json(std::move(a));
      }
      error("expected ',' or ']' in an array");
    }
  }
  unsigned hex4() {
    unsigned u = 0;
    for (int i = 0; i < 4; ++i) {
      const char c = peek();
      u <<= 4;
      if (c >= '0' && c <= '9') u |= unsigned(c - '0');
      else if (c >= 'a' && c <= 'f') u |= unsigned(c - 'a' + 10);
      else if (c >= 'A' && c <= 'F') u |= unsigned(c - 'A' + 10);
      else error("invalid \\u escape");
      ++pos_;
    }
    return u;
  }
  static void append_utf8(std::string& out, std::uint32_t cp) {
    if (cp < 0x80) {
      out += static_cast<char>(cp);
    } else if (cp < 0x800) {
      out += static_cast<char>(0xC0 | (cp >> 6));
      out += static_cast<char>(0x80 | (cp & 0x3F));
    } else if (cp < 0x10000) {
      out += static_cast<char>(0xE0 | (cp >> 12));
      out += static_cast<char>(0x80 | ((cp >> 6) & 0x3F));
      out += static_cast<char>(0x80 | (cp & 0x3F));
    } else {
      out += static_cast<char>(0xF0 | (cp >> 18));
      out += static_cast<char>(0x80 | ((cp >> 12) & 0x3F));
      out += static_cast<char>(0x80 | ((cp >> 6) & 0x3F));
      out += static_cast<char>(0x80 | (cp & 0x3F));
    }
  }
  std::string string() {
    expect('"');
    std::string out;
    while (true) {
      if (at_end()) error("unterminated string");
      const char c = s_[pos_];
      if (c == '"') {
        ++pos_;
        return out;
      }
      if (static_cast<unsigned char>(c) < 0x20) error("control character in a string");
      if (c != '\\') {
        out += c;
        ++pos_;
        continue;
      }
      ++pos_;
      const char e = peek();
      ++pos_;
      switch (e) {
        case '"': out += '"'; break;
        case '\\': out += '\\'; break;
        case '/': out += '/'; break;
        case 'b': out += '\b'; break;
        case 'f': out += '\f'; break;
        case 'n': out += '\n'; break;
        case 'r': out += '\r'; break;
        case 't': out += '\t'; break;
        case 'u': {
          std::uint32_t cp = hex4();
          if (cp >= 0xD800 && cp < 0xDC00) {
            // a high surrogate must be followed by a low one
            if (peek() != '\\') error("unpaired surrogate in \\u escape");
            ++pos_;
            if (peek() != 'u') error("unpaired surrogate in \\u escape");
            ++pos_;
            const std::uint32_t lo = hex4();
            if (lo < 0xDC00 || lo >= 0xE000) error("unpaired surrogate in \\u escape");
            cp = 0x10000 + ((cp - 0xD800) << 10) + (lo - 0xDC00);
          } else if (cp >= 0xDC00 && cp < 0xE000) {
            error("unpaired surrogate in \\u escape");
          }
          append_utf8(out, cp);
          break;
        }
        default: --pos_; error("invalid escape in a string");
      }
    }
  }
  double number() {
    // validate the RFC 8259 grammar first: from_chars alone accepts "inf", "1." and leading '+'
    const std::size_t start = pos_;
    if (peek() == '-') ++pos_;
    if (peek() == '0') {
      ++pos_;
    } else if (peek() >= '1' && peek() <= '9') {
      while (peek() >= '0' && peek() <= '9') ++pos_;
    } else {
      error("invalid value");
    }
    if (peek() == '.') {
      ++pos_;
      if (!(peek() >= '0' && peek() <= '9')) error("expected a digit after '.'");
      while (peek() >= '0' && peek() <= '9') ++pos_;
    }
    if (peek() == 'e' || peek() == 'E') {
      ++pos_;
      if (peek() == '+' || peek() == '-') ++pos_;
      if (!(peek() >= '0' && peek() <= '9')) error("expected a digit in the exponent");
      while (peek() >= '0' && peek() <= '9') ++pos_;
    }
    double x = 0;
    const auto r = std::from_chars(s_.data() + start, s_.data() + pos_, x);
    if (r.ec != std::errc()) {
      pos_ = start;
      error("number out of range");
    }
    return x;
  }

  std::string_view s_;
  std::size_t pos_ = 0;
};

inline Json Json::parse(std::string_view text) { return JsonParser(text).document(); }

}  // namespace wmloco::core
