#include <gtest/gtest.h>

#include "manyeyes/dds/alarm_book.hpp"

using namespace manyeyes;
using namespace manyeyes::dds;

TEST(AlarmBook, FirstOfABurstGoesOutAtOnceTheRestAreFolded) {
  AlarmBook book("occupancy", 200 * kNsPerMs);
  book.raise("latency_budget", "t", 40, 30, 1 * kNsPerMs);
  for (int i = 0; i < 9; ++i) book.raise("latency_budget", "t", 41 + i, 30, (2 + i) * kNsPerMs);
  auto out = book.take(20 * kNsPerMs);
  ASSERT_EQ(out.size(), 1u);
  EXPECT_EQ(out[0].count, 1u);
  EXPECT_EQ(out[0].source, "occupancy");
  EXPECT_TRUE(book.take(100 * kNsPerMs).empty());  // window still open
  out = book.take(250 * kNsPerMs);
  ASSERT_EQ(out.size(), 1u);
  EXPECT_EQ(out[0].count, 9u);
  EXPECT_DOUBLE_EQ(out[0].measured, 49);              // the latest value
  EXPECT_EQ(book.counts().at("latency_budget"), 10);  // every event counted
}

TEST(AlarmBook, DifferentTopicsAndKindsAreSeparate) {
  AlarmBook book("x");
  book.raise("a", "t1", 0, 0, 0);
  book.raise("a", "t2", 0, 0, 0);
  book.raise("b", "t1", 0, 0, 0);
  EXPECT_EQ(book.take(0).size(), 3u);
  book.raise("a", "t1", 0, 0, 1);
  EXPECT_EQ(book.take(0, true).size(), 1u);  // flush
}
