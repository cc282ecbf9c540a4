#pragma once
#include <mutex>

#include "ObjectDetectionsPubSubTypes.h"
#include "TrackedObjectPubSubTypes.h"
#include "manyeyes/dds/component.hpp"
#include "manyeyes/tracker_logic.hpp"

namespace manyeyes {

// The synchronous tracking line: a Kalman filter ticking every Δq (the tracked_object
// contract's period), predicting to the present (eq. 3.1).
//   in:  object_detections
//   out: tracked_object every Δq (valid = false until the track is established)
class TrackerComponent final : public dds::Component {
 public:
  TrackerComponent(dds::Node& node, const dds::RunContext& run);
  nlohmann::json report() const override;

 private:
  dds::Node& node_;
  mutable std::mutex mutex_;
  TrackerLogic logic_;
  int run_reacquire_after_;
  std::string model_;  // the motion model of the filter
  dds::Writer<TrackedObject>& out_;
  long published_valid_ = 0;
  long reacquired_seen_ = 0;  // reacquisitions already alarmed (the tick thread only)
};

}  // namespace manyeyes
