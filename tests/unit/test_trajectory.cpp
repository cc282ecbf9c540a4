// Paul's transition polynomials and Alter increments: continuity of position, velocity and
// acceleration at every joint of the three cases, and orientation increments as matrices.
#include <gtest/gtest.h>

#include <cmath>

#include "manyeyes/alter_controller.hpp"
#include "manyeyes/trajectory.hpp"

using namespace manyeyes;

namespace {

constexpr double kDeg = 3.14159265358979323846 / 180.0;

Joints deg(std::array<double, 6> d) {
  Joints q;
  for (int i = 0; i < 6; ++i) q[i] = d[i] * kDeg;
  return q;
}

// Our own worked example (the seed's Figure 2.6 has unreadable numbers): initial joints,
// goal joints, an interruption and a new goal.
const Joints kInitial = deg({0, 20, 85, 0, 75, 0});
const Joints kGoal = deg({30, 35, 70, 10, 75, -20});
const Joints kNewGoal = deg({-20, 25, 95, -5, 60, 15});

void expect_continuous(const PaulSegment& s, double t, double tol_q, double tol_qd, double tol_qdd) {
  const double e = 1e-7;
  const auto before = s.at(t - e), after = s.at(t + e);
  for (int i = 0; i < 6; ++i) {
    EXPECT_NEAR(before.q[i], after.q[i], tol_q) << "joint " << i << " at " << t;
    EXPECT_NEAR(before.qd[i], after.qd[i], tol_qd) << "joint " << i << " at " << t;
    EXPECT_NEAR(before.qdd[i], after.qdd[i], tol_qdd) << "joint " << i << " at " << t;
  }
}

// Case 2: a new goal at t leaves the trajectory where it was, with its velocity (and, with
// `acceleration`, its acceleration).
void expect_interruption_keeps_state(JointTrajectory& tr, const Joints& new_goal, double t, bool acceleration) {
  const auto before = tr.at(t);
  ASSERT_FALSE(tr.go_to(Rx130Kinematics{}.forward(new_goal), t));
  const auto after = tr.at(t);
  for (int i = 0; i < 6; ++i) {
    EXPECT_NEAR(after.q[i], before.q[i], 1e-9) << i;
    EXPECT_NEAR(after.qd[i], before.qd[i], 1e-9) << i;
    if (acceleration) {
      EXPECT_NEAR(after.qdd[i], before.qdd[i], 1e-9) << i;
    }
  }
}

}  // namespace

TEST(PaulPolynomials, SmoothStartIsContinuousAndStartsAtRest) {
  const PaulSegment s{kInitial, kInitial, kGoal, 0.2, 1.5};
  const auto start = s.at(-0.2);
  for (int i = 0; i < 6; ++i) {
    EXPECT_NEAR(start.q[i], kInitial[i], 1e-12);
    EXPECT_NEAR(start.qd[i], 0, 1e-12);
    EXPECT_NEAR(start.qdd[i], 0, 1e-12);
  }
  expect_continuous(s, 0.2, 1e-6, 1e-5, 1e-4);  // h = 1: the blend meets the straight segment
  // the straight segment: constant speed, reaching C at T1
  const auto mid = s.at(1.0), end = s.at(1.5 - 1e-9);
  for (int i = 0; i < 6; ++i) {
    EXPECT_NEAR(mid.qd[i], (kGoal[i] - kInitial[i]) / 1.5, 1e-12);
    EXPECT_NEAR(mid.qdd[i], 0, 1e-12);
    EXPECT_NEAR(end.q[i], kGoal[i], 1e-6);
  }
  // the velocity and acceleration are the derivatives of the position (checked numerically)
  for (double t = -0.19; t < 1.4; t += 0.07) {
    const double e = 1e-6;
    const auto m = s.at(t - e), p = s.at(t + e), c = s.at(t);
    for (int i = 0; i < 6; ++i) {
      EXPECT_NEAR((p.q[i] - m.q[i]) / (2 * e), c.qd[i], 1e-5) << t;
      EXPECT_NEAR((p.qd[i] - m.qd[i]) / (2 * e), c.qdd[i], 1e-3) << t;
    }
  }
}

