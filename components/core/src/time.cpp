#include "manyeyes/time.hpp"

#include <algorithm>
#include <stdexcept>

#include <time.h>

namespace manyeyes {

namespace {
TimeNs system_ns() {
  return std::chrono::duration_cast<std::chrono::nanoseconds>(std::chrono::system_clock::now().time_since_epoch())
      .count();
}

TimeNs monotonic_ns() {
  timespec ts{};
  clock_gettime(CLOCK_MONOTONIC, &ts);
  return static_cast<TimeNs>(ts.tv_sec) * kNsPerSec + ts.tv_nsec;
}
}  // namespace

void ClockStepDetector::observe(TimeNs offset, TimeNs monotonic, TimeNs synchronised) {
  std::unique_lock<std::mutex> lock(mutex_, std::try_to_lock);
  if (!lock.owns_lock() || monotonic < base_monotonic_) return;
  const TimeNs d = offset - base_;
  base_ = offset;  // within the threshold this follows the rate difference
  base_monotonic_ = monotonic;
  if (d > -kThreshold && d < kThreshold) return;
  last_.store(d);
  last_at_.store(synchronised);
  count_.fetch_add(1);
}

ClockSteps ClockStepDetector::steps() const {
  ClockSteps s;
  s.count = count_.load();
  s.last = last_.load();
  s.last_at = last_at_.load();
  return s;
}

SteadyClock::SteadyClock(TimeNs offset)
    : offset_(offset), detector_(system_ns() + offset - monotonic_ns(), monotonic_ns()) {}

TimeNs SteadyClock::monotonic() const { return monotonic_ns(); }

TimeNs SteadyClock::now() const {
  // the synchronised clock as it is, steps and all; a pair of readings close enough together
  // tells the detector whether it stepped
  const TimeNs m0 = monotonic_ns();
  const TimeNs sys = system_ns() + offset_.load(std::memory_order_relaxed);
  const TimeNs m1 = monotonic_ns();
  if (m1 - m0 <= kPairWindow) detector_.observe(sys - (m0 + (m1 - m0) / 2), m1, sys);
  return sys;
}

bool SteadyClock::sleep_until(TimeNs t) {
  // until the synchronised clock reaches t, in waits on the monotonic clock: a step on the way
  // moves the end (this is a wait for a time, not a period: periodic tasks use monotonic())
  for (;;) {
    if (stopped_.load()) return false;
    const TimeNs left = t - now();
    if (left <= 0) return true;
    if (!sleep_until_monotonic(monotonic() + std::min(left, kShortSleep))) return false;
  }
}

bool SteadyClock::sleep_until_monotonic(TimeNs t) {
  // The last stretch (at most kShortSleep) is an absolute sleep on CLOCK_MONOTONIC with no
  // lock: every periodic task of a process sleeps here, and a mutex shared by all of them made
  // a control task that woke on time wait for whichever thread held it. Longer waits wait on
  // the condition variable (steady_clock: CLOCK_MONOTONIC), so stop() wakes them at once; a
  // short sleep notices stop() when it ends, within kShortSleep.
  for (;;) {
    if (stopped_.load()) return false;
    const TimeNs left = t - monotonic_ns();
    if (left <= 0) return true;
    if (left <= kShortSleep) {
      const timespec at{static_cast<time_t>(t / kNsPerSec), static_cast<long>(t % kNsPerSec)};
      clock_nanosleep(CLOCK_MONOTONIC, TIMER_ABSTIME, &at, nullptr);  // EINTR: the loop goes on
      continue;
    }
    std::unique_lock<std::mutex> lock(mutex_);
    cv_.wait_for(lock, std::chrono::nanoseconds(left - kShortSleep), [this] { return stopped_.load(); });
  }
}

void SteadyClock::stop() {
  {
    std::lock_guard<std::mutex> lock(mutex_);
    stopped_.store(true);
  }
  cv_.notify_all();
}

TimeNs SimulatedClock::now() const {
  std::lock_guard<std::mutex> lock(mutex_);
  return now_;
}

bool SimulatedClock::sleep_until(TimeNs t) {
  std::unique_lock<std::mutex> lock(mutex_);
  cv_.wait(lock, [&] { return stopped_ || now_ >= t; });
  return !stopped_;
}

void SimulatedClock::stop() {
  {
    std::lock_guard<std::mutex> lock(mutex_);
    stopped_ = true;
  }
  cv_.notify_all();
}

void SimulatedClock::set(TimeNs t) {
  {
    std::lock_guard<std::mutex> lock(mutex_);
    if (t < now_) throw std::logic_error("SimulatedClock::set: time may not go backwards");
    now_ = t;
  }
  cv_.notify_all();
}

}  // namespace manyeyes
