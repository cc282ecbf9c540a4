#include "manyeyes/dds/alarm_book.hpp"

namespace manyeyes::dds {

void AlarmBook::raise(const std::string& kind, const std::string& topic, double measured, double contract, TimeNs stamp,
                      const std::string& detail, std::uint32_t count) {
  std::lock_guard<std::mutex> lock(mutex_);
  counts_[kind] += count;
  auto key = std::make_pair(topic, kind);
  auto it = pending_.find(key);
  if (it == pending_.end()) {
    // the first of a burst goes out at once; later ones are folded into the window
    ready_.push_back({source_, topic, kind, measured, contract, stamp, count, detail});
    pending_[key] = Pending{{source_, topic, kind, measured, contract, stamp, 0, detail}, stamp, true};
    return;
  }
  auto& p = it->second.event;
  p.count += count;
  p.measured = measured;  // the latest value
  p.stamp = stamp;
  if (!detail.empty()) p.detail = detail;
}

std::vector<AlarmEvent> AlarmBook::take(TimeNs now, bool flush) {
  std::lock_guard<std::mutex> lock(mutex_);
  std::vector<AlarmEvent> out;
  out.swap(ready_);
  for (auto it = pending_.begin(); it != pending_.end();) {
    if (flush || now - it->second.opened >= window_) {
      if (it->second.event.count > 0) out.push_back(it->second.event);
      it = pending_.erase(it);
    } else {
      ++it;
    }
  }
  return out;
}

std::map<std::string, long> AlarmBook::counts() const {
  std::lock_guard<std::mutex> lock(mutex_);
  return counts_;
}

}  // namespace manyeyes::dds