TEST(PaulPolynomials, InterruptionAndStopKeepPositionVelocityAndAcceleration) {
  JointTrajectory tr(Rx130Kinematics{}, kInitial, 0.15, 0.6);
  const Rx130Kinematics kin;
  ASSERT_FALSE(tr.go_to(kin.forward(kGoal), 0.0));
  // interrupted on the straight part of the first motion
  const double t_int = 0.6;
  expect_interruption_keeps_state(tr, kNewGoal, t_int, true);
  // the blend onto the new goal is smooth, and the arm arrives there
  for (double t = t_int + 0.01; t < t_int + 0.3; t += 0.01) {
    const auto a = tr.at(t), b = tr.at(t + 1e-6);
    for (int i = 0; i < 6; ++i) EXPECT_NEAR(a.q[i], b.q[i], 1e-5);
  }
  double t = t_int;
  while (!tr.done(t)) t += 0.01;
  const auto there = tr.at(t);
  for (int i = 0; i < 6; ++i) EXPECT_NEAR(there.q[i], kNewGoal[i], 1e-9) << i;
  // a smooth stop from mid-motion ends at rest, continuously
  JointTrajectory st(Rx130Kinematics{}, kInitial, 0.15, 0.6);
  ASSERT_FALSE(st.go_to(kin.forward(kGoal), 0.0));
  const auto moving = st.at(0.5);
  st.stop(0.5);
  const auto stopping = st.at(0.5);
  for (int i = 0; i < 6; ++i) {
    EXPECT_NEAR(stopping.q[i], moving.q[i], 1e-9);
    EXPECT_NEAR(stopping.qd[i], moving.qd[i], 1e-9);
  }
  const auto rest = st.at(0.5 + 0.3);
  for (int i = 0; i < 6; ++i) {
    EXPECT_NEAR(rest.qd[i], 0, 1e-9);
    EXPECT_NEAR(rest.qdd[i], 0, 1e-9);
  }
}

TEST(PaulPolynomials, UnreachableGoalsAreRefusedAndThePlanKept) {
  JointTrajectory tr(Rx130Kinematics{}, kInitial, 0.15, 0.6);
  const auto refusal = tr.go_to({Vec3(3.0, 0, 0.5), tool_down_rotation()}, 0.0);
  ASSERT_TRUE(refusal);
  EXPECT_NE(refusal->find("reach"), std::string::npos) << *refusal;
  for (int i = 0; i < 6; ++i) EXPECT_NEAR(tr.at(1.0).q[i], kInitial[i], 1e-12);
}

// The controller applies each Alter rotation as R_inc = Rx Ry Rz on the goal. Increments
// taken as matrices and decomposed in that order reproduce the planned orientations; the naive
// way, differences of yaw-pitch-roll sent as rx, ry, rz, drifts away.
TEST(AlterOrientation, MatrixIncrementsAreRightAndYprDifferencesAreWrong) {
  const int steps = 200;
  Mat3 goal_ours = ypr_rotation(0.1, -0.2, 0.3), goal_naive = goal_ours;
  double y0, p0, r0;
  ypr_angles(goal_ours, y0, p0, r0);
  Pose prev{Vec3::Zero(), goal_ours};
  for (int k = 1; k <= steps; ++k) {
    const double s = static_cast<double>(k) / steps;
    const Mat3 target = ypr_rotation(0.1 + 1.2 * s, -0.2 + 0.5 * s, 0.3 - 0.9 * s);
    const AlterDelta d = alter_between(prev, {Vec3::Zero(), target});
    goal_ours = alter_rotation(d.rx, d.ry, d.rz) * goal_ours;
    double y, p, r;
    ypr_angles(target, y, p, r);
    double py, pp, pr;
    ypr_angles(prev.rotation, py, pp, pr);
    // naive: the YPR differences as if they were the Alter angles
    goal_naive = alter_rotation(r - pr, p - pp, y - py) * goal_naive;
    prev.rotation = target;
  }
  const Mat3 final_target = ypr_rotation(1.3, 0.3, -0.6);
  EXPECT_LT((goal_ours - final_target).cwiseAbs().maxCoeff(), 1e-9);
  const double naive_error = Eigen::AngleAxisd(goal_naive * final_target.transpose()).angle();
  EXPECT_GT(naive_error, 0.05) << "the naive way should drift by several degrees";
}

TEST(AlterOrientation, TrajectoryAltersSumToTheMotion) {
  JointTrajectory tr(Rx130Kinematics{}, kInitial, 0.15, 0.6);
  const Rx130Kinematics kin;
  ASSERT_FALSE(tr.go_to(kin.forward(kGoal), 0.0));
  double t_end = 0;
  while (!tr.done(t_end)) t_end += 0.004;
  const auto alters = alters_for(tr, 0.0, t_end, 0.004);  // Δc = 4 ms
  Pose p = kin.forward(kInitial);
  for (const auto& a : alters) {
    p.position += a.translation;
    p.rotation = alter_rotation(a.rx, a.ry, a.rz) * p.rotation;
  }
  const Pose goal = kin.forward(kGoal);
  EXPECT_LT((p.position - goal.position).norm(), 1e-9);
  EXPECT_LT((p.rotation - goal.rotation).cwiseAbs().maxCoeff(), 1e-9);
}

