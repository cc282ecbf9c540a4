#include <gtest/gtest.h>

#include <random>

#include "manyeyes/alter_controller.hpp"

using namespace manyeyes;

namespace {
const Joints kHome = {0, 20 * M_PI / 180, 85 * M_PI / 180, 0, 75 * M_PI / 180, 0};
constexpr TimeNs kCycle = 16 * kNsPerMs, kLag = 130 * kNsPerMs;

AlterController controller(TimeNs start = 0) {
  return AlterController(Rx130Kinematics(), kHome, 0.002, kCycle, kLag, start);
}

// When the arm first reaches the goal after a single Alter at t_a, sampled every 1 ms.
TimeNs completion(AlterController& c, TimeNs ta) {
  Rx130Kinematics kin;
  const Vec3 goal = c.goal().position;
  for (TimeNs t = ta; t < ta + 400 * kNsPerMs; t += kNsPerMs)
    if ((kin.forward(c.joints_at(t)).position - goal).norm() < 1e-9) return t;
  return -1;
}
}  // namespace

TEST(AlterController, AltersAreRelativeAndCumulative) {
  auto c = controller();
  const Vec3 start = c.goal().position;
  for (std::uint64_t s = 1; s <= 10; ++s) c.apply({s, Vec3(0.001, -0.002, 0.0005)}, 0);
  EXPECT_LT((c.goal().position - (start + Vec3(0.01, -0.02, 0.005))).norm(), 1e-12);
  EXPECT_EQ(c.last_goal_sequence(), 10u);
}

TEST(AlterController, MotionCompletesDfAfterTheLastCommand) {
  // Δf = D + T + (pickup wait in [0, T)): uniform in [D + T, D + 2T), D = Δf - 1.5 T
  std::mt19937 rng(5);
  double sum = 0;
  const int n = 200;
  for (int i = 0; i < n; ++i) {
    auto c = controller();
    const TimeNs ta = kNsPerSec + std::uniform_int_distribution<TimeNs>(0, kCycle - 1)(rng);
    ASSERT_EQ(c.apply({1, Vec3(0.0, 0.0, -0.002)}, ta).status, AlterStatus::kApplied);
    const TimeNs done = completion(c, ta);
    ASSERT_GT(done, 0);
    const TimeNs lag = done - ta;
    EXPECT_GE(lag, c.pipeline_delay() + kCycle - kNsPerMs);
    EXPECT_LE(lag, c.pipeline_delay() + 2 * kCycle + kNsPerMs);  // 1 ms sampling
    sum += ns_to_ms(lag);
  }
  EXPECT_NEAR(sum / n, 130.0, 2.0);
}

TEST(AlterController, NothingMovesBeforeThePipelineDelay) {
  auto c = controller();
  const Joints before = c.joints_at(kNsPerSec);
  c.apply({1, Vec3(0.002, 0, 0)}, kNsPerSec);
  const Joints at = c.joints_at(kNsPerSec + c.pipeline_delay());
  for (int i = 0; i < 6; ++i) EXPECT_DOUBLE_EQ(at[i], before[i]);
}

TEST(AlterController, RefusesAStepLargerThanD) {
  auto c = controller();
  const Vec3 start = c.goal().position;
  const auto out = c.apply({1, Vec3(0.0025, 0, 0)}, 0);
  EXPECT_EQ(out.status, AlterStatus::kStepTooLarge);
  EXPECT_NE(out.detail.find("limit is 2 mm"), std::string::npos) << out.detail;
  EXPECT_EQ(c.rejected(), 1u);
  EXPECT_LT((c.goal().position - start).norm(), 1e-15);
}

TEST(AlterController, RefusesAnUnreachableGoal) {
  auto c = controller();
  AlterOutcome last;
  std::uint64_t s = 0;
  for (int i = 0; i < 2000 && last.status == AlterStatus::kApplied; ++i) last = c.apply({++s, Vec3(0.002, 0, 0)}, 0);
  EXPECT_EQ(last.status, AlterStatus::kUnreachable);
  EXPECT_LT(c.goal().position.x(), 1.9);
}

TEST(AlterController, CountsLostSequenceNumbers) {
  auto c = controller();
  c.apply({1, Vec3::Zero()}, 0);
  const auto out = c.apply({4, Vec3::Zero()}, 0);
  EXPECT_EQ(out.lost_before, 2u);
  EXPECT_EQ(c.lost(), 2u);
}

