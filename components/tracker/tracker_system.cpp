#include "tracker_system.hpp"

#include "manyeyes/dds/conversions.hpp"
#include "manyeyes/errors.hpp"
#include "manyeyes/sample_check.hpp"

namespace manyeyes {

nlohmann::json TrackerReport::to_json() const {
  return {{"measurements", counters.measurements},
          {"gated_out", counters.gated_out},
          {"size_rejected", counters.size_rejected},
          {"out_of_order", counters.out_of_order},
          {"reacquired", counters.reacquired},
          {"model", model},
          {"valid_estimates", valid_estimates},
          {"shape_rejected", counters.shape_rejected},
          {"tracks_lost", counters.lost},
          {"detections_refused", detections_refused},
          {"last_region_refusals", last_region_refusals}};
}

TimeNs tracking_period(const dds::ContractSet& contracts) {
  return contracts.role(ports::kTrackedObject.role).period();
}

TrackerTiming TrackerTiming::from(const dds::ContractSet& contracts) {
  TrackerTiming t;
  const auto& track = contracts.role(ports::kTrackedObject.role);
  t.period = track.period();
  t.lease = ms_to_ns(track.reader.lease_ms);
  t.max_future = contracts.role(ports::kCameraFrame.role).period();
  if (!(track.reader.lease_ms < dds::kInfinite))
    throw InputError(contracts.file(), track.reader.profile, "lease infinite",
                     "a track ends after its lease without a measurement: the lease must be finite");
  return t;
}

TrackerTiming TrackerTiming::with_period(TimeNs dq) const {
  TrackerTiming t = *this;
  t.lease = static_cast<TimeNs>(static_cast<double>(lease) * static_cast<double>(dq) / static_cast<double>(period));
  t.period = dq;
  return t;
}

TrackerSystem::TrackerSystem(const TrackerConfig& config, double table_height_m, const TrackerTiming& timing)
    : System("tracker"),
      logic_(config, table_height_m, timing.lease),
      reacquire_after_(config.reacquire_after),
      model_(config.model),
      out_(declare_output(ports::kTrackedObject)),
      timing_(timing) {
  declare_input(ports::kObjectDetections, 0, [this](const ObjectDetections& d, const systems::Receipt& r) {
    SampleCheck c("ObjectDetections");
    // a set from the future would hold every later one out of order; one older than the lease
    // carries nothing a track may still use
    c.stamp("capture_ns", static_cast<TimeNs>(d.capture_ns()), r.reception, timing_.max_future, timing_.lease);
    for (std::size_t i = 0; i < d.detections().size() && c.ok(); ++i) {
      const auto& x = d.detections()[i];
      const std::string k = "detections[" + std::to_string(i) + "].";
      c.finite(k + "centroid_m", x.centroid_m().data(), 3)
          .finite(k + "bbox_min_m", x.bbox_min_m().data(), 3)
          .finite(k + "bbox_max_m", x.bbox_max_m().data(), 3)
          .range(k + "volume_m3", x.volume_m3(), 0, 1e3);
      for (int a = 0; a < 3; ++a)
        c.that(x.bbox_min_m()[a] <= x.bbox_max_m()[a], k + "bbox_max_m",
               [a] { return "bbox_max_m[" + std::to_string(a) + "] is below bbox_min_m"; });
    }
    if (!c.ok()) {
      ++refused_;
      raise(dds::alarm_kind::kMalformedSample, ports::kObjectDetections.topic(), 0, 0, "refused: " + c.message());
      return;
    }
    arrived_.push_back(dds::to_detection_set(d, r.reception));
    // a tick takes every set received by then; more than a second of sets waiting is a stall
    while (arrived_.size() > 64) {
      arrived_.pop_front();
      raise(dds::alarm_kind::kInputDropped, ports::kObjectDetections.topic(), 64, 64,
            "detection sets waiting for the tracking line: the oldest dropped");
    }
  });
  declare_periodic("track", timing.period, [this](TimeNs t) { track(t); });  // Δq
  for (const auto k : {dds::alarm_kind::kTrackReacquired, dds::alarm_kind::kMalformedSample,
                       dds::alarm_kind::kRegionRejected, dds::alarm_kind::kInputDropped})
    declare_alarm(k);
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
  // a track that ends after its lease is published as valid = false and counted: whoever acts
  // on it alarms what it did (the commander, the robot's supervisor); at a catch the bowl hides
  // the object, and that is no alarm
  // a region the size gate refuses in kPersistentRejections sets in a row is something that
  // stays in the cell (an arm reaching in): alarmed, with why; a single set's (the robot mask's
  // fringe merging with the object) is only counted and kept for the report
  if (auto why = logic_.take_shape_refusal()) {
    if (last_refusals_.size() >= 8) last_refusals_.erase(last_refusals_.begin());
    last_refusals_.push_back(*why);
    if (++rejected_in_a_row_ == kPersistentRejections)
      raise(dds::alarm_kind::kRegionRejected, out_.topic(), rejected_in_a_row_, kPersistentRejections, *why);
  } else if (e) {
    rejected_in_a_row_ = 0;
  }
  TrackedObject msg = dds::to_tracked_object(1, now, e);
  if (e && e->valid) ++published_valid_;
  out_.publish(msg, now);
}

TrackerReport TrackerSystem::typed_report() const {
  return {logic_.counters(), model_, published_valid_, refused_, last_refusals_};
}

}  // namespace manyeyes
