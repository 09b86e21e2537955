#include <catch2/catch.hpp>

#include <cstdio>
#include <filesystem>
#include <fstream>

#include <wmloco/nn/linear.hpp>
#include <wmloco/nn/serialize.hpp>

#include "support/bytes.hpp"

using namespace wmloco;
namespace fs = std::filesystem;

namespace {
struct TempFile {
  std::string path;
  explicit TempFile(const std::string& name)
      : path((fs::temp_directory_path() / ("wmloco_nn_" + name)).string()) {}
  ~TempFile() {
    std::error_code ec;
    fs::remove(path, ec);
  }
};

nn::ParamArena<float> model(Index hidden, core::Rng& rng) {
  nn::ParamArena<float> a;
  nn::make_linear(a, "l0", {.in = 3, .out = hidden}, rng);
  nn::make_linear(a, "l1", {.in = hidden, .out = 2}, rng);
  return a;
}

std::string read(const std::string& path) {
  std::ifstream f(path, std::ios::binary);
  return {std::istreambuf_iterator<char>(f), std::istreambuf_iterator<char>()};
}
void write(const std::string& path, const std::string& bytes) {
  std::ofstream(path, std::ios::binary).write(bytes.data(), std::streamsize(bytes.size()));
}
}  // namespace

TEST_CASE("weights round-trip exactly, and Adam state with its step", "[nn][serialize]") {
  core::Rng rng(1);
  TempFile file("roundtrip.bin");
  auto a = model(4, rng);
  nn::save(file.path, a);
  CHECK_FALSE(fs::exists(file.path + ".tmp"));
  auto b = model(4, rng);
  REQUIRE(b.values() != a.values());
  nn::load(file.path, b);
  CHECK(b.values() == a.values());
  // the header is as documented: magic, version 2, 4-byte scalars, 4 tensors
  const std::string bytes = read(file.path);
  CHECK(bytes.substr(0, 8) == "WMLOCONN");
  CHECK(bytes[8] == 2);
  CHECK(bytes[12] == 4);
  CHECK(bytes[24] == 4);

  auto state = nn::make_adam_state(a);
  state.m.setLinSpaced(-1.f, 1.f);
  state.v.setConstant(0.25f);
  state.step = 1234567;
  TempFile opt("adam.bin");
  nn::save(opt.path, state);
  auto restored = nn::make_adam_state(a);
  nn::load(opt.path, restored);
  CHECK(restored.step == 1234567);
  CHECK(restored.m == state.m);
  CHECK(restored.v == state.v);
}

TEST_CASE("loading rejects foreign, mismatched and truncated files", "[nn][serialize]") {
  core::Rng rng(2);
  TempFile file("reject.bin"), bad("reject_bad.bin");
  auto a = model(4, rng);
  nn::save(file.path, a);
  const std::string good = read(file.path);

  SECTION("wrong magic") {
    std::string b = good;
    b[0] = 'X';
    write(bad.path, b);
    CHECK_THROWS_WITH(nn::load(bad.path, a), Catch::Contains("bad magic"));
  }
  SECTION("wrong version") {
    std::string b = good;
    b[8] = 3;
    write(bad.path, b);
    CHECK_THROWS_WITH(nn::load(bad.path, a), Catch::Contains("format version 3, expected 2"));
  }
  SECTION("wrong scalar type") {
    nn::ParamArena<double> d;
    d.add("l0.w", 4, 3);
    CHECK_THROWS_WITH(nn::load(file.path, d), Catch::Contains("scalar size 4 bytes, expected 8"));
  }
  SECTION("wrong shape names the tensor and both shapes") {
    auto other = model(5, rng);
    CHECK_THROWS_WITH(nn::load(file.path, other),
                      Catch::Contains("tensor 'l0.w' has shape 4x3, expected 5x3"));
  }
  SECTION("wrong name") {
    nn::ParamArena<float> other;
    nn::make_linear(other, "enc", {.in = 3, .out = 4}, rng);
    nn::make_linear(other, "l1", {.in = 4, .out = 2}, rng);
    CHECK_THROWS_WITH(nn::load(file.path, other),
                      Catch::Contains("found tensor 'l0.w' where 'enc.w' was expected"));
  }
  SECTION("wrong tensor count") {
    nn::ParamArena<float> other;
    nn::make_linear(other, "l0", {.in = 3, .out = 4}, rng);
    CHECK_THROWS_WITH(nn::load(file.path, other), Catch::Contains("4 tensors, expected 2"));
  }
  SECTION("truncated data") {
    write(bad.path, good.substr(0, good.size() - 3));
    const auto before = a.values();
    CHECK_THROWS_WITH(nn::load(bad.path, a), Catch::Contains("is truncated"));
    CHECK(a.values() == before);  // nothing is written before the whole file checks out
  }
  SECTION("truncated header") {
    write(bad.path, good.substr(0, 30));
    CHECK_THROWS_WITH(nn::load(bad.path, a), Catch::Contains("is truncated"));
  }
  SECTION("trailing bytes") {
    write(bad.path, good + "xx");
    CHECK_THROWS_WITH(nn::load(bad.path, a), Catch::Contains("2 trailing bytes"));
  }
  SECTION("missing file") {
    CHECK_THROWS_WITH(nn::load(bad.path + ".none", a), Catch::Contains("cannot open"));
  }
}

TEST_CASE("every single flipped bit of a weights file is refused, naming the tensor it hit",
          "[nn][serialize]") {
  core::Rng rng(3);
  TempFile file("flip.bin"), bad("flip_bad.bin");
  auto a = model(4, rng);
  nn::save(file.path, a);
  const std::string good = read(file.path);
  // the data follows the header: 4 tensors (l0.w 4x3, l0.b 4x1, l1.w 2x4, l1.b 2x1) at the end
  const std::size_t data_bytes = (12 + 4 + 8 + 2) * sizeof(float);
  const std::size_t data_start = good.size() - data_bytes;
  const auto before = a.values();
  std::size_t refused = 0, named = 0;
  for (std::size_t byte = 0; byte < good.size(); ++byte)
    for (int bit = 0; bit < 8; ++bit) {
      std::string b = good;
      b[byte] = static_cast<char>(b[byte] ^ (1 << bit));
      write(bad.path, b);
      try {
        nn::load(bad.path, a);
      } catch (const Error& e) {
        ++refused;
        const std::string what = e.what();
        if (byte >= data_start && byte < data_start + 12 * sizeof(float))
          named += what.find("tensor 'l0.w' does not match its checksum") != std::string::npos;
      }
      REQUIRE(a.values() == before);  // a refused file leaves the target untouched
    }
  CHECK(refused == good.size() * 8);
  CHECK(named == 12 * sizeof(float) * 8);
}

TEST_CASE("a version-1 weights file (before checksums) still loads", "[nn][serialize]") {
  // written here by hand, as the format's documentation describes version 1
  using test::put;
  std::string v1("WMLOCONN", 8);
  put(v1, std::uint32_t{1});
  put(v1, std::uint32_t{4});
  put(v1, std::uint64_t{7});
  put(v1, std::uint64_t{1});
  put(v1, std::uint32_t{1});
  v1 += "w";
  put(v1, std::int64_t{2});
  put(v1, std::int64_t{1});
  put(v1, 1.5f);
  put(v1, -2.0f);
  TempFile file("v1.bin");
  write(file.path, v1);
  Eigen::VectorXf w(2);
  CHECK(nn::load_tensors<float>(file.path, {{"w", 2, 1, w.data()}}) == 7);
  CHECK(w(0) == 1.5f);
  CHECK(w(1) == -2.0f);
}
