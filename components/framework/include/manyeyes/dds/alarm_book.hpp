#pragma once
// Counters and an episode queue of alarms for one component. Events raised on DDS listener
// threads land here; the node publishes them on the alarms topic from its own thread. Every
// event is counted. Events of one (topic, kind) less than `episode_gap` apart are one
// episode: its first event goes out at once (a single real miss shows), the rest are folded
// into one closing sample when the episode ends (count, worst value, duration in `detail`),
// with a folded "still active" sample at most every `reannounce` while it lasts. A flood is
// then a line a second, not a line an event; the counts of all samples add up to the events.
#include <cstdint>
#include <map>
#include <mutex>
#include <string>
#include <vector>

#include "manyeyes/time.hpp"

namespace manyeyes::dds {

struct AlarmEvent {
  std::string source;
  std::string topic;
  std::string kind;
  double measured = 0;
  double contract = 0;
  TimeNs stamp = 0;
  std::uint32_t count = 1;
  std::string detail;
  // The episode this sample belongs to: its first event, the last one so far, the worst
  // (largest) measured value and every event in it (also those sent in earlier samples).
  TimeNs episode_start = 0, episode_last = 0;
  double episode_worst = 0;
  std::uint64_t episode_events = 0;
  bool episode_closed = false;
};

// Kinds raised by the framework itself (components add their own, e.g. intercept_constraint).
namespace alarm_kind {
constexpr const char* kDeadlineOffered = "deadline_missed_offered";
constexpr const char* kDeadlineRequested = "deadline_missed_requested";
constexpr const char* kLivelinessLost = "liveliness_lost";      // our writer failed to assert
constexpr const char* kLivelinessChanged = "writer_not_alive";  // a remote writer died
constexpr const char* kIncompatibleQos = "incompatible_qos";
constexpr const char* kLatencyBudget = "latency_budget";
constexpr const char* kSampleLost = "sample_lost";
constexpr const char* kSampleRejected = "sample_rejected";
constexpr const char* kPeriodOverrun = "period_overrun";
constexpr const char* kWriteFailed = "write_failed";
}  // namespace alarm_kind

class AlarmBook {
 public:
  static constexpr TimeNs kEpisodeGap = 200 * kNsPerMs;
  static constexpr TimeNs kReannounce = 1000 * kNsPerMs;
  explicit AlarmBook(std::string source, TimeNs episode_gap = kEpisodeGap, TimeNs reannounce = kReannounce)
      : source_(std::move(source)), gap_(episode_gap), reannounce_(reannounce) {}

  void raise(const std::string& kind, const std::string& topic, double measured, double contract, TimeNs stamp,
             const std::string& detail = "", std::uint32_t count = 1);
  // Alarms ready to publish at `now`: first events, episodes that have ended (no event for the
  // gap), re-announcements of long ones; every open episode is closed when flush.
  std::vector<AlarmEvent> take(TimeNs now, bool flush = false);
  std::map<std::string, long> counts() const;  // kind -> events
  const std::string& source() const { return source_; }

 private:
  struct Episode {
    AlarmEvent folded;     // events not yet sent (count) and the latest of them
    TimeNs last_sent = 0;  // when a sample of this episode last went out
  };
  AlarmEvent summary(const Episode& e, bool closed) const;
  std::string source_;
  TimeNs gap_, reannounce_;
  mutable std::mutex mutex_;
  std::map<std::string, long> counts_;
  std::map<std::pair<std::string, std::string>, Episode> open_;
  std::vector<AlarmEvent> ready_;
};

}  // namespace manyeyes::dds
