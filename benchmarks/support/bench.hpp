#pragma once
// Timing and reporting shared by the benchmarks. A figure is the median of repeated timed runs
// (each run long enough to dwarf the clock), so one slow run does not move it.
#include <algorithm>
#include <chrono>
#include <cstdio>
#include <string>
#include <vector>

namespace wmloco::bench {

/// Seconds per call of fn: the median over `samples` runs of ≥ `min_run_s` each, after a warm-up.
template <class Fn>
double seconds_per_call(Fn&& fn, int samples = 7, double min_run_s = 0.05) {
  using clock = std::chrono::steady_clock;
  fn();
  // calibrate the number of calls per run
  long calls = 1;
  while (true) {
    const auto t0 = clock::now();
    for (long i = 0; i < calls; ++i) fn();
    const double dt = std::chrono::duration<double>(clock::now() - t0).count();
    if (dt >= min_run_s || calls > (1L << 30)) break;
    calls *= 2;
  }
  std::vector<double> runs;
  for (int s = 0; s < samples; ++s) {
    const auto t0 = clock::now();
    for (long i = 0; i < calls; ++i) fn();
    runs.push_back(std::chrono::duration<double>(clock::now() - t0).count() / double(calls));
  }
  std::nth_element(runs.begin(), runs.begin() + samples / 2, runs.end());
  return runs[static_cast<std::size_t>(samples / 2)];
}

/// One comparison as a JSON line. For times, ratio = anchor / ours (> 1: we are faster); for
/// rates (unit ending in "/s"), ratio = ours / anchor, with the same meaning.
inline void report(const std::string& benchmark, const std::string& case_name, double ours,
                   double anchor, const std::string& anchor_name, const std::string& unit) {
  const bool rate = unit.size() > 2 && unit.compare(unit.size() - 2, 2, "/s") == 0;
  const double ratio = rate ? ours / anchor : anchor / ours;
  std::printf("%-28s %-36s ours %12.4g  %-18s %12.4g %-8s ratio %.3f\n", benchmark.c_str(),
              case_name.c_str(), ours, anchor_name.c_str(), anchor, unit.c_str(), ratio);
  std::printf("{\"benchmark\": \"%s\", \"case\": \"%s\", \"ours\": %.6g, \"anchor\": %.6g, "
              "\"anchor_name\": \"%s\", \"unit\": \"%s\", \"ratio\": %.4f}\n",
              benchmark.c_str(), case_name.c_str(), ours, anchor, anchor_name.c_str(),
              unit.c_str(), ratio);
  std::fflush(stdout);
}

/// Keeps the optimiser from deleting a computation whose result is otherwise unused.
template <class T>
inline void keep(const T& value) {
  asm volatile("" : : "g"(&value) : "memory");
}

}  // namespace wmloco::bench