// Case 3 at every goal: the straight segment hands over to a stop t_acc before it would reach
// the goal (A = the point there, B = C = the goal), with position, velocity and acceleration
// continuous at the switch, and the arm arrives at rest. After an interruption too.
TEST(PaulPolynomials, EveryGoalIsReachedAtRest) {
  const double t_acc = 0.15;
  JointTrajectory tr(Rx130Kinematics{}, kInitial, t_acc, 0.6);
  const Rx130Kinematics kin;
  ASSERT_FALSE(tr.go_to(kin.forward(kGoal), 0.0));
  double end = 0;
  while (!tr.done(end)) end += 1e-3;
  // the straight part's speed, then the stop: find the switch where the acceleration leaves 0
  double last_straight = -1;
  for (double t = 2 * t_acc + 1e-3; t < end; t += 1e-3) {
    const auto s = tr.at(t);
    bool straight = true, moving = false;
    for (int i = 0; i < 6; ++i) {
      straight = straight && std::abs(s.qdd[i]) < 1e-12;
      moving = moving || std::abs(s.qd[i]) > 1e-6;
    }
    straight = straight && moving;
    if (straight) last_straight = t;
  }
  ASSERT_GT(last_straight, 0) << "no straight part";
  const double e = 1e-7;
  for (double t = last_straight; t < last_straight + 2e-3; t += 1e-4) {
    const auto a = tr.at(t - e), b = tr.at(t + e);
    for (int i = 0; i < 6; ++i) {
      EXPECT_NEAR(a.q[i], b.q[i], 1e-6) << t;
      EXPECT_NEAR(a.qd[i], b.qd[i], 1e-5) << t;
      EXPECT_NEAR(a.qdd[i], b.qdd[i], 1e-3) << t;
    }
  }
  EXPECT_NEAR(end - last_straight, 2 * t_acc, 2e-3) << "the stop is the blend 2 t_acc";
  const auto there = tr.at(end);
  for (int i = 0; i < 6; ++i) {
    EXPECT_NEAR(there.q[i], kGoal[i], 1e-9) << i;
    EXPECT_NEAR(there.qd[i], 0, 1e-9) << i;
    EXPECT_NEAR(there.qdd[i], 0, 1e-9) << i;
  }
  // interrupted inside that stop: case 2 leaves it with its velocity, and the new goal is
  // reached at rest as well
  const double t_int = end - t_acc;
  expect_interruption_keeps_state(tr, kNewGoal, t_int, false);
  double end2 = t_int;
  while (!tr.done(end2)) end2 += 1e-3;
  for (double t = t_int; t < end2; t += 1e-3) {
    const auto a = tr.at(t), b = tr.at(t + 1e-6);
    for (int i = 0; i < 6; ++i) EXPECT_NEAR(a.qd[i], b.qd[i], 1e-3) << t;  // no velocity step anywhere
  }
  const auto rest = tr.at(end2);
  for (int i = 0; i < 6; ++i) {
    EXPECT_NEAR(rest.q[i], kNewGoal[i], 1e-9) << i;
    EXPECT_NEAR(rest.qd[i], 0, 1e-9) << i;
  }
}

namespace {

// The largest change between consecutive Alters on any axis (the discrete velocity step)
double largest_change(const std::vector<Vec3>& steps, const Vec3& before) {
  double worst = 0;
  Vec3 prev = before;
  for (const Vec3& s : steps) {
    worst = std::max(worst, (s - prev).cwiseAbs().maxCoeff());
    prev = s;
  }
  return std::max(worst, prev.cwiseAbs().maxCoeff());  // and the step to rest after the last
}

}  // namespace

