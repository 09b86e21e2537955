// State files (core/state_file.hpp): fixed and resizable fields, then finish().
#include "fuzz.hpp"

#include <vector>

#include <wmloco/core/rng.hpp>
#include <wmloco/core/state_file.hpp>

WMLOCO_FUZZ_TARGET

void fuzz_one(const std::string& input) {
  wmloco::core::StateReader r(input, "fuzz_state.bin");
  int count = 0;
  std::vector<double> values;
  wmloco::MatX<float> matrix = wmloco::MatX<float>::Zero(2, 3);
  wmloco::core::Rng rng;
  r.field("count", count);
  r.field("values", values, /*resize=*/true);
  r.field("matrix", matrix);
  r.field("rng", rng);
  r.finish();
}
