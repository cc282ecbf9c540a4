// The deadline decided by the gap since the last sample, not by Fast DDS's timer alone
// (EndpointStats, node.hpp): its timer is armed in whole milliseconds, truncated, and fires
// up to 1 ms early.
#include <gtest/gtest.h>

#include "manyeyes/dds/node.hpp"

using manyeyes::TimeNs;
using manyeyes::dds::EndpointStats;

namespace {
constexpr TimeNs ms(double v) { return static_cast<TimeNs>(v * 1e6); }
constexpr double kDeadline = 8.0;  // alter_command: 2 Δc
}  // namespace

TEST(DeadlineGap, ATimerFireBeforeTheDeadlineIsCountedNotRaised) {
  EndpointStats s;
  s.count(ms(100));
  EXPECT_FALSE(s.deadline_missed_at_timer(ms(107.2), kDeadline));  // Fast DDS armed 7 ms
  EXPECT_EQ(s.early_deadline_fires.load(), 1);
  // the sample comes within the deadline: no miss at all
  EXPECT_FALSE(s.deadline_missed_at_sample(s.count(ms(107.6)), ms(107.6), kDeadline));
}

TEST(DeadlineGap, AFireAfterTheDeadlineIsAMissWithTheGap) {
  EndpointStats s;
  s.count(ms(100));
  const auto gap = s.deadline_missed_at_timer(ms(108.5), kDeadline);
  ASSERT_TRUE(gap);
  EXPECT_NEAR(*gap, 8.5, 1e-9);
  // the late sample after a reported miss is not a second one
  EXPECT_FALSE(s.deadline_missed_at_sample(s.count(ms(112)), ms(112), kDeadline));
  // and the next gap is judged afresh
  EXPECT_TRUE(s.deadline_missed_at_sample(s.count(ms(121)), ms(121), kDeadline));
}

TEST(DeadlineGap, AGapNoFireReportedIsRaisedWhenItsSampleComes) {
  // the early fire was dropped at 7 ms, the sample came at 9 ms, before the next fire
  EndpointStats s;
  s.count(ms(100));
  EXPECT_FALSE(s.deadline_missed_at_timer(ms(107.1), kDeadline));
  const auto gap = s.deadline_missed_at_sample(s.count(ms(109)), ms(109), kDeadline);
  ASSERT_TRUE(gap);
  EXPECT_NEAR(*gap, 9.0, 1e-9);
}

TEST(DeadlineGap, TheFirstSampleAndAnInfiniteDeadlineMissNothing) {
  EndpointStats s;
  EXPECT_FALSE(s.deadline_missed_at_sample(s.count(ms(100)), ms(100), kDeadline));
  EXPECT_FALSE(s.deadline_missed_at_sample(s.count(ms(5000)), ms(5000), std::numeric_limits<double>::infinity()));
}
