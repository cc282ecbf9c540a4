#include "manyeyes/dds/alarm_book.hpp"

#include <algorithm>
#include <cstdio>

namespace manyeyes::dds {

void AlarmBook::raise(const std::string& kind, const std::string& topic, double measured, double contract, TimeNs stamp,
                      const std::string& detail, std::uint32_t count) {
  std::lock_guard<std::mutex> lock(mutex_);
  counts_[kind] += count;
  auto key = std::make_pair(topic, kind);
  auto it = open_.find(key);
  if (it == open_.end()) {
    // a new episode: its first event goes out at once
    AlarmEvent first{source_, topic, kind, measured, contract, stamp, count, detail};
    first.episode_start = first.episode_last = stamp;
    first.episode_worst = measured;
    first.episode_events = count;
    ready_.push_back(first);
    AlarmEvent folded = first;
    folded.count = 0;
    open_[key] = Episode{folded, stamp};
    return;
  }
  auto& p = it->second.folded;
  p.count += count;
  p.measured = measured;  // the latest value
  p.stamp = stamp;
  p.episode_last = stamp;
  p.episode_worst = std::max(p.episode_worst, measured);
  p.episode_events += count;
  if (!detail.empty()) p.detail = detail;
}

AlarmEvent AlarmBook::summary(const Episode& e, bool closed) const {
  AlarmEvent a = e.folded;
  a.episode_closed = closed;
  char text[160];
  std::snprintf(text, sizeof text, "episode %s: %llu events in %.0f ms, worst %.3g", closed ? "ended" : "active",
                static_cast<unsigned long long>(a.episode_events), ns_to_ms(a.episode_last - a.episode_start),
                a.episode_worst);
  a.detail = a.detail.empty() ? std::string(text) : std::string(text) + "; " + a.detail;
  return a;
}

std::vector<AlarmEvent> AlarmBook::take(TimeNs now, bool flush) {
  std::lock_guard<std::mutex> lock(mutex_);
  std::vector<AlarmEvent> out;
  out.swap(ready_);
  for (auto it = open_.begin(); it != open_.end();) {
    Episode& e = it->second;
    if (flush || now - e.folded.episode_last >= gap_) {
      // ended: the folded rest goes out as the episode's closing sample
      if (e.folded.count > 0) out.push_back(summary(e, true));
      it = open_.erase(it);
      continue;
    }
    if (e.folded.count > 0 && now - e.last_sent >= reannounce_) {
      out.push_back(summary(e, false));
      e.folded.count = 0;
      e.last_sent = now;
    }
    ++it;
  }
  return out;
}

std::map<std::string, long> AlarmBook::counts() const {
  std::lock_guard<std::mutex> lock(mutex_);
  return counts_;
}

}  // namespace manyeyes::dds
