#pragma once
// Joint-space trajectories through Alter (seed chapter 2, seed-notes section 1): R. Paul's
// transition polynomials for a smooth start, an interruption to a new goal and a smooth stop;
// inverse kinematics of the poses, joint interpolation, forward kinematics of every point,
// and the Cartesian difference of consecutive points as the Alter input (translation, and the
// rotation increment R_i R_(i-1)^T decomposed in the controller's Rx Ry Rz order).
#include <array>
#include <optional>
#include <string>
#include <vector>

#include "manyeyes/rx130.hpp"

namespace manyeyes {

struct JointSample {
  Joints q{}, qd{}, qdd{};  // rad, rad/s, rad/s^2
};

// One transition: from A through a blend of 2 t_acc around B onto the straight segment B -> C
// that takes T1. Time t runs from -t_acc; the blend ends at t_acc; the segment reaches C at
// t = T1 (and holds there).
//   case 1 smooth start:  A = B = initial joints, C = goal
//   case 2 interrupted:   A = current joints, B = joints predicted at t_acc on the old path, C = new goal
//   case 3 smooth stop:   A = current joints, B = C = goal
struct PaulSegment {
  Joints a{}, b{}, c{};
  double t_acc = 0.1;  // s: half the blend time
  double t1 = 1.0;     // s: segment time B -> C
  JointSample at(double t) const;
};

// T1 for a segment B -> C at no more than `speed_rad_s` on any joint (constant speed), never
// shorter than the blend.
double segment_time(const Joints& b, const Joints& c, double speed_rad_s, double t_acc);

// A trajectory of the tool: starts smoothly towards a goal pose, can be interrupted with a
// new goal at any time, and stops smoothly. Pure: time is passed in.
class JointTrajectory {
 public:
  JointTrajectory(Rx130Kinematics kinematics, const Joints& start, double t_acc_s, double speed_rad_s);

  // Plans to a goal pose from time `now` (smooth start when standing still, otherwise the
  // interruption case) and into a smooth stop at it (case 3, from t_acc before the straight
  // segment would reach it: A = the point there, B = C = the goal, so the arm arrives at rest,
  // t_acc later than the straight segment alone). Returns the refusal (out of reach, joint
  // limit) and leaves the plan unchanged when the goal cannot be reached.
  std::optional<std::string> go_to(const Pose& goal, double now);
  // Comes to a smooth stop (case 3) from `now`, where the current motion takes the arm in t_acc.
  void stop(double now);
  JointSample at(double t) const;
  bool done(double t) const;
  const Rx130Kinematics& kinematics() const { return kin_; }

 private:
  Rx130Kinematics kin_;
  double t_acc_, speed_;
  PaulSegment seg_;
  double t0_ = 0;  // wall time of the segment's t = -t_acc
  // case 3 into seg_'s goal, from its t = t1 - t_acc on (none after stop(): seg_ is that case)
  std::optional<PaulSegment> arrival_;
};

// One Alter: the Cartesian difference between consecutive trajectory points.
struct AlterDelta {
  Vec3 translation = Vec3::Zero();
  double rx = 0, ry = 0, rz = 0;  // the controller's order: R_inc = Rx Ry Rz
};

// The Alter input between two tool poses: translation difference, and the rotation increment
// R_next R_prev^T decomposed into the Alter order (never a difference of yaw-pitch-roll).
AlterDelta alter_between(const Pose& previous, const Pose& next);

// Samples the trajectory every dc_s from t_begin to t_end, forward kinematics of each point,
// and the Alters between consecutive points.
std::vector<AlterDelta> alters_for(const JointTrajectory& trajectory, double t_begin, double t_end, double dc_s);

// Paul's smooth stop (case 3) of an Alter stream moving `step` per Δc: A = the goal now, B = C =
// A + t_acc v with v = step / Δc. Returns the Alters, one per Δc, that bring the goal to rest
// over the blend 2 t_acc (rounded up to whole periods). The speed falls as v (1 - 3h^2 + 2h^3),
// so no Alter is longer than `step` and consecutive ones differ by at most 0.75 |step| Δc / t_acc;
// they add up to t_acc v, the stopping distance of the goal.
std::vector<Vec3> stopping_alters(const Vec3& step, double dc_s, double t_acc_s);

// One plan of the commander's Alter stream with Paul's transitions, per Cartesian axis of the
// goal. Every axis leaves the goal's present velocity `from_velocity` (m/s, the last Alter over
// Δc) by case 2 onto a straight segment that reaches `displacement` at the same Alter as
// (3.7)'s constant steps, after `steps` Alters of dc_s (T = steps Δc, B = t v0, blend half time
// t = min(t_acc_s, T/4)). Then, per axis:
//   - rest_at_goal: the goal does not move on this axis (the table's height, a still object):
//     case 3 into C, from t before the straight part reaches it, so it arrives at rest; the
//     segment takes T1 = T - 2t and runs at (C - t v0) / (T - 2t);
//   - otherwise the goal moves on with the object: the segment takes T1 = T - t, reaches C at
//     (C - t v0) / (T - t) (no faster than the constant steps in steady state, where v0 is that
//     speed), and only if no replan comes first stops past it by case 3 (A = C, B = C = C + t v),
//     in ceil(2t / Δc) more Alters.
// A rest axis coming in so fast that B = t v0 would pass C (an earlier plan's case 3,
// interrupted) is case 3 itself, B = C, with the blend half time |C| / |v0| that keeps its
// velocity, so no rest axis ever passes its goal (the bowl never dips below the rim height).
// Every other axis reaches C at the same Alter, as in the seed's lunge.
// No velocity steps at the switch, at C or in the stop. t_acc_s = 0 gives the seed's constant
// steps displacement / steps and nothing after. The increments up to C add up to
// `displacement` exactly (the last takes up the rounding).
std::vector<Vec3> blended_steps(const Vec3& from_velocity, const Vec3& displacement, int steps, double dc_s,
                                double t_acc_s, const std::array<bool, 3>& rest_at_goal);

// Planning's yaw-pitch-roll (R = Rz(yaw) Ry(pitch) Rx(roll)).
Mat3 ypr_rotation(double yaw, double pitch, double roll);
void ypr_angles(const Mat3& r, double& yaw, double& pitch, double& roll);

}  // namespace manyeyes
