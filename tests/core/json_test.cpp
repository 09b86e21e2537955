#include <catch2/catch.hpp>
#include <cmath>
#include <string>

#include <wmloco/core/json.hpp>
#include <wmloco/core/rng.hpp>

using wmloco::core::Json;

namespace {

std::string error_of(const std::string& text) {
  try {
    Json::parse(text);
  } catch (const wmloco::Error& e) {
    return e.what();
  }
  return "";
}

}  // namespace

TEST_CASE("json parses every kind of value", "[json]") {
  const Json v = Json::parse(R"( {"a": [1, -2.5e3, 0.125], "b": {"t": true, "f": false},
                                  "n": null, "s": "x\"y\\z\u00e9\n"} )");
  REQUIRE(v.is_object());
  CHECK(v.at("a").size() == 3);
  CHECK(v.at("a").at(0).as_int() == 1);
  CHECK(v.at("a").at(1).as_number() == -2500.0);
  CHECK(v.at("a").at(2).as_number() == 0.125);
  CHECK(v.at("b").at("t").as_bool());
  CHECK_FALSE(v.at("b").at("f").as_bool());
  CHECK(v.at("n").is_null());
  CHECK(v.at("s").as_string() == "x\"y\\z\xc3\xa9\n");
  CHECK(v.find("missing") == nullptr);
  // members keep their order
  CHECK(v.as_object()[0].first == "a");
  CHECK(v.as_object()[3].first == "s");
}

TEST_CASE("json surrogate pairs decode to one code point", "[json]") {
  CHECK(Json::parse(R"("\ud83d\ude00")").as_string() == "\xf0\x9f\x98\x80");
  CHECK(error_of(R"("\ud83d")").find("surrogate") != std::string::npos);
}

TEST_CASE("json round trip preserves values and doubles bit for bit", "[json]") {
  wmloco::core::Rng rng(7);
  Json doc = Json::object();
  Json& xs = doc.set("xs", Json::array());
  for (int i = 0; i < 200; ++i) xs.push_back(rng.normal<double>() * std::pow(10.0, i % 40 - 20));
  doc.set("name", "tile \"A\"\t1");
  doc.set("nested", Json(Json::Array{Json(Json::Array{1, 2}), Json::object(), nullptr, true}));
  for (const int indent : {0, 2}) {
    const Json back = Json::parse(doc.dump(indent));
    CHECK(back == doc);
  }
  CHECK(doc.dump() == Json::parse(doc.dump(2)).dump());
}

TEST_CASE("json set replaces an existing member", "[json]") {
  Json o;
  o.set("k", 1);
  o.set("k", 2);
  CHECK(o.size() == 1);
  CHECK(o.at("k").as_int() == 2);
}

TEST_CASE("json parse errors name line and column", "[json]") {
  const std::string e = error_of("{\n  \"a\": 1,\n  \"b\": ]\n}");
  CHECK(e.find("line 3, column 8") != std::string::npos);
  CHECK(error_of("[1, 2").find("line 1, column 6") != std::string::npos);
  CHECK(error_of("{\"a\": 1, \"a\": 2}").find("duplicate key \"a\"") != std::string::npos);
  CHECK(error_of("[1,]").find("line 1, column 4") != std::string::npos);
  for (const char* bad : {"", "nul", "01", "1.", "+1", "-", "1e", ".5", "\"abc", "[1] 2",
                          "{1: 2}", "\"a\x01\"", "\"\\q\"", "inf", "NaN", "1e999"}) {
    INFO(bad);
    CHECK(error_of(bad).find("JSON parse error at line 1") != std::string::npos);
  }
}

TEST_CASE("json accessors name the field and the kind found", "[json]") {
  const Json v = Json::parse(R"({"x": "s", "i": 1.5})");
  CHECK_THROWS_WITH(v.at("x").as_number("tiles[0].x"),
                    Catch::Contains("tiles[0].x must be a number, got a string"));
  CHECK_THROWS_WITH(v.at("i").as_int("level"), Catch::Contains("level must be an integer"));
  CHECK_THROWS_WITH(v.at("q"), Catch::Contains("missing field \"q\""));
  CHECK_THROWS_AS(Json(std::nan("")).dump(), wmloco::Error);
}
