// Real Fast DDS in one process; each test on its own domain id.
#include <gtest/gtest.h>

#include <atomic>
#include <thread>

#include "AlarmPubSubTypes.h"
#include "JointStatePubSubTypes.h"
#include "manyeyes/dds/node.hpp"
#include "manyeyes/dds/topics.hpp"

using namespace manyeyes;
using namespace manyeyes::dds;

namespace {

const ContractSet& contracts() {
  static const ContractSet set = ContractSet::load(std::string(MANYEYES_SOURCE_DIR) + "/qos/manyeyes_profiles.xml");
  return set;
}

long count(const Node& n, const std::string& kind) {
  const auto c = const_cast<Node&>(n).alarms().counts();
  const auto it = c.find(kind);
  return it == c.end() ? 0 : it->second;
}

void sleep_ms(int ms) { std::this_thread::sleep_for(std::chrono::milliseconds(ms)); }

// Waits up to `ms` for a predicate.
template <class F>
bool eventually(F f, int ms = 3000) {
  for (int i = 0; i < ms / 10; ++i) {
    if (f()) return true;
    sleep_ms(10);
  }
  return f();
}

}  // namespace

TEST(NodeAlarms, StoppingAWriterRaisesDeadlineAndLivelinessAlarms) {
  SteadyClock clock;
  Node writer_node("writer", contracts(), 101, clock);
  Node reader_node("reader", contracts(), 101, clock);
  auto& w = writer_node.writer<JointStatePubSubType>("test/joint_state", "joint_state");
  std::atomic<int> received{0};
  reader_node.reader<JointStatePubSubType>("test/joint_state", "joint_state",
                                           [&](JointState&, const SampleMeta&) { ++received; });
  writer_node.start();
  reader_node.start();
  ASSERT_TRUE(eventually([&] { return w.matched() > 0; }));
  const TimeNs period = contracts().role("joint_state").period();
  JointState js;
  for (int i = 0; i < 30; ++i) {
    w.write(js);
    clock.sleep_until(clock.now() + period);
  }
  ASSERT_TRUE(eventually([&] { return received >= 25; }));
  const long requested_before = count(reader_node, alarm_kind::kDeadlineRequested);
  const long offered_before = count(writer_node, alarm_kind::kDeadlineOffered);
  // the writer goes quiet: its deadline (32 ms) and its liveliness lease (100 ms) run out
  ASSERT_TRUE(eventually([&] {
    return count(reader_node, alarm_kind::kDeadlineRequested) > requested_before &&
           count(writer_node, alarm_kind::kDeadlineOffered) > offered_before &&
           count(reader_node, alarm_kind::kLivelinessChanged) > 0 &&
           count(writer_node, alarm_kind::kLivelinessLost) > 0;
  }));
}

TEST(NodeAlarms, ASampleOverItsLatencyBudgetRaisesAnAlarm) {
  SteadyClock clock;
  Node writer_node("writer", contracts(), 102, clock);
  Node reader_node("reader", contracts(), 102, clock);
  auto& w = writer_node.writer<JointStatePubSubType>("test/joint_state", "joint_state");
  std::atomic<double> latency{0};
  std::atomic<int> received{0};
  auto& r = reader_node.reader<JointStatePubSubType>("test/joint_state", "joint_state",
                                                     [&](JointState&, const SampleMeta& m) {
                                                       latency = m.latency_ms();
                                                       ++received;
                                                     });
  ASSERT_TRUE(eventually([&] { return w.matched() > 0 && r.stats().matched > 0; }));
  JointState js;
  // best effort: repeat until one arrives (the first may precede the reader's matching)
  ASSERT_TRUE(eventually([&] {
    w.write(js, clock.now() - 50 * kNsPerMs);  // stamped 50 ms ago; the budget is 8 ms
    return received > 0;
  }));
  EXPECT_GT(latency.load(), 49.0);
  ASSERT_TRUE(eventually([&] { return count(reader_node, alarm_kind::kLatencyBudget) >= received; }));
  const long alarms = count(reader_node, alarm_kind::kLatencyBudget);
  const int before = received;
  ASSERT_TRUE(eventually([&] {
    w.write(js);  // fresh samples are within budget
    return received > before + 5;
  }));
  EXPECT_EQ(count(reader_node, alarm_kind::kLatencyBudget), alarms);
}

