// Terrain JSON (terrain/export.hpp): a world read back from its exchange format.
#include "fuzz.hpp"

#include <wmloco/terrain/export.hpp>

WMLOCO_FUZZ_TARGET

void fuzz_one(const std::string& input) {
  (void)wmloco::terrain::world_from_json<double>(wmloco::core::Json::parse(input));
}
