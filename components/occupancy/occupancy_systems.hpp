#pragma once
// The occupancy builder as three systems of one component, linked in-process:
//
//   camera_info[id] --> TableBuilder --(table built)--> Carver --(camera ready)--> FrameSetAssembler
//   camera_frame[id], joint_state --> FrameSetAssembler --(frame set, queued)--> Carver
//   Carver --> object_detections (per frame set), occupancy_map (its contract's period)
//
// The assembler gathers each frame set (frames sharing one frame index). A set is released
// when every live camera has delivered, or when two newer sets have begun and it has at least
// min_cameras frames; otherwise it is dropped and counted. A camera is live while the carver has
// its voxel table and it delivered (calibrated or not yet) within three frame periods: a camera
// that has been delivering joins the moment its table is ready, one that has not yet delivered
// (a process just started) joins with its first frame. (So a cell whose tables are all ready
// before any frame, as an experiment's, drops its first set: its first frame's camera is then
// the only live one.) A released set carries the
// joint state nearest its capture among those received by then (the robot as it stood): with
// none within the joint_state deadline the arm cannot be masked, and the set is dropped.
// Cameras plug in: besides the config's, any camera id whose writers show up on the bus joins,
// up to occupancy.max_cameras (beyond: camera_refused). Its camera info gives it a slot (the
// config's cameras hold slots 0..n-1 in config order), and its frames are fused once the
// carver has its table. Each camera id has one owner at a time, the writer whose frames (and
// camera info) are in use: a second writer delivering while the owner still delivers (its
// frames within three frame periods; its camera info while the owner is matched) is refused,
// and alarmed naming both (duplicate_camera). A writer that took over from a silent owner (a
// camera killed and restarted) is its new owner.
// The table builder turns each camera info into its voxel -> pixel table off the carve's path.
// The carver differences every frame against its camera's background (the collage: pixels it
// never revealed abstain), marks where the arm may be seen as unknown, carves the visual hull,
// removes the robot and publishes the connected regions stamped with the capture time; then
// it carves the protective field (a coarse hull of the whole cell) from the same masks and
// publishes its regions the same way (protective_field).
#include <cstdint>
#include <deque>
#include <map>
#include <memory>
#include <optional>
#include <set>
#include <string>
#include <vector>

#include <octomap/OcTree.h>
#include <opencv2/core.hpp>

#include "manyeyes/cell_config.hpp"
#include "manyeyes/collage.hpp"
#include "manyeyes/dds/contracts.hpp"
#include "manyeyes/occupancy_builder.hpp"
#include "manyeyes/rx130.hpp"
#include "manyeyes/systems/ports.hpp"
#include "manyeyes/systems/system.hpp"
#include "manyeyes/tick_timing.hpp"

