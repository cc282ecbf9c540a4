// Paul's transition polynomials and Alter increments: continuity of position, velocity and
// acceleration at every joint of the three cases, and orientation increments as matrices.
#include <gtest/gtest.h>

#include <cmath>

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
  const auto before = tr.at(t_int);
  ASSERT_FALSE(tr.go_to(kin.forward(kNewGoal), t_int));
  const auto after = tr.at(t_int);
  for (int i = 0; i < 6; ++i) {
    EXPECT_NEAR(after.q[i], before.q[i], 1e-9) << i;
    EXPECT_NEAR(after.qd[i], before.qd[i], 1e-9) << i;
    EXPECT_NEAR(after.qdd[i], before.qdd[i], 1e-9) << i;
  }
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
