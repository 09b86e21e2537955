#pragma once
/// \file A minimal XML reader for MJCF files: elements, attributes, comments, declarations.
/// Text content and CDATA are skipped (MJCF keeps everything in attributes). Malformed input
/// throws `wmloco::Error` naming the line.

#include <cstddef>
#include <string>
#include <string_view>
#include <utility>
#include <vector>

#include <wmloco/core/check.hpp>

namespace wmloco::sim::detail {

/// One XML element: its tag, its attributes in file order, its child elements.
struct XmlElement {
  std::string name;                                         ///< tag name
  std::vector<std::pair<std::string, std::string>> attributes;  ///< (name, unescaped value)
  std::vector<XmlElement> children;                         ///< child elements in file order
  int line = 0;                                             ///< 1-based line of the start tag

  /// The value of attribute `key`, or nullptr when absent.
  const std::string* find(std::string_view key) const {
    for (const auto& [k, v] : attributes)
      if (k == key) return &v;
    return nullptr;
  }
};

class XmlParser {
 public:
  explicit XmlParser(std::string_view text) : text_(text) {}

  /// Parses the whole document and returns its root element.
  XmlElement parse() {
    skip_misc();
    WMLOCO_REQUIRE(peek() == '<', "xml: expected a root element at line ", line_);
    XmlElement root = parse_element();
    skip_misc();
    WMLOCO_REQUIRE(pos_ >= text_.size(), "xml: content after the root element at line ", line_);
    return root;
  }

 private:
  std::string_view text_;
  std::size_t pos_ = 0;
  int line_ = 1;

  char peek(std::size_t ahead = 0) const {
    return pos_ + ahead < text_.size() ? text_[pos_ + ahead] : '\0';
  }
  bool starts_with(std::string_view s) const { return text_.substr(pos_, s.size()) == s; }
  void advance(std::size_t n = 1) {
    for (std::size_t i = 0; i < n && pos_ < text_.size(); ++i, ++pos_)
      if (text_[pos_] == '\n') ++line_;
  }
  void skip_space() {
    while (peek() == ' ' || peek() == '\t' || peek() == '\n' || peek() == '\r') advance();
  }
  void skip_until(std::string_view end) {
    const int start = line_;
    while (pos_ < text_.size() && !starts_with(end)) advance();
    WMLOCO_REQUIRE(pos_ < text_.size(), "xml: unterminated construct from line ", start);
    advance(end.size());
  }
  // comments, declarations, processing instructions and whitespace between elements
  void skip_misc() {
    while (true) {
      skip_space();
      if (starts_with("<!--")) {
        skip_until("-->");
      } else if (starts_with("<?")) {
        skip_until("?>");
      } else if (starts_with("<!")) {
        skip_until(">");
      } else {
        return;
      }
    }
  }
  static bool name_char(char c) {
    return (c >= 'a' && c <= 'z') || (c >= 'A' && c <= 'Z') || (c >= '0' && c <= '9') ||
           c == '_' || c == '-' || c == ':' || c == '.';
  }
  std::string parse_name() {
    const std::size_t start = pos_;
    while (name_char(peek())) advance();
    WMLOCO_REQUIRE(pos_ > start, "xml: expected a name at line ", line_);
    return std::string(text_.substr(start, pos_ - start));
  }
  static std::string unescape(std::string_view raw) {
    std::string out;
    out.reserve(raw.size());
    for (std::size_t i = 0; i < raw.size(); ++i) {
      if (raw[i] != '&') {
        out += raw[i];
        continue;
      }
      const std::size_t end = raw.find(';', i);
      const std::string_view ent = raw.substr(i + 1, end - i - 1);
      if (end == std::string_view::npos) {
        out += raw[i];
        continue;
      }
      if (ent == "lt") out += '<';
      else if (ent == "gt") out += '>';
      else if (ent == "amp") out += '&';
      else if (ent == "quot") out += '"';
      else if (ent == "apos") out += '\'';
      else out += std::string("&") + std::string(ent) + ";";
      i = end;
    }
    return out;
  }
  XmlElement parse_element() {
    XmlElement el;
    el.line = line_;
    advance();  // '<'
    el.name = parse_name();
    while (true) {
      skip_space();
      if (starts_with("/>")) {
        advance(2);
        return el;
      }
      if (peek() == '>') {
        advance();
        break;
      }
      WMLOCO_REQUIRE(peek() != '\0', "xml: unterminated tag <", el.name, "> at line ", el.line);
      std::string key = parse_name();
      skip_space();
      WMLOCO_REQUIRE(peek() == '=', "xml: expected '=' after attribute '", key, "' at line ",
                     line_);
      advance();
      skip_space();
      const char quote = peek();
      WMLOCO_REQUIRE(quote == '"' || quote == '\'', "xml: attribute '", key,
                     "' needs a quoted value at line ", line_);
      advance();
      const std::size_t start = pos_;
      while (pos_ < text_.size() && peek() != quote) advance();
      WMLOCO_REQUIRE(pos_ < text_.size(), "xml: unterminated value of '", key, "'");
      el.attributes.emplace_back(std::move(key), unescape(text_.substr(start, pos_ - start)));
      advance();
    }
    // content: children, comments and ignored text until the matching end tag
    while (true) {
      while (pos_ < text_.size() && peek() != '<') advance();
      WMLOCO_REQUIRE(pos_ < text_.size(), "xml: element <", el.name, "> from line ", el.line,
                     " is not closed");
      if (starts_with("</")) {
        advance(2);
        const std::string end = parse_name();
        WMLOCO_REQUIRE(end == el.name, "xml: <", el.name, "> from line ", el.line,
                       " closed by </", end, "> at line ", line_);
        skip_space();
        WMLOCO_REQUIRE(peek() == '>', "xml: malformed end tag at line ", line_);
        advance();
        return el;
      }
      if (starts_with("<!--")) {
        skip_until("-->");
      } else if (starts_with("<![CDATA[")) {
        skip_until("]]>");
      } else if (starts_with("<?")) {
        skip_until("?>");
      } else {
        el.children.push_back(parse_element());
      }
    }
  }
};

/// Parses an XML document held in memory.
inline XmlElement parse_xml(std::string_view text) { return XmlParser(text).parse(); }

}  // namespace wmloco::sim::detail
