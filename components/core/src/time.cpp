#include "manyeyes/time.hpp"

#include <stdexcept>

namespace manyeyes {

SteadyClock::SteadyClock() : anchor_(std::chrono::steady_clock::now()) {
  offset_ns_ =
      std::chrono::duration_cast<std::chrono::nanoseconds>(std::chrono::system_clock::now().time_since_epoch()).count();
}

TimeNs SteadyClock::now() const {
  return offset_ns_ +
         std::chrono::duration_cast<std::chrono::nanoseconds>(std::chrono::steady_clock::now() - anchor_).count();
}

bool SteadyClock::sleep_until(TimeNs t) {
  std::unique_lock<std::mutex> lock(mutex_);
  const auto deadline = anchor_ + std::chrono::nanoseconds(t - offset_ns_);
  cv_.wait_until(lock, deadline, [this] { return stopped_; });
  return !stopped_;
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
