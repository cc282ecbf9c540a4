#include <gtest/gtest.h>

#include <random>

#include "manyeyes/tracker_logic.hpp"

using namespace manyeyes;

namespace {
DetectedRegion region(const Vec3& c, int voxels = 40) {
  DetectedRegion r;
  r.centroid = c;
  r.bbox_min = c - Vec3(0.035, 0.035, 0.03);
  r.bbox_max = c + Vec3(0.035, 0.035, 0.03);
  r.voxels = voxels;
  return r;
}
}  // namespace

// Detections every Δs with a processing lag of 20 ms; the line ticks every Δq = 40 ms and
// predicts to the tick time (eq. 3.1).
TEST(TrackerLogic, PredictsToThePresentAndMeasuresTheLags) {
  TrackerConfig cfg;
  TrackerLogic tracker(cfg, 0.0);
  std::mt19937 rng(9);
  std::normal_distribution<double> noise(0, 0.002);
  const Vec3 p0(0.85, -0.3, 0.03), v(0, 0.135, 0);
  const TimeNs ds = 33'333'333, lag = 20 * kNsPerMs, dq = 40 * kNsPerMs;
  TimeNs next_frame = 0;
  std::optional<TrackEstimate> last;
  for (TimeNs t = dq; t <= 3 * kNsPerSec; t += dq) {
    while (next_frame + lag <= t) {
      DetectionSet d;
      d.capture = next_frame;
      d.received = next_frame + lag;
      d.regions = {region(p0 + v * ns_to_s(next_frame) + Vec3(noise(rng), noise(rng), noise(rng)))};
      tracker.on_detections(d);
      next_frame += ds;
    }
    last = tracker.tick(t);
  }
  ASSERT_TRUE(last && last->valid);
  const Vec3 truth = p0 + v * ns_to_s(last->stamp);
  EXPECT_LT((last->state.head<3>() - truth).norm(), 0.004);
  EXPECT_LT((last->state.tail<3>() - v).norm(), 0.02);
  EXPECT_DOUBLE_EQ(last->processing_lag_ms(), 20.0);  // Δl = received - capture
  EXPECT_GE(last->pickup_wait_ms(), 0.0);             // Δk = tick - received
  EXPECT_LT(last->pickup_wait_ms(), 40.0);
}

TEST(TrackerLogic, GatesOutRegionsFarFromTheTrack) {
  TrackerConfig cfg;
  TrackerLogic tracker(cfg, 0.0);
  TimeNs t = 0;
  for (int i = 0; i < 10; ++i, t += 33 * kNsPerMs) tracker.on_detections({t, t, {region(Vec3(0.8, 0, 0.03))}});
  tracker.tick(t);
  tracker.on_detections({t, t, {region(Vec3(0.8, 0.5, 0.03))}});  // 0.5 m away: a phantom
  const auto e = tracker.tick(t + kNsPerMs);
  ASSERT_TRUE(e);
  EXPECT_EQ(tracker.counters().gated_out, 1);
  EXPECT_LT(std::abs(e->state[1]), 0.01);
}

TEST(TrackerLogic, RejectsRegionsOfTheWrongSize) {
  TrackerConfig cfg;
  TrackerLogic tracker(cfg, 0.0);
  TimeNs t = 0;
  for (int i = 0; i < 10; ++i, t += 33 * kNsPerMs) tracker.on_detections({t, t, {region(Vec3(0.8, 0, 0.03), 40)}});
  tracker.on_detections({t, t, {region(Vec3(0.8, 0.02, 0.03), 12)}});  // mostly masked by the robot
  tracker.tick(t);
  EXPECT_EQ(tracker.counters().size_rejected, 1);
}

TEST(TrackerLogic, NothingBeforeTheFirstMeasurement) {
  TrackerConfig cfg;
  TrackerLogic tracker(cfg, 0.0);
  EXPECT_FALSE(tracker.tick(kNsPerSec));
}