TEST(NodeAlarms, AlarmsArePublishedOnTheAlarmTopic) {
  SteadyClock clock;
  Node source("occupancy", contracts(), 103, clock);
  Node monitor("monitor", contracts(), 103, clock);
  std::mutex m;
  std::vector<Alarm> seen;
  monitor.reader<AlarmPubSubType>(topics::alarms(), "alarm", [&](Alarm& a, const SampleMeta&) {
    std::lock_guard<std::mutex> lock(m);
    seen.push_back(a);
  });
  source.start();
  monitor.start();
  source.raise(manyeyes::dds::alarm_kind::kFrameSetDropped, "manyeyes/occupancy/detections", 2, 3, "test");
  ASSERT_TRUE(eventually([&] {
    std::lock_guard<std::mutex> lock(m);
    for (const auto& a : seen)
      if (a.source() == "occupancy" && a.kind() == "frame_set_dropped") return true;
    return false;
  }));
  std::lock_guard<std::mutex> lock(m);
  for (const auto& a : seen)
    if (a.kind() == "frame_set_dropped") {
      EXPECT_EQ(a.topic(), "manyeyes/occupancy/detections");
      EXPECT_DOUBLE_EQ(a.measured(), 2);
      EXPECT_DOUBLE_EQ(a.contract(), 3);
    }
}

TEST(NodeAlarms, PeriodicTasksTickOnTheEpochGrid) {
  SimulatedClock clock(1'000'000'003);
  Node node("ticker", contracts(), 104, clock);
  std::mutex m;
  std::vector<TimeNs> ticks;
  node.every("t", 10 * kNsPerMs, [&](TimeNs t) {
    std::lock_guard<std::mutex> lock(m);
    ticks.push_back(t);
  });
  node.start();
  for (int i = 0; i < 50; ++i) {
    clock.advance(kNsPerMs);
    sleep_ms(1);
  }
  ASSERT_TRUE(eventually([&] {
    std::lock_guard<std::mutex> lock(m);
    return ticks.size() >= 4;
  }));
  clock.stop();
  node.stop();
  std::lock_guard<std::mutex> lock(m);
  for (std::size_t i = 0; i < ticks.size(); ++i)
    EXPECT_EQ(ticks[i], 1'010'000'000 + static_cast<TimeNs>(i) * 10 * kNsPerMs);
}

// Two topics of one type share the registered type and its refusal counter: a sample that does
// not decode on the second topic is refused, never delivered, and alarmed with its count (the
// second topic's type support was once freed while the node still read its counter).
TEST(NodeAlarms, AnUndecodableSampleOnASecondTopicOfATypeIsRefusedAndAlarmed) {
  SteadyClock clock;
  Node writer_node("writer", contracts(), 105, clock);
  Node reader_node("reader", contracts(), 105, clock);
  std::atomic<int> delivered{0};
  ReaderBase* second = nullptr;
  for (const char* topic : {"test/a/joint_state", "test/b/joint_state"})
    second = &reader_node.reader<JointStatePubSubType>(topic, "joint_state",
                                                       [&](JointState&, const SampleMeta&) { ++delivered; });
  auto& w = writer_node.raw_writer("test/b/joint_state", "joint_state", type_info("JointState"));
  writer_node.start();
  reader_node.start();
  // best effort: both ends must have matched before a sample is sure to arrive
  ASSERT_TRUE(eventually([&] { return w.matched() > 0 && second->stats().matched.load() > 0; }))
      << "the raw writer and the second topic's reader never matched each other";
  RawSample truncated;
  truncated.bytes = {0, 1, 0, 0, 7, 0, 0};  // CDR little-endian header, then 3 bytes of a JointState
  const int sent = 3;
  for (int i = 0; i < sent; ++i) w.write(truncated);
  ASSERT_TRUE(eventually([&] { return count(reader_node, alarm_kind::kMalformedSample) >= sent; }))
      << "malformed_sample counted " << count(reader_node, alarm_kind::kMalformedSample) << " of the " << sent
      << " undecodable samples sent";
  EXPECT_EQ(count(reader_node, alarm_kind::kMalformedSample), sent);
  EXPECT_EQ(delivered.load(), 0);
}
