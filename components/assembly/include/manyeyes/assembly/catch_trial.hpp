#pragma once
// One run of the seed's catch experiment (Table 3.2) on a simulated clock: the pipeline's own
// classes, stepped in time order with no DDS and no threads, so a seed gives the same run
// every time and a run takes less than its simulated time.
//
//   the live cell's own systems on the discrete-event executor, with the trial's timing:
//   world (belt-dragged cylinder) -> camera array (the robot, bowl and object as each camera
//   sees them, noise and flicker) -> frame-set assembler and carver on the measured
//   calibration and collage -> tracker every Δq -> commander every Δc (follow, then the lunge
//   of eqs. 3.1-3.7) -> controller (16 ms trajectory cycle, motion lag Δf) -> the arm the
//   cameras render next.
//
// The sensing lag Δl is applied per frame set by a lag model (the transport of the frames): the seed's prototype
// (frames go through the consecutive-double-buffered pipeline of the timing model: 23 Hz, Δl about 151 ms) or ours
// (every frame set, Δl = the object_detections latency budget). Caught: when the bowl touches down its centre is within
// (bowl radius - object radius) of the object's.
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>
#include <opencv2/core.hpp>

#include "manyeyes/camera_model.hpp"
#include "manyeyes/cell_config.hpp"
#include "manyeyes/lunge.hpp"
#include "manyeyes/occupancy_grid.hpp"
#include "manyeyes/scene_renderer.hpp"
#include "manyeyes/supervisor.hpp"
#include "manyeyes/time.hpp"

namespace manyeyes {

// kMeasured: the real-time runs over DDS, whose lags are the live pipeline's own (live_trial.hpp).
enum class LagModel { kSeed, kOurs, kMeasured };
const char* to_string(LagModel m);

// The timing terms of one run (nominal values come from the contracts; see catch_experiment).
struct TrialTiming {
  TimeNs frame_period = 0;         // Δs, camera_frame period
  TimeNs tracking_period = 0;      // Δq, tracked_object period
  TimeNs control_period = 0;       // Δc, alter_command period
  TimeNs controller_cycle = 0;     // the trajectory cycle, joint_state period (16 ms)
  TimeNs truth_period = 0;         // the world's, sim_truth period
  TimeNs motion_lag = 0;           // Δf of the simulated controller (and the lunge's assumption)
  TimeNs planned_motion_lag = -1;  // the Δf the commander plans with (< 0: motion_lag; an ablation sets another)
  TimeNs joint_state_deadline = 0;
  LagModel lags = LagModel::kSeed;
  TimeNs our_processing_lag = 0;  // ours: Δl of every frame set
  // the robot's supervisor, from the contracts at their own periods: a trial with another Δq
  // or Δf carries the tracked_object deadline and lease in the same ratio to Δq, and Δf_max
  // with its Δf (trial_supervisor in catch_trial.cpp)
  SupervisorTiming supervisor;
  TimeNs supervisor_tracking_period = 0;  // the Δq `supervisor` was read at
  TimeNs supervisor_status_period = 0;    // supervisor_status period
  TimeNs supervisor_status_deadline = 0;  // supervisor_status deadline (the commander's lease on it)
};

// What every run of an experiment shares: the simulator's cameras (truth, for rendering) and
// the pipeline's (measured calibration and collage), with each camera's voxel table built once.
class CatchCell {
 public:
  struct Camera {
    int id = 0;
    // the truth: renders the images. Shared by the runs of every job, so only its thread-safe
    // render_full is reachable (the incremental render() draws on the renderer's own canvas).
    std::unique_ptr<const SceneRenderer> renderer;
    CameraModel measured;  // the calibration file's model: the pipeline's
    CameraTable table;
  };
  // Reads <calibration>/camera_<id>.yaml and the collage for every simulated camera of the
  // config; throws InputError naming the file when one is missing or bad.
  CatchCell(const CellConfig& cell, const std::string& calibration_dir, const std::string& collage_dir);
  const CellConfig& cell() const { return cell_; }
  const std::vector<Camera>& cameras() const { return cameras_; }
  const std::string& collage_dir() const { return collage_dir_; }  // the carver reads the collage there

