#pragma once
// The supervisor at the robot end: the last line before motion (docs/safety.md). It watches
// every input the robot acts on, each with its contract's deadline or lease, and when one goes
// stale, or a protective stop is asked for, it brings the tool to rest itself with Paul's
// smooth stop (case 3) from the goal's last velocity, refusing the commander's Alters until it
// may resume. Pure: time is passed in; the robot component feeds it and applies what it says.
//
//   running          every watched input is fresh: the commander's Alters move the arm
//   holding          a watched input is stale or not yet seen; resumes on its own once every
//                    input has been fresh for `resume_after` and the stop has ended
//   protective_stop  an intrusion within the separation distance, or an alarm whose declared
//                    reaction is a protective stop; latched: resumes as holding does, and only
//                    once its cause has been clear for `protective_clear`
//   fault            the robot component itself failed (a handler threw); stops, and stays
//                    until the component is restarted
#include <optional>
#include <string>
#include <vector>

#include "manyeyes/geometry.hpp"
#include "manyeyes/time.hpp"

namespace manyeyes {

enum class SupervisorState { kRunning, kHolding, kProtectiveStop, kFault };
const char* to_string(SupervisorState s);

enum class WatchedInput { kAlterStream, kJointState, kTrack, kField };
const char* to_string(WatchedInput w);

// Every figure from the contracts (robot/supervisor_timing in the robot component).
struct SupervisorTiming {
  TimeNs dc = 0;                // Δc: the Alter period, and the supervisor's tick
  TimeNs alter_deadline = 0;    // alter_command lease: the commander's stream may pause this long
  TimeNs alter_max_age = 0;     // alter_command lease: an Alter older than this is not acted on
  TimeNs joint_deadline = 0;    // joint_state lease
  TimeNs track_deadline = 0;    // tracked_object lease: a sample at least this often
  TimeNs track_lease = 0;       // tracked_object lease: a measurement fused (`fresh`) at least this often
  TimeNs motion_lag_max = 0;    // the upper end of Δf: the arm ends the goal's motion this long after
  TimeNs stop_t_acc = 0;        // half of the stopping blend (Paul's case 3)
  TimeNs resume_after = 0;      // every input fresh this long before Alters move the arm again
  TimeNs protective_clear = 0;  // a protective stop's cause clear this long before resuming
  // the longest a committed lunge may run on after its last fresh measurement (robot.max_blind_s)
  TimeNs max_blind = 0;
  TimeNs field_deadline = 0;  // protective_field lease: without a field this recent, nobody watches the cell
};

// What an Alter rests on (AlterCommand.basis_ns, committed_until_ns).
struct AlterBasis {
  TimeNs measured = 0;         // the newest measurement its plan was made from (0: none)
  TimeNs committed_until = 0;  // committed (runs without new measurements) until then; 0: not
};

// The worst case of a stop caused by an input whose lease (or deadline) is `lease`, from the
// moment its source stopped to the arm at rest, with the goal moving at most d per axis per Δc
// (so at most v_max = sqrt(3) d/Δc):
//   time     = upstream + lease + Δc (the tick that sees it) + 2 t_acc (the blend) + Δf_max
//   distance = v_max (Δf_max + upstream + lease + Δc + t_acc)  (the arm trails the goal by at
//              most Δf_max, the goal runs on at most v_max until the stop and covers v t_acc in
//              the blend)
// `upstream`: how long after its source stopped the input's last fresh sample may still come
// (what was in flight: a detection set the tracker fuses at its next tick, a sample's transport).
struct StopBound {
  std::string input;
  double upstream_ms = 0, lease_ms = 0, tick_ms = 0, blend_ms = 0, motion_lag_ms = 0, time_ms = 0;
  double distance_m = 0, max_step_m = 0;
};
StopBound stop_bound(const SupervisorTiming& t, double d_m, WatchedInput input, TimeNs upstream = 0);
TimeNs lease_of(const SupervisorTiming& t, WatchedInput input);

// What the supervisor made of one Alter from the commander.
struct AlterVerdict {
  bool apply = false;   // hand it to the controller
  bool moves = false;   // a non-zero Alter
  std::string refusal;  // why not (empty when applied, or a zero Alter held)
};

struct SupervisorTransition {
  TimeNs at = 0;
  SupervisorState from = SupervisorState::kHolding, to = SupervisorState::kHolding;
  std::string cause;
  bool interrupted_motion = false;  // the goal was moving when it stopped
};

class Supervisor {
 public:
  // watch_track: the robot follows the track (the catch); a procedure that plans its own
  // moves from the joint state (calibration, collage) does not watch it.
  // watch_field: the robot moves only while the protective field is fresh (separation.hpp).
  Supervisor(const SupervisorTiming& timing, double d_m, bool watch_track, bool watch_field = false);

