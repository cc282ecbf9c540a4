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
                                            DetectionSet set;
                                            set.capture = static_cast<TimeNs>(d.capture_ns());
                                            set.received = m.reception;
                                            for (const auto& r : d.detections()) {
                                              DetectedRegion g;
                                              g.centroid = dds::to_vec3(r.centroid_m());
                                              g.bbox_min = dds::to_vec3(r.bbox_min_m());
                                              g.bbox_max = dds::to_vec3(r.bbox_max_m());
                                              g.volume_m3 = r.volume_m3();
                                              g.voxels = static_cast<int>(r.voxels());
                                              set.regions.push_back(g);
                                            }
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
      node_.raise("track_reacquired", dds::topics::tracked_object(), static_cast<double>(run_reacquire_after_), 0,
                  "every detection was outside the gate " + std::to_string(run_reacquire_after_) +
                      " times in a row: the track was given up and acquired again");
      reacquired_seen_ = reacquired;
    }
    TrackedObject msg;
    msg.track_id(1);
    msg.stamp_ns(static_cast<unsigned long long>(now));
    if (e) {
      msg.capture_ns(static_cast<unsigned long long>(e->capture));
      msg.received_ns(static_cast<unsigned long long>(e->received));
      msg.processing_lag_ms(e->processing_lag_ms());
      msg.pickup_wait_ms(e->pickup_wait_ms());
      msg.position_m(dds::to_array(e->state.head<3>()));
      msg.velocity_m_s(dds::to_array(e->state.tail<3>()));
      std::array<double, 36> cov;
      for (int i = 0; i < 36; ++i) cov[i] = e->covariance(i / 6, i % 6);
      msg.covariance(cov);
      msg.extent_m(dds::to_array(e->extent));
      msg.updates(static_cast<uint32_t>(e->updates));
      msg.valid(e->valid);
      msg.fresh(e->fresh);
      if (e->valid) ++published_valid_;
    }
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
