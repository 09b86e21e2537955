#include <catch2/catch.hpp>

#include <string>

#include <wmloco/core/check.hpp>

TEST_CASE("REQUIRE names the field and value in its error", "[core][check]") {
  const int envs = -3;
  try {
    WMLOCO_REQUIRE(envs > 0, "envs must be > 0, got ", envs);
    FAIL("no throw");
  } catch (const wmloco::Error& e) {
    CHECK(std::string(e.what()).find("envs must be > 0, got -3") != std::string::npos);
  }
}

TEST_CASE("CHECK_SIZE reports expected and actual sizes when checks are on", "[core][check]") {
  try {
    WMLOCO_CHECK_SIZE(3, 4, "obs rows");
    FAIL("no throw");
  } catch (const wmloco::CheckError& e) {
    CHECK(std::string(e.what()).find("obs rows: expected 4, got 3") != std::string::npos);
  }
  CHECK_NOTHROW([] { WMLOCO_CHECK(1 + 1 == 2, "arithmetic"); }());
}
