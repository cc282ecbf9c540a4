// The robot's supervisor (supervisor.hpp), driven with exact times.
#include <gtest/gtest.h>

#include <cmath>

#include "manyeyes/supervisor.hpp"
#include "manyeyes/trajectory.hpp"

using namespace manyeyes;

namespace {

constexpr TimeNs kMs = kNsPerMs;

// The checked-in contract's figures (qos/manyeyes_profiles.xml), written out so the logic is
// tested alone; test_systems.cpp runs it on the contracts themselves.
SupervisorTiming timing() {
  SupervisorTiming t;
  t.dc = 4 * kMs;
  t.alter_deadline = 50 * kMs;  // the leases (dds::supervisor_timing)
  t.alter_max_age = 50 * kMs;
  t.joint_deadline = 100 * kMs;
  t.track_deadline = 200 * kMs;
  t.track_lease = 200 * kMs;
  t.motion_lag_max = 138 * kMs;
  t.stop_t_acc = 100 * kMs;
  t.resume_after = 200 * kMs;
  t.protective_clear = 1000 * kMs;
  t.max_blind = 500 * kMs;
  return t;
}

constexpr double kD = 0.002;

// Feeds every input the supervisor watches at its own rate from `from` to `to` (a tick every
// Δc), with `step` as the commander's Alter; returns the stop steps the ticks gave.
struct Cell {
  Supervisor sup{timing(), kD, true};
  TimeNs now = 1000 * kMs;
  bool alters = true, joints = true, tracks = true, fresh = true;
  Vec3 step = Vec3::Zero();
  AlterBasis basis;
  std::vector<Vec3> stops;
  std::vector<AlterVerdict> verdicts;
  void run_for(TimeNs dt) {
    const TimeNs end = now + dt;
    for (; now < end; now += 4 * kMs) {
      if (joints && now % (16 * kMs) == 0) sup.on_joint_state(now);
      if (tracks && now % (40 * kMs) == 0) sup.on_track(true, fresh, now);
      if (alters) verdicts.push_back(sup.on_alter(step, false, basis, now));
      if (auto s = sup.tick(now)) stops.push_back(*s);
    }
  }
};

}  // namespace

TEST(Supervisor, HoldsUntilEveryInputHasBeenFreshForALeaseThenRuns) {
  Cell c;
  EXPECT_EQ(c.sup.state(), SupervisorState::kHolding);
  c.run_for(100 * kMs);
  EXPECT_EQ(c.sup.state(), SupervisorState::kHolding) << "fresh for less than resume_after";
  EXPECT_GT(c.sup.alters_held(), 0);
  EXPECT_EQ(c.sup.alters_refused(), 0) << "zero Alters are held, not refused";
  c.run_for(200 * kMs);
  EXPECT_EQ(c.sup.state(), SupervisorState::kRunning);
  EXPECT_TRUE(c.stops.empty());
}

