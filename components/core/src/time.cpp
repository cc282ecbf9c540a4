#include "manyeyes/time.hpp"

#include <algorithm>
#include <stdexcept>

namespace manyeyes {

namespace {
TimeNs system_ns() {
  return std::chrono::duration_cast<std::chrono::nanoseconds>(std::chrono::system_clock::now().time_since_epoch())
      .count();
}
}  // namespace

SteadyClock::SteadyClock() : last_(system_ns()) {}

TimeNs SteadyClock::now() const {
  // the system clock, held where it was if it ever steps back
  const TimeNs sys = system_ns();
  TimeNs last = last_.load();
  while (sys > last && !last_.compare_exchange_weak(last, sys)) {
  }
  return std::max(sys, last);
}

bool SteadyClock::sleep_until(TimeNs t) {
  std::unique_lock<std::mutex> lock(mutex_);
  // waits run on the monotonic clock; the loop absorbs the two clocks' different rates
  for (;;) {
    if (stopped_) return false;
    const TimeNs left = t - now();
    if (left <= 0) return true;
    cv_.wait_for(lock, std::chrono::nanoseconds(left), [this] { return stopped_; });
  }
}

void SteadyClock::stop() {
  {
    std::lock_guard<std::mutex> lock(mutex_);
    stopped_ = true;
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
