#pragma once
// Timing and reporting shared by the benchmarks. A figure is the median of repeated timed runs
// (each run long enough to dwarf the clock), so one slow run does not move it; a comparison of
// two whole programs runs them in turn and takes the median of the pair-by-pair ratios.
#include <algorithm>
#include <chrono>
#include <cstdio>
#include <optional>
#include <string>
#include <vector>

namespace wmloco::bench {

namespace detail {

// calls per timed run of fn so that a run lasts ≥ min_run_s (after one warm-up call)
template <class Fn>
long calls_per_run(Fn& fn, double min_run_s) {
  fn();
  long calls = 1;
  while (true) {
    const auto t0 = std::chrono::steady_clock::now();
    for (long i = 0; i < calls; ++i) fn();
    const double dt = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    if (dt >= min_run_s || calls > (1L << 30)) return calls;
    calls *= 2;
  }
}

// seconds per call over one run of `calls` calls
template <class Fn>
double timed_run(Fn& fn, long calls) {
  const auto t0 = std::chrono::steady_clock::now();
  for (long i = 0; i < calls; ++i) fn();
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count() /
         double(calls);
}

inline double median(std::vector<double> v) {
  std::nth_element(v.begin(), v.begin() + std::ptrdiff_t(v.size() / 2), v.end());
  return v[v.size() / 2];
}

}  // namespace detail

/// Seconds per call of fn: the median over `samples` runs of ≥ `min_run_s` each, after a warm-up.
template <class Fn>
double seconds_per_call(Fn&& fn, int samples = 7, double min_run_s = 0.05) {
  const long calls = detail::calls_per_run(fn, min_run_s);
  std::vector<double> runs;
  for (int s = 0; s < samples; ++s) runs.push_back(detail::timed_run(fn, calls));
  return detail::median(runs);
}

/// Two functions timed in turn.
struct Paired {
  double a = 0, b = 0;  ///< seconds per call of each: medians of their runs
  double ratio = 0;     ///< median of the run-by-run ratios b / a
};

/// Seconds per call of fa and fb timed in turn (A B A B …, `samples` runs of ≥ `min_run_s`
/// each, after a warm-up): a drift of the machine's speed moves a pair of runs alike, so the
/// median of the pair-by-pair ratios holds where a ratio of separate medians would not.
template <class FnA, class FnB>
Paired paired_seconds_per_call(FnA&& fa, FnB&& fb, int samples = 9, double min_run_s = 0.1) {
  const long calls_a = detail::calls_per_run(fa, min_run_s);
  const long calls_b = detail::calls_per_run(fb, min_run_s);
  std::vector<double> a, b, ratio;
  for (int s = 0; s < samples; ++s) {
    a.push_back(detail::timed_run(fa, calls_a));
    b.push_back(detail::timed_run(fb, calls_b));
    ratio.push_back(b.back() / a.back());
  }
  return {detail::median(a), detail::median(b), detail::median(ratio)};
}

/// One comparison as a JSON line. For times, ratio = anchor / ours (> 1: we are faster); for
/// rates (unit ending in "/s"), ratio = ours / anchor, with the same meaning. `paired_ratio`,
/// when given (from `paired_seconds_per_call`), is printed instead of the ratio of the figures.
inline void report(const std::string& benchmark, const std::string& case_name, double ours,
                   double anchor, const std::string& anchor_name, const std::string& unit,
                   std::optional<double> paired_ratio = {}) {
  const bool rate = unit.size() > 2 && unit.compare(unit.size() - 2, 2, "/s") == 0;
  const double ratio = paired_ratio ? *paired_ratio : rate ? ours / anchor : anchor / ours;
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