// The object is elsewhere now (the track diverged in a stall, or it was moved): after
// reacquire_after measurements in a row all outside the gate, the track starts again there.
TEST(TrackerLogic, ReacquiresAfterEveryDetectionIsGatedOutTooLong) {
  TrackerConfig cfg;
  cfg.reacquire_after = 5;
  TrackerLogic tracker(cfg, 0.0);
  TimeNs t = 0;
  for (int i = 0; i < 10; ++i, t += 33 * kNsPerMs) tracker.on_detections({t, t, {region(Vec3(0.8, 0, 0.03))}});
  tracker.tick(t);
  for (int i = 0; i < 4; ++i, t += 33 * kNsPerMs) tracker.on_detections({t, t, {region(Vec3(0.8, 0.5, 0.03))}});
  auto e = tracker.tick(t);
  EXPECT_EQ(tracker.counters().gated_out, 4);
  EXPECT_EQ(tracker.counters().reacquired, 0);  // four in a row: still coasting
  for (int i = 0; i < 8; ++i, t += 33 * kNsPerMs) tracker.on_detections({t, t, {region(Vec3(0.8, 0.5, 0.03))}});
  e = tracker.tick(t);
  ASSERT_TRUE(e);
  EXPECT_EQ(tracker.counters().reacquired, 1);
  EXPECT_NEAR(e->state[1], 0.5, 0.01);  // the new track is where the object is
  EXPECT_TRUE(e->valid);                // 8 updates since: more than min_updates
}

TEST(TrackerLogic, TheConstantAccelerationModelIsAnOption) {
  TrackerConfig cfg;
  cfg.model = "constant_acceleration";
  TrackerLogic tracker(cfg, 0.0);
  TimeNs t = 0;
  for (int i = 0; i < 30; ++i, t += 33 * kNsPerMs) {
    const double s = ns_to_s(t);
    tracker.on_detections({t, t, {region(Vec3(0.8, 0.05 * s + 0.1 * s * s, 0.03))}});
  }
  const auto e = tracker.tick(t);
  ASSERT_TRUE(e && e->valid);
  const double s = ns_to_s(t);
  EXPECT_NEAR(e->state[4], 0.05 + 0.2 * s, 0.02);  // the speed now, not the mean speed
}

// The size gate compares whole-voxel sizes with half a voxel of tolerance, and says which limit
// a region broke and by how much: 7 voxels of 15 mm against a 105 mm height is in (as a float
// 7 x 0.015 is a hair over 0.105, and such a region was refused, in --processes demos and a
// layout of 8 cameras), 8 voxels is out.
TEST(TrackerLogic, TheSizeGateHasAStatedToleranceForWholeVoxelSizesAndSaysWhy) {
  TrackerConfig cfg;
  cfg.target_max_width_m = 0.115;
  cfg.target_max_height_m = 0.105;
  cfg.size_tolerance_m = 0.015 / 2;
  auto box = [](int nx, int ny, int nz) {
    DetectedRegion r;
    r.bbox_min = Vec3(0.85, 0.0, 0.0);
    r.bbox_max = r.bbox_min + Vec3(nx * 0.015, ny * 0.015, nz * 0.015);
    r.centroid = 0.5 * (r.bbox_min + r.bbox_max);
    return r;
  };
  EXPECT_FALSE(target_size_refusal(box(5, 4, 7), cfg).has_value());
  DetectedRegion hair = box(5, 4, 7);  // a hair over, as voxel boundaries subtracted come out
  hair.bbox_max.z() = hair.bbox_min.z() + 0.105 + 1e-12;
  EXPECT_FALSE(target_size_refusal(hair, cfg).has_value());
  const auto tall = target_size_refusal(box(5, 4, 8), cfg);
  ASSERT_TRUE(tall.has_value());
  EXPECT_NE(tall->find("tall, over 0.105 m"), std::string::npos) << *tall;
  EXPECT_EQ(tall->find("wide, over"), std::string::npos) << *tall;
  EXPECT_NE(tall->find("0.0075 m of tolerance"), std::string::npos) << *tall;
  const auto wide = target_size_refusal(box(9, 4, 5), cfg);
  ASSERT_TRUE(wide.has_value());
  EXPECT_NE(wide->find("wide, over 0.115 m"), std::string::npos) << *wide;
}
