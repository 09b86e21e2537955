// Weight and checkpoint-tensor files (nn/serialize.hpp) into a fixed set of tensors.
#include "fuzz.hpp"

#include <cstdlib>
#include <vector>

#include <wmloco/nn/serialize.hpp>

WMLOCO_FUZZ_TARGET

void fuzz_one(const std::string& input) {
  std::vector<float> w(6, 0.0f), b(2, 0.0f);
  const std::vector<float> w0 = w, b0 = b;
  try {
    wmloco::nn::read_tensors<float>(input, "fuzz.bin", {{"l0.w", 2, 3, w.data()}, {"l0.b", 2, 1, b.data()}});
  } catch (const wmloco::Error&) {
    if (w != w0 || b != b0) std::abort();  // a refused file must leave the target untouched
    throw;
  }
}
