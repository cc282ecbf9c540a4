#include <gtest/gtest.h>

#include <random>

#include "manyeyes/lunge.hpp"

using namespace manyeyes;

namespace {
const LungeTiming kSeed{0.004, 0.130, 0.002};  // Δc = 4 ms, Δf = 130 ms, d = 2 mm
}

TEST(Lunge, PresentPositionCompensatesTheProcessingLag) {  // (3.1)
  const Vec3 x = present_position(Vec3(0.1, 0.2, 0.0), Vec3(0.09, 0.0, 0.0), 0.151);
  EXPECT_NEAR(x.x(), 0.1 + 0.09 * 0.151, 1e-15);
  EXPECT_NEAR(x.y(), 0.2, 1e-15);
}

TEST(Lunge, ImpactPointForFixedN) {  // (3.2): Δi = Δc (N - 1) + Δf
  const Vec3 x = impact_point(Vec3(0, 0, 0), Vec3(0.1, -0.05, 0), 10, kSeed);
  EXPECT_NEAR(x.x(), 0.1 * (0.036 + 0.130), 1e-15);
  EXPECT_NEAR(x.y(), -0.05 * 0.166, 1e-15);
}

// By hand: v = 0.1 m/s from rest at the object.
// n = ceil(((0.130 - 0.004) 0.1 + 0) / (0.002 - 0.004 * 0.1)) = ceil(0.0126 / 0.0016) = ceil(7.875) = 8
// Δi = 0.004 * 7 + 0.130 = 0.158 s, impact 0.0158 m, Δd = 0.0158 / 8 = 0.001975 m.
TEST(Lunge, HandComputedMovingObject) {
  const LungePlan p = plan_intercept(Vec3::Zero(), Vec3(0.1, 0, 0), Vec3::Zero(), kSeed);
  ASSERT_TRUE(p.feasible);
  EXPECT_EQ(p.n_axis[0], 8);
  EXPECT_EQ(p.n_axis[1], 0);
  EXPECT_EQ(p.steps, 8);
  EXPECT_NEAR(p.impact_in_s, 0.158, 1e-12);
  EXPECT_NEAR(p.impact.x(), 0.0158, 1e-12);
  EXPECT_NEAR(p.step.x(), 0.001975, 1e-12);
}

// By hand: object 10 mm ahead, coming back at 50 mm/s.
// n = ceil((0.126 * 0.05 + 0.01) / (0.002 - 0.0002)) = ceil(0.0163 / 0.0018) = ceil(9.056) = 10
// Δi = 0.036 + 0.130 = 0.166 s, impact = 0.01 - 0.05 * 0.166 = 0.0017 m, Δd = 0.00017 m.
TEST(Lunge, HandComputedOffsetAndReversing) {
  const LungePlan p = plan_intercept(Vec3(0.01, 0, 0), Vec3(-0.05, 0, 0), Vec3::Zero(), kSeed);
  EXPECT_EQ(p.steps, 10);
  EXPECT_NEAR(p.impact.x(), 0.0017, 1e-12);
  EXPECT_NEAR(p.step.x(), 0.00017, 1e-12);
}

TEST(Lunge, NIsTheSlowestAxis) {  // (3.7)
  // z: 300 mm descent at rest -> n = 150; x: moving at 0.1 m/s -> n = 8
  const LungePlan p = plan_intercept(Vec3(0, 0, 0.0), Vec3(0.1, 0, 0), Vec3(0, 0, 0.3), kSeed);
  EXPECT_EQ(p.n_axis[2], 150);
  EXPECT_EQ(p.n_axis[0], 8);
  EXPECT_EQ(p.steps, 150);
  EXPECT_NEAR(p.impact_in_s, 0.004 * 149 + 0.130, 1e-12);
  EXPECT_NEAR(p.step.z(), -0.002, 1e-12);
  EXPECT_NEAR(p.step.x(), 0.1 * p.impact_in_s / 150, 1e-12);
}

TEST(Lunge, RefusesAnObjectFasterThanOneAlterPerCycle) {  // (3.6): |v| < d / Δc = 0.5 m/s
  const LungePlan p = plan_intercept(Vec3::Zero(), Vec3(0, 0.6, 0), Vec3::Zero(), kSeed);
  EXPECT_FALSE(p.feasible);
  EXPECT_EQ(p.violating_axis, 1);
  EXPECT_DOUBLE_EQ(p.violating_speed, 0.6);
  EXPECT_EQ(p.steps, 0);
  EXPECT_FALSE(plan_intercept(Vec3::Zero(), Vec3(0.5, 0, 0), Vec3::Zero(), kSeed).feasible);  // the limit itself
}

// Seeded property: every feasible plan keeps each Alter within d and lands on x_t + v Δi.
TEST(Lunge, PlansNeverExceedTheAlterStep) {
  std::mt19937 rng(42);
  std::uniform_real_distribution<double> pos(-0.5, 0.5), vel(-0.45, 0.45);
  for (int i = 0; i < 5000; ++i) {
    const Vec3 x(pos(rng), pos(rng), pos(rng)), v(vel(rng), vel(rng), vel(rng)), c(pos(rng), pos(rng), pos(rng));
    const LungePlan p = plan_intercept(x, v, c, kSeed);
    ASSERT_TRUE(p.feasible);
    for (int a = 0; a < 3; ++a) ASSERT_LE(std::abs(p.step[a]), kSeed.d_max_m * (1 + 1e-9)) << "case " << i;
    ASSERT_LT((c + p.steps * p.step - (x + v * p.impact_in_s)).norm(), 1e-12);
  }
}

