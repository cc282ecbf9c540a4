// Recorded-sample tests: tests/data recordings through the pipeline's logic in stepped mode.
#include <gtest/gtest.h>

#include <cstring>
#include <map>

#include "CameraFramePubSubTypes.h"
#include "JointStatePubSubTypes.h"
#include "ObjectDetectionsPubSubTypes.h"
#include "SimTruthPubSubTypes.h"
#include "TrackedObjectPubSubTypes.h"
#include "catch_experiment.hpp"
#include "manyeyes/assembly/catch_trial.hpp"
#include "manyeyes/assembly/stepped_replay.hpp"
#include "manyeyes/dds/contracts.hpp"
#include "manyeyes/dds/raw_type.hpp"
#include "manyeyes/storage/mcap.hpp"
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

// The stepped replay runs the live cell's own systems: every frame set the live builder
// published from frames the recording holds whole gives the same regions, to 1 mm.
TEST(RecordedCatch, DetectionsMatchTheLiveOccupancyBuilderForEveryWholeFrameSet) {
  const auto r = replay();
  std::map<unsigned long long, int> frames_of;  // frame index -> frames recorded
  for (int cam = 0; cam < 6; ++cam)
    for (const auto& f : decode_topic<CameraFramePubSubType>("manyeyes/camera/" + std::to_string(cam) + "/frame"))
      ++frames_of[f.frame_index()];
  std::map<std::uint64_t, const SteppedDetection*> stepped;
  for (const auto& d : r.detections) stepped[d.frame_index] = &d;
  const auto live = decode_topic<ObjectDetectionsPubSubType>("manyeyes/occupancy/detections");
  ASSERT_GT(live.size(), 100u);
  std::size_t compared = 0;
  for (const auto& d : live) {
    if (frames_of[d.frame_index()] < 6) continue;  // the recorder missed a frame of it
    ++compared;
    const auto it = stepped.find(d.frame_index());
    ASSERT_NE(it, stepped.end()) << "frame set " << d.frame_index()
                                 << ": the live builder published it, the stepped one did not";
    const auto& regions = it->second->regions;
    ASSERT_EQ(regions.size(), d.detections().size()) << "frame set " << d.frame_index();
    for (std::size_t k = 0; k < regions.size(); ++k) {
      EXPECT_EQ(regions[k].voxels, d.detections()[k].voxels()) << "frame set " << d.frame_index() << " region " << k;
      for (int j = 0; j < 3; ++j)
        EXPECT_NEAR(regions[k].centroid[j], d.detections()[k].centroid_m()[j], 1e-3)
            << "frame set " << d.frame_index() << " region " << k << " axis " << j;
    }
  }
  EXPECT_GE(compared, live.size() * 95 / 100) << "frame sets the recording holds whole";
}

// The live and stepped tracks agree to 1 mm at every estimate of the live tracker, and neither
// holds a valid track further than the track's lease from its newest measurement (a recording
// made before the lease, issue 13, coasted on under the bowl for 1.6 s).
TEST(RecordedCatch, TheSteppedTrackIsTheLiveTrack) {
  const auto r = replay();
  std::map<TimeNs, const TrackEstimate*> stepped;
  for (const auto& t : r.tracks) stepped[t.stamp] = &t;
  const TimeNs lease = ms_to_ns(contracts().role("tracked_object").reader.lease_ms);
  std::size_t compared = 0;
  for (const auto& t : r.tracks) EXPECT_LE(t.stamp - t.received, lease) << "the stepped track coasted past its lease";
  for (const auto& t : decode_topic<TrackedObjectPubSubType>("manyeyes/tracker/object")) {
    if (!t.valid()) continue;
    EXPECT_LE(static_cast<TimeNs>(t.stamp_ns() - t.received_ns()), lease) << "the live track coasted past its lease";
    const auto it = stepped.find(static_cast<TimeNs>(t.stamp_ns()));
    ASSERT_NE(it, stepped.end()) << "no stepped estimate at the live estimate's stamp " << t.stamp_ns();
    ++compared;
    for (int j = 0; j < 3; ++j)
      EXPECT_NEAR(it->second->state[j], t.position_m()[j], 1e-3) << "estimate at " << t.stamp_ns() << " axis " << j;
  }
  EXPECT_GT(compared, 50u);
  const TrackEstimate* last = nullptr;
  for (const auto& t : r.tracks)
    if (t.fresh) last = &t;
  ASSERT_NE(last, nullptr);
  EXPECT_NEAR(last->state[4], 0.090, 0.015);  // the belt's 90 mm/s
}

// ... and the stepped commander's lunge puts the bowl where the live one did, to 1 mm.
TEST(RecordedCatch, TheSteppedLungeTargetIsTheLiveOne) {
  const auto r = replay();
  ASSERT_TRUE(r.lunge_target) << "no lunge committed";
  const auto js = decode_topic<JointStatePubSubType>("manyeyes/robot/joint_state");
  ASSERT_FALSE(js.empty());
  const auto goal = js.back().goal_position_m();  // the sum of the live commander's Alters
  for (int j = 0; j < 3; ++j) EXPECT_NEAR((*r.lunge_target)[j], goal[j], 1e-3) << "axis " << j;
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

// The catch experiment runs the live cell's systems on the discrete-event executor: the same
// scenario and seed give the same run, figure for figure, and the small cell catches.
TEST(CatchTrial, TheSameSpecGivesAByteIdenticalReportAndACatch) {
  const CellConfig cell = load_cell_config(kSrc + "/tests/data/small_cell.yaml");
  const CatchCell catch_cell(cell, kSrc + "/tests/data/catch_small_calibration",
                             kSrc + "/tests/data/catch_small_backgrounds");
  CatchTrialSpec spec;
  spec.timing = nominal_timing(contracts(), cell, LagModel::kOurs);
  spec.speed_m_s = 0.09;
  spec.seed = 7;
  const CatchTrialResult a = run_catch_trial(catch_cell, spec);
  const CatchTrialResult b = run_catch_trial(catch_cell, spec);
  EXPECT_EQ(a.to_json(false).dump(), b.to_json(false).dump());
  EXPECT_TRUE(a.caught) << a.to_json().dump(1);
  EXPECT_GT(a.frame_sets, 30);
  EXPECT_EQ(a.frames_skipped, 0);  // our lags: every frame set processed
  spec.timing.lags = LagModel::kSeed;
  const CatchTrialResult seed = run_catch_trial(catch_cell, spec);
  EXPECT_GT(seed.frames_skipped, 0) << "the seed's 23 Hz pipeline skips frames";
  EXPECT_TRUE(seed.caught) << seed.to_json().dump(1);
}