  // A commander Alter that passed validation, received at `now`. In running it is applied;
  // otherwise a moving Alter is refused and a zero one held. While the last applied Alter's
  // commitment lasts, and ends within max_blind of the last fresh track, a stale track does not
  // stop it: the lunge's last stretch, the object hidden under the bowl. A commitment with no
  // measurement to rest on is refused.
  AlterVerdict on_alter(const Vec3& translation, bool rotates, const AlterBasis& basis, TimeNs now);
  void on_joint_state(TimeNs now);
  // A validated track sample: valid (the tracker holds a track), fresh (a measurement was fused).
  void on_track(bool valid, bool fresh, TimeNs now);
  // A validated protective field sample whose coverage meets the contract's requirement (its
  // separation is checked by the robot component): it renews the field's lease.
  void on_field(TimeNs now) { last_field_ = now; }
  // A validated field that too few cameras carved: it renews nothing, so the robot holds at the
  // field's lease; the hold's cause says that fields came but were not covered.
  void on_uncovered_field(TimeNs now) { last_uncovered_field_ = now; }
  // An intrusion, or an alarm whose reaction is a protective stop; seen again while it lasts.
  void protective_stop(const std::string& cause, TimeNs now);
  // An alarm whose reaction is hold: holds until `until` (the episode's lease).
  void hold_for(const std::string& cause, TimeNs until);
  void fault(const std::string& cause, TimeNs now);
  // The synchronised clock stepped by `step`: every time kept moves with it, so each input's
  // age reads the same after the step as before (Δc's tick goes on, on the monotonic clock).
  void shift_time(TimeNs step);

  // Every Δc: checks the leases, changes state, and returns the stop's Alter for this period
  // (std::nullopt when the supervisor is not stopping the tool).
  std::optional<Vec3> tick(TimeNs now);

  SupervisorState state() const { return state_; }
  const std::string& cause() const { return cause_; }
  bool stopping() const { return next_stop_ < stop_.size(); }
  // Transitions since the last call (the component alarms and reports them).
  std::vector<SupervisorTransition> take_transitions();
  long transition_count() const { return transitions_; }
  TimeNs since() const { return since_; }
  // The input that is stale at `now`: which, how old, the limit it broke and which limit.
  struct Stale {
    WatchedInput input;
    TimeNs age = 0, limit = 0;  // limit: the input's lease in the contracts
    bool fresh_check = false;   // the track: a sample came, but no fresh measurement
    bool uncovered = false;     // the field: fields came, but too few cameras carved them
  };
  std::optional<Stale> stale_input(TimeNs now) const;
  long alters_refused() const { return refused_; }
  long alters_held() const { return held_; }
  double max_stop_step_m() const { return max_stop_step_m_; }
  const SupervisorTiming& timing() const { return timing_; }
  // The goal's speed over its last step (m/s): the arm's v_r for the separation distance.
  double goal_speed() const { return last_step_.norm() / ns_to_s(timing_.dc); }

 private:
  void enter(SupervisorState s, const std::string& cause, TimeNs now);
  void start_stop();
  SupervisorTiming timing_;
  double d_m_;
  bool watch_track_;
  bool watch_field_;
  SupervisorState state_ = SupervisorState::kHolding;
  std::string cause_ = "starting: no input seen yet";
  std::optional<TimeNs> last_alter_, last_joint_, last_track_, last_fresh_track_, last_field_, last_uncovered_field_;
  bool track_valid_ = false;
  std::optional<TimeNs> fresh_since_;  // every input fresh since
  TimeNs protective_last_ = 0, hold_until_ = 0;
  std::string hold_cause_;
  Vec3 last_step_ = Vec3::Zero();  // the goal's last motion per Δc (applied Alter or stop)
  TimeNs committed_until_ = 0;
  TimeNs last_step_at_ = 0;
  std::vector<Vec3> stop_;
  std::size_t next_stop_ = 0;
  long refused_ = 0, held_ = 0;
  double max_stop_step_m_ = 0;
  std::vector<SupervisorTransition> pending_;
  long transitions_ = 0;
  TimeNs since_ = 0;
};

}  // namespace manyeyes
