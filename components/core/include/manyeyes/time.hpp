#pragma once
// Time in the workcell: nanoseconds since the Unix epoch, as DDS source timestamps use.
#include <atomic>
#include <chrono>
#include <condition_variable>
#include <cstdint>
#include <mutex>

namespace manyeyes {

using TimeNs = std::int64_t;
constexpr TimeNs kNsPerMs = 1'000'000;
constexpr TimeNs kNsPerSec = 1'000'000'000;

inline double ns_to_ms(TimeNs ns) { return static_cast<double>(ns) / 1e6; }
inline double ns_to_s(TimeNs ns) { return static_cast<double>(ns) / 1e9; }
inline TimeNs ms_to_ns(double ms) { return static_cast<TimeNs>(ms * 1e6 + (ms >= 0 ? 0.5 : -0.5)); }
inline TimeNs s_to_ns(double s) { return ms_to_ns(s * 1e3); }

// The steps of a clock's synchronised time against its monotonic time, as detected so far.
struct ClockSteps {
  std::uint64_t count = 0;  // steps detected
  TimeNs last = 0;          // the last one's size (negative: the clock went back)
  TimeNs last_at = 0;       // the synchronised time just after it
};

// Finds steps in pairs of readings (synchronised, monotonic): their difference moves only at
// the two clocks' rate difference (0.5 % on this VM, NTP's slew at most 0.05 %) between
// readings taken every few ms, so a change of kThreshold or more between two readings is a
// step (NTP or PTP setting the clock). Any thread may observe and none waits: a reading that
// finds another thread observing is skipped, and one older (by its monotonic time) than the
// last observed says nothing, so a step is counted once.
class ClockStepDetector {
 public:
  static constexpr TimeNs kThreshold = 5'000'000;
  ClockStepDetector(TimeNs offset, TimeNs monotonic) : base_(offset), base_monotonic_(monotonic) {}
  // `offset`: synchronised minus monotonic, of one pair of readings taken together at `monotonic`.
  void observe(TimeNs offset, TimeNs monotonic, TimeNs synchronised);
  ClockSteps steps() const;

 private:
  std::mutex mutex_;  // only ever try-locked
  TimeNs base_, base_monotonic_;
  std::atomic<std::uint64_t> count_{0};
  std::atomic<TimeNs> last_{0}, last_at_{0};
};

// All timing logic takes its time from a Clock, never from the wall clock directly, so tests
// drive it exactly (SimulatedClock) and the live cell runs on SteadyClock.
//
// Two times: now() is the synchronised clock, which stamps samples and may step (NTP, PTP);
// monotonic() never steps, and periodic tasks wait on it, so a step never stalls a task. A
// clock that detects steps says so in steps(); whoever acts on stamps is told of each (Node).
class Clock {
 public:
  virtual ~Clock() = default;
  virtual TimeNs now() const = 0;
  // Blocks until now() >= t (or the clock is stopped). Returns false when stopped.
  virtual bool sleep_until(TimeNs t) = 0;
  // Wakes every sleeper; later sleeps return false at once.
  virtual void stop() = 0;
  // A time that never steps (for a clock that never steps, now() itself).
  virtual TimeNs monotonic() const { return now(); }
  // Blocks until monotonic() >= t (or the clock is stopped). Returns false when stopped.
  virtual bool sleep_until_monotonic(TimeNs t) { return sleep_until(t); }
  virtual ClockSteps steps() const { return {}; }
  // What to add to a time the system clock stamped (Fast DDS's reception stamps) to read it
  // on this clock: the steps injected into it (SteadyClock::inject_step), so that a fault
  // injected here moves receptions as a real step of the host's clock would. 0 otherwise.
  virtual TimeNs system_correction() const { return 0; }
};

// The system clock (ns since the epoch): the clock Fast DDS stamps receptions with, and the
// one every process on a machine (and, with chrony/PTP, every PC) shares, steps and all
// (anchoring the monotonic clock to it once does not do: on this VM the two run 0.5 % apart,
// so after a minute every stamp was 300 ms off Fast DDS's reception stamps and another
// process's). Its steps are detected at every reading; waits on monotonic() run on
// CLOCK_MONOTONIC.
class SteadyClock final : public Clock {
 public:
  // `offset`: added to every reading, as a host whose clock is that far ahead would read (a
  // fault injected for the clock-offset test; 0 in every real use).
  explicit SteadyClock(TimeNs offset = 0);
  TimeNs now() const override;
  bool sleep_until(TimeNs t) override;
  void stop() override;
  TimeNs monotonic() const override;
  bool sleep_until_monotonic(TimeNs t) override;
  ClockSteps steps() const override { return detector_.steps(); }
  // A fault injected for the clock-step tests and scenarios: from now on every reading of the
  // synchronised clock is `by` further on (negative: back), as after NTP stepped the host's.
  void inject_step(TimeNs by) {
    injected_.fetch_add(by);
    offset_.fetch_add(by);
  }
  TimeNs system_correction() const override { return injected_.load(); }

 private:
  static constexpr TimeNs kShortSleep = 20'000'000;  // the lock-free last stretch of a sleep
  static constexpr TimeNs kPairWindow = 200'000;     // a pair of readings further apart says nothing of steps
  std::atomic<TimeNs> offset_;
  std::atomic<TimeNs> injected_{0};
  mutable ClockStepDetector detector_;
  mutable std::mutex mutex_;
  std::condition_variable cv_;
  std::atomic<bool> stopped_{false};
};

// Time that moves only when told to: for exact tests and faster-than-real-time runs.
class SimulatedClock final : public Clock {
 public:
  explicit SimulatedClock(TimeNs start = 0) : now_(start) {}
  TimeNs now() const override;
  bool sleep_until(TimeNs t) override;
  void stop() override;
  void set(TimeNs t);  // must not go backwards
  void advance(TimeNs dt) { set(now() + dt); }

 private:
  mutable std::mutex mutex_;
  std::condition_variable cv_;
  TimeNs now_;
  bool stopped_ = false;
};

}  // namespace manyeyes