 private:
  CellConfig cell_;
  std::string collage_dir_;
  std::vector<Camera> cameras_;
};

struct CatchTrialSpec {
  double speed_m_s = 0.09;         // the belt's mean speed (along +y)
  double speed_stdev_m_s = 0.002;  // its variation
  unsigned seed = 1;               // speed variation and sensor noise
  int cameras = 0;                 // the first this many cameras (0: all)
  TrialTiming timing;
  std::string tracker_model;    // "constant_velocity" or "constant_acceleration" (empty: the config's)
  std::string strategy;         // "predicted" or "measured" (empty: the config's)
  std::string lunge_steps;      // "eq_3_5" or "smallest" (empty: the config's)
  double max_s = 12.0;          // simulated time before the run is given up
  double startup_s = 0;         // time the pipeline takes to start (a live cell's discovery), added
                                // to the object's approach so the lunge still comes down in the cell
  std::string task = "catch";   // the cell's task (TaskConfig): catch, scoop or trap
  std::string motion = "belt";  // the object's motion (ObjectSpec): belt, accelerating or fan
  double acceleration_m_s2 = 0;
  double fan_sigma_m_s = 0, fan_tau_s = 0.5;
  bool flexible = false;                  // the cell's flexible_effector instead of the rigid mount
  bool plan_without_sensing_lag = false;  // ablation: the tracker does not carry its estimate over Δl + Δk (3.1)
};

// A run's scene: the config's first object on a belt along +y at the run's speed, starting
// where the lunge will come down inside the work volume (a faster belt starts further upstream,
// and its following is shortened so the object is still in the cell when the bowl comes down),
// and the commander and tracker as the run asks for them.
struct CatchScenario {
  ObjectSpec object;
  CommanderConfig commander;
  TrackerConfig tracker;
  TaskConfig task;
  EffectorConfig effector;  // kind rigid unless the spec asks for the flexible one
  TaskRegion region;        // where the tool's centre may land about the object's
  double tolerance_mm = 0;  // the region's smaller half-width (a disc: its radius), reported
  double lunge_y_m = 0.1;   // where the touchdown should come
};
// What a trial's commander plans its lunge with: Δc, the planned Δf, d, the stop blend.
LungeTiming trial_lunge(const CellConfig& cell, const TrialTiming& timing);

// Whether a touchdown error (tool centre minus object centre, horizontal) succeeds for the task.
bool task_succeeds(const CatchScenario& scenario, const Vec3& error);
CatchScenario catch_scenario(const CellConfig& cell, const CatchTrialSpec& spec);

struct CatchTrialResult {
  bool caught = false;
  std::string outcome;  // caught, missed, constraint (3.6), no touchdown, object left the cell
  double error_mm = -1;
  double tolerance_mm = 0;
  double speed_mean_mm_s = 0, speed_stdev_mm_s = 0;  // the object's, measured over the run
  double touchdown_s = -1;                           // from the start of the run
  long frame_sets = 0, frames_skipped = 0;           // processed / never processed (seed's 23 Hz)
  long alters = 0, alters_rejected = 0, replans = 0, constraint_violations = 0;
  std::string first_rejection;  // the controller's reason, when it refused an Alter
  std::string phase_at_end;     // the commander's phase when the run ended
  // the lunge error's parts at the last replan (mm, horizontal): the estimate's error of the
  // object's present position, the error its velocity estimate makes over the impact time Δi,
  // and how far the belt's speed variation moved the object away from the straight prediction
  double estimate_error_mm = 0, velocity_error_mm = 0, belt_variation_mm = 0;
  double impact_in_ms = 0;                // Δi of the last plan
  double plan_age_ms = 0;                 // the last plan's time since the capture of the newest measurement it had
  double error_x_mm = 0, error_y_mm = 0;  // the touchdown error's parts: across and along the belt
  double deflection_mm = 0;               // a flexible tool's sway at the touchdown
  std::string task;
  double impact_sigma_mm = 0;                             // the track's horizontal uncertainty carried to that impact
  long lunges_deferred = 0;                               // estimates too uncertain to lunge on
  std::vector<double> processing_lag_ms, pickup_wait_ms;  // Δl, Δk of fused measurements
  // horizontal error of the largest detected region's centroid against the object at capture,
  // before the commander starts following and while it follows or lunges (the arm overhead)
  std::vector<double> detection_error_away_mm, detection_error_overhead_mm;
  long sets_without_object = 0;  // processed frame sets with no region
  long supervisor_stops = 0;     // the robot's supervisor stopped a moving tool (docs/safety.md)
  long tracks_lost = 0;          // the commander lost its track (no measurement for the lease)
  nlohmann::json supervisor_transitions = nlohmann::json::array();  // at_s, to, cause, interrupted_motion
  double wall_s = 0;                                                // the run's own compute time
  bool error_parts = true;  // the three parts above were measured (live: only after a touchdown)
  std::string report_file;  // live runs: the run's report (docs/run-report.md)
  // One run's figures (docs/experiments.md, runs_detail); `with_wall` adds its compute time,
  // the one figure that differs between two runs of the same spec.
  nlohmann::json to_json(bool with_wall = true) const;
};

CatchTrialResult run_catch_trial(const CatchCell& cell, const CatchTrialSpec& spec);

}  // namespace manyeyes
