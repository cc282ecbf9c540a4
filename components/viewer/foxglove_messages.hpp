#pragma once
// The workcell's samples as the Foxglove schemas viewers draw (foxglove.RawImage,
// CompressedImage, CameraCalibration, FrameTransforms, SceneUpdate, Log), JSON-encoded with
// JSON schemas of our own writing. Pure conversion: no DDS, no sockets. The live bridge and
// `manyeyes export --foxglove` both use it, so a live cell and a recording look the same.
//
// Frames: `world` is the cell's frame (the robot base at its origin, z up); `camera_<id>` is
// each camera's optical frame (x right, y down, z forward: OpenCV's, which Foxglove expects);
// `tool` is the bowl's rim centre with z out of the bowl.
#include <atomic>
#include <cstdint>
#include <deque>
#include <functional>
#include <map>
#include <mutex>
#include <optional>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "Alarm.h"
#include "CameraFrame.h"
#include "CameraInfo.h"
#include "JointState.h"
#include "ObjectDetections.h"
#include "OccupancyMap.h"
#include "SimTruth.h"
#include "TrackedObject.h"
#include "manyeyes/rx130.hpp"
#include "manyeyes/time.hpp"

namespace manyeyes::viewer {

inline constexpr const char* kWorldFrame = "world";
inline constexpr const char* kToolFrame = "tool";
std::string camera_frame_id(std::uint32_t camera_id);

struct ImageOptions {
  bool jpeg = true;       // foxglove.CompressedImage (JPEG) or foxglove.RawImage (mono8)
  int downscale = 2;      // 1, 2, 4 or 8: every side divided by it (INTER_AREA)
  int jpeg_quality = 80;  // 1-100
};
// Throws std::invalid_argument naming the field, value and allowed range.
void check(const ImageOptions& o);

// The Foxglove channels' topic names and schemas
namespace channel {
std::string image(std::uint32_t camera_id);        // /camera_<id>/image
std::string calibration(std::uint32_t camera_id);  // /camera_<id>/calibration
inline constexpr const char* kTransforms = "/tf";
inline constexpr const char* kOccupancy = "/scene/occupancy";
inline constexpr const char* kDetections = "/scene/detections";
inline constexpr const char* kField = "/scene/field";  // the protective field's regions
inline constexpr const char* kRobot = "/scene/robot";
inline constexpr const char* kTrack = "/scene/track";
inline constexpr const char* kTruth = "/scene/truth";
inline constexpr const char* kAlarms = "/alarms";
}  // namespace channel

// A JSON schema of one of the Foxglove schemas used here ("foxglove.RawImage", ...), as text.
// Throws std::invalid_argument for another name.
const std::string& json_schema(const std::string& schema_name);
const char* image_schema_name(const ImageOptions& o);

nlohmann::json timestamp(TimeNs t);

// Each conversion returns nothing for a sample that is not well formed (sizes that disagree,
// a map that does not parse): the caller counts it.
std::optional<nlohmann::json> image(const CameraFrame& f, const ImageOptions& o);
std::optional<nlohmann::json> camera_calibration(const CameraInfo& info, const ImageOptions& o);
// world -> camera_<id>: the camera's pose in the world, from its extrinsics (world to camera)
nlohmann::json camera_transform(const CameraInfo& info);
nlohmann::json tool_transform(TimeNs stamp, const Pose& tool);
nlohmann::json frame_transforms(const std::vector<nlohmann::json>& transforms);

struct OccupancyScene {
  nlohmann::json update;  // foxglove.SceneUpdate
  std::size_t cubes = 0, occupied = 0;
  bool truncated = false;  // more occupied voxels than max_cubes: the rest are not drawn
};
std::optional<OccupancyScene> occupancy_scene(const OccupancyMap& map, std::size_t max_cubes);
nlohmann::json detections_scene(const ObjectDetections& d);
// The arm's six links as cylinders (the base column to the bowl, which is the sixth), the
// commanded goal as a small sphere.
nlohmann::json robot_scene(const JointState& js, const Rx130Kinematics& kinematics);
// The track: its position, the 3-sigma ellipsoid of its position covariance (axes along the
// covariance's eigenvectors) and its velocity as an arrow of 0.5 s.
nlohmann::json track_scene(const TrackedObject& t);
nlohmann::json truth_scene(const SimTruth& truth);
nlohmann::json alarm_log(const Alarm& a);

std::string base64(const std::uint8_t* data, std::size_t size);

}  // namespace manyeyes::viewer

