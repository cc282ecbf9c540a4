#include "tracker_system.hpp"

#include "manyeyes/dds/conversions.hpp"

namespace manyeyes {

nlohmann::json TrackerReport::to_json() const {
  return {{"measurements", counters.measurements},   {"gated_out", counters.gated_out},
          {"size_rejected", counters.size_rejected}, {"out_of_order", counters.out_of_order},
          {"reacquired", counters.reacquired},       {"model", model},
          {"valid_estimates", valid_estimates}};
}

TimeNs tracking_period(const dds::ContractSet& contracts) {
  return contracts.role(ports::kTrackedObject.role).period();
}

TrackerSystem::TrackerSystem(const TrackerConfig& config, double table_height_m, TimeNs period)
    : System("tracker"),
      logic_(config, table_height_m),
      reacquire_after_(config.reacquire_after),
      model_(config.model),
      out_(declare_output(ports::kTrackedObject)) {
  declare_input(ports::kObjectDetections, 0, [this](const ObjectDetections& d, const systems::Receipt& r) {
    arrived_.push_back(dds::to_detection_set(d, r.reception));
  });
  declare_periodic("track", period, [this](TimeNs t) { track(t); });  // Δq
  declare_alarm(dds::alarm_kind::kTrackReacquired);
}

void TrackerSystem::track(TimeNs now) {
  // the tick at `now` fuses the sets received by `now` (Δk >= 0): one that came while a late
  // tick was waking waits for the next tick, so the estimates depend on the stamps, not on how
  // late the thread ran
  while (!arrived_.empty() && arrived_.front().received <= now) {
    logic_.on_detections(std::move(arrived_.front()));
    arrived_.pop_front();
  }
  const std::optional<TrackEstimate> e = logic_.tick(now);
  if (logic_.counters().reacquired > reacquired_seen_) {
    raise(dds::alarm_kind::kTrackReacquired, out_.topic(), static_cast<double>(reacquire_after_), 0,
          "every detection was outside the gate " + std::to_string(reacquire_after_) +
              " times in a row: the track was given up and acquired again");
    reacquired_seen_ = logic_.counters().reacquired;
  }
  TrackedObject msg = dds::to_tracked_object(1, now, e);
  if (e && e->valid) ++published_valid_;
  out_.publish(msg, now);
}

TrackerReport TrackerSystem::typed_report() const { return {logic_.counters(), model_, published_valid_}; }

}  // namespace manyeyes
