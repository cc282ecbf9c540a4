#pragma once
#include <deque>
#include <optional>
#include <utility>
#include <vector>

#include "manyeyes/cell_config.hpp"
#include "manyeyes/commander_logic.hpp"
#include "manyeyes/dds/contracts.hpp"
#include "manyeyes/systems/ports.hpp"
#include "manyeyes/systems/system.hpp"

namespace manyeyes {

struct CommanderReport {
  std::uint64_t alters_sent = 0;
  long replans = 0, constraint_violations = 0, lunges_deferred = 0;
  CommandPhase phase = CommandPhase::kWaiting;
  std::vector<std::pair<TimeNs, CommandPhase>> phase_changes;  // at the Δc tick that changed it (the first 256)
  long tracks_refused = 0, tracks_lost = 0, resyncs = 0, plans_refused = 0, robot_holds = 0;
  long joint_states_refused = 0, statuses_refused = 0;  // validation's
  std::string failed;  // why it stopped sending (a handler threw; empty: it has not)
  TimeNs lunge_start = 0, hold_start = 0;
  double impact_sigma_mm = 0;
  Vec3 commanded = Vec3::Zero();  // where the Alters sent so far put the bowl
  nlohmann::json to_json() const;
};

// Δc, Δf and d of the lunge: Δc the alter_command period, Δf the robot's promise in the same
// contract, d the largest Alter step of the config (checked against the controller model).
LungeTiming lunge_timing(const dds::ContractSet& contracts, const CellConfig& cell);

// What the commander accepts of a track, and how long it follows one without a measurement.
struct TrackAcceptance {
  Vec3 bounds_min = Vec3::Zero(), bounds_max = Vec3::Zero();  // the occupancy grid: nothing outside was measured
  double max_speed_m_s = 0;   // on any axis: 10 d/Δc, ten times what the cell can intercept
  double max_extent_m = 0;    // the grid's largest side
  TimeNs lease = 0;           // tracked_object lease: no fresh measurement this long, the track is lost
  TimeNs max_future = 0;      // tracked_object deadline: a stamp at most this far ahead
  TimeNs robot_lease = 0;     // joint_state deadline: the robot's goal is known if heard this recently
  TimeNs alter_budget = 0;    // alter_command latency budget: Alters in flight reach the robot within it
  TimeNs max_blind = 0;       // robot.max_blind_s: a lunge whose impact is this close to its last measurement ends blind
  Vec3 fence_min = Vec3::Zero(), fence_max = Vec3::Zero();  // robot.envelope: a goal outside is no robot's
  TimeNs status_lease = 0;    // supervisor_status deadline: the robot's supervisor is known if heard this recently
  TimeNs clock_tolerance = 0; // how far ahead of this clock a robot sample's stamp may be
};
TrackAcceptance track_acceptance(const dds::ContractSet& contracts, const CellConfig& cell);

// The robot-command writer: follows, then lunges (eqs. 3.1-3.7), one Alter every Δc.
//   in:  tracked_object (validated; lost after its lease without a measurement),
//        joint_state (validated; the robot's goal: to start from, and to replan from after a
//        refusal; older than robot_lease, nothing moving is sent and the plan restarts from the
//        goal once it is heard again), supervisor_status (validated; nothing moving is sent
//        unless the robot's supervisor said `running` within status_lease)
//   out: alter_command every Δc
class CommanderSystem final : public systems::System {
 public:
  // `timing`: the lunge's Δc, Δf and d (lunge_timing(), or an experiment's own); Alters go
  // out every timing.dc_s.
  CommanderSystem(const CommanderConfig& config, const LungeTiming& timing, double table_height_m,
                  const TrackAcceptance& acceptance);
  CommanderReport typed_report() const;
  nlohmann::json report() const override { return typed_report().to_json(); }
  const CommanderLogic& logic() const { return logic_; }
  // Its times (the track's, the robot's, the plan's) move with the step.
  void on_clock_step(TimeNs step, TimeNs now) override;
  // A handler threw: the commander sends nothing more until it is restarted, so the robot's
  // supervisor stops the tool smoothly at the Alter stream's lease (a commander that kept
  // ticking on a state it could not finish updating could move the arm on anything).
  void enter_safe_state(const std::string& why, TimeNs now) noexcept override;

 private:
  void tick(TimeNs now);  // Δc
  CommanderLogic logic_;
  std::deque<std::pair<TimeNs, TrackEstimate>> arrived_;  // received (reception, estimate), not yet due
  std::optional<TrackEstimate> pending_track_;
  std::optional<Vec3> start_goal_;
  void on_track(const TrackedObject& t, TimeNs reception);
  void on_joint_state(const JointState& js, TimeNs reception);
  void on_status(const SupervisorStatus& st, TimeNs reception);
  // why nothing moving may be sent at `now` (empty: the robot runs and its goal is known)
  std::string robot_not_ready(TimeNs now) const;
  void lose_track(TimeNs now, const std::string& why);
  // the committed lunge's last stretch, within max_blind of the last measurement: it ends blind
  bool blind_ok(TimeNs now) const;
  TrackAcceptance accept_;
  TimeNs last_fresh_ = 0;           // the last estimate with a new measurement
  TimeNs basis_ = 0;                // the newest measurement of the plan being sent
  TimeNs committed_until_ = 0;      // the lunge's committed last stretch ends
  bool following_track_ = false;    // a valid track is being followed
  std::uint64_t robot_rejected_ = 0;  // the robot's refusals as last heard
  bool resync_pending_ = false;     // replan from the robot's goal once it is known again
  TimeNs halted_at_ = 0;            // the tick that stopped sending moving Alters
  std::string robot_state_;         // the robot's supervisor, as last heard
  TimeNs robot_state_at_ = 0;       // its reception (0: never heard)
  std::optional<JointState> last_js_;
  TimeNs last_js_at_ = 0;           // its reception
  long joint_states_refused_ = 0, statuses_refused_ = 0;
  std::string failed_;  // why it entered its safe state (empty: it has not)
  long tracks_refused_ = 0, tracks_lost_ = 0, resyncs_ = 0, robot_holds_ = 0;
  systems::Output<AlterCommand> out_;
  std::uint64_t sequence_ = 0;
  long constraint_violations_ = 0, replans_ = 0;
  TimeNs hold_start_ = 0;
  std::vector<std::pair<TimeNs, CommandPhase>> phase_changes_;
};

}  // namespace manyeyes
