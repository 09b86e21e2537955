#include <catch2/catch.hpp>

#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <string>

#include <wmloco/core/file.hpp>

using namespace wmloco;
namespace fs = std::filesystem;

namespace {

// a fresh directory holding `relative` with `text` in it
fs::path data_tree(const std::string& name, const std::string& relative, const std::string& text) {
  const fs::path root = fs::temp_directory_path() / ("wmloco_data_file_" + name);
  fs::remove_all(root);
  fs::create_directories((root / relative).parent_path());
  std::ofstream(root / relative) << text;
  return root;
}

// restores the working directory and $WMLOCO_DATA_DIR when a test case ends, pass or fail
struct Restore {
  fs::path cwd = fs::current_path();
  bool had_env = std::getenv("WMLOCO_DATA_DIR") != nullptr;
  std::string saved = had_env ? std::getenv("WMLOCO_DATA_DIR") : "";
  ~Restore() {
    fs::current_path(cwd);
    if (had_env)
      ::setenv("WMLOCO_DATA_DIR", saved.c_str(), 1);
    else
      ::unsetenv("WMLOCO_DATA_DIR");
  }
};

}  // namespace

TEST_CASE("data_file looks in the working directory, then $WMLOCO_DATA_DIR, then the build's",
          "[core][file]") {
  const Restore restore;
  // the compiled-in directory is this source tree, which holds the real G1
  const std::string g1 = "models/unitree_g1/g1_12dof.xml";
  const fs::path compiled_in = fs::path(WMLOCO_DATA_DIR) / g1;
  REQUIRE(fs::exists(compiled_in));
  const fs::path env_dir = data_tree("env", g1, "env copy");
  const fs::path work_dir = data_tree("cwd", g1, "cwd copy");
  const fs::path empty_dir = data_tree("empty", "unrelated.txt", "");

  ::unsetenv("WMLOCO_DATA_DIR");
  fs::current_path(empty_dir);
  CHECK(core::data_file(g1) == compiled_in.string());

  ::setenv("WMLOCO_DATA_DIR", env_dir.c_str(), 1);
  CHECK(core::data_file(g1) == (env_dir / g1).string());
  CHECK(core::read_file(core::data_file(g1)) == "env copy");

  fs::current_path(work_dir);
  CHECK(core::data_file(g1) == g1);  // as given: relative to the working directory
  CHECK(core::read_file(core::data_file(g1)) == "cwd copy");

  // a directory resolves like a file; an empty variable is skipped, not taken as "."
  fs::current_path(empty_dir);
  ::setenv("WMLOCO_DATA_DIR", "", 1);
  CHECK(core::data_file("models/unitree_g1") ==
        (fs::path(WMLOCO_DATA_DIR) / "models/unitree_g1").string());

  // an absolute path is taken as it is, even when nothing is there
  CHECK(core::data_file("/nonexistent/g1.xml") == "/nonexistent/g1.xml");

  // missing everywhere: the error lists every place it looked
  ::setenv("WMLOCO_DATA_DIR", env_dir.c_str(), 1);
  CHECK_THROWS_WITH(
      core::data_file("models/none.xml"),
      Catch::Contains("data file 'models/none.xml' not found") &&
          Catch::Contains((empty_dir / "models/none.xml").string()) &&
          Catch::Contains((env_dir / "models/none.xml").string() + "' ($WMLOCO_DATA_DIR)") &&
          Catch::Contains((fs::path(WMLOCO_DATA_DIR) / "models/none.xml").string()));

  fs::current_path(restore.cwd);
  for (const auto& d : {env_dir, work_dir, empty_dir}) fs::remove_all(d);
}
