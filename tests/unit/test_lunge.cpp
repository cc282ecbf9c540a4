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