namespace manyeyes::viewer {

// Turns workcell samples (their CDR bytes, as on the wire or recorded) into the Foxglove
// channels above, each at most at its rate (by the samples' own stamps, so a recording
// converts as the live cell does). Used by the live bridge and by `export --foxglove`.
class FoxgloveConverter {
 public:
  struct Options {
    ImageOptions image;
    double image_hz = 10;   // per camera
    double scene_hz = 10;   // the occupancy map's cubes
    double motion_hz = 30;  // the robot, the track, the truth, the transforms
    std::size_t max_cubes = 20000;
  };
  // Throws std::invalid_argument naming the option, its value and the allowed range.
  static void check(const Options& o);

  struct ChannelInfo {
    std::string topic, schema_name;
  };
  struct Output {
    const ChannelInfo* channel = nullptr;
    TimeNs stamp = 0;
    nlohmann::json message;
    bool latched = false;  // sent again to each new viewer (calibrations come rarely)
  };
  struct Counts {
    long published = 0, throttled = 0, malformed = 0;
    std::string last_malformed;
  };

  FoxgloveConverter(Options options, const Rx130Geometry& robot, const std::vector<std::uint32_t>& cameras);
  // What the converter takes a sample of `type` on `topic` for: its type, except the protective
  // field, which shares ObjectDetections with the detections and is drawn on its own channel.
  static std::string sample_kind(const std::string& topic, const std::string& type);
  const std::vector<ChannelInfo>& channels() const { return channels_; }

  // Which of a sample's channels are due now: wanted (the bridge: a client subscribes) and
  // past their rate's period since the last one sent. It counts the rest as throttled. Cheap
  // and nothing decoded: the bridge asks it on the publisher's thread, before queueing a copy.
  // `camera`: the camera of a frame's or an info's topic (a frame without one is not shown).
  struct Admission {
    std::vector<std::size_t> channels;
    bool update_state = false;  // a camera info: its transform is kept for /tf
    bool any() const { return update_state || !channels.empty(); }
  };
  Admission admit(const std::string& type_name, TimeNs stamp, const std::function<bool(const ChannelInfo&)>& wanted,
                  std::optional<std::uint32_t> camera = std::nullopt);
  // Converts one sample (its CDR bytes) of workcell type `type_name` stamped `stamp` for the
  // channels admitted. Thread-safe.
  void convert(const std::string& type_name, const std::vector<std::uint8_t>& bytes, TimeNs stamp,
               const Admission& admitted, const std::function<void(Output&&)>& emit);
  // Both at once (the export).
  void convert(const std::string& type_name, const std::vector<std::uint8_t>& bytes, TimeNs stamp,
               const std::function<bool(const ChannelInfo&)>& wanted, const std::function<void(Output&&)>& emit,
               std::optional<std::uint32_t> camera = std::nullopt);
  // Told of each sample that cannot be shown (counted too): the bridge alarms it.
  std::function<void(const ChannelInfo&, const std::string& why)> on_malformed;
  // Per channel topic
  std::map<std::string, Counts> counts() const;
  long occupancy_truncated() const;

 private:
  // `last` and `throttled` are atomics: admit() runs on publishers' threads (a real-time task
  // among them) and takes no lock a lower-priority worker may hold.
  struct State {
    double period_ns = 0;
    std::atomic<TimeNs> last{0};
    std::atomic<long> throttled{0};
    Counts counts;  // the rest: mutex_
  };
  std::size_t add(const std::string& topic, const char* schema, double hz);
  bool due(std::size_t c, TimeNs stamp, const std::function<bool(const ChannelInfo&)>& wanted);
  void bad(std::size_t c, const std::string& why);
  void emit_to(std::size_t c, TimeNs stamp, nlohmann::json message, const std::function<void(Output&&)>& emit,
               bool latched = false);

  Options opt_;
  Rx130Kinematics kinematics_;
  std::vector<ChannelInfo> channels_;  // stable: Outputs point into it
  mutable std::mutex mutex_;
  std::deque<State> state_;  // one per channel (a deque: atomics do not move)
  std::map<std::uint32_t, std::pair<std::size_t, std::size_t>> camera_;  // image, calibration channel
  std::map<std::uint32_t, nlohmann::json> camera_transforms_;
  std::optional<nlohmann::json> tool_transform_;
  std::size_t tf_ = 0, occupancy_ = 0, detections_ = 0, field_ = 0, robot_ = 0, track_ = 0, truth_ = 0, alarms_ = 0;
  long occupancy_truncated_ = 0;
};

}  // namespace manyeyes::viewer
