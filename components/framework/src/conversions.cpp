#include "manyeyes/dds/conversions.hpp"

#include <algorithm>
#include <filesystem>

#include "manyeyes/calibration_file.hpp"
#include "manyeyes/errors.hpp"

namespace manyeyes::dds {

ObjectDetections to_object_detections(const FrameSetResult& set, const std::vector<DetectedRegion>& regions,
                                      std::size_t& truncated) {
  ObjectDetections out;
  out.frame_index(set.frame_index);
  out.capture_ns(static_cast<unsigned long long>(set.capture));
  out.processed_ns(static_cast<unsigned long long>(set.processed));
  out.cameras_used(static_cast<uint32_t>(set.cameras_used));
  out.occupied_voxels(static_cast<uint32_t>(set.occupied_voxels));
  const std::size_t n = std::min(regions.size(), kDetectionsBound);
  truncated = regions.size() - n;
  out.detections().reserve(n);
  for (std::size_t i = 0; i < n; ++i) {
    const auto& r = regions[i];
    Detection d;
    d.centroid_m(to_array(r.centroid));
    d.bbox_min_m(to_array(r.bbox_min));
    d.bbox_max_m(to_array(r.bbox_max));
    d.volume_m3(r.volume_m3);
    d.voxels(static_cast<uint32_t>(r.voxels));
    out.detections().push_back(d);
  }
  return out;
}

ProtectiveField to_protective_field(const FrameSetResult& set, const std::vector<DetectedRegion>& regions,
                                    const std::vector<int>& cameras_carved, const std::vector<int>& cameras_unseen) {
  ProtectiveField out;
  out.frame_index(set.frame_index);
  out.capture_ns(static_cast<unsigned long long>(set.capture));
  out.processed_ns(static_cast<unsigned long long>(set.processed));
  // camera ids are >= 0 (a topic's instance), and at most kMaxCarveCameras (64) carve
  for (const int id : cameras_carved) out.cameras_carved().push_back(static_cast<std::uint32_t>(id));
  for (const int id : cameras_unseen) out.cameras_unseen().push_back(static_cast<std::uint32_t>(id));
  out.occupied_voxels(static_cast<uint32_t>(set.occupied_voxels));
  out.regions_found(static_cast<uint32_t>(regions.size()));
  const std::size_t n = std::min(regions.size(), kDetectionsBound);
  out.regions().reserve(n);
  for (std::size_t i = 0; i < n; ++i) {
    FieldBox b;
    b.bbox_min_m(to_array(regions[i].bbox_min));
    b.bbox_max_m(to_array(regions[i].bbox_max));
    b.voxels(static_cast<uint32_t>(regions[i].voxels));
    out.regions().push_back(b);
  }
  return out;
}

DetectionSet to_detection_set(const ObjectDetections& d, TimeNs received) {
  DetectionSet set;
  set.capture = static_cast<TimeNs>(d.capture_ns());
  set.received = received;
  set.regions.reserve(d.detections().size());
  for (const auto& r : d.detections()) {
    DetectedRegion g;
    g.centroid = to_vec3(r.centroid_m());
    g.bbox_min = to_vec3(r.bbox_min_m());
    g.bbox_max = to_vec3(r.bbox_max_m());
    g.volume_m3 = r.volume_m3();
    g.voxels = static_cast<int>(r.voxels());
    set.regions.push_back(g);
  }
  return set;
}

TrackedObject to_tracked_object(std::uint32_t track_id, TimeNs stamp, const std::optional<TrackEstimate>& e) {
  TrackedObject msg;
  msg.track_id(track_id);
  msg.stamp_ns(static_cast<unsigned long long>(stamp));
  if (!e) return msg;
  msg.capture_ns(static_cast<unsigned long long>(e->capture));
  msg.received_ns(static_cast<unsigned long long>(e->received));
  msg.processing_lag_ms(e->processing_lag_ms());
  msg.pickup_wait_ms(e->pickup_wait_ms());
  msg.position_m(to_array(e->state.head<3>()));
  msg.velocity_m_s(to_array(e->state.tail<3>()));
  std::array<double, 36> cov;
  for (int i = 0; i < 36; ++i) cov[i] = e->covariance(i / 6, i % 6);  // row major
  msg.covariance(cov);
  msg.extent_m(to_array(e->extent));
  msg.updates(static_cast<uint32_t>(e->updates));
  msg.valid(e->valid);
  msg.fresh(e->fresh);
  return msg;
}

TrackEstimate to_track_estimate(const TrackedObject& t) {
  TrackEstimate e;
  e.stamp = static_cast<TimeNs>(t.stamp_ns());
  e.capture = static_cast<TimeNs>(t.capture_ns());
  e.received = static_cast<TimeNs>(t.received_ns());
  e.state.head<3>() = to_vec3(t.position_m());
  e.state.tail<3>() = to_vec3(t.velocity_m_s());
  for (int i = 0; i < 36; ++i) e.covariance(i / 6, i % 6) = t.covariance()[i];
  e.extent = to_vec3(t.extent_m());
  e.updates = static_cast<int>(t.updates());
  e.valid = t.valid();
  e.fresh = t.fresh();
  return e;
}

CameraInfo to_camera_info(int id, const CameraModel& m, const std::string& source, TimeNs stamp) {
  CameraInfo ci;
  const auto& k = m.intrinsics();
  ci.camera_id(static_cast<uint32_t>(id));
  ci.width(static_cast<uint32_t>(k.width));
  ci.height(static_cast<uint32_t>(k.height));
  ci.fx(k.fx);
  ci.fy(k.fy);
  ci.cx(k.cx);
  ci.cy(k.cy);
  ci.distortion(k.distortion);
  std::array<double, 9> r;
  for (int i = 0; i < 9; ++i) r[i] = m.rotation()(i / 3, i % 3);
  ci.rotation_world_to_camera(r);
  ci.translation_world_to_camera(to_array(m.translation()));
  ci.source(source);
  ci.stamp_ns(static_cast<unsigned long long>(stamp));
  return ci;
}

CameraModel to_camera_model(const CameraInfo& ci) {
  CameraIntrinsics k;
  k.width = static_cast<int>(ci.width());
  k.height = static_cast<int>(ci.height());
  k.fx = ci.fx();
  k.fy = ci.fy();
  k.cx = ci.cx();
  k.cy = ci.cy();
  k.distortion = ci.distortion();
  Mat3 r;
  for (int i = 0; i < 9; ++i) r(i / 3, i % 3) = ci.rotation_world_to_camera()[i];
  return CameraModel(k, r, to_vec3(ci.translation_world_to_camera()));
}

nlohmann::json to_json(const Alarm& a) {
  return {{"source", a.source()},
          {"topic", a.topic()},
          {"kind", a.kind()},
          {"measured", a.measured()},
          {"contract", a.contract()},
          {"count", a.count()},
          {"stamp_ns", a.stamp_ns()},
          {"detail", a.detail()},
          {"episode_start_ns", a.episode_start_ns()},
          {"episode_events", a.episode_events()},
          {"episode_worst", a.episode_worst()},
          {"episode_ended", a.episode_ended()}};
}

std::optional<CameraInfo> calibrated_camera_info(const std::string& dir, int camera_id, int width, int height,
                                                 TimeNs stamp) {
  const std::string path = calibration_path(dir, camera_id);
  if (!std::filesystem::exists(path)) return std::nullopt;
  const CameraCalibration c = read_calibration_file(path);
  if (c.camera_id != camera_id)
    throw InputError(path, "camera_id", std::to_string(c.camera_id),
                     "must be " + std::to_string(camera_id) + " (the camera this file is named for)");
  const auto& k = c.model.intrinsics();
  if (width > 0 && (k.width != width || k.height != height))
    throw InputError(path, "image_width/image_height", std::to_string(k.width) + "x" + std::to_string(k.height),
                     "must be the camera's " + std::to_string(width) + "x" + std::to_string(height) +
                         ": recalibrate after changing the resolution");
  return to_camera_info(camera_id, c.model, "calibration:" + path, stamp);
}

CalibrationPublisher::CalibrationPublisher(std::string dir, int camera_id, int width, int height,
                                           std::function<void(CameraInfo&)> publish,
                                           std::function<void(const std::string&)> fault)
    : dir_(std::move(dir)),
      id_(camera_id),
      width_(width),
      height_(height),
      publish_(std::move(publish)),
      fault_(std::move(fault)) {}

void CalibrationPublisher::poll(TimeNs now) {
  const std::string path = calibration_path(dir_, id_);
  std::error_code ec;
  const auto when = std::filesystem::last_write_time(path, ec);
  const bool exists = !ec;
  // (the file clock's epoch is not Unix's: its counts can be negative)
  const long long stamp = exists ? static_cast<long long>(when.time_since_epoch().count()) : 0;
  const bool first = !started_;
  started_ = true;
  if (!first && exists == had_file_ && stamp == stamp_) return;
  stamp_ = stamp;
  had_file_ = exists;
  if (!exists) return;  // no file (yet): nothing to publish
  try {
    auto info = calibrated_camera_info(dir_, id_, width_, height_, now);
    source_ = info->source();
    publish_(*info);
  } catch (const InputError& e) {
    if (first) throw;
    fault_(e.what());
  }
}

}  // namespace manyeyes::dds
