#include <gtest/gtest.h>

#include <chrono>
#include <thread>

#include "manyeyes/host_stalls.hpp"

using namespace manyeyes;

namespace {
constexpr TimeNs ms(double v) { return static_cast<TimeNs>(v * 1e6); }
const TimeNs t0 = 1'800'000'000LL * kNsPerSec;
}  // namespace

TEST(HostStalls, ALatencyAlarmIsExplainedOnlyByAPauseCoveringItsExcess) {
  // an Alter 4.5 ms in flight against a 3 ms budget, received at t0 + 10 ms
  const auto span = alarm_span("latency_budget", 4.5, 3.0, 4.0, t0 + ms(10), t0 + ms(10));
  ASSERT_TRUE(span);
  // a 2 ms pause inside the 4.5 ms flight explains the 1.5 ms excess
  EXPECT_TRUE(explained_by_stalls(*span, {{0, t0 + ms(6), t0 + ms(8)}}));
  // a 1 ms pause does not: without it the sample would still have been 0.5 ms late
  EXPECT_FALSE(explained_by_stalls(*span, {{0, t0 + ms(6), t0 + ms(7)}}));
  // a long pause that ended before the sample was written explains nothing
  EXPECT_FALSE(explained_by_stalls(*span, {{1, t0, t0 + ms(5)}}));
  // nor one that began after it was received
  EXPECT_FALSE(explained_by_stalls(*span, {{1, t0 + ms(10.5), t0 + ms(20)}}));
  // only part of a pause inside the flight counts
  EXPECT_TRUE(explained_by_stalls(*span, {{1, t0 + ms(3), t0 + ms(7.1)}}));
  EXPECT_FALSE(explained_by_stalls(*span, {{1, t0 + ms(3), t0 + ms(6.9)}}));
}

TEST(HostStalls, ADeadlineMissIsExplainedByAPauseCoveringTheDeadlinesSlack) {
  // Alter: period 4 ms, deadline 8 ms; the miss was noticed at t0 + 20 ms, 8 ms after the last sample
  const auto span = alarm_span("deadline_missed_requested", 8.0, 8.0, 4.0, t0 + ms(20), t0 + ms(20));
  ASSERT_TRUE(span);
  EXPECT_TRUE(explained_by_stalls(*span, {{0, t0 + ms(13), t0 + ms(18)}}));   // 5 ms of the 8
  EXPECT_FALSE(explained_by_stalls(*span, {{0, t0 + ms(13), t0 + ms(16)}}));  // 3 ms: the writer had 1 ms more
  // a miss noticed when the late sample came, 14 ms after the one before: 10 ms of pause needed
  const auto late = alarm_span("deadline_missed_requested", 14.0, 8.0, 4.0, t0 + ms(20), t0 + ms(20));
  ASSERT_TRUE(late);
  EXPECT_TRUE(explained_by_stalls(*late, {{1, t0 + ms(7), t0 + ms(17)}}));
  EXPECT_FALSE(explained_by_stalls(*late, {{1, t0 + ms(7), t0 + ms(15)}}));
  // without a period there is no slack to cover
  EXPECT_FALSE(alarm_span("deadline_missed_requested", 1, 8.0, std::nullopt, t0, t0));
}

TEST(HostStalls, ALapsedLeaseIsExplainedOnlyByAPauseAsLongAsTheLeaseLessOnePeriod) {
  // a camera: period 33.3 ms, lease 100 ms; the lapse noticed at t0 + 100 ms
  const auto span = alarm_span("writer_not_alive", 1, 100.0, 33.333, t0 + ms(100), t0 + ms(100));
  ASSERT_TRUE(span);
  EXPECT_TRUE(explained_by_stalls(*span, {{0, t0 + ms(4), t0 + ms(98)}}));
  EXPECT_FALSE(explained_by_stalls(*span, {{0, t0 + ms(40), t0 + ms(98)}}));  // 58 ms: the camera had time to write
}

TEST(HostStalls, DropsAndBadDataAreNeverTheMachines) {
  for (const char* kind : {"camera_dropped", "frame_set_dropped", "malformed_sample", "sample_lost", "alter_rejected"})
    EXPECT_FALSE(alarm_span(kind, 100, 1, 4.0, t0, t0)) << kind;
  // a time-valued alarm within its contract has nothing to explain
  EXPECT_FALSE(alarm_span("latency_budget", 2.0, 3.0, 4.0, t0, t0));
}

TEST(HostStalls, AFoldedEpisodeIsExplainedOnlyIfOnePauseCoversItsWorstExcessWithinTheEpisode) {
  // episode from t0 + 10 ms to t0 + 12 ms, worst 5 ms against 3
  const auto span = alarm_span("latency_budget", 5.0, 3.0, 4.0, t0 + ms(10), t0 + ms(12));
  ASSERT_TRUE(span);
  EXPECT_TRUE(explained_by_stalls(*span, {{0, t0 + ms(6), t0 + ms(9)}}));
  // two CPUs' pauses do not add up: a thread lost only the pauses of the CPU it was on
  EXPECT_FALSE(explained_by_stalls(*span, {{0, t0 + ms(6), t0 + ms(7)}, {1, t0 + ms(8), t0 + ms(9)}}));
  // one CPU's do
  EXPECT_TRUE(explained_by_stalls(*span, {{0, t0 + ms(6), t0 + ms(7)}, {0, t0 + ms(8), t0 + ms(9)}}));
  // and a time they both cover counts once
  const auto o = largest_overlap(*span, {{0, t0 + ms(6), t0 + ms(7.5)}, {0, t0 + ms(7), t0 + ms(8)}});
  ASSERT_TRUE(o);
  EXPECT_EQ(o->overlap, ms(2));
  EXPECT_EQ(o->stalls, 2);
}

TEST(HostStalls, TheMonitorProbesEveryCpuAndSaysWhetherItOutranksTheCell) {
  const HostStallMonitor monitor;
  EXPECT_GE(monitor.cpus(), 1);
  // The probes run: wait for every CPU's first ten wake-ups, polling once a probe period. The
  // bound is the probe's own period: ten periods per CPU with 1000x slack for a busy machine
  // and a probe refused real-time priority.
  const long wanted = 10L * monitor.cpus();
  const auto period = std::chrono::nanoseconds(HostStallMonitor::kPeriod);
  const auto until = std::chrono::steady_clock::now() + 1000 * wanted * period;
  while (monitor.wakeups() < wanted && std::chrono::steady_clock::now() < until) std::this_thread::sleep_for(period);
  EXPECT_GE(monitor.wakeups(), wanted) << "the probes did not wake " << wanted << " times within "
                                       << std::chrono::duration<double>(1000 * wanted * period).count() << " s";
  if (!monitor.realtime()) {
    EXPECT_FALSE(monitor.why_not_realtime().empty());
  }
  for (const auto& s : monitor.stalls()) EXPECT_GE(s.duration(), HostStallMonitor::kThreshold);
}
