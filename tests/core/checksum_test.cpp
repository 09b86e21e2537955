#include <catch2/catch.hpp>

#include <filesystem>
#include <string>

#include <wmloco/core/checksum.hpp>
#include <wmloco/core/file.hpp>

using namespace wmloco;

TEST_CASE("CRC-32C matches the published check values", "[core][checksum]") {
  // the catalogue's check value, and RFC 3720 (iSCSI) appendix B.4's test patterns
  CHECK(core::crc32c(std::string_view("123456789")) == 0xE3069283u);
  CHECK(core::crc32c(std::string(32, '\0')) == 0x8A9136AAu);
  CHECK(core::crc32c(std::string(32, '\xff')) == 0x62A8AB43u);
  std::string ascending, descending;
  for (int i = 0; i < 32; ++i) {
    ascending += static_cast<char>(i);
    descending += static_cast<char>(31 - i);
  }
  CHECK(core::crc32c(ascending) == 0x46DD794Eu);
  CHECK(core::crc32c(descending) == 0x113FDB5Cu);
  CHECK(core::crc32c(std::string_view()) == 0u);
}

TEST_CASE("CRC-32C continues across pieces and sees every byte", "[core][checksum]") {
  std::string text;
  for (int i = 0; i < 1000; ++i) text += static_cast<char>((i * 37 + 11) & 0xFF);
  const auto whole = core::crc32c(text);
  for (std::size_t cut : {0u, 1u, 7u, 8u, 9u, 500u, 999u, 1000u})
    CHECK(core::crc32c(std::string_view(text).substr(cut),
                       core::crc32c(std::string_view(text).substr(0, cut))) == whole);
  for (std::size_t i = 0; i < text.size(); i += 97) {
    std::string flipped = text;
    flipped[i] = static_cast<char>(flipped[i] ^ 0x10);
    CHECK(core::crc32c(flipped) != whole);
  }
  CHECK(core::hex8(0xE3069283u) == "e3069283");
  CHECK(core::hex8(0x0000000Fu) == "0000000f");
}

TEST_CASE("a sealed text verifies, a changed one is refused, an unsealed one passes",
          "[core][checksum]") {
  std::string text = "a = 1\nb = 2\n# " + std::string(core::seal_placeholder) + "\n";
  core::seal_text(text);
  CHECK(text.find("00000000") == std::string::npos);
  CHECK(core::verify_text(text, "run.cfg"));
  std::string changed = text;
  changed[4] = '3';
  CHECK_THROWS_WITH(core::verify_text(changed, "run.cfg", "delete its seal line"),
                    Catch::Contains("'run.cfg' does not match its checksum") &&
                        Catch::Contains("delete its seal line"));
  CHECK_FALSE(core::verify_text("a = 1\n", "hand.cfg"));
  std::string unsealed = "no marker";
  CHECK_THROWS_WITH(core::seal_text(unsealed), Catch::Contains("no 'crc32c:00000000'"));
}

// A sealed file edited by hand (a renamed run directory, a changed setting) is refused when its
// run is resumed, evaluated or deployed; this finds it here rather than in a user's hands. The
// tests run in the source tree, which ships run configs and checkpoint states.
TEST_CASE("every sealed text shipped in the repository matches its seal", "[core][checksum]") {
  namespace fs = std::filesystem;
  int sealed = 0;
  for (auto it = fs::recursive_directory_iterator("."); it != fs::recursive_directory_iterator();
       ++it) {
    const std::string name = it->path().filename().string();
    if (it->is_directory() && (name.starts_with(".") || name.starts_with("build"))) {
      it.disable_recursion_pending();  // .git, build trees
      continue;
    }
    if (!it->is_regular_file() || !(name.ends_with(".cfg") || name == "state.json")) continue;
    const std::string path = it->path().string();
    INFO(path);
    CHECK_NOTHROW(sealed += core::verify_text(core::read_file(path), path) ? 1 : 0);
  }
  CHECK(sealed >= 2);  // the shipped policies' configs at least: not an empty walk
}
