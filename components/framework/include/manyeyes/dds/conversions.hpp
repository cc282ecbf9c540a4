#pragma once
// Conversions between the IDL types and the core's types, in one place.
#include <array>
#include <cstdlib>
#include <functional>
#include <optional>
#include <string>

#include <nlohmann/json.hpp>

#include "Alarm.h"
#include "CameraInfo.h"
#include "JointState.h"
#include "ObjectDetections.h"
#include "ProtectiveField.h"
#include "TrackedObject.h"
#include "manyeyes/camera_model.hpp"
#include "manyeyes/occupancy_grid.hpp"
#include "manyeyes/time.hpp"
#include "manyeyes/tracker_logic.hpp"

namespace manyeyes::dds {

inline Vec3 to_vec3(const std::array<double, 3>& a) { return Vec3(a[0], a[1], a[2]); }
inline std::array<double, 3> to_array(const Vec3& v) { return {v.x(), v.y(), v.z()}; }

// ObjectDetections: the occupancy builder's regions of one frame set. The IDL bounds the
// sequence (sequence<Detection, kDetectionsBound>, idl/ObjectDetections.idl); regions beyond
// it, the smallest (regions come largest first), are left out and their number returned in
// `truncated`, for the writer to count and alarm.
constexpr std::size_t kDetectionsBound = 64;
struct FrameSetResult {
  std::uint64_t frame_index = 0;
  TimeNs capture = 0, processed = 0;
  std::size_t cameras_used = 0, occupied_voxels = 0;
};
ObjectDetections to_object_detections(const FrameSetResult& set, const std::vector<DetectedRegion>& regions,
                                      std::size_t& truncated);
// ProtectiveField: the field's regions of one frame set (the same bound; the largest are kept,
// `regions_found` says how many there were), the ids of the cameras that carved it and of
// those counted unseen (OccupancyBuilder::carve_field).
ProtectiveField to_protective_field(const FrameSetResult& set, const std::vector<DetectedRegion>& regions,
                                    const std::vector<int>& cameras_carved, const std::vector<int>& cameras_unseen);
// The tracker's input: the regions and stamps of a received ObjectDetections.
DetectionSet to_detection_set(const ObjectDetections& d, TimeNs received);

// TrackedObject: the tracker's estimate at `stamp` (none yet: an invalid sample with only the
// track id and stamp), and back.
TrackedObject to_tracked_object(std::uint32_t track_id, TimeNs stamp, const std::optional<TrackEstimate>& estimate);
TrackEstimate to_track_estimate(const TrackedObject& t);

CameraInfo to_camera_info(int id, const CameraModel& model, const std::string& source, TimeNs stamp);
CameraModel to_camera_model(const CameraInfo& info);

// The camera info a camera driver publishes: its calibration file in `dir`, if there is one
// (source "calibration:<file>"). Throws InputError for a corrupt file, a file of another
// camera, or one calibrated at another image size than the camera delivers (width/height > 0).
std::optional<CameraInfo> calibrated_camera_info(const std::string& dir, int camera_id, int width, int height,
                                                 TimeNs stamp);

// The joint state nearest in time to t (the robot as it stood at a capture), or nullptr.
template <class Container>
const JointState* nearest_joint_state(const Container& states, TimeNs t) {
  const JointState* best = nullptr;
  long long best_gap = 0;
  for (const auto& js : states) {
    const long long gap = std::llabs(static_cast<long long>(js.stamp_ns()) - static_cast<long long>(t));
    if (!best || gap < best_gap) {
      best = &js;
      best_gap = gap;
    }
  }
  return best;
}

// A camera driver's camera info: publishes the calibration file at start-up and again
// whenever the file changes (a new `manyeyes calibrate`), so the durable sample late joiners
// get is always the current calibration.
class CalibrationPublisher {
 public:
  // How often a driver looks at its calibration file (a changed file is noticed this late).
  static constexpr TimeNs kPollPeriod = 1'000'000'000;

  // `publish` is called with each new camera info; `fault` with the message when a changed
  // file cannot be used (the last good calibration stays published).
  CalibrationPublisher(std::string dir, int camera_id, int width, int height, std::function<void(CameraInfo&)> publish,
                       std::function<void(const std::string&)> fault);
  // Start-up: throws InputError for a file that cannot be used. Later calls report to fault.
  void poll(TimeNs now);
  const std::string& source() const { return source_; }

 private:
  std::string dir_;
  int id_, width_, height_;
  std::function<void(CameraInfo&)> publish_;
  std::function<void(const std::string&)> fault_;
  std::string source_;
  long long stamp_ = 0;  // the file's modification time when last read
  bool had_file_ = false;
  bool started_ = false;
};

// An alarm sample as JSON (docs/run-report.md, alarm_log).
nlohmann::json to_json(const Alarm& alarm);

}  // namespace manyeyes::dds