namespace manyeyes {

// A frame set the assembler released: per slot its frame (empty: not delivered), and the
// robot's joints nearest the capture.
struct AssembledFrameSet {
  std::uint64_t index = 0;
  TimeNs capture = 0;
  std::vector<cv::Mat> frames;
  int count = 0;
  bool complete = false;
  Joints joints{};
  TimeNs joints_stamp = 0;
};
// A camera's voxel table, built (shared: the carver moves the table out of it).
struct CameraTableBuilt {
  std::size_t slot = 0;
  int camera_id = 0;
  CameraModel model;
  std::shared_ptr<CameraTable> table;
  std::shared_ptr<CameraTable> field_table;  // the protective field's (none when it is off)
  std::string source;                        // the camera info's source (its calibration file)
  double build_ms = 0;
};
// The carver has installed a camera's table: its frames count from now on.
struct CameraReady {
  std::size_t slot = 0;
  int camera_id = 0;
  std::string source;
};

namespace ports {
inline constexpr systems::Port<AssembledFrameSet> kFrameSet{"occupancy.frame_set", "AssembledFrameSet", nullptr};
inline constexpr systems::Port<CameraTableBuilt> kCameraTable{"occupancy.camera_table", "CameraTableBuilt", nullptr};
inline constexpr systems::Port<CameraReady> kCameraReady{"occupancy.camera_ready", "CameraReady", nullptr};
}  // namespace ports

struct AssemblerReport {
  struct Camera {
    int id = 0;
    bool configured = true;  // listed in the config (false: it plugged in)
    std::string camera_info;
    long frames_uncalibrated = 0;
    long frames_refused_duplicate = 0;  // from a second writer of this camera id
    long owner_changes = 0;             // a new writer took over from a silent one (a restart)
    TimeNs first_frame = 0;             // its first frame received (this host's clock)
    TimeNs first_fused = 0;             // when the first frame set with its frame was released
    double join_ms() const { return first_fused ? ns_to_ms(first_fused - first_frame) : -1.0; }
  };
  std::vector<Camera> cameras;  // the config's, then the others in the order they came
  long frame_sets_released = 0, frame_sets_incomplete = 0, frame_sets_dropped = 0;
  long frames_malformed = 0;  // a wrong id or size; stamps stale, ahead of the clock, going back or off their set
  long joint_states_malformed = 0;
  long frames_copied = 0;  // into a set: the assembler's one copy of each frame it fuses
  long cameras_joined = 0, cameras_dropped = 0, robot_pose_unknown = 0, cameras_refused = 0;
  int max_cameras = 0;
  DurationHistogram capture_to_reception;     // each frame fused: its reception here - its capture stamp
  DurationHistogram capture_to_set_released;  // each frame set handed to the carver - its capture stamp
  nlohmann::json to_json() const;
};

// The assembler's timing: Δs (the camera_frame period) and the joint_state deadline.
struct AssemblerTiming {
  TimeNs frame_period = 0;
  double joint_state_deadline_ms = 0;
  TimeNs clock_tolerance = 0;  // how far ahead of this clock a frame's or joint state's stamp may be
  TimeNs frame_max_age = 0;    // the oldest capture worth a set: the track's lease (the tracker refuses older sets)
  static AssemblerTiming from(const dds::ContractSet& contracts);
};

class FrameSetAssembler final : public systems::System {
 public:
  FrameSetAssembler(const CellConfig& cell, const AssemblerTiming& timing);
  AssemblerReport typed_report() const { return report_; }
  nlohmann::json report() const override { return report_.to_json(); }
  // The cameras' last captures, the open sets' and the joint states' stamps move with the step.
  void on_clock_step(TimeNs step, TimeNs now) override;

 private:
  struct Camera {
    int id = 0;
    std::optional<std::size_t> slot;  // from the carver's camera_ready
    bool calibrated = false;          // the carver has its table
    TimeNs last_frame = 0;            // the latest valid frame's capture
    std::uint64_t last_index = 0;     // and its frame_index
    bool index_known = false;         // last_index is of this clock (not before a step, nor none yet)
    bool live = false;
    std::uint64_t owner = 0;  // the writer whose frames are taken
    TimeNs owner_last = 0;    // its latest frame's reception
    std::set<std::uint64_t> duplicates_alarmed;
    std::size_t report = 0;  // its entry in report_.cameras
  };
  struct Pending {
    TimeNs capture = 0;
    std::vector<cv::Mat> frames;  // by slot
    int count = 0;
  };
  bool admit(int camera_id);
  Camera& camera(int camera_id, bool configured = false);  // its state, made on first use
  void on_frame(int camera_id, const PlainCameraFrame& f, const systems::Receipt& r);
  void on_joint_state(const JointState& js, TimeNs reception);
  // A camera that delivered nothing valid for this many frame periods is dropped from the sets.
  static constexpr int kLivePeriods = 3;
  void release_ready(std::uint64_t newest);
  void release(std::uint64_t index, Pending& set, bool complete);
  std::map<int, Camera> cameras_;  // by camera id: admitted
  std::vector<int> slot_camera_;   // slot -> camera id (-1: none yet)
  int max_cameras_;
  std::map<std::uint64_t, Pending> pending_;
  std::deque<JointState> joints_;  // the latest, for the arm at each capture
  int min_cameras_;
  TimeNs frame_period_;
  TimeNs clock_tolerance_, frame_max_age_;
  double joint_state_deadline_ms_;  // a joint state further from a capture cannot mask the arm
  systems::Output<AssembledFrameSet> out_;
  AssemblerReport report_;
};

// Why a camera info cannot be used for camera `camera_id` (its topic's), or nothing: the field,
// the value and the allowed range, as a malformed_sample alarm's detail.
std::optional<std::string> camera_info_refusal(const CameraInfo& ci, int camera_id);

class TableBuilder final : public systems::System {
 public:
  // recheck: how often a camera info held back from a second writer is looked at again (Δs)
  TableBuilder(const CellConfig& cell, TimeNs recheck);
  nlohmann::json report() const override;

