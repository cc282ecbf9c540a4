// Each IDL type converted in one place (conversions.hpp), round trip exact, and the bound of
// ObjectDetections taken from the IDL itself.
#include <gtest/gtest.h>

#include <fastdds/rtps/common/SerializedPayload.h>

#include "ObjectDetectionsPubSubTypes.h"
#include "TrackedObjectPubSubTypes.h"
#include "manyeyes/dds/conversions.hpp"

using namespace manyeyes;

namespace {
DetectedRegion region(int i) {
  DetectedRegion r;
  r.centroid = Vec3(0.1 * i, -0.2 * i, 0.035);
  r.bbox_min = r.centroid - Vec3(0.03, 0.03, 0.035);
  r.bbox_max = r.centroid + Vec3(0.03, 0.03, 0.035);
  r.volume_m3 = 1e-4 * (100 - i);
  r.voxels = 1000 - i;
  return r;
}

// Whether the message fits the payload a writer of its type has: the type's maximum size,
// which fastddsgen derives from the IDL's bounds (Fast CDR itself does not check a bound).
template <class PubSub, class T>
bool serialises(T& msg) {
  PubSub type;
  eprosima::fastrtps::rtps::SerializedPayload_t payload(type.m_typeSize);
  try {
    return type.serialize(&msg, &payload);
  } catch (const std::exception&) {
    return false;
  }
}
}  // namespace

TEST(Conversions, DetectionsRoundTripExactly) {
  std::vector<DetectedRegion> regions;
  for (int i = 0; i < 3; ++i) regions.push_back(region(i));
  std::size_t truncated = 99;
  const auto msg = dds::to_object_detections({17, 1'000'000'000, 1'004'000'000, 6, 4321}, regions, truncated);
  EXPECT_EQ(truncated, 0u);
  EXPECT_EQ(msg.frame_index(), 17u);
  EXPECT_EQ(msg.processed_ns(), 1'004'000'000u);
  EXPECT_EQ(msg.cameras_used(), 6u);
  EXPECT_EQ(msg.occupied_voxels(), 4321u);
  const DetectionSet set = dds::to_detection_set(msg, 1'006'000'000);
  EXPECT_EQ(set.capture, 1'000'000'000);
  EXPECT_EQ(set.received, 1'006'000'000);
  ASSERT_EQ(set.regions.size(), regions.size());
  for (std::size_t i = 0; i < regions.size(); ++i) {
    EXPECT_EQ(set.regions[i].centroid, regions[i].centroid);
    EXPECT_EQ(set.regions[i].bbox_min, regions[i].bbox_min);
    EXPECT_EQ(set.regions[i].bbox_max, regions[i].bbox_max);
    EXPECT_EQ(set.regions[i].volume_m3, regions[i].volume_m3);
    EXPECT_EQ(set.regions[i].voxels, regions[i].voxels);
  }
}

TEST(Conversions, RegionsBeyondTheIdlBoundAreCountedNotSilentlyLost) {
  std::vector<DetectedRegion> regions;
  for (int i = 0; i < 70; ++i) regions.push_back(region(i));
  std::size_t truncated = 0;
  auto msg = dds::to_object_detections({1, 1, 2, 6, 70}, regions, truncated);
  EXPECT_EQ(truncated, 70u - dds::kDetectionsBound);
  ASSERT_EQ(msg.detections().size(), dds::kDetectionsBound);
  // the largest regions are the ones kept
  EXPECT_EQ(msg.detections().back().voxels(), static_cast<uint32_t>(regions[dds::kDetectionsBound - 1].voxels));
  // kDetectionsBound is the IDL's: the bound serialises, one more does not
  EXPECT_TRUE(serialises<ObjectDetectionsPubSubType>(msg));
  msg.detections().push_back(msg.detections().back());
  EXPECT_FALSE(serialises<ObjectDetectionsPubSubType>(msg));
}

TEST(Conversions, TrackedObjectsRoundTripExactly) {
  TrackEstimate e;
  e.stamp = 5'000'000'000;
  e.capture = 4'980'000'000;
  e.received = 4'985'000'000;
  e.state << 0.8, -0.1, 0.035, 0.0, 0.09, 0.0;
  for (int i = 0; i < 36; ++i) e.covariance(i / 6, i % 6) = 1e-6 * (i + 1) * (i % 7 == 0 ? 10 : 1);
  e.extent = Vec3(0.07, 0.07, 0.07);
  e.updates = 42;
  e.valid = true;
  e.fresh = true;
  TrackedObject msg = dds::to_tracked_object(1, e.stamp, e);
  EXPECT_EQ(msg.track_id(), 1u);
  EXPECT_DOUBLE_EQ(msg.processing_lag_ms(), 5.0);  // Δl
  EXPECT_DOUBLE_EQ(msg.pickup_wait_ms(), 15.0);    // Δk
  EXPECT_EQ(msg.covariance()[1], e.covariance(0, 1));  // row major
  EXPECT_EQ(msg.covariance()[6], e.covariance(1, 0));
  EXPECT_TRUE(serialises<TrackedObjectPubSubType>(msg));
  const TrackEstimate back = dds::to_track_estimate(msg);
  EXPECT_EQ(back.stamp, e.stamp);
  EXPECT_EQ(back.capture, e.capture);
  EXPECT_EQ(back.received, e.received);
  EXPECT_EQ(back.state, e.state);
  EXPECT_EQ(back.covariance, e.covariance);
  EXPECT_EQ(back.extent, e.extent);
  EXPECT_EQ(back.updates, e.updates);
  EXPECT_TRUE(back.valid);
  EXPECT_TRUE(back.fresh);
}

TEST(Conversions, NoEstimateIsAnInvalidSampleWithItsStamp) {
  const TrackedObject msg = dds::to_tracked_object(1, 7'000'000'000, std::nullopt);
  EXPECT_FALSE(msg.valid());
  EXPECT_FALSE(msg.fresh());
  EXPECT_EQ(msg.stamp_ns(), 7'000'000'000u);
  EXPECT_FALSE(dds::to_track_estimate(msg).valid);
}
