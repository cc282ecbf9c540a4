#pragma once
// The cell's configuration (config/cell.yaml): geometry, cameras, objects, pipeline settings.
// Timing numbers are not here: they belong to the topic contracts in qos/.
#include <array>
#include <string>
#include <vector>

#include "manyeyes/camera_model.hpp"
#include "manyeyes/rx130.hpp"
#include "manyeyes/time.hpp"

namespace manyeyes {

// A camera of the cell. The pipeline needs only its id (its calibration comes from
// `manyeyes calibrate`); the simulator also needs where it stands and its lens, which a real
// cell's config leaves out.
struct CameraPlacement {
  int id = 0;
  bool placed = false;           // position, aim and lens given: the simulator can render it
  Vec3 position = Vec3::Zero();  // on the camera frame around the cell
  Vec3 look_at = Vec3::Zero();
  CameraIntrinsics intrinsics;
};

struct ObjectSpec {
  double radius_m = 0.035;  // the seed's 70 mm cylinder
  double height_m = 0.08;
  Vec3 start = Vec3::Zero();     // base centre at t = start of run
  Vec3 velocity = Vec3::Zero();  // straight line, mean speed (a belt)
  double brightness = 30;        // grey level of its surface
  // The belt's speed varies smoothly about |velocity| with this standard deviation (the
  // seed's runs: 0.5-3.8 mm/s); speed_seed picks the variation (see WorldModel).
  double speed_stdev_m_s = 0;
  unsigned speed_seed = 0;
  // How it moves (world_model.hpp): "belt" (the line above), "accelerating" (from `velocity`,
  // speeding up along it at acceleration_m_s2; negative slows it), or "fan" (blown about by
  // air: its velocity an Ornstein-Uhlenbeck process about `velocity` in x and y, standard
  // deviation fan_sigma_m_s, correlation time fan_tau_s, seeded by speed_seed).
  std::string motion = "belt";
  double acceleration_m_s2 = 0;
  double fan_sigma_m_s = 0;
  double fan_tau_s = 0.5;
};

struct RenderConfig {
  double noise_sigma = 2.0;    // grey levels, Gaussian sensor noise
  double gain_flicker = 0.01;  // standard deviation of each frame's gain
  unsigned seed = 1;
  int threads = 2;  // the simulated camera array renders a frame set's cameras on these
};

// `manyeyes calibrate`: the lamp visits a grid of tool positions (the seed's 64) and blinks.
struct CalibrationConfig {
  std::array<int, 3> grid{{4, 4, 4}};      // positions along x, y, z
  Vec3 box_min = Vec3(0.55, -0.45, 0.30);  // tool point, world frame (the lamp is 12 cm below)
  Vec3 box_max = Vec3(1.00, 0.45, 0.85);
  double blink_half_period_ms = 100;  // lit for this long, then dark as long
  int frames_per_state = 6;           // lit and dark frames summed per position
  int min_points = 12;                // a camera seeing fewer positions is not solved
  double max_residual_px = 1.0;       // points the fit misses by more are outliers
  double speed_m_s = 0.4;             // tool speed between positions
};

// `manyeyes collage`: the robot stands at each position while frames are taken.
struct CollageConfig {
  std::vector<Vec3> positions;  // tool points; the defaults are set by load_cell_config
  int frames_per_pose = 8;      // averaged per pose
  double margin_m = 0.02;       // the link cylinders are inflated by this when marking hidden pixels
  double speed_m_s = 0.4;
};

struct RobotConfig {
  Rx130Geometry geometry;
  Joints home{};                    // radians
  double alter_max_step_m = 0.002;  // d: the largest translation one Alter may command
  // The controller's trajectory cycle is the joint_state contract's period (it publishes its
  // state once per cycle), so it is not configured here.
  double motion_lag_ms = -1;  // simulated Δf; < 0: the contract's promised value
  // the width of Δf's range (one to two trajectory cycles; < 0: one cycle, see alter_controller.hpp)
  double motion_lag_spread_ms = -1;
  // S, the width of Δf's range, for a controller of trajectory cycle `cycle`: the configured
  // one, else one cycle
  TimeNs motion_lag_spread(TimeNs cycle) const {
    return motion_lag_spread_ms < 0 ? cycle : ms_to_ns(motion_lag_spread_ms);
  }
  // The controller model's tool speed: d may be at most this far per Alter period (d <= v Δc).
  double max_tool_speed_m_s = 1.0;
  // The supervisor (supervisor.hpp): half of its stopping blend (Paul's case 3; at least Δc),
  // and how long a protective stop's cause must be clear before the cell resumes.
  double stop_t_acc_ms = 100;
  double protective_clear_s = 1.0;
  // the longest a committed lunge may run on after its last fresh measurement: the bowl hides
  // the object for its last stretch (about 0.25 s in the Table 3.2 trials). A track lost
  // earlier in the lunge stops it.
  double max_blind_s = 0.5;
  // The motion envelope (alter_controller.hpp): the tool point's fence, above the table plane;
  // joint speed limits over one Alter period. The defaults are the project's, of the order of
  // an arm this size; set them from the arm's data sheet.
  Vec3 fence_min = Vec3(0.2, -1.0, -1.0);  // the floor is the table plane (table_height_m)
  Vec3 fence_max = Vec3(1.5, 1.0, 1.5);
  Joints joint_speed_rad_s{{3.49, 3.49, 4.45, 5.50, 6.28, 15.2}};  // 200 200 255 315 360 870 deg/s
};

struct OccupancyConfig {
  double voxel_m = 0.015;
  Vec3 bounds_min = Vec3(0.3, -0.7, 0.0);
  Vec3 bounds_max = Vec3(1.3, 0.7, 0.5);
  int min_cameras = 3;                 // cameras that must see a voxel and agree it is foreground
  int max_cameras = 12;                // cameras fused at most, the config's and those that plug in
  int diff_threshold = 25;             // |frame - background| grey levels
  double robot_margin_m = 0.04;        // voxels this close to a link cylinder are the robot
  double robot_mask_margin_m = 0.015;  // image pixels this close to a link's silhouette abstain
  int min_detection_voxels = 3;
  int threads = 1;  // threads for the per-frame-set work (differencing, voxel sweep)
  // The flat voxel -> pixel tables, every voxel swept: the benchmark's baseline and the tests'
  // reference for the block carve (occupancy_grid.hpp). Not in the file.
  bool flat_tables = false;
};

struct TrackerConfig {
  std::string model = "constant_velocity";  // or "constant_acceleration" (kalman.hpp)
  double measurement_sigma_m = 0.004;
  double accel_sigma_m_s2 = 0.15;  // constant velocity: white-acceleration noise; constant
                                   // acceleration: the initial uncertainty of the acceleration
  double jerk_sigma_m_s3 = 0.5;    // constant acceleration: white-jerk noise
  int min_updates = 5;             // before a track counts as valid
  double gate_m = 0.15;            // detections further than this from the prediction are ignored
  int reacquire_after = 10;        // measurements in a row gated out: the track is lost, start again
  // The target's size gate: a region wider or taller than this is never the target (a hand, an
  // arm reaching in). Unset in the file: from the cell's objects, 2 r + 3 voxels and h + 3 voxels
  // (here: the seed's 70 x 80 mm cylinder with 15 mm voxels).
  double target_max_width_m = 0.115;
  double target_max_height_m = 0.125;
  // A region's box is whole voxels of the occupancy grid, so the gate compares with half a
  // voxel of tolerance (set from occupancy.voxel_m at load): a region exactly at the limit,
  // 7 voxels of 15 mm against 105 mm, is in, whatever the floating point makes of 7 x 0.015.
  double size_tolerance_m = 0.0075;
  // eq. 3.1: carry the estimate from its newest capture to the present (Δl + Δk). Not in the
  // file: only the catch experiment's ablation turns it off (docs/experiments.md).
  bool predict_to_present = true;
};

struct CommanderConfig {
  double hover_height_m = 0.30;        // tool above the object's top while following
  double follow_s = 1.5;               // stable following before the lunge
  double rim_clearance_m = 0.004;      // bowl rim above the table at the end of the lunge
  std::string strategy = "predicted";  // or "measured"
  std::string lunge_steps = "eq_3_5";  // N from (3.5), or "smallest" (see lunge.hpp)
  // the lunge waits (following on) until the track's covariance, carried to the impact time,
  // gives at most this standard deviation on each horizontal axis. The filter's covariance is
  // pessimistic (its process noise covers more than a belt does): its steady-state velocity
  // sigma is 13-14 mm/s (computed), about 10-13 mm over a 0.7-0.9 s lunge, 24-29 mm/s after five
  // updates; the last plans of Table 3.2 runs carried 11-52 mm (measured). One coasting without
  // measurements grows past this limit.
  double max_impact_sigma_m = 0.05;
  // While following, the tool waits this far (horizontally) from the object: a task's approach
  // (the scoop comes in from the side; TaskConfig). The lunge goes to the object itself.
  Vec3 approach_offset = Vec3::Zero();
  // Paul's transitions in the Alter stream (trajectory.hpp blended_steps): every replan leaves
  // the goal's present velocity by case 2 and every plan ends at rest by case 3, each blend
  // 2 t_acc long (at most half the plan). 0: the seed's constant steps Δd, a velocity step at
  // every replan and at every goal.
  double blend_t_acc_s = 0.008;
};

// A simulated intruder (world_model.hpp): an arm-sized body, upright, that comes in from
// `from` towards `to` at `speed`, stays `dwell_s`, and goes back out the same way. The
// occupancy builder sees it like anything else; nothing in the pipeline is told of it.
struct IntruderSpec {
  bool set = false;
  double enter_s = 2.5;            // seconds after the world's start it leaves `from`
  double speed_m_s = 1.6;          // ISO/TS 15066's approach speed of a person
  Vec3 from = Vec3(0.9, -1.6, 0);  // base centre, outside the protective field (x, y; z below)
  Vec3 to = Vec3(0.9, -0.7, 0);    // where it stops (x, y)
  double dwell_s = 1.0;
  double radius_m = 0.05;  // a forearm and hand
  double length_m = 0.45;
  double bottom_z_m = 0.25;  // its lowest point above the table plane
};

// The protective field (separation.hpp, docs/safety.md): a coarse visual hull of the whole
// cell, carved from the same difference images as the occupancy grid, in which the robot's
// supervisor measures how close anything that is neither the arm nor a part comes to the arm.
struct ProtectiveFieldConfig {
  bool enabled = true;
  double voxel_m = 0.05;
  Vec3 bounds_min = Vec3(-0.8, -1.4, 0.0);
  Vec3 bounds_max = Vec3(2.0, 1.4, 1.0);
  int min_cameras = 3;
  int min_region_voxels = 2;
  double robot_margin_m = 0.09;  // field voxels this close to a link are the arm (>= half a voxel diagonal)
  double human_speed_m_s = 1.6;  // ISO/TS 15066 speed and separation monitoring, v_h
};

// A dynamic task (docs/capability.md): where the tool waits while it follows, and the region
// of the tool centre about the object's centre at touchdown that succeeds.
//   catch: the bowl comes down over the object: a disc, tool_radius - object radius;
//   scoop: approaches low from the side and comes down with its mouth around the object, then
//          lifts it: a box, width/2 - r across the belt (x), length/2 - r along it (y);
//   trap:  a cover comes down and pins the object before its centre crosses exit_y_m: a disc,
//          cover_radius - r, and the touchdown before the exit.
struct TaskConfig {
  std::string name;
  std::string shape = "disc";           // disc or box
  double radius_m = 0;                  // disc: the tool's inner radius (catch: robot.geometry.tool_radius_m)
  double width_m = 0, length_m = 0;     // box: the mouth across (x) and along (y) the belt
  double hover_height_m = 0.30;         // the tool above the object's top while following
  Vec3 approach_offset = Vec3::Zero();  // the hover point's horizontal offset from the object
  double exit_y_m = 1e9;                // trap: the touchdown must come before the object's centre passes this y
};

// The end effector's mount (flexible_tool.hpp): rigid, or a spring-mounted tool whose tip sways
// horizontally about the flange (natural frequency, damping ratio) and whose compliant rim
// rides over the object's edge and recentres it by up to max_deflection_m (the tolerance widens).
struct EffectorConfig {
  std::string kind = "rigid";  // or flexible
  double natural_hz = 5.0;
  double damping_ratio = 0.2;
  double max_deflection_m = 0.008;
};

// Where the tool's centre may be about the object's at the touchdown for the task to succeed:
// a disc of the tool's radius less the object's, or a box of the mouth's half-widths less it,
// widened by a flexible rim's deflection. The simulator's success test and the capability
// model both use it.
struct TaskRegion {
  bool box = false;
  double half_x_m = 0, half_y_m = 0;  // a disc: its radius, twice
  bool contains(double ex, double ey) const;
};
TaskRegion task_region(const TaskConfig& task, double object_radius_m, const EffectorConfig& effector);

struct CellConfig {
  std::string source_file;
  std::vector<CameraPlacement> cameras;
  std::vector<ObjectSpec> objects;
  RenderConfig render;
  RobotConfig robot;
  OccupancyConfig occupancy;
  TrackerConfig tracker;
  CommanderConfig commander;
  CalibrationConfig calibration;
  CollageConfig collage;
  ProtectiveFieldConfig field;
  IntruderSpec intruder;
  std::vector<TaskConfig> tasks;     // catch, scoop, trap (defaults from the robot's bowl)
  EffectorConfig flexible_effector;  // the flexible mount's parameters (the rigid one has none)
  double demo_duration_s = 7.0;
  double table_height_m = 0.0;

  // The protective field as a grid: its voxels and bounds, the occupancy's other settings.
  OccupancyConfig field_grid() const;
  // The true models (simulation); throws InputError for a camera without a placement.
  std::vector<CameraModel> camera_models() const;
  CameraModel true_model(int camera_id) const;
  const CameraPlacement* camera(int camera_id) const;
  // The task of that name; throws InputError listing the tasks when there is none.
  const TaskConfig& task(const std::string& name) const;
};

// Parses and validates; throws InputError naming the file, field, value and allowed range.
// Unknown keys are an error.
CellConfig load_cell_config(const std::string& path);

}  // namespace manyeyes