 private:
  struct Camera {
    std::size_t slot = 0;
    std::uint64_t owner = 0;  // the writer of the camera info in use
    std::optional<CameraInfo> in_use;
    std::optional<std::pair<CameraInfo, std::uint64_t>> held;  // from another writer while the owner is matched
  };
  bool admit(int camera_id);
  void on_info(int camera_id, const CameraInfo& ci, const systems::Receipt& r);
  void build(int camera_id, Camera& cam, const CameraInfo& ci);
  void recheck_held();
  OccupancyGrid grid_;
  std::optional<OccupancyGrid> field_;
  systems::Output<CameraTableBuilt> out_;
  std::map<int, Camera> cameras_;
  int max_cameras_;
  long built_ = 0, refused_ = 0, unchanged_ = 0, held_ = 0, cameras_refused_ = 0;
  double build_ms_max_ = 0;
};

struct CarverReport {
  struct Camera {
    int id = 0;
    std::string background;  // the collage image in use
  };
  std::vector<Camera> cameras;
  std::array<int, 3> grid{};
  double voxel_m = 0;
  long frame_sets_processed = 0, frame_sets_over_budget = 0, regions_truncated = 0;
  std::array<int, 3> field_grid{};  // the protective field's (0: off)
  double field_voxel_m = 0, field_ms_max = 0;
  int threads = 1;
  long maps_published = 0, map_nodes_updated = 0;
  double carve_ms_mean = 0, carve_ms_max = 0;
  // each frame set, from its capture stamp: the carve done (Δu's end) and the detections written
  DurationHistogram capture_to_carve_start, capture_to_carve_done, capture_to_detections_written;
  nlohmann::json to_json() const;
};

// The carver's timing: the object_detections budget and the occupancy_map period.
struct CarverTiming {
  double budget_ms = 0;
  TimeNs map_period = 0;
  static CarverTiming from(const dds::ContractSet& contracts);
};

class Carver final : public systems::System {
 public:
  // collage_dir: where background_<id>.png and revealed_<id>.png are (manyeyes collage).
  Carver(const CellConfig& cell, const CarverTiming& timing, std::string collage_dir);
  CarverReport typed_report() const;
  nlohmann::json report() const override { return typed_report().to_json(); }

 private:
  void install(const CameraTableBuilt& t);
  void grow(std::size_t slots);
  void carve(const AssembledFrameSet& set);
  void load_backgrounds(const AssembledFrameSet& set);
  void publish_map(TimeNs now);
  std::vector<int> camera_ids_;       // by slot (-1: none yet)
  std::vector<cv::Size> image_size_;  // by slot: its calibration's
  std::string collage_dir_;
  Rx130Kinematics kinematics_;
  OccupancyBuilder builder_;
  CarveResult result_, field_result_;  // the last set's, reused (their scratch too)
  std::vector<std::string> background_file_;
  std::vector<bool> background_alarmed_;
  double budget_ms_;  // object_detections' latency budget: capture to detections written
  systems::Output<ObjectDetections> detections_;
  std::optional<systems::Output<ProtectiveField>> field_;  // the protective field, when on
  std::vector<int> field_carved_, field_unseen_;             // camera ids, kept between sets
  systems::Output<OccupancyMap> map_;
  systems::Output<CameraReady> ready_;
  std::vector<std::int32_t> last_occupied_;  // voxel indices, ascending
  TimeNs last_capture_ = 0;
  // the map: a persistent OcTree fed only the voxels that changed since the last map
  std::unique_ptr<octomap::OcTree> tree_;
  std::vector<std::int32_t> in_tree_;
  CarverReport report_;
  double carve_ms_sum_ = 0;
};

}  // namespace manyeyes
