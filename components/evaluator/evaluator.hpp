#pragma once
#include <limits>
#include <map>
#include <mutex>
#include <optional>
#include <tuple>

#include "AlarmPubSubTypes.h"
#include "AlterCommandPubSubTypes.h"
#include "CameraFramePubSubTypes.h"
#include "JointStatePubSubTypes.h"
#include "ObjectDetectionsPubSubTypes.h"
#include "OccupancyMapPubSubTypes.h"
#include "SimTruthPubSubTypes.h"
#include "SupervisorStatusPubSubTypes.h"
#include "TrackedObjectPubSubTypes.h"
#include "manyeyes/dds/component.hpp"
#include "manyeyes/geometry.hpp"
#include "manyeyes/host_stalls.hpp"
#include "manyeyes/rx130.hpp"
#include "manyeyes/separation.hpp"

namespace manyeyes {

// samples, median, p95, min, max of a measured series ({"samples": 0} when empty): every lag
// distribution a report prints has these fields.
nlohmann::json distribution_summary(std::vector<double> v);

// Watches a running cell from outside the pipeline: the only reader of the simulation truth
// besides the simulator. Measures the catch, the lags (from stamps), every topic's rate and
// the alarms, and keeps the newest occupancy map.
class Evaluator final : public dds::Component {
 public:
  // Discovery and the first frames: alarms before the warm-up ends are counted, but not as
  // steady state. It ends `warmup` after the evaluator started, or kSettle after every topic it
  // reads delivered its first sample, whichever is later: component processes build after the
  // run's t = 0, and a cell whose last camera starts at 3 s is still starting at 3 s.
  static constexpr TimeNs kDefaultWarmup = 1'500'000'000;
  static constexpr TimeNs kSettle = 1'000'000'000;
  // `host_stalls`, when given, tells which steady-state alarms a pause of the machine explains
  // (host_stalls.hpp); it must outlive the evaluator.
  Evaluator(dds::Node& node, const dds::RunContext& run, TimeNs warmup = kDefaultWarmup,
            const HostStallMonitor* host_stalls = nullptr);
  // The run report (docs/run-report.md). `measured_until` closes the measurement window.
  nlohmann::json report_at(TimeNs measured_until) const;
  // Writes the newest map as an OctoMap .bt file; false when none arrived.
  bool write_map(const std::string& path) const;
  // One progress line.
  std::string progress() const;
  // Called now and then by whoever drives the run (the demo, every 20 ms): at each whole
  // minute since the run started it keeps every topic's sample count and this process's RSS,
  // for the report's per-minute rates and memory.
  void sample(TimeNs now);
  void close();  // stop counting (components are about to shut down)
  std::optional<TimeNs> first_alarm(const std::string& kind, TimeNs after) const;
  long detections_after(TimeNs t) const;  // detection sets received after t
  // Frames of camera `id` this evaluator has received (-1: not a camera of the cell).
  long frames_received(int camera_id) const;
  // The robot's supervisor was last heard running and the tool moved within `within` of the
  // newest joint state: the robot follows (a fault injected now meets a moving arm).
  bool robot_following(TimeNs within) const;
  // Why the robot does not follow now, in words (empty: it does): its supervisor unheard or not
  // running (with its cause), or the tool still for `within` (after the touchdown, if it came).
  std::string why_not_following(TimeNs within) const;
  // A commander restarted: the reception of the first Alter from a writer first heard after
  // `after`, and the first joint state after `after` at which the tool moved (more than 0.01 mm
  // in a cycle) once it had come to rest after `rest_from` (at rest, only applied Alters move it).
  std::optional<TimeNs> first_alter_from_new_writer(TimeNs after) const;
  std::vector<TimeNs> alter_writers_first() const;  // each Alter writer's first sample's reception
  std::optional<TimeNs> tool_moving_again(TimeNs rest_from, TimeNs after) const;
  // When the robot's supervisor went back to running after `after` (its status's since_ns).
  std::optional<TimeNs> supervisor_running_after(TimeNs after) const;
  // Samples this evaluator has received on a topic (-1: a topic it does not read).
  long samples_received(const std::string& topic) const;
  // When the occupancy builder last published detections fused from every camera of the cell
  // (it has frames from all of them): empty before the first such set.
  std::optional<TimeNs> last_set_from_every_camera() const;
  // how many cameras the newest detections were fused from (0: none yet)
  int cameras_in_newest_set() const;

