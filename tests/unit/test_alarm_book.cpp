#include <gtest/gtest.h>

#include <fstream>
#include <regex>
#include <set>
#include <string>

#include "manyeyes/dds/alarm_book.hpp"

using namespace manyeyes;
using namespace manyeyes::dds;

TEST(AlarmBook, FirstOfAnEpisodeGoesOutAtOnceTheRestWhenItEnds) {
  AlarmBook book("occupancy", 200 * kNsPerMs, 1000 * kNsPerMs);
  book.raise("latency_budget", "t", 40, 30, 1 * kNsPerMs);
  for (int i = 0; i < 9; ++i) book.raise("latency_budget", "t", i == 3 ? 80 : 41 + i, 30, (2 + 30 * i) * kNsPerMs);
  auto out = book.take(20 * kNsPerMs);
  ASSERT_EQ(out.size(), 1u);
  EXPECT_EQ(out[0].count, 1u);
  EXPECT_EQ(out[0].source, "occupancy");
  EXPECT_FALSE(out[0].episode_closed);
  EXPECT_TRUE(book.take(300 * kNsPerMs).empty());  // last event at 242 ms: the episode goes on
  out = book.take(443 * kNsPerMs);                 // 201 ms of quiet: it has ended
  ASSERT_EQ(out.size(), 1u);
  EXPECT_EQ(out[0].count, 9u);
  EXPECT_TRUE(out[0].episode_closed);
  EXPECT_DOUBLE_EQ(out[0].measured, 49);  // the latest value
  EXPECT_DOUBLE_EQ(out[0].episode_worst, 80);
  EXPECT_EQ(out[0].episode_events, 10u);
  EXPECT_EQ(out[0].episode_start, 1 * kNsPerMs);
  EXPECT_EQ(out[0].episode_last, 242 * kNsPerMs);
  EXPECT_NE(out[0].detail.find("episode ended: 10 events in 241 ms, worst 80"), std::string::npos) << out[0].detail;
  EXPECT_EQ(book.counts().at("latency_budget"), 10);  // every event counted
  // a new event after the end opens a new episode, sent at once
  book.raise("latency_budget", "t", 35, 30, 500 * kNsPerMs);
  out = book.take(500 * kNsPerMs);
  ASSERT_EQ(out.size(), 1u);
  EXPECT_EQ(out[0].episode_start, 500 * kNsPerMs);
}

TEST(AlarmBook, AFloodIsALineASecondAndItsCountsAddUp) {
  AlarmBook book("cameras", 200 * kNsPerMs, 1000 * kNsPerMs);
  long sent = 0, samples = 0;
  for (TimeNs t = 0; t < 10 * kNsPerSec; t += 10 * kNsPerMs) {  // 100 events a second for 10 s
    book.raise("latency_budget", "t", 12, 10, t);
    if (t % (50 * kNsPerMs) == 0)
      for (const auto& a : book.take(t)) {
        sent += a.count;
        ++samples;
      }
  }
  for (const auto& a : book.take(11 * kNsPerSec)) {
    sent += a.count;
    ++samples;
    EXPECT_TRUE(a.episode_closed);
    EXPECT_EQ(a.episode_events, 1000u);
  }
  EXPECT_EQ(sent, 1000);
  EXPECT_LE(samples, 12);  // the first, one a second, the end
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

// The alarm kinds live in one registry (alarm_kind::kAll); docs/qos-contracts.md's alarm table
// documents every one of them and no other.
TEST(AlarmKinds, TheRegistryAndTheDocumentedTableAgree) {
  std::ifstream doc(std::string(MANYEYES_SOURCE_DIR) + "/docs/qos-contracts.md");
  ASSERT_TRUE(doc) << "docs/qos-contracts.md is missing";
  std::set<std::string> documented;
  bool in_alarms = false;
  const std::regex kind("`([a-z_]+)`");
  for (std::string line; std::getline(doc, line);) {
    if (line.rfind("## ", 0) == 0) in_alarms = line == "## Alarms";
    if (!in_alarms || line.rfind("| `", 0) != 0) continue;
    const std::string first = line.substr(1, line.find('|', 1) - 1);  // the kind column
    for (std::sregex_iterator it(first.begin(), first.end(), kind), end; it != end; ++it) documented.insert((*it)[1]);
  }
  std::set<std::string> registered;
  for (const auto& k : manyeyes::dds::alarm_kind::kAll) {
    EXPECT_TRUE(registered.insert(k.name).second) << k.name << " is registered twice";
    EXPECT_TRUE(documented.count(k.name)) << k.name << " is raised but not in the alarm table of docs/qos-contracts.md";
  }
  for (const auto& d : documented) EXPECT_TRUE(registered.count(d)) << d << " is documented but not registered";
}
