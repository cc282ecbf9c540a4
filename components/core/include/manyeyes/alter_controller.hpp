#pragma once
// The simulated robot controller: accepts Alter commands (relative, cumulative, world frame)
// and moves the arm with the seed's motion lag Δf.
//
// Motion model. Alters change the commanded goal at once. Every trajectory cycle (T, 16 ms in
// chapter 2) the controller takes the goal as it stood a pipeline delay D earlier and moves
// the arm linearly to it over that cycle. A command arriving at t_a is picked up by the first
// cycle t_k >= t_a + D and completes at t_k + T, so
//     Δf = t_done - t_a  is uniform in [D + T, D + 2T),  mean D + 1.5 T.
// D is set from the nominal Δf: D = Δf - 1.5 T (130 ms -> 122..138 ms, inside the seed's
// observed 120-150 ms).
//
// A wider spread S (T <= S <= 2T): each cycle's delay is D + J u_k, J = S - T, u_k in [0, 1)
// drawn per cycle (seeded, reproducible), D = Δf - 1.5 T - J / 2, so Δf spans
// [Δf - S/2, Δf + S/2) with the same mean; S <= 2T keeps the goal times of successive cycles
// in order (the arm never runs back to an older goal).
//
// Alters are accepted at up to 500 Hz: one arriving less than 2 ms after the previous one
// (transport bunching) takes effect 2 ms after it, and is counted (`bunched`). A stream faster
// than that on average would push the goal ever further ahead of its arrival and grow the goal
// history without bound, so an Alter that could take effect only more than kMaxAlterLead after
// it arrived is refused (kTooFast).
#include <cstdint>
#include <deque>
#include <string>

#include "manyeyes/ring.hpp"
#include "manyeyes/rx130.hpp"
#include "manyeyes/time.hpp"

namespace manyeyes {

struct AlterStep {
  std::uint64_t sequence = 0;
  Vec3 translation = Vec3::Zero();
  double rx = 0, ry = 0, rz = 0;
  std::uint64_t writer = 0;  // whose count `sequence` is (a gap is counted within one writer's)
};

enum class AlterStatus { kApplied, kStepTooLarge, kUnreachable, kOutsideEnvelope, kJointSpeed, kTooFast };
const char* to_string(AlterStatus s);

// Where the tool may go (robot.envelope in the cell config): the goal's tool point stays
// inside the fence and above the floor plane (the table), and no joint moves faster than its
// limit over one Alter period. Alters that would cross it are refused.
struct MotionEnvelope {
  bool set = false;
  Vec3 fence_min = Vec3::Zero(), fence_max = Vec3::Zero();
  double floor_z_m = 0;
  Joints joint_speed_rad_s{};
  TimeNs alter_period = 0;  // Δc: the time one Alter's joint motion may take
};

struct AlterOutcome {
  AlterStatus status = AlterStatus::kApplied;
  std::uint64_t lost_before = 0;  // sequence numbers skipped before this one
  std::string detail;
};

class AlterController {
 public:
  static constexpr double kMaxRotationStepRad = 0.02;

  static constexpr TimeNs kMinAlterInterval = 2'000'000;  // 500 Hz, the controller's maximum
  static constexpr TimeNs kMaxAlterLead = 4 * kMinAlterInterval;

  // motion_lag_spread: S, 0 for one trajectory cycle (the narrowest the model has).
  AlterController(Rx130Kinematics kinematics, const Joints& start, double max_step_m, TimeNs trajectory_cycle,
                  TimeNs motion_lag, TimeNs start_time, TimeNs motion_lag_spread = 0, unsigned seed = 1);

  void set_envelope(const MotionEnvelope& envelope) { envelope_ = envelope; }
  const MotionEnvelope& envelope() const { return envelope_; }

  AlterOutcome apply(const AlterStep& step, TimeNs arrival);
  // Counts the sequence number of an Alter that is not applied (refused before the controller):
  // returns how many were skipped before it. Counts run per writer: the first Alter of a
  // writer other than the last one's starts a new count (a commander that took over).
  std::uint64_t account(std::uint64_t sequence, std::uint64_t writer = 0);
  // One step of the supervisor's own stop: moves the goal like an Alter, with no sequence number.
  AlterOutcome apply_stop(const Vec3& translation, TimeNs arrival);
  // Measured joints at t; t must not decrease between calls (but see shift_time).
  Joints joints_at(TimeNs t);
  // The synchronised clock stepped by `step`: the controller's own timeline (its cycles, the
  // goals' times) moves with it, so the arm runs on as it was and later times are the new clock's.
  void shift_time(TimeNs step);
  // The tool's highest speed (m/s) over every trajectory cycle that runs at some time in
  // [from, to], from the cycles' own states: cycle k moves the joints linearly from the goal
  // as it stood at goal_time(k - 1) to the goal at goal_time(k), so the arm's speed over the
  // next Δf is already fixed by the goals sent. Each cycle is taken as kSpeedChords chords of
  // its tool path. Const, and folds nothing: `from` may be as early as the cycle of the last
  // joints_at() call.
  double tool_speed_max(TimeNs from, TimeNs to) const;
  static constexpr int kSpeedChords = 4;

  const Pose& goal() const { return goal_; }
  const Joints& goal_joints() const { return goal_q_; }
  std::uint64_t last_sequence() const { return last_seq_; }
  std::uint64_t last_goal_sequence() const { return last_goal_seq_; }  // last Alter that moved the goal
  TimeNs last_alter_time() const { return last_alter_ns_; }
  std::uint64_t rejected() const { return rejected_; }
  std::uint64_t lost() const { return lost_; }
  TimeNs pipeline_delay() const { return delay_; }
  TimeNs delay_jitter() const { return jitter_; }
  std::uint64_t bunched() const { return bunched_; }
  const Rx130Kinematics& kinematics() const { return kin_; }

 private:
  AlterOutcome move_goal(const AlterStep& step, TimeNs arrival, bool commanded);
  Joints goal_at(TimeNs t) const;    // the goal as it stood at time t
  TimeNs goal_time(TimeNs k) const;  // the goal time cycle k moves to: t_k - D - J u_k
  Rx130Kinematics kin_;
  double max_step_m_;
  TimeNs cycle_, delay_, start_, jitter_ = 0;
  unsigned seed_;
  TimeNs last_effective_ = 0;
  std::uint64_t bunched_ = 0;
  Pose goal_;
  Joints goal_q_;
  // goal changes, oldest first: at most one Alter per 2 ms and a stop step per Δc arrive over
  // the span the cycles still need (Δf_max + a cycle + kMaxAlterLead, under 200 ms), so well
  // under kHistoryBound; folded every cycle (joints_at)
  static constexpr std::size_t kHistoryBound = 1024;
  Ring<std::pair<TimeNs, Joints>> history_{kHistoryBound, "the controller's goal history"};
  Joints initial_;
  std::uint64_t last_writer_ = 0;
  std::uint64_t last_seq_ = 0, last_goal_seq_ = 0, rejected_ = 0, lost_ = 0;
  TimeNs last_alter_ns_ = 0;
  MotionEnvelope envelope_;
};

}  // namespace manyeyes
