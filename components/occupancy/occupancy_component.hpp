#pragma once
#include <condition_variable>
#include <deque>
#include <map>
#include <mutex>
#include <thread>

#include <octomap/OcTree.h>

#include "CameraFramePubSubTypes.h"
#include "CameraInfoPubSubTypes.h"
#include "JointStatePubSubTypes.h"
#include "ObjectDetectionsPubSubTypes.h"
#include "OccupancyMapPubSubTypes.h"
#include "manyeyes/collage.hpp"
#include "manyeyes/dds/component.hpp"
#include "manyeyes/occupancy_builder.hpp"

namespace manyeyes {

// The occupancy builder: gathers each frame set (frames sharing one capture stamp),
// differences every frame against its camera's background (the collage from `manyeyes
// collage`: pixels it never revealed abstain), carves the visual hull, removes
// the robot, and publishes the connected regions as detections stamped with the capture time.
//   in:  camera_frame and camera_info (the calibration) of every camera in the cell config,
//        joint_state
//   out: object_detections (per frame set), occupancy_map (OctoMap, its contract's period)
// Pixels where the robot (inflated by robot_margin) may be seen are marked unknown in each
// mask, so a camera abstains there instead of voting.
// A frame set is processed when every live camera has delivered, or when a newer set starts
// and this one has at least min_cameras frames; otherwise it is dropped and counted. Frames
// of a camera whose calibration (camera info) has not arrived or whose table is still being
// built are counted and alarmed, never fused: a set of them is no evidence of an empty cell.
class OccupancyComponent final : public dds::Component {
 public:
  OccupancyComponent(dds::Node& node, const dds::RunContext& run);
  ~OccupancyComponent() override;
  nlohmann::json report() const override;

 private:
  struct Slot {
    int camera_id = 0;
    bool calibrated = false;
    bool background_loaded = false;  // handed to the builder
    bool background_missing_raised = false;
    long frames_uncalibrated = 0;  // frames that came before the camera's info (not fused)
    std::string info_source;      // the camera info's source (its calibration file)
    std::string background_file;  // the collage image in use
    TimeNs last_frame = 0;
    bool live = false;  // calibrated and delivering: part of the fusion
  };
  struct TableJob {
    std::size_t slot;
    CameraModel model;
  };
  struct FrameSet {
    TimeNs capture = 0;
    std::uint64_t index = 0;
    std::vector<cv::Mat> frames;  // per slot; empty = not delivered
    int count = 0;
  };
  void on_frame(std::size_t slot, CameraFrame& f, const dds::SampleMeta& meta);
  void on_info(std::size_t slot, CameraInfo& info);
  void release_ready(std::uint64_t newest);  // caller holds mutex_
  void work();
  void process(FrameSet& set);
  std::optional<CollageImages> load_background(Slot& s);  // nothing when not (yet) available
  void publish_map(TimeNs now);
  void build_tables();  // the table builder thread: camera info -> voxel table, off the hot path

  dds::Node& node_;
  dds::RunContext run_;
  Rx130Kinematics kinematics_;
  OccupancyBuilder builder_;
  std::vector<Slot> slots_;
  dds::Writer<ObjectDetections>& detections_;
  dds::Writer<OccupancyMap>& map_;
  TimeNs frame_period_;

  std::mutex grid_mutex_;     // builder_ (its look-up tables change when a camera is calibrated)
  mutable std::mutex mutex_;  // slots_, pending_, ready_, joints_
  std::condition_variable cv_;
  std::map<std::uint64_t, FrameSet> pending_;
  std::deque<FrameSet> ready_;
  std::deque<JointState> joints_;
  bool stopping_ = false;
  std::thread worker_;

  std::mutex table_mutex_;
  std::condition_variable table_cv_;
  std::deque<TableJob> table_jobs_;
  std::thread table_builder_;
  double table_build_ms_max_ = 0;
  long tables_built_ = 0;

  mutable std::mutex result_mutex_;
  std::vector<std::int32_t> last_occupied_;  // voxel indices, ascending
  TimeNs last_capture_ = 0;
  // the map: a persistent OcTree fed only the voxels that changed since the last map
  std::unique_ptr<octomap::OcTree> tree_;
  std::vector<std::int32_t> in_tree_;
  long map_nodes_updated_ = 0, maps_published_ = 0;

  double budget_ms_;                // object_detections' latency budget: capture to detections written
  double joint_state_deadline_ms_;  // a joint state further from a capture cannot mask the arm
  long sets_processed_ = 0, sets_incomplete_ = 0, sets_dropped_ = 0, frames_bad_ = 0, over_budget_ = 0;
  long cameras_joined_ = 0, cameras_dropped_ = 0;
  long regions_truncated_ = 0;  // regions left out of ObjectDetections by the IDL bound
  double carve_ms_sum_ = 0, carve_ms_max_ = 0;
};

}  // namespace manyeyes
