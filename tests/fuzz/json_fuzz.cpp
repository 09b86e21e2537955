// core::Json: parse, and a parsed value dumps to text that parses to the same value.
#include "fuzz.hpp"

#include <cstdlib>

#include <wmloco/core/json.hpp>

WMLOCO_FUZZ_TARGET

void fuzz_one(const std::string& input) {
  const auto j = wmloco::core::Json::parse(input);
  const std::string once = j.dump(0);
  if (wmloco::core::Json::parse(once).dump(0) != once) std::abort();
}
