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

// Every alarm kind of the cell, in one registry: Node::raise takes only these, so a kind
// cannot be misspelt in a component, and a test checks the registry against the alarm table
// of docs/qos-contracts.md both ways.
struct AlarmKind {
  const char* name;
  // a kind reads as its name wherever a name is wanted; no name converts to a kind
  constexpr operator const char*() const { return name; }  // NOLINT(google-explicit-constructor)
  operator std::string() const { return name; }            // NOLINT(google-explicit-constructor)
};

inline bool operator==(const std::string& s, AlarmKind k) { return s == k.name; }
inline bool operator==(AlarmKind k, const std::string& s) { return s == k.name; }
inline bool operator!=(const std::string& s, AlarmKind k) { return !(s == k); }
inline bool operator!=(AlarmKind k, const std::string& s) { return !(s == k); }

namespace alarm_kind {
inline constexpr AlarmKind kDeadlineOffered{
    "deadline_missed_offered"};  // a writer: no sample within the offered deadline
inline constexpr AlarmKind kDeadlineRequested{
    "deadline_missed_requested"};                                   // a reader: no sample within the requested deadline
inline constexpr AlarmKind kLivelinessLost{"liveliness_lost"};      // our writer failed to assert liveliness
inline constexpr AlarmKind kLivelinessChanged{"writer_not_alive"};  // a remote writer died
inline constexpr AlarmKind kIncompatibleQos{"incompatible_qos"};
inline constexpr AlarmKind kLatencyBudget{"latency_budget"};
inline constexpr AlarmKind kSampleLost{"sample_lost"};
inline constexpr AlarmKind kSampleRejected{"sample_rejected"};
inline constexpr AlarmKind kPeriodOverrun{"period_overrun"};
inline constexpr AlarmKind kWriteFailed{"write_failed"};
inline constexpr AlarmKind kFrameSetDropped{"frame_set_dropped"};             // occupancy
inline constexpr AlarmKind kRobotPoseUnknown{"robot_pose_unknown"};           // occupancy
inline constexpr AlarmKind kProcessingOverBudget{"processing_over_budget"};   // occupancy
inline constexpr AlarmKind kCameraDropped{"camera_dropped"};                  // occupancy
inline constexpr AlarmKind kCameraUncalibrated{"camera_uncalibrated"};        // occupancy
inline constexpr AlarmKind kDetectionsTruncated{"detections_truncated"};      // occupancy
inline constexpr AlarmKind kMalformedSample{"malformed_sample"};              // occupancy, tracker, commander
inline constexpr AlarmKind kBackgroundMissing{"background_missing"};          // occupancy
inline constexpr AlarmKind kBackgroundUnreadable{"background_unreadable"};    // occupancy
inline constexpr AlarmKind kBackgroundMismatch{"background_mismatch"};        // occupancy
inline constexpr AlarmKind kCalibrationUnreadable{"calibration_unreadable"};  // camera drivers
inline constexpr AlarmKind kGrabFailed{"grab_failed"};                        // capture
inline constexpr AlarmKind kSourceEnded{"source_ended"};                      // capture
inline constexpr AlarmKind kNoReader{"no_reader"};                            // capture
inline constexpr AlarmKind kTrackReacquired{"track_reacquired"};              // tracker
inline constexpr AlarmKind kAlterRejected{"alter_rejected"};                  // robot
inline constexpr AlarmKind kAlterLost{"alter_lost"};                          // robot
inline constexpr AlarmKind kInterceptConstraint{"intercept_constraint"};      // commander
inline constexpr AlarmKind kRecordDropped{"record_dropped"};                  // recorder
inline constexpr AlarmKind kRecordPriority{"record_priority"};                // recorder
inline constexpr AlarmKind kViewerDropped{"viewer_dropped"};          // bridge: a client's bounded queue was full
inline constexpr AlarmKind kReplayUndecodable{"replay_undecodable"};  // replay
inline constexpr AlarmKind kHandlerFailed{"handler_failed"};          // any system: a handler threw
inline constexpr AlarmKind kInputDropped{"input_dropped"};            // any system: a queued input was full
inline constexpr AlarmKind kInputStale{"input_stale"};  // robot: a watched input went stale, the supervisor holds
inline constexpr AlarmKind kProtectiveStop{
    "protective_stop"};                                 // robot: the supervisor stopped the arm (intrusion, alarm)
inline constexpr AlarmKind kRobotFault{"robot_fault"};  // robot: the robot component failed; stopped until restarted
inline constexpr AlarmKind kResumed{"supervisor_resumed"};  // robot: back to running after an interruption
inline constexpr AlarmKind kIntrusion{"intrusion"};         // robot: a foreign body within the separation distance S_p
inline constexpr AlarmKind kFieldCoverage{"field_coverage"};  // robot: a protective field too few cameras carved
inline constexpr AlarmKind kClockStep{"clock_step"};  // any node: the synchronised clock stepped (its size)
inline constexpr AlarmKind kTrackLost{"track_lost"};        // tracker: no measurement for the track's lease
inline constexpr AlarmKind kRegionRejected{"region_rejected"};  // tracker: a region fails the target's size gate
inline constexpr AlarmKind kPlanRefused{"plan_refused"};        // commander: a plan longer than its bound
inline constexpr AlarmKind kGoalResync{"goal_resync"};          // commander: replanned from the robot's goal
inline constexpr AlarmKind kClockOffset{"clock_offset"};        // a reader: a sample stamped ahead of this host's clock
inline constexpr AlarmKind kUnauthorizedParticipant{
    "unauthorized_participant"};                                  // a secured node: a participant failed authentication
inline constexpr AlarmKind kSecondWriter{"second_writer"};        // a reader: 2+ writers on an exclusively owned topic
inline constexpr AlarmKind kCameraRefused{"camera_refused"};      // occupancy: a camera beyond occupancy.max_cameras
inline constexpr AlarmKind kDuplicateCamera{"duplicate_camera"};  // occupancy: two publishers of one camera id
inline constexpr AlarmKind kAll[] = {kClockOffset,
                                     kCameraRefused,
                                     kDuplicateCamera,
                                     kSecondWriter,
                                     kUnauthorizedParticipant,
                                     kDeadlineOffered,
                                     kDeadlineRequested,
                                     kLivelinessLost,
                                     kLivelinessChanged,
                                     kIncompatibleQos,
                                     kLatencyBudget,
                                     kSampleLost,
                                     kSampleRejected,
                                     kPeriodOverrun,
                                     kWriteFailed,
                                     kFrameSetDropped,
                                     kRobotPoseUnknown,
                                     kProcessingOverBudget,
                                     kCameraDropped,
                                     kCameraUncalibrated,
                                     kDetectionsTruncated,
                                     kMalformedSample,
                                     kBackgroundMissing,
                                     kBackgroundUnreadable,
                                     kBackgroundMismatch,
                                     kCalibrationUnreadable,
                                     kGrabFailed,
                                     kSourceEnded,
                                     kNoReader,
                                     kTrackReacquired,
                                     kAlterRejected,
                                     kAlterLost,
                                     kInterceptConstraint,
                                     kRecordDropped,
                                     kRecordPriority,
                                     kViewerDropped,
                                     kReplayUndecodable,
                                     kHandlerFailed,
                                     kInputDropped,
                                     kInputStale,
                                     kProtectiveStop,
                                     kRobotFault,
                                     kResumed,
                                     kIntrusion,
                                     kFieldCoverage,
                                     kClockStep,
                                     kTrackLost,
                                     kRegionRejected,
                                     kPlanRefused,
                                     kGoalResync};
}  // namespace alarm_kind

class AlarmBook {
 public:
  static constexpr TimeNs kEpisodeGap = 200 * kNsPerMs;
  static constexpr TimeNs kReannounce = 1000 * kNsPerMs;
  explicit AlarmBook(std::string source, TimeNs episode_gap = kEpisodeGap, TimeNs reannounce = kReannounce)
      : source_(std::move(source)), gap_(episode_gap), reannounce_(reannounce) {}

  void raise(const std::string& kind, const std::string& topic, double measured, double contract, TimeNs stamp,
             const std::string& detail = "", std::uint32_t count = 1);
  void raise(AlarmKind kind, const std::string& topic, double measured, double contract, TimeNs stamp,
             const std::string& detail = "", std::uint32_t count = 1) {
    raise(std::string(kind.name), topic, measured, contract, stamp, detail, count);
  }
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