TEST(Supervisor, ADeadCommanderIsStoppedSmoothlyWithinTheBound) {
  Cell c;
  c.run_for(300 * kMs);
  ASSERT_EQ(c.sup.state(), SupervisorState::kRunning);
  c.step = Vec3(kD, -0.5 * kD, 0);  // moving at d/Δc on x
  c.run_for(100 * kMs);
  ASSERT_TRUE(c.verdicts.back().apply);
  const TimeNs died = c.now;
  c.alters = false;  // the commander is gone
  c.run_for(600 * kMs);
  ASSERT_EQ(c.sup.state(), SupervisorState::kHolding);
  EXPECT_NE(c.sup.cause().find("alter_command stale"), std::string::npos) << c.sup.cause();
  ASSERT_FALSE(c.stops.empty());
  // the stop: every step within d, falling smoothly from the last velocity to zero
  const auto t = timing();
  Vec3 prev = c.step, sum = Vec3::Zero();
  for (const Vec3& s : c.stops) {
    EXPECT_LE(s.cwiseAbs().maxCoeff(), kD * (1 + 1e-12));
    EXPECT_LE((s - prev).norm(), 0.75 * c.step.norm() * ns_to_s(t.dc) / ns_to_s(t.stop_t_acc) + 1e-12);
    EXPECT_LE(s.norm(), prev.norm() + 1e-15) << "the speed never rises";
    prev = s;
    sum += s;
  }
  EXPECT_NEAR((sum - c.step / ns_to_s(t.dc) * ns_to_s(t.stop_t_acc)).norm(), 0, 1e-9) << "the goal stops at A + t_acc v";
  EXPECT_EQ(static_cast<long>(c.stops.size()), 2 * t.stop_t_acc / t.dc);
  // it started within the deadline and a tick of the last Alter
  const auto trs = c.sup.take_transitions();
  ASSERT_FALSE(trs.empty());
  const auto& stop = trs.back();
  EXPECT_EQ(stop.to, SupervisorState::kHolding);
  EXPECT_TRUE(stop.interrupted_motion);
  EXPECT_LE(stop.at - (died - t.dc), t.alter_deadline + t.dc);
  const StopBound b = stop_bound(t, kD, WatchedInput::kAlterStream);
  EXPECT_DOUBLE_EQ(b.time_ms, 50 + 4 + 200 + 138);
  EXPECT_NEAR(b.distance_m, std::sqrt(3.0) * kD / 0.004 * (0.138 + 0.05 + 0.004 + 0.1), 1e-12);
  EXPECT_LE(ns_to_ms(stop.at - died) + 2 * ns_to_ms(t.stop_t_acc) + ns_to_ms(t.motion_lag_max), b.time_ms);
}

TEST(Supervisor, RefusesMovingAltersWhileHoldingAndResumesOnlyWhenTheStopHasEndedAndInputsAreFresh) {
  Cell c;
  c.run_for(300 * kMs);
  c.step = Vec3(kD, 0, 0);
  c.run_for(40 * kMs);
  c.tracks = false;  // the tracker dies; the commander keeps extrapolating
  c.run_for(300 * kMs);
  ASSERT_EQ(c.sup.state(), SupervisorState::kHolding);
  EXPECT_NE(c.sup.cause().find("tracked_object"), std::string::npos) << c.sup.cause();
  EXPECT_GT(c.sup.alters_refused(), 0);
  EXPECT_FALSE(c.verdicts.back().apply);
  EXPECT_NE(c.verdicts.back().refusal.find("holding"), std::string::npos) << c.verdicts.back().refusal;
  c.tracks = true;
  c.step = Vec3::Zero();
  c.run_for(100 * kMs);
  EXPECT_EQ(c.sup.state(), SupervisorState::kHolding) << "fresh again for less than a lease";
  c.run_for(200 * kMs);
  EXPECT_EQ(c.sup.state(), SupervisorState::kRunning);
}

TEST(Supervisor, ATrackLostForItsLeaseStopsUnlessTheLungeEndsBlindWithinMaxBlind) {
  // the lunge's last stretch: committed to end 300 ms after the last measurement (within 500)
  {
    Cell c;
    c.run_for(300 * kMs);
    c.step = Vec3(0, 0, -kD);
    c.basis = {c.now - 10 * kMs, c.now + 300 * kMs};
    c.run_for(40 * kMs);
    c.fresh = false;  // the bowl hides the object
    c.run_for(250 * kMs);
    EXPECT_EQ(c.sup.state(), SupervisorState::kRunning) << c.sup.cause();
  }
  // committed to end 800 ms after it: a track lost early in the lunge stops it
  {
    Cell c;
    c.run_for(300 * kMs);
    c.step = Vec3(0, 0, -kD);
    c.basis = {c.now - 10 * kMs, c.now + 800 * kMs};
    c.run_for(40 * kMs);
    c.fresh = false;
    c.run_for(250 * kMs);
    EXPECT_EQ(c.sup.state(), SupervisorState::kHolding);
    EXPECT_NE(c.sup.cause().find("no fresh measurement"), std::string::npos) << c.sup.cause();
  }
}