  // For a run driven from outside (the real-time catch experiment).
  bool touched_down() const;
  // The arm came to rest at its goal (a Δf sample) after the touchdown.
  bool settled_after_touchdown() const;
  std::optional<Vec3> object_position() const;  // the first object's, from the newest truth sample
  // The lunge error's parts (mm, horizontal) for the plan the commander committed at
  // `committed`, from the truth and the fresh estimates received: the newest estimate's error
  // of the object's position at that time (eq. 3.1's input), its velocity error over the time
  // to touchdown Δi, and how far the belt's speed variation moved the object off the straight
  // prediction over Δi. Empty before touchdown or without an estimate by then.
  struct LungeErrorParts {
    double estimate_mm = 0, velocity_mm = 0, belt_mm = 0, impact_in_ms = 0;
  };
  std::optional<LungeErrorParts> lunge_error_parts(TimeNs committed) const;
  // What the robot did after a component was killed at `killed_at` (docs/run-report.md,
  // safety.stale_stop): when its supervisor stopped and why, when the arm was at rest, the
  // longest step, and whether the goal moved on after the stop beyond the stop itself.
  // `until`: the end of the window (a partition's end, after which the arm resumes).
  nlohmann::json stale_stop(TimeNs killed_at, TimeNs until = std::numeric_limits<TimeNs>::max()) const;
  // The robot's supervisor as heard (safety.supervisor).
  nlohmann::json supervisor_report() const;
  // How the cell met a simulated intruder (docs/run-report.md, safety.intrusion), from the
  // truth: the true separation of the intruder from the arm's links over time, against S_p
  // computed here from `timing` and `geometry` with the arm's measured speed; when it first
  // came within S_p, when the supervisor stopped, when the arm was at rest, when it resumed.
  nlohmann::json intrusion_report(const SeparationTiming& timing, const SeparationGeometry& geometry) const;
  // Δl and Δk of every fresh estimate (ms), in arrival order.
  std::vector<double> processing_lags_ms() const;
  // The alarms of one kind as received, with their details (the first kMaxNotes of the run).
  struct SeenAlarm {
    std::string source, detail;
    double at_s = 0;  // since the run's t = 0
  };
  std::vector<SeenAlarm> alarms_of_kind(const std::string& kind) const;
  std::vector<double> pickup_waits_ms() const;