// The commander's plans (blended_steps): case 2 from the goal's velocity, case 3 into a goal at
// rest, or on past a moving one; the smoothstep blend changes the velocity by at most
// 1.5 |Δv| / (2 t_acc), so consecutive Alters differ by at most 0.75 |Δstep| Δc / t_acc.
TEST(PaulPolynomials, CommanderPlansBlendEveryReplanAndEveryGoal) {
  const double dc = 0.004, t_acc = 0.02;
  const Vec3 v0(0.3, -0.1, 0.0);  // m/s: the goal as the replan finds it
  const Vec3 gap(0.02, 0.01, -0.06);
  const int n = 40;
  // x and y move on with the object, z comes to rest at its goal (the table)
  const auto steps = blended_steps(v0, gap, n, dc, t_acc, {false, false, true});
  ASSERT_GT(steps.size(), static_cast<std::size_t>(n)) << "the moving axes stop after the goal";
  Vec3 at_goal = Vec3::Zero();
  for (int k = 0; k < n; ++k) at_goal += steps[k];
  EXPECT_LT((at_goal - gap).norm(), 1e-12) << "the goal at the same Alter as the constant steps";
  for (std::size_t k = n; k < steps.size(); ++k) EXPECT_EQ(steps[k].z(), 0) << "z rests at its goal";
  // each blend changes the step by at most the largest step plus the one it starts from
  double largest = 0;
  for (const Vec3& s : steps) largest = std::max(largest, s.cwiseAbs().maxCoeff());
  const double bound = 0.75 * dc / t_acc * (largest + (v0 * dc).cwiseAbs().maxCoeff());
  EXPECT_LE(largest_change(steps, v0 * dc), bound + 1e-12);
  // the constant steps of t_acc = 0 jump at the switch and stop dead at the goal
  const auto seed = blended_steps(v0, gap, n, dc, 0, {false, false, true});
  ASSERT_EQ(seed.size(), static_cast<std::size_t>(n));
  EXPECT_GT(largest_change(seed, v0 * dc), 3 * largest_change(steps, v0 * dc));
  // a rest axis coming in fast (B = t v0 past its goal) never passes it
  const auto in = blended_steps(Vec3(0, 0, -0.5), Vec3(0, 0, -0.004), 30, dc, t_acc, {true, true, true});
  double z = 0, lowest = 0;
  for (const Vec3& s : in) {
    z += s.z();
    lowest = std::min(lowest, z);
  }
  EXPECT_NEAR(z, -0.004, 1e-12);
  EXPECT_GE(lowest, -0.004 - 1e-12) << "passed the goal";
}

// Rotation Alters against the controller model. Calibrate and collage plan in joint space as
// the seed's section 2.2.1 does (inverse kinematics of both poses, joint interpolation, forward
// kinematics of every point), so a move whose end poses differ in orientation turns the tool
// on the way; each Alter carries the rotation increment R_i R_(i-1)^T decomposed in the
// controller's Rx Ry Rz order (2.2.2). Streamed into the AlterController every Δc, its goal
// follows the planned poses, rotation included, and ends on the goal pose; the yaw-pitch-roll
// differences sent as the Alter angles end elsewhere.
TEST(AlterOrientation, RotationAltersTakeTheControllerToThePlannedPoses) {
  const Rx130Kinematics kin;
  const double dc = 0.004;
  JointTrajectory tr(kin, kInitial, 0.15, 0.2);
  ASSERT_FALSE(tr.go_to(kin.forward(kGoal), 0.0));
  double end = 0;
  while (!tr.done(end)) end += dc;
  const auto alters = alters_for(tr, 0.0, end, dc);
  AlterController ours(kin, kInitial, 0.002, 16 * kNsPerMs, 130 * kNsPerMs, 0);
  AlterController naive(kin, kInitial, 0.002, 16 * kNsPerMs, 130 * kNsPerMs, 0);
  double turned = 0;
  std::uint64_t seq = 0;
  Pose prev = kin.forward(kInitial);
  for (std::size_t k = 0; k < alters.size(); ++k) {
    const AlterDelta& a = alters[k];
    turned = std::max({turned, std::abs(a.rx), std::abs(a.ry), std::abs(a.rz)});
    const TimeNs t = static_cast<TimeNs>((k + 1) * dc * kNsPerSec);
    const auto out = ours.apply({++seq, a.translation, a.rx, a.ry, a.rz}, t);
    ASSERT_EQ(out.status, AlterStatus::kApplied) << k << ": " << out.detail;
    const Pose planned = kin.forward(tr.at((k + 1) * dc).q);
    ASSERT_LT((ours.goal().rotation - planned.rotation).cwiseAbs().maxCoeff(), 1e-9) << k;
    ASSERT_LT((ours.goal().position - planned.position).norm(), 1e-9) << k;
    double y, p, r, py, pp, pr;
    ypr_angles(planned.rotation, y, p, r);
    ypr_angles(prev.rotation, py, pp, pr);
    naive.apply({seq, planned.position - prev.position, r - pr, p - pp, y - py}, t);
    prev = planned;
  }
  EXPECT_GT(turned, 1e-3) << "the move should turn the tool";
  const Pose goal = kin.forward(kGoal);
  EXPECT_LT((ours.goal().rotation - goal.rotation).cwiseAbs().maxCoeff(), 1e-9);
  // the controller's arm, Δf after the last Alter, stands at the goal joints
  const Joints q = ours.joints_at(static_cast<TimeNs>((end + 0.3) * kNsPerSec));
  for (int i = 0; i < 6; ++i) EXPECT_NEAR(q[i], kGoal[i], 1e-6) << i;
  EXPECT_GT(Eigen::AngleAxisd(naive.goal().rotation * goal.rotation.transpose()).angle(), 1e-3)
      << "yaw-pitch-roll differences as Alter angles should miss the goal orientation";
}
