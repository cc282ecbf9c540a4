#pragma once
#include <deque>
#include <string>
#include <vector>

#include "manyeyes/cell_config.hpp"
#include "manyeyes/dds/contracts.hpp"
#include "manyeyes/systems/ports.hpp"
#include "manyeyes/systems/system.hpp"
#include "manyeyes/tracker_logic.hpp"

namespace manyeyes {

struct TrackerReport {
  TrackerCounters counters;
  std::string model;  // the filter's motion model
  long valid_estimates = 0;
  long detections_refused = 0;
  std::vector<std::string> last_region_refusals;  // why, for the last few regions the size gate refused
  nlohmann::json to_json() const;
};

// The synchronous tracking line: a Kalman filter ticking every Δq (the tracked_object
// contract's period), predicting to the present (eq. 3.1).
//   in:  object_detections
//   out: tracked_object every Δq (valid = false until the track is established)
// Δq: the tracked_object contract's period.
TimeNs tracking_period(const dds::ContractSet& contracts);

struct TrackerTiming {
  TimeNs period = 0;      // Δq
  TimeNs lease = 0;       // tracked_object lease: a track with no measurement this long ends
  TimeNs max_future = 0;  // camera_frame period Δs: a capture stamp at most one frame ahead
  // Δq, the lease from the tracked_object contract, Δs from camera_frame's
  static TrackerTiming from(const dds::ContractSet& contracts);
  // the same ratios for another Δq (an experiment's)
  TrackerTiming with_period(TimeNs dq) const;
};

class TrackerSystem final : public systems::System {
 public:
  TrackerSystem(const TrackerConfig& config, double table_height_m, const TrackerTiming& timing);
  TrackerReport typed_report() const;
  nlohmann::json report() const override { return typed_report().to_json(); }
  // The track's times and the sets waiting for a tick move with the step.
  void on_clock_step(TimeNs step, TimeNs) override {
    logic_.shift_time(step);
    for (auto& set : arrived_) {
      set.capture += step;
      set.received += step;
    }
    if (newest_capture_) newest_capture_ += step;
  }

 private:
  void track(TimeNs now);  // Δq
  TrackerLogic logic_;
  std::deque<DetectionSet> arrived_;  // received, not yet due (reception order)
  int reacquire_after_;
  std::string model_;
  systems::Output<TrackedObject> out_;
  long published_valid_ = 0;
  long reacquired_seen_ = 0;  // reacquisitions already alarmed
  static constexpr int kPersistentRejections = 3;
  int rejected_in_a_row_ = 0;
  std::vector<std::string> last_refusals_;
  long refused_ = 0;          // ObjectDetections refused by validation
  TrackerTiming timing_;
  TimeNs newest_capture_ = 0;
};

}  // namespace manyeyes
