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
}  // namespace

SteadyClock::SteadyClock(TimeNs offset) : last_(system_ns()), offset_(offset) {}

TimeNs SteadyClock::now() const {
  // the system clock, held where it was if it ever steps back
  const TimeNs sys = system_ns();
  TimeNs last = last_.load();
  while (sys > last && !last_.compare_exchange_weak(last, sys)) {
  }
  return std::max(sys, last) + offset_;
}

bool SteadyClock::sleep_until(TimeNs t) {
  // The last stretch (at most kShortSleep) is an absolute sleep on the system clock with no
  // lock: every periodic task of a process sleeps here, and a mutex shared by all of them made
  // a control task that woke on time wait for whichever thread held it. Longer waits wait on
  // the condition variable, so stop() wakes them at once; a short sleep notices stop() when it
  // ends, within kShortSleep.
  for (;;) {
    if (stopped_.load()) return false;
    const TimeNs left = t - now();
    if (left <= 0) return true;
    if (left <= kShortSleep) {
      const TimeNs sys = t - offset_;  // on the system clock
      const timespec at{static_cast<time_t>(sys / kNsPerSec), static_cast<long>(sys % kNsPerSec)};
      clock_nanosleep(CLOCK_REALTIME, TIMER_ABSTIME, &at, nullptr);  // EINTR: the loop goes on
      continue;
    }
    std::unique_lock<std::mutex> lock(mutex_);
    // waits run on the monotonic clock; the loop absorbs the two clocks' different rates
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
