#pragma once
/// \file Named settings: configuration fields addressable by dotted keys, so a user changes any
/// of them from a file or the command line without recompiling.
///
///   Settings s;
///   s.add("ppo.learning_rate", cfg.ppo.learning_rate, "initial learning rate");
///   s.apply("ppo.learning_rate=5e-4");      // --set key=value
///   s.load_file("my.cfg");                  // key = value lines, '#' comments
///   s.dump();                               // the resolved configuration, one key per line
///
/// An unknown key is an error that lists the valid ones; a value that does not parse names the
/// key and the value. Keys with a registered prefix (e.g. "rewards.") are forwarded to that
/// prefix's handler (the reward schedule parses its own term names).

#include <algorithm>
#include <charconv>
#include <cmath>
#include <fstream>
#include <functional>
#include <map>
#include <sstream>
#include <string>
#include <type_traits>
#include <vector>

#include <wmloco/core/check.hpp>
#include <wmloco/core/checksum.hpp>
#include <wmloco/core/file.hpp>

namespace wmloco::train {

class Settings {
 public:
  /// Registers a numeric, bool or string field under `key`.
  template <class T>
  void add(const std::string& key, T& field, std::string help) {
    WMLOCO_REQUIRE(!entries_.count(key), "setting '", key, "' registered twice");
    Entry e;
    e.help = std::move(help);
    e.set = [&field, key](const std::string& v) { field = parse<T>(key, v); };
    e.get = [&field] { return show(field); };
    entries_.emplace(key, std::move(e));
  }
  /// Registers a field whose value is one of `choices` (an enum, a mode), with its own
  /// conversion.
  void add_choice(const std::string& key, std::vector<std::string> choices,
                  std::function<void(const std::string&)> set, std::function<std::string()> get,
                  std::string help) {
    Entry e;
    e.help = std::move(help) + " (" + join(choices, "|") + ")";
    e.set = [key, choices, set](const std::string& v) {
      WMLOCO_REQUIRE(std::find(choices.begin(), choices.end(), v) != choices.end(), "setting '",
                     key, "': '", v, "' is not one of ", join(choices, ", "));
      set(v);
    };
    e.get = std::move(get);
    entries_.emplace(key, std::move(e));
  }
  /// Every key starting with `prefix` goes to `handler(full "key=value")`.
  void add_prefix(const std::string& prefix, std::function<void(const std::string&)> handler,
                  std::string help) {
    prefixes_.push_back({prefix, std::move(handler), std::move(help)});
  }

  void set(const std::string& key, const std::string& value) {
    for (const auto& p : prefixes_)
      if (key.rfind(p.prefix, 0) == 0) {
        p.handler(key + "=" + value);
        forwarded_.push_back(key + "=" + value);
        return;
      }
    const auto it = entries_.find(key);
    if (it == entries_.end()) {
      std::string valid;
      for (const auto& [k, e] : entries_) valid += "\n  " + k;
      for (const auto& p : prefixes_) valid += "\n  " + p.prefix + "* (" + p.help + ")";
      WMLOCO_REQUIRE(false, "unknown setting '", key, "'; valid settings:", valid);
    }
    it->second.set(value);
  }
  /// "key=value".
  void apply(const std::string& assignment) {
    const auto eq = assignment.find('=');
    WMLOCO_REQUIRE(eq != std::string::npos && eq > 0, "a setting must read key=value, got '",
                   assignment, "'");
    set(trim(assignment.substr(0, eq)), trim(assignment.substr(eq + 1)));
  }
  /// A file of `key = value` lines; '#' starts a comment. Errors name the file and line. A file
  /// that `save_file` wrote is checked against its seal first.
  void load_file(const std::string& path) { load_text(core::read_file(path, "config file"), path); }
  /// The text of a config file; `path` names it in errors.
  void load_text(const std::string& text, const std::string& path) {
    core::verify_text(text, path,
                      "if you edited it on purpose, delete its last line (the '# crc32c:' seal)");
    std::istringstream in(text);
    std::string line;
    int number = 0;
    while (std::getline(in, line)) {
      ++number;
      const auto hash = line.find('#');
      if (hash != std::string::npos) line.resize(hash);
      if (trim(line).empty()) continue;
      try {
        apply(line);
      } catch (const Error& e) {
        WMLOCO_REQUIRE(false, path, ":", number, ": ", e.what());
      }
    }
  }
  /// Writes `comment` (a '#' line), `dump(omit)` and a CRC-32C seal line to `path` atomically.
  void save_file(const std::string& path, const std::string& comment,
                 const std::vector<std::string>& omit = {}) const {
    std::string text = "# " + comment + "\n" + dump(omit) + "# " +
                       std::string(core::seal_placeholder) +
                       " (the checksum of this file: edit it, and delete this line)\n";
    core::seal_text(text);
    core::write_file_atomic(path, text);
  }
  /// The resolved configuration: every key with its value, then the forwarded assignments;
  /// keys that start with one of `omit` are left out (a program's own keys, machine paths).
  std::string dump(const std::vector<std::string>& omit = {}) const {
    const auto kept = [&](const std::string& key) {
      for (const auto& o : omit)
        if (key.rfind(o, 0) == 0) return false;
      return true;
    };
    std::string out;
    for (const auto& [k, e] : entries_)
      if (kept(k)) out += k + " = " + e.get() + "\n";
    for (const auto& f : forwarded_) {
      const auto eq = f.find('=');
      if (kept(f.substr(0, eq))) out += f.substr(0, eq) + " = " + f.substr(eq + 1) + "\n";
    }
    return out;
  }
  /// One line per key with its help, for --help.
  std::string help() const {
    std::string out;
    for (const auto& [k, e] : entries_) out += "  " + k + " = " + e.get() + "    " + e.help + "\n";
    for (const auto& p : prefixes_) out += "  " + p.prefix + "<name> = ...    " + p.help + "\n";
    return out;
  }

