#pragma once
// What the benchmarks share: wall time and this process's CPU time.
#include <sys/resource.h>

#include <algorithm>
#include <chrono>
#include <vector>

namespace manyeyes::bench_util {

using WallClock = std::chrono::steady_clock;

inline double ms_since(WallClock::time_point t0) {
  return std::chrono::duration<double, std::milli>(WallClock::now() - t0).count();
}

// The median of a series of timings (0 for none).
inline double median(std::vector<double> v) {
  if (v.empty()) return 0.0;
  std::sort(v.begin(), v.end());
  return v[v.size() / 2];
}

// User + system CPU seconds of this process so far.
inline double cpu_seconds() {
  rusage u{};
  getrusage(RUSAGE_SELF, &u);
  return u.ru_utime.tv_sec + u.ru_utime.tv_usec / 1e6 + u.ru_stime.tv_sec + u.ru_stime.tv_usec / 1e6;
}

}  // namespace manyeyes::bench_util
