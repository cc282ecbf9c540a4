#pragma once
// Counters and a coalescing queue of alarms for one component. Events raised on DDS listener
// threads land here; the node publishes them on the alarms topic from its own thread. Every
// event is counted; samples for the same (topic, kind) within the coalescing window are
// folded into one sample carrying the count, so a stream of misses cannot flood the topic.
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
  explicit AlarmBook(std::string source, TimeNs coalesce_window = 200 * kNsPerMs)
      : source_(std::move(source)), window_(coalesce_window) {}

  void raise(const std::string& kind, const std::string& topic, double measured, double contract, TimeNs stamp,
             const std::string& detail = "", std::uint32_t count = 1);
  // Alarms ready to publish at `now` (coalescing windows that have closed, or all when flush).
  std::vector<AlarmEvent> take(TimeNs now, bool flush = false);
  std::map<std::string, long> counts() const;  // kind -> events
  const std::string& source() const { return source_; }

 private:
  struct Pending {
    AlarmEvent event;
    TimeNs opened = 0;
    bool sent_first = false;
  };
  std::string source_;
  TimeNs window_;
  mutable std::mutex mutex_;
  std::map<std::string, long> counts_;
  std::map<std::pair<std::string, std::string>, Pending> pending_;
  std::vector<AlarmEvent> ready_;
};

}  // namespace manyeyes::dds
