// Recorded-sample tests: tests/data recordings through the pipeline's logic in stepped mode.
#include <gtest/gtest.h>

#include <cstring>

#include "JointStatePubSubTypes.h"
#include "ObjectDetectionsPubSubTypes.h"
#include "SimTruthPubSubTypes.h"
#include "TrackedObjectPubSubTypes.h"
#include "manyeyes/dds/contracts.hpp"
#include "manyeyes/dds/raw_type.hpp"
#include "manyeyes/storage/mcap.hpp"
#include "manyeyes/assembly/stepped_replay.hpp"
#include "support/recordings.hpp"

using namespace manyeyes;

namespace {

const std::string kSrc = MANYEYES_SOURCE_DIR;
const std::string kFile = kSrc + "/tests/data/catch_small.mcap";

template <class PubSub>
std::vector<typename PubSub::type> decode_topic(const std::string& topic) {
  return test_support::decode_topic<PubSub>(kFile, topic);
}

const dds::ContractSet& contracts() {
  static const auto set = dds::ContractSet::load(kSrc + "/qos/manyeyes_profiles.xml");
  return set;
}

SteppedResult replay() {
  const CellConfig cell = load_cell_config(kSrc + "/tests/data/small_cell.yaml");
  return replay_stepped(kFile, cell, contracts(), kSrc + "/tests/data/catch_small_backgrounds");
}

}  // namespace

TEST(RecordedCatch, TheSameRecordingGivesTheSameResult) {
  EXPECT_EQ(replay().to_json().dump(), replay().to_json().dump());
}

TEST(RecordedCatch, DetectionsMatchTheLiveOccupancyBuilder) {
  const auto r = replay();
  std::map<unsigned long long, std::array<double, 3>> live;
  for (const auto& d : decode_topic<ObjectDetectionsPubSubType>("manyeyes/occupancy/detections"))
    if (!d.detections().empty()) live[d.frame_index()] = d.detections()[0].centroid_m();
  ASSERT_GT(live.size(), 80u);
  std::size_t compared = 0, same = 0;
  for (const auto& d : r.detections) {
    const auto it = live.find(d.frame_index);
    if (it == live.end() || d.regions.empty()) continue;
    ++compared;
    double e = 0;
    for (int k = 0; k < 3; ++k) e = std::max(e, std::abs(d.regions[0].centroid[k] - it->second[k]));
    same += e < 1e-3;
  }
  EXPECT_GE(compared, live.size() * 9 / 10);
  EXPECT_GE(same, compared * 95 / 100) << same << " of " << compared;
}

// Compared at the last estimate that fused a measurement: after the catch the bowl hides the
// object and both tracks coast.
TEST(RecordedCatch, TrackedVelocityMatchesTheLiveTracker) {
  const auto r = replay();
  const TrackEstimate* last = nullptr;
  for (const auto& t : r.tracks)
    if (t.fresh) last = &t;
  ASSERT_NE(last, nullptr);
  std::array<double, 3> live{};
  for (const auto& t : decode_topic<TrackedObjectPubSubType>("manyeyes/tracker/object"))
    if (t.valid() && t.fresh()) live = t.velocity_m_s();
  EXPECT_NEAR(last->state[3], live[0], 0.010);
  EXPECT_NEAR(last->state[4], live[1], 0.010);
  EXPECT_NEAR(last->state[4], 0.090, 0.015);  // the belt's 90 mm/s
}

TEST(RecordedCatch, TheLungeLandsOnTheObject) {
  const auto r = replay();
  ASSERT_TRUE(r.lunge_target) << "no lunge committed";
  const TimeNs arrival = r.last_step + ms_to_ns(contracts().number("alter_command", "manyeyes.motion_lag_ms"));  // + Δf
  const SimTruth* at = nullptr;
  const auto truth = decode_topic<SimTruthPubSubType>("manyeyes/sim/truth");
  for (const auto& t : truth)
    if (static_cast<TimeNs>(t.stamp_ns()) <= arrival) at = &t;
  ASSERT_NE(at, nullptr);
  const auto& o = at->objects()[0];
  const double dt = ns_to_s(arrival - static_cast<TimeNs>(at->stamp_ns()));
  const double ex = r.lunge_target->x() - (o.position_m()[0] + dt * o.velocity_m_s()[0]);
  const double ey = r.lunge_target->y() - (o.position_m()[1] + dt * o.velocity_m_s()[1]);
  EXPECT_LT(std::hypot(ex, ey), 0.010) << "lunge error " << 1e3 * std::hypot(ex, ey) << " mm";
  EXPECT_NEAR(r.lunge_target->z(), 0.004, 1e-6);  // the bowl's rim at the table
}
