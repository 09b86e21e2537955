// MJCF (sim/mjcf.hpp over sim/detail/xml.hpp): the subset of the G1 files.
#include "fuzz.hpp"

#include <wmloco/sim/mjcf.hpp>

WMLOCO_FUZZ_TARGET

void fuzz_one(const std::string& input) { (void)wmloco::sim::load_mjcf_string(input); }