// A wider motion-lag spread: Δf spans [Δf - S/2, Δf + S/2) about the same mean (S = 30 ms:
// 115-145 ms, as wide as the seed's observed 120-150 ms).
TEST(AlterController, TheMotionLagSpreadIsConfigurable) {
  std::mt19937 rng(9);
  const TimeNs spread = 30 * kNsPerMs;
  double sum = 0, lo = 1e9, hi = 0;
  const int n = 400;
  for (int i = 0; i < n; ++i) {
    AlterController c(Rx130Kinematics(), kHome, 0.002, kCycle, kLag, 0, spread, 7);
    const TimeNs ta = kNsPerSec + std::uniform_int_distribution<TimeNs>(0, 20 * kCycle)(rng);
    ASSERT_EQ(c.apply({1, Vec3(0.0, 0.0, -0.002)}, ta).status, AlterStatus::kApplied);
    const TimeNs done = completion(c, ta);
    ASSERT_GT(done, 0);
    const double lag = ns_to_ms(done - ta);
    sum += lag;
    lo = std::min(lo, lag);
    hi = std::max(hi, lag);
  }
  EXPECT_NEAR(sum / n, 130.0, 2.5);
  EXPECT_GE(lo, 115.0 - 1.0);
  EXPECT_LE(hi, 145.0 + 1.0);
  EXPECT_GT(hi - lo, 24.0);  // wider than one cycle's 16 ms
  EXPECT_THROW(AlterController(Rx130Kinematics(), kHome, 0.002, kCycle, kLag, 0, 40 * kNsPerMs), std::invalid_argument);
}

// Alters arriving faster than 500 Hz take effect one per 2 ms: the third of three that
// arrive together is picked up a trajectory cycle later when its slot crosses a pickup.
TEST(AlterController, AcceptsAltersAtUpTo500Hz) {
  auto one = controller();
  const TimeNs ta = 10 * kCycle - one.pipeline_delay() - kNsPerMs;  // 1 ms before cycle 10's pickup
  one.apply({1, Vec3(0, 0, -0.002)}, ta);
  EXPECT_EQ(one.bunched(), 0u);
  auto bunched = controller();
  bunched.apply({1, Vec3(0.001, 0, 0)}, ta);
  bunched.apply({2, Vec3(0.001, 0, 0)}, ta);
  bunched.apply({3, Vec3(0, 0, -0.002)}, ta);
  EXPECT_EQ(bunched.bunched(), 2u);
  const TimeNs t_one = completion(one, ta), t_bunched = completion(bunched, ta);
  ASSERT_GT(t_one, 0);
  ASSERT_GT(t_bunched, 0);
  EXPECT_EQ(t_bunched - t_one, kCycle);
}

// After a step of the synchronised clock the controller's timeline moves with it: the arm's
// joints at the same moment read the same on the new clock, and it goes on moving to the goals
// already sent as it would have.
TEST(AlterController, AClockStepMovesItsTimelineAndTheArmRunsOn) {
  AlterController a = controller(), b = controller();
  for (int i = 1; i <= 50; ++i) {
    const AlterStep s{static_cast<std::uint64_t>(i), Vec3(0.001, 0, 0)};
    a.apply(s, i * 4 * kNsPerMs);
    b.apply(s, i * 4 * kNsPerMs);
  }
  constexpr TimeNs kStep = -1000 * kNsPerMs;
  const TimeNs at = 210 * kNsPerMs;
  a.joints_at(at);
  b.joints_at(at);
  b.shift_time(kStep);
  EXPECT_GT(a.tool_speed_max(at, at + kLag), 0.1);
  EXPECT_NEAR(a.tool_speed_max(at, at + kLag), b.tool_speed_max(at + kStep, at + kStep + kLag), 1e-9);
  for (TimeNs t = at; t < at + 300 * kNsPerMs; t += 4 * kNsPerMs) {
    const Joints qa = a.joints_at(t), qb = b.joints_at(t + kStep);
    for (int j = 0; j < 6; ++j) EXPECT_NEAR(qa[j], qb[j], 1e-12) << "joint " << j << " at " << ns_to_ms(t) << " ms";
  }
}
