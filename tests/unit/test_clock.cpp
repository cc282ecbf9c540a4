#include <gtest/gtest.h>

#include <thread>

#include "manyeyes/tick_timing.hpp"
#include "manyeyes/time.hpp"

using namespace manyeyes;

TEST(SimulatedClock, SleepWakesExactlyWhenTimeIsSet) {
  SimulatedClock clock(1000);
  TimeNs woke_at = 0;
  std::thread sleeper([&] {
    ASSERT_TRUE(clock.sleep_until(5000));
    woke_at = clock.now();
  });
  clock.set(3000);
  clock.set(5000);
  sleeper.join();
  EXPECT_EQ(woke_at, 5000);
}

TEST(SimulatedClock, RefusesToGoBackwards) {
  SimulatedClock clock(10);
  EXPECT_THROW(clock.set(9), std::logic_error);
}

TEST(SimulatedClock, StopReleasesSleepers) {
  SimulatedClock clock(0);
  bool result = true;
  std::thread sleeper([&] { result = clock.sleep_until(1'000'000); });
  clock.stop();
  sleeper.join();
  EXPECT_FALSE(result);
}

TEST(SteadyClock, IsNearTheSystemClock) {
  SteadyClock clock;
  const TimeNs a = clock.now(), b = clock.now();
  EXPECT_LE(a, b);
  const TimeNs sys =
      std::chrono::duration_cast<std::chrono::nanoseconds>(std::chrono::system_clock::now().time_since_epoch()).count();
  EXPECT_LT(std::llabs(sys - b), 50 * kNsPerMs);
}

// It stays on the system clock (the one Fast DDS stamps receptions with) however long it
// runs: a clock anchored once drifted 5 ms a second from it on this VM. And sleep_until
// returns once now() has reached the time.
TEST(SteadyClock, StaysOnTheSystemClockAndSleepsUntilTheTime) {
  SteadyClock clock;
  for (int i = 0; i < 4; ++i) {
    const TimeNs t = clock.now() + 500 * kNsPerMs;
    ASSERT_TRUE(clock.sleep_until(t));
    EXPECT_GE(clock.now(), t);
  }
  const TimeNs sys =
      std::chrono::duration_cast<std::chrono::nanoseconds>(std::chrono::system_clock::now().time_since_epoch()).count();
  EXPECT_LT(std::llabs(sys - clock.now()), 2 * kNsPerMs);
}

// A step is a change of (synchronised - monotonic) of the threshold or more between two
// readings; the rate difference of the two clocks is followed, not counted; a reading older
// than the last observed says nothing; a step is counted once.
TEST(ClockStepDetector, CountsAStepOnceAndFollowsTheRateDifference) {
  ClockStepDetector d(0, 0);
  TimeNs mono = 0, offset = 0;
  for (int i = 0; i < 1000; ++i) {  // 0.5 % apart, read every 4 ms: 20 us a reading
    mono += 4 * kNsPerMs;
    offset += 20'000;
    d.observe(offset, mono, mono + offset);
  }
  EXPECT_EQ(d.steps().count, 0u) << "the rate difference (20 ms over 4 s) was taken for a step";
  offset -= kNsPerSec;  // NTP steps the clock back by a second
  mono += 4 * kNsPerMs;
  d.observe(offset, mono, mono + offset);
  d.observe(offset, mono + 1, mono + 1 + offset);
  d.observe(offset + kNsPerSec, mono - 1, mono - 1 + offset + kNsPerSec);  // read before the step, seen late
  const ClockSteps s = d.steps();
  EXPECT_EQ(s.count, 1u);
  EXPECT_EQ(s.last, -kNsPerSec);
  EXPECT_EQ(s.last_at, mono + offset);
  d.observe(offset + ClockStepDetector::kThreshold, mono + 2, 0);  // forward, at the threshold
  EXPECT_EQ(d.steps().count, 2u);
}

// SteadyClock reads the system clock as it is (an injected step moves now(), not monotonic())
// and finds the step; a sleep on the monotonic clock is not moved by it.
TEST(SteadyClock, AStepMovesNowNotTheMonotonicClockAndIsFound) {
  SteadyClock clock;
  const TimeNs now0 = clock.now(), mono0 = clock.monotonic();
  clock.inject_step(-kNsPerSec);
  const TimeNs now1 = clock.now(), mono1 = clock.monotonic();
  EXPECT_LT(now1, now0 - kNsPerSec / 2);
  EXPECT_GE(mono1, mono0);
  ASSERT_EQ(clock.steps().count, 1u);
  EXPECT_NEAR(static_cast<double>(clock.steps().last), -1e9, 1e6);
  const TimeNs wake = clock.monotonic() + 20 * kNsPerMs;
  ASSERT_TRUE(clock.sleep_until_monotonic(wake));
  EXPECT_GE(clock.monotonic(), wake);
}

// ---- a periodic task's punctuality ----------------------------------------------------------

TEST(TickTiming, MeasuresLatenessAndJitterOnTheReleaseGrid) {
  const TimeNs p = 4 * kNsPerMs;  // Δc
  TickTiming t(p);
  // 99 ticks on time, one 2 ms late: one late wake-up, and two periods off by 2 ms
  for (int k = 1; k <= 100; ++k) t.tick(k * p, k * p + (k == 50 ? 2 * kNsPerMs : 0));
  EXPECT_EQ(t.release_late().count(), 100);
  EXPECT_EQ(t.release_late().max(), 2 * kNsPerMs);
  EXPECT_EQ(t.release_late().quantile(0.98), 0);
  EXPECT_EQ(t.release_late().quantile(1.0), 2 * kNsPerMs);
  EXPECT_EQ(t.period_jitter().count(), 99);
  EXPECT_EQ(t.period_jitter().quantile(0.97), 0);
  EXPECT_EQ(t.period_jitter().quantile(0.99), 2 * kNsPerMs);
}

TEST(TickTiming, ATickSkippedAfterAnOverrunIsNotJitter) {
  const TimeNs p = 4 * kNsPerMs;
  TickTiming t(p);
  t.tick(p, p);
  t.tick(3 * p, 3 * p + 10'000);  // the release at 2p was skipped: 10 us off its own release
  EXPECT_EQ(t.period_jitter().max(), 10'000);
}

TEST(DurationHistogram, AQuantilePastItsRangeIsTheMaximumNeverLess) {
  DurationHistogram h;
  h.add(5 * kNsPerMs);
  h.add(80 * kNsPerMs);  // beyond the 50 ms of bins
  EXPECT_EQ(h.quantile(0.5), 5 * kNsPerMs);
  EXPECT_EQ(h.quantile(0.99), 80 * kNsPerMs);
  EXPECT_EQ(h.max(), 80 * kNsPerMs);
}
