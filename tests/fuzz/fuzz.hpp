// A fuzz target's contract: any input either parses or throws `wmloco::Error` with a message;
// everything else — a crash, a sanitizer report, another exception type, a hang — is a finding.
// Each target defines `void fuzz_one(const std::string& input)`; `WMLOCO_FUZZ_TARGET` turns it
// into libFuzzer's entry point, which replay_main.cpp also drives over a corpus (CTest).
#pragma once
#include <cstddef>
#include <cstdint>
#include <string>

#include <wmloco/core/check.hpp>

void fuzz_one(const std::string& input);

#define WMLOCO_FUZZ_TARGET                                                        \
  extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t n) { \
    try {                                                                         \
      fuzz_one(std::string(reinterpret_cast<const char*>(data), n));              \
    } catch (const wmloco::Error&) {                                              \
    }                                                                             \
    return 0;                                                                     \
  }