TEST(Lunge, MeasuredStrategyGoesToThePositionItself) {
  const LungePlan p = plan_to_measured(Vec3(0.01, 0, 0), Vec3::Zero(), kSeed);
  EXPECT_EQ(p.steps, 5);
  EXPECT_NEAR(p.step.x(), 0.002, 1e-15);
  EXPECT_NEAR(p.impact.x(), 0.01, 1e-15);
}

// By hand, the commanded position trailing the object (what (3.5) assumes): both forms agree.
// x_t = 0, v = 0.1 m/s, commanded 5 mm behind: (3.5) n = ceil((0.0126 + 0.005) / 0.0016) = 11;
// smallest: g = 0 + 0.0126 + 0.005 = 0.0176, away, n = ceil(0.0176 / 0.0016) = 11.
TEST(Lunge, SmallestNEqualsEq35WhenTheCommandedPositionTrails) {
  const Vec3 behind(-0.005, 0, 0);
  const LungePlan a = plan_intercept(Vec3::Zero(), Vec3(0.1, 0, 0), behind, kSeed);
  const LungePlan b = plan_intercept_smallest(Vec3::Zero(), Vec3(0.1, 0, 0), behind, kSeed);
  EXPECT_EQ(a.steps, 11);
  EXPECT_EQ(b.steps, 11);
  EXPECT_NEAR((a.impact - b.impact).norm(), 0, 1e-15);
}

// By hand, a replanned goal already 12 mm ahead of an object at 0.3 m/s:
// (3.5): n = ceil((0.126 * 0.3 + 0.012) / (0.002 - 0.0012)) = ceil(0.0498 / 0.0008) = 63 (0.25 s);
// smallest: g = 0.0378 - 0.012 = 0.0258, away, n = ceil(0.0258 / 0.0008) = ceil(32.25) = 33.
// Both land on x_t + v Δi with every Alter within d.
TEST(Lunge, SmallestNIsShorterWhenTheGoalIsAlreadyAhead) {
  const Vec3 ahead(0.012, 0, 0), v(0.3, 0, 0);
  const LungePlan a = plan_intercept(Vec3::Zero(), v, ahead, kSeed);
  const LungePlan b = plan_intercept_smallest(Vec3::Zero(), v, ahead, kSeed);
  EXPECT_EQ(a.steps, 63);
  EXPECT_EQ(b.steps, 33);
  EXPECT_NEAR(b.impact.x(), 0.3 * (0.004 * 32 + 0.130), 1e-12);
  EXPECT_LE(std::abs(b.step.x()), kSeed.d_max_m);
  // an object moving toward a goal 30 mm ahead of it at 50 mm/s
  const LungePlan c = plan_intercept_smallest(Vec3(0, 0, 0), Vec3(0.05, 0, 0), Vec3(0.03, 0, 0), kSeed);
  // g = 0.0063 - 0.03 = -0.0237, v > 0: toward, n = ceil(0.0237 / (0.002 + 0.0002)) = ceil(10.77) = 11
  EXPECT_EQ(c.steps, 11);
  EXPECT_FALSE(plan_intercept_smallest(Vec3::Zero(), Vec3(0, 0.5, 0), Vec3::Zero(), kSeed).feasible);  // (3.6)
}

// Seeded property: the smallest N never exceeds (3.5)'s, and its plans keep every Alter within
// d and land on x_t + v Δi; N - 1 would break the step limit on some axis.
TEST(Lunge, SmallestNIsTheSmallestThatKeepsEveryAlterWithinD) {
  std::mt19937 rng(7);
  std::uniform_real_distribution<double> pos(-0.5, 0.5), vel(-0.45, 0.45);
  for (int i = 0; i < 5000; ++i) {
    const Vec3 x(pos(rng), pos(rng), pos(rng)), v(vel(rng), vel(rng), vel(rng)), c(pos(rng), pos(rng), pos(rng));
    const LungePlan p = plan_intercept_smallest(x, v, c, kSeed);
    ASSERT_TRUE(p.feasible);
    ASSERT_LE(p.steps, plan_intercept(x, v, c, kSeed).steps) << "case " << i;
    for (int a = 0; a < 3; ++a) ASSERT_LE(std::abs(p.step[a]), kSeed.d_max_m * (1 + 1e-9)) << "case " << i;
    ASSERT_LT((c + p.steps * p.step - (x + v * p.impact_in_s)).norm(), 1e-12);
    if (p.steps > 1) {
      const int n = p.steps - 1;
      const Vec3 shorter = (impact_point(x, v, n, kSeed) - c) / n;
      ASSERT_GT(shorter.cwiseAbs().maxCoeff(), kSeed.d_max_m * (1 - 1e-9)) << "case " << i;
    }
  }
}
