#pragma once
// The command line of every example program: named settings set by --config FILE, --set
// key=value and the program's own flags, switches, a run directory's saved configuration, and
// main()'s error handling. Kept apart from setup.hpp so that the examples that need no agent
// (depth_view, terrain_gallery) do not compile the whole library.
#include <exception>
#include <filesystem>
#include <iostream>
#include <string>
#include <utility>
#include <vector>

#include <wmloco/train/settings.hpp>

namespace wmloco::examples {

/// The file of a --config argument: a path as given, or the name of a configuration shipped in
/// examples/configs/ (`--config flat` is examples/configs/flat.cfg).
inline std::string config_file(const std::string& arg) {
  namespace fs = std::filesystem;
  if (fs::exists(arg)) return arg;
  const fs::path shipped = fs::path(WMLOCO_SOURCE_DIR) / "examples" / "configs";
  const fs::path named = shipped / (arg + ".cfg");
  if (arg.find('/') == std::string::npos && fs::exists(named)) return named.string();
  std::string names;
  if (fs::is_directory(shipped))
    for (const auto& f : fs::directory_iterator(shipped))
      if (f.path().extension() == ".cfg") names += " " + f.path().stem().string();
  WMLOCO_REQUIRE(false, "--config ", arg, ": no such file, and not a shipped configuration; "
                 "shipped:", names.empty() ? " (none)" : names);
  return {};
}

/// The command line shared by the examples: --config FILE, --set key=value, --help, and the
/// program's own flags (name → setting key) and switches, applied in order. An unknown option
/// is an error that lists the valid ones. Returns false for --help.
inline bool parse_command_line(int argc, char** argv, train::Settings& s,
                               const std::vector<std::pair<std::string, std::string>>& flags,
                               std::vector<std::string>& switches,
                               const std::vector<std::string>& known_switches, const char* usage) {
  for (int i = 1; i < argc; ++i) {
    const std::string arg = argv[i];
    auto value = [&]() -> std::string {
      WMLOCO_REQUIRE(i + 1 < argc, "option ", arg, " needs a value");
      return argv[++i];
    };
    if (arg == "--help" || arg == "-h") {
      std::cout << usage << "\nsettings (--set key=value or key = value lines in --config):\n"
                << s.help();
      return false;
    }
    if (arg == "--config") {
      s.load_file(config_file(value()));
      continue;
    }
    if (arg == "--set") {
      s.apply(value());
      continue;
    }
    bool matched = false;
    for (const auto& [flag, key] : flags)
      if (arg == flag) {
        s.set(key, value());
        matched = true;
      }
    for (const auto& sw : known_switches)
      if (arg == sw) {
        switches.push_back(sw);
        matched = true;
      }
    if (!matched) {
      std::string valid = "--help --config FILE --set KEY=VALUE";
      for (const auto& [flag, key] : flags) valid += " " + flag + " <" + key + ">";
      for (const auto& sw : known_switches) valid += " " + sw;
      WMLOCO_REQUIRE(false, "unknown option '", arg, "'; valid options: ", valid);
    }
  }
  return true;
}

/// Registers the string `field` as a setting whose value is one of `choices`.
inline void add_choice(train::Settings& s, const std::string& key, std::vector<std::string> choices,
                       std::string& field, std::string help) {
  s.add_choice(
      key, std::move(choices), [&field](const std::string& v) { field = v; },
      [&field] { return field; }, std::move(help));
}

/// Whether the switch `s` was on the command line (of the `switches` parse_command_line found).
inline bool has(const std::vector<std::string>& switches, const std::string& s) {
  for (const auto& x : switches)
    if (x == s) return true;
  return false;
}

/// Whether `arg` is on the command line: a pre-scan, for what decides how the settings are
/// loaded before the command line is applied.
inline bool on_command_line(int argc, char** argv, const std::string& arg) {
  for (int i = 1; i < argc; ++i)
    if (argv[i] == arg) return true;
  return false;
}

/// A train run's saved configuration, loaded before the command line is applied so that the
/// command line overrides it: with `--run-dir DIR` (and no --smoke, which makes its own run),
/// loads DIR/config.cfg into `s`; a DIR without one needs `--config FILE` with the run's
/// settings. Returns DIR, or "" without --run-dir or under --smoke.
inline std::string load_run_config(int argc, char** argv, train::Settings& s) {
  if (on_command_line(argc, argv, "--smoke")) return "";
  std::string dir;
  for (int i = 1; i + 1 < argc; ++i)
    if (std::string(argv[i]) == "--run-dir") dir = argv[++i];
  if (dir.empty()) return dir;
  WMLOCO_REQUIRE(std::filesystem::is_directory(dir), "run directory '", dir, "' does not exist");
  const std::string cfg = dir + "/config.cfg";
  if (std::filesystem::exists(cfg))
    s.load_file(cfg);
  else
    WMLOCO_REQUIRE(on_command_line(argc, argv, "--config"), "no '", cfg,
                   "' (written by train): is it a train run directory? Otherwise pass --config "
                   "FILE with the run's settings");
  return dir;
}

/// A fresh (emptied) temporary directory for the --smoke run `name`.
inline std::string fresh_smoke_dir(const std::string& name) {
  const auto dir = std::filesystem::temp_directory_path() / ("wmloco_" + name + "_smoke");
  std::filesystem::remove_all(dir);
  return dir.string();
}

/// main() of an example: `run(argc, argv)`, with an error reported on one line prefixed by the
/// program's name and exit status 2.
template <class Run>
int guarded_main(const char* name, int argc, char** argv, Run run) {
  try {
    return run(argc, argv);
  } catch (const std::exception& e) {
    std::cerr << name << ": " << e.what() << "\n";
    return 2;
  }
}

}  // namespace wmloco::examples
