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

// All timing logic takes its time from a Clock, never from the wall clock directly, so tests
// drive it exactly (SimulatedClock) and the live cell runs on SteadyClock.
class Clock {
 public:
  virtual ~Clock() = default;
  virtual TimeNs now() const = 0;
  // Blocks until now() >= t (or the clock is stopped). Returns false when stopped.
  virtual bool sleep_until(TimeNs t) = 0;
  // Wakes every sleeper; later sleeps return false at once.
  virtual void stop() = 0;
};

// The system clock (ns since the epoch), never running backwards: held where it was if the
// system clock steps back. It is the clock Fast DDS stamps receptions with, and the one every
// process on a machine (and, with chrony/PTP, every PC) shares. (Anchoring the monotonic
// clock to the system clock once does not do: on this VM the two run 0.5 % apart, so after
// a minute every stamp was 300 ms off Fast DDS's reception stamps and another process's.)
class SteadyClock final : public Clock {
 public:
  // `offset`: added to every reading, as a host whose clock is that far ahead would read (a
  // fault injected for the clock-offset test; 0 in every real use).
  explicit SteadyClock(TimeNs offset = 0);
  TimeNs now() const override;
  bool sleep_until(TimeNs t) override;
  void stop() override;

 private:
  static constexpr TimeNs kShortSleep = 20'000'000;  // the lock-free last stretch of a sleep
  mutable std::atomic<TimeNs> last_;
  TimeNs offset_;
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