 private:
  // the parts of report_at (mutex_ held)
  void report_catch(nlohmann::json& j) const;
  void report_alarms(nlohmann::json& j, TimeNs warmup_end) const;
  void report_deadline_episodes(nlohmann::json& j, TimeNs warmup_end) const;
  void report_minutes_and_platform(nlohmann::json& j, TimeNs until) const;
  void on_joint_state(const JointState& js);
  dds::Node& node_;
  dds::RunContext run_;
  TimeNs warmup_min_end_;  // the fixed part of the warm-up
  const HostStallMonitor* host_stalls_;
  // when the warm-up ended (see kSettle), what ended it, and the topics never received
  struct Warmup {
    TimeNs end = 0;
    std::string ended_by, last_topic;
    std::vector<std::string> never_received;
  };
  Warmup warmup() const;
  mutable std::mutex mutex_;
  bool closed_ = false;
  std::optional<SimTruth> truth_;
  std::optional<JointState> last_js_;
  struct ToolSample {
    TimeNs stamp;
    Vec3 tool, goal;
    Joints q;
  };
  struct IntruderSample {
    TimeNs stamp;
    Cylinder body;
  };
  std::vector<IntruderSample> intruder_log_;             // the intruder's truth (bounded: kMaxLog)
  std::vector<std::pair<TimeNs, double>> required_log_;  // the robot's S_p as it published it
  std::vector<ToolSample> tool_log_;                     // every joint state (bounded: kMaxLog)
  std::vector<std::pair<TimeNs, double>> alter_steps_;   // stamp, largest axis step (bounded: kMaxLog)
  std::vector<SupervisorStatus> supervisor_changes_;     // each change of state (bounded)
  std::map<std::uint64_t, TimeNs> alter_writers_;        // each Alter writer's first sample's reception (a few)
  std::optional<SupervisorStatus> supervisor_last_;
  long tool_log_dropped_ = 0;
  static constexpr std::size_t kMaxLog = 200000;
  std::optional<double> lunge_error_mm_;
  TimeNs touchdown_ = 0;
  std::array<double, 2> lunge_error_xy_mm_{};
  std::array<double, 5> last_track_error_{}, track_at_touchdown_{};  // dx, dy, dvx, dvy (mm, mm/s), stamp s
  std::uint64_t last_settled_alter_ = 0;
  TimeNs last_settled_ = 0;  // joint-state stamp of the newest Δf sample
  std::vector<double> motion_lag_ms_, processing_lag_ms_, pickup_wait_ms_, track_error_mm_, detection_lag_ms_;
  std::vector<double> command_lag_ms_;      // fresh estimate -> the first Alter after it
  std::optional<TimeNs> awaiting_command_;  // the newest fresh estimate's stamp, not yet commanded
  double awaiting_from_capture_ms_ = 0;     // its measurement's capture to it
  std::vector<double> capture_to_track_ms_, capture_to_first_alter_ms_;
  std::map<std::string, long> alarms_;
  std::map<std::string, std::map<std::string, long>> alarms_by_topic_;  // topic -> kind
  // every alarm sample received: steady state and host-stall attribution are decided at report
  // time, when the warm-up's end and the stalls around each alarm are known
  struct AlarmSample {
    std::string topic, kind;
    TimeNs stamp = 0, first = 0;
    double measured = 0, contract = 0;
    long count = 0;
    std::size_t episode = 0;
  };
  std::vector<AlarmSample> alarm_samples_;
  // One entry per alarm episode (source, topic, kind, first event), from its samples.
  struct AlarmEpisode {
    std::string source, topic, kind;
    TimeNs start = 0, last = 0;
    long events = 0;
    double worst = 0, contract = 0;
    bool ended = false;
  };
  std::vector<AlarmEpisode> alarm_episodes_;
  std::map<std::tuple<std::string, std::string, std::string, TimeNs>, std::size_t> episode_index_;
  std::vector<nlohmann::json> alarm_log_;
  std::vector<std::pair<std::string, SeenAlarm>> alarm_notes_;  // kind, what was said (bounded)
  static constexpr std::size_t kMaxNotes = 5000;
  std::vector<std::uint8_t> map_;
  std::vector<TimeNs> detection_times_;
  std::optional<TimeNs> last_full_set_;
  int newest_set_cameras_ = 0;
  std::map<int, dds::ReaderBase*> camera_readers_;
  std::vector<dds::ReaderBase*> readers_;
  struct Minute {
    TimeNs at;
    double rss_mb;
    std::map<std::string, long> samples;  // topic -> samples received so far
  };
  std::vector<Minute> minutes_;  // [0] at the first sample() call, then one per whole minute
  double rss_start_mb_ = 0;
  // the first object's truth and the fresh estimates, for the lunge error's parts
  struct Sample {
    TimeNs t;
    Vec3 position, velocity;
  };
  std::vector<Sample> truth_history_, track_history_;
  // the run's trajectory for its report page: tool, first object and fresh estimates, one
  // point per kPathStep (report.json `trajectory`)
  struct PathPoint {
    TimeNs t;
    Vec3 p;
  };
  static constexpr TimeNs kPathStep = 50'000'000;
  void add_path(std::vector<PathPoint>& path, TimeNs t, const Vec3& p);
  std::vector<PathPoint> tool_path_, object_path_, track_path_;
  std::vector<double> object_speed_mm_s_;
};

}  // namespace manyeyes
