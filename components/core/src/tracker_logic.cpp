#include "manyeyes/tracker_logic.hpp"

#include <algorithm>
#include <sstream>

namespace manyeyes {

std::optional<std::string> target_size_refusal(const DetectedRegion& r, const TrackerConfig& config) {
  const Vec3 size = r.bbox_max - r.bbox_min;
  const double width = std::max(size.x(), size.y()), tol = config.size_tolerance_m;
  const bool too_wide = width > config.target_max_width_m + tol, too_tall = size.z() > config.target_max_height_m + tol;
  if (!too_wide && !too_tall) return std::nullopt;
  std::ostringstream s;
  s << "a region of " << size.x() << " x " << size.y() << " x " << size.z() << " m at (" << r.centroid.x() << ", "
    << r.centroid.y() << ", " << r.centroid.z() << ") is larger than the target:";
  if (too_wide) s << " " << width << " m wide, over " << config.target_max_width_m << " m";
  if (too_wide && too_tall) s << " and";
  if (too_tall) s << " " << size.z() << " m tall, over " << config.target_max_height_m << " m";
  s << " (with " << tol << " m of tolerance: region sizes are whole voxels): not taken as the target";
  return s.str();
}

TrackerLogic::TrackerLogic(const TrackerConfig& config, double table_height_m, TimeNs lease)
    : config_(config),
      table_z_(table_height_m),
      lease_(lease),
      kf_(make_motion_filter(config.model, config.measurement_sigma_m, config.accel_sigma_m_s2,
                             config.jerk_sigma_m_s3)) {}

void TrackerLogic::restart() {
  kf_ = make_motion_filter(config_.model, config_.measurement_sigma_m, config_.accel_sigma_m_s2,
                           config_.jerk_sigma_m_s3);
  sizes_.clear();
  updates_ = 0;
  gated_in_a_row_ = 0;
}

std::optional<std::string> TrackerLogic::take_shape_refusal() {
  auto r = std::move(shape_refusal_);
  shape_refusal_.reset();
  return r;
}

void TrackerLogic::on_detections(DetectionSet set) { pending_.push_back(std::move(set)); }

const DetectedRegion* TrackerLogic::choose(const DetectionSet& set) {
  const DetectedRegion* best = nullptr;
  // the size gate first: a region larger than the target is never it, whether acquiring or
  // following (an arm reaching in next to the object is not associated with the track)
  std::vector<const DetectedRegion*> fit;
  for (const auto& r : set.regions) {
    if (auto why = target_size_refusal(r, config_)) {
      ++counters_.shape_rejected;
      shape_refusal_ = std::move(why);
      continue;
    }
    fit.push_back(&r);
  }
  if (!kf_->initialised()) {
    // acquire: the largest region resting on the table
    for (const DetectedRegion* r : fit)
      if (r->bbox_min.z() < table_z_ + 0.05 && (!best || r->voxels > best->voxels)) best = r;
    return best;
  }
  Vec6 x;
  Mat6 p;
  kf_->predicted(ns_to_s(set.capture - filter_time_), x, p);
  double best_d = config_.gate_m;
  for (const DetectedRegion* r : fit) {
    const double d = (r->centroid - x.head<3>()).norm();
    if (d < best_d) {
      best_d = d;
      best = r;
    }
  }
  if (!best) {
    ++counters_.gated_out;
    // every region far from the prediction, time after time: the track has gone (a stall, a
    // wrong association); start again from the next acquisition rather than coast for ever
    if (!fit.empty() && ++gated_in_a_row_ >= config_.reacquire_after) {
      ++counters_.reacquired;
      restart();
      return choose(set);  // acquire from this very set
    }
    return nullptr;
  }
  gated_in_a_row_ = 0;
  if (sizes_.size() >= 5) {
    // the robot mask or phantom voxels change a region's size and bias its centroid
    std::vector<int> s(sizes_.begin(), sizes_.end());
    std::nth_element(s.begin(), s.begin() + s.size() / 2, s.end());
    const int median = s[s.size() / 2];
    if (best->voxels < median / 2 || best->voxels > 2 * median) {
      ++counters_.size_rejected;
      return nullptr;
    }
  }
  return best;
}

std::optional<TrackEstimate> TrackerLogic::tick(TimeNs now) {
  const int updates_before = updates_;
  std::sort(pending_.begin(), pending_.end(),
            [](const DetectionSet& a, const DetectionSet& b) { return a.capture < b.capture; });
  for (const auto& set : pending_) {
    if (kf_->initialised() && set.capture <= filter_time_) {
      ++counters_.out_of_order;
      continue;
    }
    ++counters_.measurements;
    const DetectedRegion* r = choose(set);
    if (!r) continue;
    if (!kf_->initialised()) {
      kf_->initialise(r->centroid, config_.measurement_sigma_m, 0.5);
    } else {
      kf_->predict(ns_to_s(set.capture - filter_time_));
      kf_->update(r->centroid);
    }
    filter_time_ = set.capture;
    last_capture_ = set.capture;
    last_received_ = set.received;
    extent_ = r->bbox_max - r->bbox_min;
    sizes_.push_back(r->voxels);
    if (sizes_.size() > 15) sizes_.pop_front();
    ++updates_;
  }
  pending_.clear();
  if (!kf_->initialised()) return std::nullopt;
  // the lease: a track that no measurement has refreshed for this long is not coasted on (its
  // prediction's error grows without bound); it ends, and the next acquisition starts again
  if (lease_ > 0 && now - last_received_ > lease_) {
    ++counters_.lost;
    restart();
    return std::nullopt;
  }
  TrackEstimate e;
  e.stamp = now;
  e.capture = last_capture_;
  e.received = last_received_;
  // eq. 3.1: predict over Δl + Δk (= now - capture of the state) to the present
  kf_->predicted(config_.predict_to_present ? ns_to_s(now - filter_time_) : 0.0, e.state, e.covariance);
  e.extent = extent_;
  e.updates = updates_;
  e.valid = updates_ >= config_.min_updates;
  e.fresh = updates_ > updates_before;
  return e;
}

}  // namespace manyeyes