TEST(Supervisor, AProtectiveStopIsLatchedUntilItsCauseHasBeenClear) {
  Cell c;
  c.run_for(300 * kMs);
  c.step = Vec3(kD, 0, 0);
  c.run_for(20 * kMs);
  c.sup.protective_stop("intrusion at 0.4 m", c.now);
  c.run_for(500 * kMs);
  EXPECT_EQ(c.sup.state(), SupervisorState::kProtectiveStop);
  EXPECT_FALSE(c.stops.empty());
  const TimeNs last_seen = c.now;
  c.sup.protective_stop("intrusion at 0.5 m", last_seen);
  c.step = Vec3::Zero();
  c.run_for(900 * kMs);
  EXPECT_EQ(c.sup.state(), SupervisorState::kProtectiveStop) << "clear for less than protective_clear";
  c.run_for(200 * kMs);
  EXPECT_EQ(c.sup.state(), SupervisorState::kRunning);
}

TEST(Supervisor, AFaultStopsAndNeverResumes) {
  Cell c;
  c.run_for(300 * kMs);
  c.step = Vec3(kD, 0, 0);
  c.run_for(20 * kMs);
  c.sup.fault("a handler threw", c.now);
  c.run_for(3000 * kMs);
  EXPECT_EQ(c.sup.state(), SupervisorState::kFault);
  EXPECT_EQ(static_cast<long>(c.stops.size()), 50);
  EXPECT_LE(c.sup.max_stop_step_m(), kD);
}

TEST(Supervisor, ACommitmentWithNoMeasurementIsRefused) {
  Cell c;
  c.run_for(300 * kMs);
  const AlterVerdict v = c.sup.on_alter(Vec3(kD, 0, 0), false, {0, c.now + 100 * kMs}, c.now);
  EXPECT_FALSE(v.apply);
  EXPECT_NE(v.refusal.find("no measurement"), std::string::npos) << v.refusal;
}

TEST(StoppingAlters, FallFromTheStepToRestAndAddUpToTAccV) {
  const Vec3 step(0.002, 0.001, -0.0015);
  const auto s = stopping_alters(step, 0.004, 0.1);
  ASSERT_EQ(s.size(), 50u);
  Vec3 sum = Vec3::Zero();
  for (const auto& a : s) sum += a;
  EXPECT_NEAR((sum - step / 0.004 * 0.1).norm(), 0, 1e-12);
  EXPECT_NEAR((s.front() - step).norm(), 0, 0.01 * step.norm()) << "the first keeps the velocity";
  EXPECT_LT(s.back().norm(), 0.001 * step.norm()) << "the last is almost at rest";
  EXPECT_TRUE(stopping_alters(Vec3::Zero(), 0.004, 0.1).empty());
}

// The synchronised clock steps back a second: with its times moved by the step every lease
// reads the same age as before, so a commander that dies at the step is stopped within its
// lease on the new clock, not a second later; inputs that go on keep it running.
TEST(Supervisor, AfterAClockStepItsLeasesReadTheSameAges) {
  for (const bool commander_dies : {false, true}) {
    Cell c;
    c.step = Vec3(0.001, 0, 0);
    c.run_for(400 * kMs);
    ASSERT_EQ(c.sup.state(), SupervisorState::kRunning);
    c.now -= 1000 * kMs;
    c.sup.shift_time(-1000 * kMs);
    c.alters = !commander_dies;
    c.run_for(timing().alter_deadline + 3 * timing().dc);
    if (commander_dies) {
      EXPECT_EQ(c.sup.state(), SupervisorState::kHolding) << "the dead commander was not noticed within its lease";
      EXPECT_NE(c.sup.cause().find("alter_command"), std::string::npos) << c.sup.cause();
    } else {
      EXPECT_EQ(c.sup.state(), SupervisorState::kRunning) << c.sup.cause();
    }
  }
}
