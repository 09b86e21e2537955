#include <catch2/catch.hpp>

#include <filesystem>
#include <fstream>
#include <string>
#include <vector>

#include <wmloco/core/file.hpp>
#include <wmloco/core/rng.hpp>
#include <wmloco/core/state_file.hpp>

#include "support/bytes.hpp"

using namespace wmloco;

namespace {

// an object with one field of each kind an archive takes
struct Thing {
  int count = 0;
  std::vector<std::uint8_t> flags;
  std::vector<double> values;
  MatX<float> matrix;
  core::Rng rng;
  template <class Archive>
  void state_fields(Archive& a) {
    a.field("count", count);
    a.field("flags", flags);
    a.field("values", values, /*resize=*/true);
    core::PrefixedArchive<Archive> nested{a, "nested/"};
    nested.field("matrix", matrix);
    nested.field("rng", rng);
  }
};

Thing sized(Index rows, Index cols) {
  Thing t;
  t.flags.assign(3, 0);
  t.matrix = MatX<float>::Zero(rows, cols);
  return t;
}

std::string temp_path(const char* name) {
  return (std::filesystem::temp_directory_path() / name).string();
}

}  // namespace

TEST_CASE("state files restore every field bit-exactly, resizable ones with their size",
          "[core][state]") {
  Thing a = sized(2, 3);
  a.count = 42;
  a.flags = {1, 0, 1};
  a.values = {0.1, -2.5e-300, 7};
  a.matrix << 1, 2, 3, 4, 5, 6;
  a.rng = core::Rng(9, 4);
  a.rng.uniform<double>();  // a state mid-block
  const std::string path = temp_path("wmloco_state_roundtrip.bin");
  core::StateWriter w;
  a.state_fields(w);
  w.save(path);
  CHECK_FALSE(std::filesystem::exists(path + ".tmp"));

  Thing b = sized(2, 3);
  core::StateReader r(path);
  b.state_fields(r);
  r.finish();
  CHECK(b.count == 42);
  CHECK(b.flags == a.flags);
  CHECK(b.values == a.values);
  CHECK(b.matrix == a.matrix);
  CHECK(b.rng.uniform<double>() == a.rng.uniform<double>());
}

TEST_CASE("state files of another shape, order or format are refused, naming the field",
          "[core][state]") {
  const std::string path = temp_path("wmloco_state_bad.bin");
  Thing a = sized(2, 3);
  core::StateWriter w;
  a.state_fields(w);
  w.save(path);

  Thing wrong_shape = sized(3, 2);
  core::StateReader r1(path);
  CHECK_THROWS_WITH(wrong_shape.state_fields(r1),
                    Catch::Contains("nested/matrix") && Catch::Contains("2 x 3") &&
                        Catch::Contains("3 x 2"));

  // a reader that expects fewer fields finds the rest unread
  core::StateReader r2(path);
  int count = 0;
  r2.field("count", count);
  CHECK_THROWS_WITH(r2.finish(), Catch::Contains("unread fields"));

  // a reader that expects other names
  core::StateReader r3(path);
  CHECK_THROWS_WITH(r3.field("steps", count), Catch::Contains("found field 'count'") &&
                                                  Catch::Contains("'steps' was expected"));

  // truncated and foreign files
  const std::string bytes = core::read_file(path);
  core::write_file_atomic(path, bytes.substr(0, bytes.size() - 5));
  CHECK_THROWS_WITH(core::StateReader(path), Catch::Contains("does not match its checksum"));
  core::write_file_atomic(path, "not a state file");
  CHECK_THROWS_WITH(core::StateReader(path), Catch::Contains("bad magic"));
  CHECK_THROWS_WITH(core::StateReader(temp_path("wmloco_state_missing.bin")),
                    Catch::Contains("cannot open state file"));
}

TEST_CASE("every single flipped bit of a state file is refused, naming the field it hit",
          "[core][state_file]") {
  const std::string path = temp_path("wmloco_state_flip.bin");
  Thing a = sized(2, 3);
  a.count = 5;
  a.flags = {1, 0, 1};
  a.values = {0.5, -1.0};
  a.matrix.setConstant(2.5f);
  core::StateWriter w;
  a.state_fields(w);
  w.save(path);
  const std::string good = core::read_file(path);
  // nested/matrix's 6 floats sit before its checksum, nested/rng's record and the file's checksum
  const std::size_t matrix_end = good.find("nested/rng") - 4 - 4;
  const std::size_t matrix_start = matrix_end - 6 * sizeof(float);
  std::size_t refused = 0, named = 0;
  for (std::size_t byte = 0; byte < good.size(); ++byte)
    for (int bit = 0; bit < 8; ++bit) {
      std::string b = good;
      b[byte] = static_cast<char>(b[byte] ^ (1 << bit));
      core::write_file_atomic(path, b);
      try {
        core::StateReader r(path);
        Thing c = sized(2, 3);
        c.state_fields(r);
        r.finish();
      } catch (const Error& e) {
        ++refused;
        if (byte >= matrix_start && byte < matrix_end)
          named += std::string(e.what()).find("first damage in field 'nested/matrix'") !=
                   std::string::npos;
      }
    }
  CHECK(refused == good.size() * 8);
  CHECK(named == 6 * sizeof(float) * 8);
  std::filesystem::remove(path);
}

TEST_CASE("a version-1 state file (before checksums) still loads", "[core][state_file]") {
  std::string v1 = test::v1_state_file("steps", 8, 1);
  test::put(v1, std::int64_t{42});
  const std::string path = temp_path("wmloco_state_v1.bin");
  core::write_file_atomic(path, v1);
  core::StateReader r(path);
  std::int64_t steps = 0;
  r.field("steps", steps);
  r.finish();
  CHECK(steps == 42);
  std::filesystem::remove(path);
}
