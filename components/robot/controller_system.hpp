#pragma once
#include <map>
#include <optional>
#include <vector>

#include "manyeyes/alter_controller.hpp"
#include "manyeyes/cell_config.hpp"
#include "manyeyes/dds/contracts.hpp"
#include "manyeyes/dds/robot_limits.hpp"
#include "manyeyes/separation.hpp"
#include "manyeyes/supervisor.hpp"
#include "manyeyes/systems/ports.hpp"
#include "manyeyes/systems/system.hpp"

namespace manyeyes {

struct ControllerReport {
  long alters_applied = 0;
  std::uint64_t alters_rejected = 0, alters_lost = 0, alters_bunched = 0;
  double pipeline_delay_ms = 0, delay_jitter_ms = 0;
  // the supervisor's
  std::string supervisor_state;
  long alters_refused = 0, alters_held = 0, alters_invalid = 0, tracks_invalid = 0, stop_steps = 0;
  double max_stop_step_m = 0;
  std::vector<SupervisorTransition> transitions;
  std::map<std::string, long> reactions;  // "<reaction> <kind>" -> alarms acted on
  // the protective field (when watched)
  bool field_watched = false;
  long fields_seen = 0, fields_invalid = 0, fields_intruded = 0;
  long fields_uncovered = 0;  // valid, but carved by fewer cameras than the contract requires: no lease renewed
  long fields_truncated = 0;  // more regions than the field holds: an intrusion
  double min_separation_m = -1;      // the nearest intruder region to the arm over the run (-1: none)
  double required_separation_m = 0;  // S_p at that moment
  nlohmann::json to_json() const;
};

// The timing of the simulated controller: its trajectory cycle is the joint_state period, Δf
// comes from dds::motion_lag(), the spread from the config (one cycle when unset). Throws
// InputError naming the file and field when Δf or the spread leave the model no room.
struct ControllerTiming {
  TimeNs cycle = 0, motion_lag = 0, spread = 0;
};
ControllerTiming controller_timing(const dds::ContractSet& contracts, const CellConfig& cell);

// What the robot needs to watch the protective field (separation.hpp).
struct FieldWatch {
  SeparationTiming timing;
  SeparationGeometry geometry;
  PartGate parts;               // what in the field is a part, not an intruder
  Vec3 bounds_min, bounds_max;  // the field's (a region outside them by a voxel is malformed)
  dds::FieldCoverage coverage;  // which cameras must have carved a field for it to renew the lease
};
// From the contracts and the config, with the calibration's ray error `ray_error_m`.
FieldWatch field_watch(const dds::ContractSet& contracts, const CellConfig& cell, double ray_error_m);
// The same with the ray error from the calibration files in `calibration_dir` (a camera without
// one is not in the field); throws InputError for an unreadable one.
FieldWatch field_watch(const dds::ContractSet& contracts, const CellConfig& cell, const std::string& calibration_dir);

// The envelope of the config for Alters every `alter_period`.
MotionEnvelope motion_envelope(const CellConfig& cell, TimeNs alter_period);

// The robot end: the simulated RX-130 and its controller, behind the supervisor
// (supervisor.hpp), the last line before motion.
//   in:  alter_command (relative, cumulative Alters; validated, then applied only while the
//        supervisor runs), tracked_object (watched: the robot follows it), alarm (each kind's
//        declared reaction), protective_field (watched: anything but the arm and a part nearer
//        to the arm than S_p is a protective stop)
//   out: joint_state every trajectory cycle, supervisor_status at every change and period
class ControllerSystem final : public systems::System {
 public:
  // `start`: the controller's first cycle (a multiple of the cycle, on the epoch grid); `seed`
  // draws the per-cycle spread of Δf (alter_controller.hpp). `reactions`: the contracts'
  // alarm reactions (empty: alarms are not watched).
  ControllerSystem(const CellConfig& cell, const ControllerTiming& timing, const SupervisorTiming& supervision,
                   bool watch_track, TimeNs start, unsigned seed, std::map<std::string, dds::Reaction> reactions,
                   TimeNs status_period, std::optional<FieldWatch> field = std::nullopt);
  ControllerReport typed_report() const;
  nlohmann::json report() const override { return typed_report().to_json(); }
  const AlterController& controller() const { return controller_; }
  const Supervisor& supervisor() const { return supervisor_; }
  void enter_safe_state(const std::string& why, TimeNs now) noexcept override;
  // Its times move with the step; the step's declared reaction (clock_step: hold) holds it for
  // resume_after, as stamps from either side of a step do not compare.
  void on_clock_step(TimeNs step, TimeNs now) override;
  // S_p and its terms as the last valid field was checked against them
  const ProtectiveSeparation& last_separation() const { return last_separation_; }

 private:
  void on_alter(const AlterCommand& cmd, const systems::Receipt& r);
  void on_alarm(const Alarm& a, TimeNs reception);
  void on_field(const ProtectiveField& f, TimeNs reception);
  // why `f` does not meet the field's coverage (empty when it does)
  std::string coverage_shortfall(const ProtectiveField& f) const;
  void cycle(TimeNs now);
  void supervise(TimeNs now);  // Δc
  void publish_status(TimeNs now);
  AlterController controller_;
  Supervisor supervisor_;
  std::optional<FieldWatch> field_;
  TimeNs last_field_capture_ = 0;
  double separation_ = -1, required_ = 0;  // the last field's
  ProtectiveSeparation last_separation_;
  long fields_seen_ = 0, fields_invalid_ = 0, fields_intruded_ = 0, fields_uncovered_ = 0, fields_truncated_ = 0;
  double min_separation_ = -1, min_required_ = 0;
  SupervisorTiming timing_;
  double d_m_;
  std::map<std::string, dds::Reaction> reactions_;
  systems::Output<JointState> state_;
  systems::Output<SupervisorStatus> status_;
  long applied_ = 0, invalid_ = 0, tracks_invalid_ = 0, stop_steps_ = 0, protective_stops_ = 0;
  std::map<std::uint64_t, std::uint64_t> last_sequence_;  // writer -> its last valid sequence_number
  std::map<std::string, long> reactions_taken_;
  std::vector<SupervisorTransition> transitions_;  // the first kMaxTransitions, for the report
  static constexpr std::size_t kMaxTransitions = 256;
  TimeNs stop_started_ = 0;
  bool resume_alarm_due_ = false;  // a stop that stopped something: its end is alarmed too
};

}  // namespace manyeyes
