#pragma once
// The robot-command writer's logic: follow the tracked object from hover_height above its
// top, then lunge down over it; one Alter every Δc. Each new track estimate (every Δq)
// replans with the lunge equations from the last commanded position; between estimates the
// planned steps are streamed, then zero Alters hold the goal. The steps follow Paul's
// transitions (case 2 from the goal's velocity at each replan, case 3 into each plan's goal;
// CommanderConfig::blend_t_acc_s), arriving at the Alter the lunge equations give.
#include <deque>
#include <optional>
#include <string>

#include "manyeyes/cell_config.hpp"
#include "manyeyes/lunge.hpp"
#include "manyeyes/time.hpp"
#include "manyeyes/tracker_logic.hpp"

namespace manyeyes {

enum class CommandPhase { kWaiting, kFollowing, kLunging, kHolding };
const char* to_string(CommandPhase p);

struct CommanderEvent {
  bool constraint_violated = false;  // (3.6) broken: the object is too fast on some axis
  int axis = -1;
  double speed_m_s = 0;
  double limit_m_s = 0;
  bool plan_too_long = false;  // more than kMaxPlanSteps steps: refused, holding
  int plan_steps = 0;
};

class CommanderLogic {
 public:
  CommanderLogic(const CommanderConfig& config, const LungeTiming& timing, double table_height_m);

  // The controller's goal when the commander starts: Alters are relative to it.
  void set_start(const Vec3& commanded);
  bool started() const { return started_; }
  // A new estimate at `now` (the commander predicts it from its stamp to now, eq. 3.1).
  CommanderEvent on_track(const TrackEstimate& track, TimeNs now);
  // The next Alter translation (zero when holding).
  Vec3 next_step();
  // The track is lost (stale past its lease, or no longer valid): the following and any lunge
  // end. The tool comes to rest smoothly from its last step (Paul's case 3), and the next track
  // starts a new following from the waiting phase.
  void lose_track();
  // The synchronised clock stepped by `step`: the times it keeps move with it.
  void shift_time(TimeNs step) {
    if (follow_start_) follow_start_ += step;
    if (lunge_start_) lunge_start_ += step;
  }
  // The robot did not do what was commanded (it refused Alters, or its supervisor stopped the
  // tool): drop the plan, and plan on from the robot's goal.
  void resync(const Vec3& robot_goal);
  // A plan of more steps than this is refused (kPlanTooLong): no track of the cell needs one.
  static constexpr int kMaxPlanSteps = 5000;  // 20 s at Δc = 4 ms
  // The tool counts as down once its rim is within this of the lunge's rim clearance (the
  // touchdown of the catch trials and of the capability model's nominal lunge)
  static constexpr double kTouchdownMarginM = 0.002;
  long plans_refused() const { return plans_refused_; }
  // Alters added to plans so that Paul's blends keep every step within d (on_track)
  long plans_lengthened() const { return plans_lengthened_; }
  std::size_t queued() const { return queue_.size(); }  // planned Alters not yet sent
  const LungeTiming& timing() const { return timing_; }

  CommandPhase phase() const { return phase_; }
  const Vec3& commanded() const { return commanded_; }
  const LungePlan& last_plan() const { return plan_; }
  TimeNs lunge_started() const { return lunge_start_; }
  long lunges_deferred() const { return deferred_; }         // estimates too uncertain to lunge on
  double impact_sigma_m() const { return impact_sigma_m_; }  // of the last plan (see below)
  // The horizontal standard deviation (the larger axis) of the object's position `ahead_s`
  // after the estimate, from its position and velocity covariance.
  static double impact_sigma(const TrackEstimate& track, double ahead_s);

 private:
  CommanderConfig config_;
  LungeTiming timing_;
  double table_z_;
  bool started_ = false;
  CommandPhase phase_ = CommandPhase::kWaiting;
  Vec3 commanded_ = Vec3::Zero();
  std::deque<Vec3> queue_;
  Vec3 last_step_ = Vec3::Zero();
  long plans_refused_ = 0, plans_lengthened_ = 0;
  LungePlan plan_;
  TimeNs follow_start_ = 0, lunge_start_ = 0;
  long deferred_ = 0;
  double impact_sigma_m_ = 0;
};

}  // namespace manyeyes