 private:
  struct Entry {
    std::string help;
    std::function<void(const std::string&)> set;
    std::function<std::string()> get;
  };
  struct Prefix {
    std::string prefix;
    std::function<void(const std::string&)> handler;
    std::string help;
  };

  static std::string trim(const std::string& s) {
    const auto b = s.find_first_not_of(" \t\r");
    if (b == std::string::npos) return "";
    return s.substr(b, s.find_last_not_of(" \t\r") - b + 1);
  }
  static std::string join(const std::vector<std::string>& v, const char* sep) {
    std::string out;
    for (std::size_t i = 0; i < v.size(); ++i) out += (i ? sep : "") + v[i];
    return out;
  }
  template <class T>
  struct is_vector : std::false_type {};
  template <class T>
  struct is_vector<std::vector<T>> : std::true_type {};

  template <class T>
  static T parse(const std::string& key, const std::string& v) {
    if constexpr (is_vector<T>::value) {  // comma-separated list, e.g. layer sizes "256,128"
      T out;
      std::stringstream ss(v);
      std::string item;
      while (std::getline(ss, item, ','))
        out.push_back(parse<typename T::value_type>(key, trim(item)));
      WMLOCO_REQUIRE(!out.empty(), "setting '", key, "' needs a comma-separated list, got '", v,
                     "'");
      return out;
    } else if constexpr (std::is_same_v<T, std::string>) {
      return v;
    } else if constexpr (std::is_same_v<T, bool>) {
      if (v == "true" || v == "1" || v == "on") return true;
      if (v == "false" || v == "0" || v == "off") return false;
      WMLOCO_REQUIRE(false, "setting '", key, "' takes true or false, got '", v, "'");
      return false;
    } else {
      T out{};
      const char* end = v.data() + v.size();
      const auto r = std::from_chars(v.data(), end, out);  // exact and locale-free
      WMLOCO_REQUIRE(r.ec == std::errc() && r.ptr == end, "setting '", key, "': '", v,
                     "' is not a valid ", std::is_floating_point_v<T> ? "number" : "integer");
      if constexpr (std::is_floating_point_v<T>)
        WMLOCO_REQUIRE(std::isfinite(out), "setting '", key, "' must be finite, got '", v, "'");
      return out;
    }
  }
  template <class T>
  static std::string show(const T& v) {
    if constexpr (is_vector<T>::value) {
      std::string out;
      for (std::size_t i = 0; i < v.size(); ++i) {
        if (i > 0) out += ',';
        out += show(v[i]);
      }
      return out;
    } else if constexpr (std::is_same_v<T, std::string>) {
      return v;
    } else if constexpr (std::is_same_v<T, bool>) {
      return v ? "true" : "false";
    } else {
      std::ostringstream s;
      s.precision(10);
      s << v;
      return s.str();
    }
  }

  std::map<std::string, Entry> entries_;
  std::vector<Prefix> prefixes_;
  std::vector<std::string> forwarded_;
};

}  // namespace wmloco::train
