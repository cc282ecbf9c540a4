#pragma once
// How punctually a periodic task runs: per tick its release lateness (wake-up minus release)
// and its period jitter (the time since the previous tick's start against the periods
// between their releases). Kept as 10 us histograms, so an hour at 250 Hz costs what a second
// does and the p99 is exact to one bin; for values past the histogram only the maximum is
// kept, and a quantile that lands there is reported as that maximum (never less).
#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>
#include <cstdlib>

#include "manyeyes/time.hpp"

namespace manyeyes {

class DurationHistogram {
 public:
  static constexpr TimeNs kBin = 10 * 1000;   // 10 us
  static constexpr std::size_t kBins = 5000;  // to 50 ms

  void add(TimeNs d) {
    if (d < 0) d = 0;
    ++count_;
    max_ = std::max(max_, d);
    const auto bin = static_cast<std::size_t>((d + kBin - 1) / kBin);  // bin b holds ((b-1) kBin, b kBin]
    if (bin < kBins) ++bins_[bin];
  }
  long count() const { return count_; }
  TimeNs max() const { return max_; }
  // The smallest bin edge at or below which at least q of the values lie (q in [0, 1]): at
  // least the true quantile, and at most one bin above it.
  TimeNs quantile(double q) const {
    if (count_ == 0) return 0;
    const auto need = std::max(1L, static_cast<long>(std::ceil(q * static_cast<double>(count_) - 1e-9)));
    long seen = 0;
    for (std::size_t b = 0; b < kBins; ++b) {
      seen += bins_[b];
      if (seen >= need) return std::min(max_, static_cast<TimeNs>(b) * kBin);
    }
    return max_;
  }

 private:
  std::array<std::uint32_t, kBins> bins_{};
  long count_ = 0;
  TimeNs max_ = 0;
};

class TickTiming {
 public:
  explicit TickTiming(TimeNs period) : period_(period) {}
  // One tick released at `release` (on the task's grid) that started at `begin`.
  void tick(TimeNs release, TimeNs begin) {
    late_.add(begin - release);
    if (last_release_ != 0 && period_ > 0) {
      // Δ between starts against Δ between releases: a tick skipped after an overrun is not
      // a period's jitter, the overrun is counted on its own
      const TimeNs expected = release - last_release_;
      jitter_.add(std::llabs((begin - last_begin_) - expected));
    }
    last_release_ = release;
    last_begin_ = begin;
  }
  const DurationHistogram& release_late() const { return late_; }
  const DurationHistogram& period_jitter() const { return jitter_; }

 private:
  TimeNs period_;
  TimeNs last_release_ = 0, last_begin_ = 0;
  DurationHistogram late_, jitter_;
};

}  // namespace manyeyes
