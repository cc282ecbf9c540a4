#include "tracker_component.hpp"

#include "manyeyes/dds/conversions.hpp"
#include "manyeyes/dds/topics.hpp"

namespace manyeyes {

TrackerComponent::TrackerComponent(dds::Node& node, const dds::RunContext& run)
    : node_(node),
      logic_(run.cell.tracker, run.cell.table_height_m),
      run_reacquire_after_(run.cell.tracker.reacquire_after),
      model_(run.cell.tracker.model),
      out_(node.writer<TrackedObjectPubSubType>(dds::topics::tracked_object(), "tracked_object")) {
  node.reader<ObjectDetectionsPubSubType>(dds::topics::object_detections(), "object_detections",
                                          [this](ObjectDetections& d, const dds::SampleMeta& m) {
                                            DetectionSet set = dds::to_detection_set(d, m.reception);
                                            std::lock_guard<std::mutex> lock(mutex_);
                                            logic_.on_detections(std::move(set));
                                          });
  // Δq: the synchronous tracking line
  node.every("track", node.contract("tracked_object").period(), [this](TimeNs now) {
    std::optional<TrackEstimate> e;
    long reacquired;
    {
      std::lock_guard<std::mutex> lock(mutex_);
      e = logic_.tick(now);
      reacquired = logic_.counters().reacquired;
    }
    if (reacquired > reacquired_seen_) {
      node_.raise(dds::alarm_kind::kTrackReacquired, dds::topics::tracked_object(), static_cast<double>(run_reacquire_after_), 0,
                  "every detection was outside the gate " + std::to_string(run_reacquire_after_) +
                      " times in a row: the track was given up and acquired again");
      reacquired_seen_ = reacquired;
    }
    TrackedObject msg = dds::to_tracked_object(1, now, e);
    if (e && e->valid) ++published_valid_;
    out_.write(msg, now);
  });
}

nlohmann::json TrackerComponent::report() const {
  std::lock_guard<std::mutex> lock(mutex_);
  const auto& c = logic_.counters();
  return {{"measurements", c.measurements},     {"gated_out", c.gated_out},   {"size_rejected", c.size_rejected},
          {"out_of_order", c.out_of_order},     {"reacquired", c.reacquired}, {"model", model_},
          {"valid_estimates", published_valid_}};
}

}  // namespace manyeyes
