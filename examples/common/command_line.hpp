#pragma once
// The command line of every example program: named settings set by --config FILE, --set
// key=value and the program's own flags, switches, a run directory's saved configuration, and
// main()'s error handling. Kept apart from setup.hpp so that the examples that need no agent
// (depth_view, terrain_gallery) do not compile the whole library.
#include <exception>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <sstream>
#include <string>
#include <utility>
#include <vector>

#include <wmloco/core/file.hpp>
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
  WMLOCO_REQUIRE(false, "--config ", arg,
                 ": no such file, and not a shipped configuration; "
                 "shipped:",
                 names.empty() ? " (none)" : names);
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

/// The items of a comma-separated list argument, empty items dropped.
inline std::vector<std::string> split_list(const std::string& list) {
  std::vector<std::string> out;
  std::stringstream in(list);
  for (std::string item; std::getline(in, item, ',');)
    if (!item.empty()) out.push_back(item);
  return out;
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

/// The policies shipped with the library: models/pretrained/<name>/, each a run directory
/// (config.cfg, checkpoint/) with its evaluation tables and provenance in README.md.
inline std::filesystem::path pretrained_root() {
  return core::data_file("models/pretrained");
}

/// The run directory of the shipped policy `name`; an unknown name lists the shipped ones.
/// `option` is what the user typed it after (--init-from takes a run directory too).
inline std::string pretrained_dir(const std::string& name,
                                  const std::string& option = "--pretrained") {
  namespace fs = std::filesystem;
  const fs::path dir = pretrained_root() / name;
  if (!name.empty() && name.find('/') == std::string::npos && fs::exists(dir / "config.cfg"))
    return dir.string();
  std::string names;
  if (fs::is_directory(pretrained_root()))
    for (const auto& d : fs::directory_iterator(pretrained_root()))
      if (fs::exists(d.path() / "config.cfg")) names += " " + d.path().filename().string();
  WMLOCO_REQUIRE(false, option, " ", name, ": not a shipped policy",
                 option == "--pretrained" ? "" : " nor a run directory",
                 "; shipped:", names.empty() ? " (none)" : names);
  return {};
}

/// The value of `key` in a settings file (`key = value` lines), or "" when it is absent.
inline std::string setting_in_file(const std::string& path, const std::string& key) {
  std::ifstream f(path);
  std::string line;
  while (std::getline(f, line)) {
    const auto eq = line.find('=');
    if (line.empty() || line[0] == '#' || eq == std::string::npos) continue;
    auto trim = [](std::string v) {
      v.erase(0, v.find_first_not_of(" \t"));
      v.erase(v.find_last_not_of(" \t\r") + 1);
      return v;
    };
    if (trim(line.substr(0, eq)) == key) return trim(line.substr(eq + 1));
  }
  return "";
}

/// Where a program's trained policy comes from: `--run-dir DIR` (a train run) or
/// `--pretrained NAME` (a shipped policy, read-only).
struct PolicySource {
  std::string dir;         ///< the run directory ("" without either flag or under --smoke)
  std::string pretrained;  ///< the shipped policy's name ("" for a run directory)
};

/// The configuration a run's checkpoint was last trained with: `dir`/config.resumed.cfg when the
/// run was resumed (its --set overrides included), else `dir`/config.cfg.
inline std::string run_config_file(const std::string& dir) {
  const std::string resumed = dir + "/config.resumed.cfg";
  return std::filesystem::exists(resumed) ? resumed : dir + "/config.cfg";
}

/// A train run's saved configuration, loaded before the command line is applied so that the
/// command line overrides it: with `--run-dir DIR` or `--pretrained NAME` (and no --smoke, which
/// makes its own run), loads the run's `run_config_file` into `s`; a DIR without one needs
/// `--config FILE` with the run's settings.
inline PolicySource load_run_config(int argc, char** argv, train::Settings& s) {
  if (on_command_line(argc, argv, "--smoke")) return {};
  PolicySource src;
  for (int i = 1; i + 1 < argc; ++i) {
    if (std::string(argv[i]) == "--run-dir")
      src.dir = argv[++i];
    else if (std::string(argv[i]) == "--pretrained")
      src.pretrained = argv[++i];
  }
  if (!src.pretrained.empty()) {
    WMLOCO_REQUIRE(src.dir.empty(), "--run-dir and --pretrained name two policies: pass one");
    src.dir = pretrained_dir(src.pretrained);
  }
  if (src.dir.empty()) return src;
  WMLOCO_REQUIRE(std::filesystem::is_directory(src.dir), "run directory '", src.dir,
                 "' does not exist");
  const std::string cfg = run_config_file(src.dir);
  if (std::filesystem::exists(cfg))
    s.load_file(cfg);
  else
    WMLOCO_REQUIRE(on_command_line(argc, argv, "--config"), "no '", cfg,
                   "' (written by train): is it a train run directory? Otherwise pass --config "
                   "FILE with the run's settings");
  return src;
}

/// A shipped policy runs only where it was trained to: a `terrain` other than its own is an
/// error that names the field; another `backend` is a sim-to-sim run, said so.
inline void check_pretrained(const PolicySource& src, const std::string& terrain,
                             const std::string& backend) {
  if (src.pretrained.empty()) return;
  const std::string cfg = run_config_file(src.dir);
  const std::string trained_terrain = setting_in_file(cfg, "terrain");
  WMLOCO_REQUIRE(terrain == trained_terrain, "--pretrained ", src.pretrained,
                 ": trained with terrain = ", trained_terrain, ", asked for terrain = ", terrain,
                 " (field 'terrain' of ", cfg, ")");
  const std::string trained_backend = setting_in_file(cfg, "backend");
  if (backend != trained_backend)
    std::cout << "note: --pretrained " << src.pretrained
              << " was trained with backend = " << trained_backend
              << ", runs on backend = " << backend << " (sim-to-sim, no retraining)\n";
}

/// A fresh (emptied) temporary directory for the --smoke run `name`; `empty` false names it only
/// (the ranks of a data-parallel run beside the one that empties it).
inline std::string fresh_smoke_dir(const std::string& name, bool empty = true) {
  const auto dir = std::filesystem::temp_directory_path() / ("wmloco_" + name + "_smoke");
  if (empty) std::filesystem::remove_all(dir);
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
