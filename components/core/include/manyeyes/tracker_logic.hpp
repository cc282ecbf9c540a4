#pragma once
// The synchronous tracking line (period Δq): detections arrive asynchronously, stamped with
// their frame set's capture time; each tick fuses the ones that arrived since the last tick
// in capture order, then predicts the state to the present (eq. 3.1):
//     x_t = x_(t-Δl-Δk) + v (Δl + Δk)
// where Δl = received - capture (processing lag) and Δk = tick - received (pickup wait).
#include <deque>
#include <memory>
#include <optional>
#include <vector>

#include "manyeyes/cell_config.hpp"
#include "manyeyes/kalman.hpp"
#include "manyeyes/occupancy_grid.hpp"
#include "manyeyes/time.hpp"

namespace manyeyes {

struct DetectionSet {
  TimeNs capture = 0;
  TimeNs received = 0;
  std::vector<DetectedRegion> regions;
};

struct TrackEstimate {
  TimeNs stamp = 0;    // the time the state refers to
  TimeNs capture = 0;  // newest measurement's capture stamp
  TimeNs received = 0;
  Vec6 state = Vec6::Zero();
  Mat6 covariance = Mat6::Identity();
  Vec3 extent = Vec3::Zero();  // bounding-box size of the newest accepted region
  int updates = 0;
  bool valid = false;
  bool fresh = false;  // a new measurement was fused on this tick (Δl, Δk refer to it)
  double processing_lag_ms() const { return ns_to_ms(received - capture); }  // Δl
  double pickup_wait_ms() const { return ns_to_ms(stamp - received); }       // Δk
};

struct TrackerCounters {
  long measurements = 0;
  long gated_out = 0;      // too far from the prediction
  long size_rejected = 0;  // region much smaller or larger than the object (robot mask, phantoms)
  long out_of_order = 0;   // older than a measurement already fused
  long reacquired = 0;     // tracks given up after reacquire_after gated-out measurements in a row
  long shape_rejected = 0; // regions wider or taller than the target (an intruder, a hand)
  long lost = 0;           // tracks ended after their lease without a measurement
};

// Why a region is not the target, or nothing when it fits the target's size gate.
std::optional<std::string> target_size_refusal(const DetectedRegion& r, const TrackerConfig& config);

class TrackerLogic {
 public:
  // lease: a track with no measurement fused for this long is lost (ends; the next
  // acquisition starts a new one); 0: coasts for ever (no lease).
  TrackerLogic(const TrackerConfig& config, double table_height_m, TimeNs lease = 0);
  void on_detections(DetectionSet set);
  // One step of the tracking line at `now`; nothing until the first measurement.
  std::optional<TrackEstimate> tick(TimeNs now);
  const TrackerCounters& counters() const { return counters_; }
  // The synchronised clock stepped by `step`: the times the filter and the waiting sets keep
  // move with it, so the track goes on as it was.
  void shift_time(TimeNs step) {
    for (TimeNs* t : {&filter_time_, &last_capture_, &last_received_})
      if (*t) *t += step;
    for (auto& set : pending_) {
      set.capture += step;
      set.received += step;
    }
  }
  // The last region refused by the size gate, and why (for the alarm), since the last call.
  std::optional<std::string> take_shape_refusal();

 private:
  const DetectedRegion* choose(const DetectionSet& set);
  void restart();
  TrackerConfig config_;
  double table_z_;
  TimeNs lease_ = 0;
  std::optional<std::string> shape_refusal_;
  std::unique_ptr<MotionFilter> kf_;
  int gated_in_a_row_ = 0;
  std::deque<DetectionSet> pending_;
  TimeNs filter_time_ = 0;  // capture time the filter state refers to
  TimeNs last_capture_ = 0, last_received_ = 0;
  Vec3 extent_ = Vec3::Zero();
  std::deque<int> sizes_;  // voxel counts of recent accepted regions
  int updates_ = 0;
  TrackerCounters counters_;
};

}  // namespace manyeyes
