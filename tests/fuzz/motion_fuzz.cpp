// Motion clips (amp/motion.hpp, the wmloco-motion v1 CSV) and what AMP derives from them.
#include "fuzz.hpp"

#include <sstream>

#include <wmloco/amp/motion.hpp>

WMLOCO_FUZZ_TARGET

void fuzz_one(const std::string& input) {
  std::istringstream in(input);
  const auto clip = wmloco::amp::parse_motion_csv(in, "fuzz.csv");
  if (clip.frames() >= 2) (void)wmloco::amp::amp_states(clip);
}
