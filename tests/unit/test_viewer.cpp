// The Foxglove conversions (no DDS, no sockets): what a viewer is sent for each sample.
#include <gtest/gtest.h>
#include <octomap/OcTree.h>

#include <opencv2/imgcodecs.hpp>
#include <sstream>

#include "CameraFramePubSubTypes.h"
#include "JointStatePubSubTypes.h"
#include "foxglove_messages.hpp"
#include "manyeyes/dds/raw_type.hpp"

using namespace manyeyes;
using namespace manyeyes::viewer;

namespace {

std::vector<std::uint8_t> from_base64(const std::string& s) {
  auto val = [](char c) -> int {
    if (c >= 'A' && c <= 'Z') return c - 'A';
    if (c >= 'a' && c <= 'z') return c - 'a' + 26;
    if (c >= '0' && c <= '9') return c - '0' + 52;
    return c == '+' ? 62 : c == '/' ? 63 : -1;
  };
  std::vector<std::uint8_t> out;
  int bits = 0;
  std::uint32_t acc = 0;
  for (char c : s) {
    const int v = val(c);
    if (v < 0) break;
    acc = ((acc << 6) | static_cast<std::uint32_t>(v)) & 0xffffffu;  // the last 24 bits are all it needs
    bits += 6;
    if (bits >= 8) {
      bits -= 8;
      out.push_back(static_cast<std::uint8_t>((acc >> bits) & 0xff));
    }
  }
  return out;
}

CameraFrame gradient_frame(std::uint32_t id, int w = 64, int h = 48) {
  CameraFrame f;
  f.camera_id(id);
  f.capture_ns(1'700'000'000'123'456'789ull);
  f.width(w);
  f.height(h);
  f.step(w);
  std::vector<std::uint8_t> px(static_cast<std::size_t>(w) * h);
  for (int y = 0; y < h; ++y)
    for (int x = 0; x < w; ++x) px[static_cast<std::size_t>(y) * w + x] = static_cast<std::uint8_t>(2 * x + y);
  f.pixels(px);
  return f;
}

}  // namespace

TEST(Viewer, Base64MatchesTheRfcVectors) {
  const std::pair<const char*, const char*> vectors[] = {{"", ""},
                                                         {"f", "Zg=="},
                                                         {"fo", "Zm8="},
                                                         {"foo", "Zm9v"},
                                                         {"foob", "Zm9vYg=="},
                                                         {"fooba", "Zm9vYmE="},
                                                         {"foobar", "Zm9vYmFy"}};
  for (const auto& [in, out] : vectors)
    EXPECT_EQ(base64(reinterpret_cast<const std::uint8_t*>(in), std::strlen(in)), out) << in;
}

TEST(Viewer, ARawImageIsTheFrameDownscaledWithItsTimestampAndFrame) {
  ImageOptions o;
  o.jpeg = false;
  o.downscale = 2;
  const auto f = gradient_frame(3);
  const auto img = image(f, o);
  ASSERT_TRUE(img);
  EXPECT_EQ((*img)["frame_id"], "camera_3");
  EXPECT_EQ((*img)["encoding"], "mono8");
  EXPECT_EQ((*img)["width"], 32);
  EXPECT_EQ((*img)["height"], 24);
  EXPECT_EQ((*img)["step"], 32);
  EXPECT_EQ((*img)["timestamp"]["sec"], 1'700'000'000);
  EXPECT_EQ((*img)["timestamp"]["nsec"], 123'456'789);
  const auto px = from_base64((*img)["data"]);
  ASSERT_EQ(px.size(), 32u * 24u);
  // INTER_AREA at 2: each pixel the mean of a 2x2 block of the gradient (2x + y)
  EXPECT_NEAR(px[5 * 32 + 7], (2 * 14 + 10 + 2 * 15 + 10 + 2 * 14 + 11 + 2 * 15 + 11) / 4.0, 1.0);
}

TEST(Viewer, AJpegImageDecodesToTheDownscaledFrame) {
  ImageOptions o;
  o.jpeg = true;
  o.downscale = 4;
  const auto img = image(gradient_frame(1), o);
  ASSERT_TRUE(img);
  EXPECT_EQ((*img)["format"], "jpeg");
  const auto bytes = from_base64((*img)["data"]);
  const cv::Mat decoded = cv::imdecode(bytes, cv::IMREAD_GRAYSCALE);
  ASSERT_FALSE(decoded.empty());
  EXPECT_EQ(decoded.cols, 16);
  EXPECT_EQ(decoded.rows, 12);
}

TEST(Viewer, AFrameWhoseSizesDisagreeIsNotShown) {
  auto f = gradient_frame(1);
  f.height(f.height() + 1);  // more rows than pixels
  EXPECT_FALSE(image(f, ImageOptions{}));
  f = gradient_frame(1);
  f.step(f.width() - 1);
  EXPECT_FALSE(image(f, ImageOptions{}));
}

TEST(Viewer, TheCalibrationIsScaledWithTheImageAndTheTransformInvertsTheExtrinsics) {
  CameraInfo c;
  c.camera_id(2);
  c.width(640);
  c.height(480);
  c.fx(800);
  c.fy(810);
  c.cx(319.5);
  c.cy(239.5);
  // a camera 2 m above the origin looking down: world z down the optical axis
  const Mat3 r_cw = (Mat3() << 1, 0, 0, 0, -1, 0, 0, 0, -1).finished();
  const Vec3 centre(0.3, -0.2, 2.0), t_cw = -r_cw * centre;
  for (int i = 0; i < 9; ++i) c.rotation_world_to_camera()[i] = r_cw(i / 3, i % 3);
  for (int i = 0; i < 3; ++i) c.translation_world_to_camera()[i] = t_cw[i];
  ImageOptions o;
  o.downscale = 2;
  const auto cal = camera_calibration(c, o);
  ASSERT_TRUE(cal);
  EXPECT_EQ((*cal)["width"], 320);
  EXPECT_DOUBLE_EQ((*cal)["K"][0].get<double>(), 400);
  EXPECT_DOUBLE_EQ((*cal)["K"][2].get<double>(), 159.5);  // pixel centres: (319.5 + 0.5) / 2 - 0.5
  EXPECT_DOUBLE_EQ((*cal)["K"][5].get<double>(), 119.5);
  const auto t = camera_transform(c);
  EXPECT_EQ(t["parent_frame_id"], "world");
  EXPECT_EQ(t["child_frame_id"], "camera_2");
  EXPECT_NEAR(t["translation"]["x"].get<double>(), 0.3, 1e-12);
  EXPECT_NEAR(t["translation"]["z"].get<double>(), 2.0, 1e-12);
  // the camera's z axis (its view) is the world's -z: a rotation of pi about x
  EXPECT_NEAR(std::abs(t["rotation"]["x"].get<double>()), 1.0, 1e-12);
}

TEST(Viewer, TheOccupancySceneDrawsEveryOccupiedVoxelUpToItsBound) {
  octomap::OcTree tree(0.02);
  for (int i = 0; i < 10; ++i) tree.updateNode(octomap::point3d(0.01 + 0.02 * i, 0.01, 0.01), true);
  tree.updateNode(octomap::point3d(0.5, 0.5, 0.5), false);  // free: not drawn
  std::ostringstream bin;
  ASSERT_TRUE(tree.writeBinary(bin));
  OccupancyMap m;
  m.resolution_m(0.02);
  const std::string b = bin.str();
  m.octomap_binary(std::vector<std::uint8_t>(b.begin(), b.end()));
  auto sc = occupancy_scene(m, 100);
  ASSERT_TRUE(sc);
  EXPECT_EQ(sc->occupied, 10u);
  EXPECT_EQ(sc->cubes, 10u);
  EXPECT_FALSE(sc->truncated);
  EXPECT_EQ(sc->update["entities"][0]["cubes"].size(), 10u);
  EXPECT_DOUBLE_EQ(sc->update["entities"][0]["cubes"][0]["size"]["x"].get<double>(), 0.02);
  sc = occupancy_scene(m, 4);
  EXPECT_EQ(sc->cubes, 4u);
  EXPECT_TRUE(sc->truncated);
  m.octomap_binary({1, 2, 3});
  EXPECT_FALSE(occupancy_scene(m, 100));
}

TEST(Viewer, TheTrackEllipsoidIsThreeSigmaAlongTheCovariancesAxes) {
  TrackedObject t;
  t.position_m({0.1, 0.2, 0.3});
  t.velocity_m_s({0.135, 0, 0});
  std::array<double, 36> cov{};
  cov[0] = 1e-4;   // 10 mm in x
  cov[7] = 4e-4;   // 20 mm in y
  cov[14] = 9e-6;  // 3 mm in z
  t.covariance(cov);
  t.valid(true);
  const auto sc = track_scene(t);
  const auto& e = sc["entities"][0];
  const auto& size = e["spheres"][0]["size"];
  std::vector<double> s{size["x"], size["y"], size["z"]};
  std::sort(s.begin(), s.end());
  EXPECT_NEAR(s[0], 6 * 0.003, 1e-9);
  EXPECT_NEAR(s[1], 6 * 0.01, 1e-9);
  EXPECT_NEAR(s[2], 6 * 0.02, 1e-9);
  ASSERT_EQ(e["arrows"].size(), 1u);  // the velocity over 0.5 s
  EXPECT_NEAR(e["arrows"][0]["shaft_length"].get<double>() + e["arrows"][0]["head_length"].get<double>(), 0.5 * 0.135,
              1e-12);
}

TEST(Viewer, AnUnknownSchemaNameIsRefusedAndTheKnownOnesParse) {
  EXPECT_THROW(json_schema("foxglove.PointCloud"), std::invalid_argument);
  for (const char* name : {"foxglove.RawImage", "foxglove.CompressedImage", "foxglove.CameraCalibration",
                           "foxglove.FrameTransforms", "foxglove.SceneUpdate", "foxglove.Log"}) {
    const auto j = nlohmann::json::parse(json_schema(name));
    EXPECT_EQ(j["title"], name);
    EXPECT_FALSE(j["required"].empty());
  }
}

TEST(Viewer, BadOptionsAreRefusedWithTheirRange) {
  FoxgloveConverter::Options o;
  o.image.downscale = 3;
  try {
    FoxgloveConverter::check(o);
    FAIL() << "a downscale of 3 was accepted";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("allowed are 1, 2, 4, 8"), std::string::npos) << e.what();
  }
  o = {};
  o.image_hz = 0;
  EXPECT_THROW(FoxgloveConverter::check(o), std::invalid_argument);
}

namespace {
std::vector<std::uint8_t> encoded(CameraFrame f) {
  std::vector<std::uint8_t> b;
  EXPECT_TRUE(dds::encode_payload<CameraFramePubSubType>(f, b));
  return b;
}
}  // namespace

// 30 Hz frames at an image rate of 10 Hz: every third is sent, the rest counted throttled;
// nothing is decoded or counted for a channel nobody wants.
TEST(Viewer, TheConverterKeepsEachChannelToItsRateBySampleStamps) {
  FoxgloveConverter::Options o;
  o.image_hz = 10;
  FoxgloveConverter conv(o, Rx130Geometry{}, {0, 1});
  std::vector<FoxgloveConverter::Output> sent;
  const auto all = [](const FoxgloveConverter::ChannelInfo&) { return true; };
  const auto none = [](const FoxgloveConverter::ChannelInfo&) { return false; };
  const auto keep = [&](FoxgloveConverter::Output&& out) { sent.push_back(std::move(out)); };
  const TimeNs period = 33'333'333;
  for (int k = 0; k < 30; ++k) {
    auto f = gradient_frame(0);
    f.capture_ns(1'000'000'000 + k * period);
    conv.convert("CameraFrame", encoded(f), static_cast<TimeNs>(f.capture_ns()), all, keep, 0u);
    conv.convert("CameraFrame", encoded(gradient_frame(1)), static_cast<TimeNs>(f.capture_ns()), none, keep, 1u);
  }
  const auto counts = conv.counts();
  EXPECT_EQ(counts.at(channel::image(0)).published, 10);
  EXPECT_EQ(counts.at(channel::image(0)).throttled, 20);
  EXPECT_EQ(counts.at(channel::image(1)).published + counts.at(channel::image(1)).throttled, 0);
  ASSERT_EQ(sent.size(), 10u);
  for (std::size_t i = 1; i < sent.size(); ++i) EXPECT_EQ(sent[i].stamp - sent[i - 1].stamp, 3 * period);
  EXPECT_EQ(sent[0].channel->schema_name, "foxglove.CompressedImage");
}

TEST(Viewer, AMalformedSampleIsCountedAndReported) {
  FoxgloveConverter conv({}, Rx130Geometry{}, {0});
  std::vector<std::string> told;
  conv.on_malformed = [&](const FoxgloveConverter::ChannelInfo& ch, const std::string& why) {
    told.push_back(ch.topic + ": " + why);
  };
  const auto all = [](const FoxgloveConverter::ChannelInfo&) { return true; };
  auto f = gradient_frame(0);
  f.height(f.height() * 2);  // claims more rows than it carries
  conv.convert(
      "CameraFrame", encoded(f), 1, all, [](FoxgloveConverter::Output&&) { FAIL() << "sent a bad frame"; }, 0u);
  conv.convert("JointState", {0, 1, 0, 0, 5}, 1, all, [](FoxgloveConverter::Output&&) { FAIL() << "sent garbage"; });
  ASSERT_EQ(told.size(), 2u);
  EXPECT_EQ(conv.counts().at(channel::image(0)).malformed, 1);
  EXPECT_EQ(conv.counts().at(channel::kRobot).malformed, 1);
}

TEST(Viewer, AJointStateGivesTheRobotAndTheToolFrame) {
  FoxgloveConverter conv({}, Rx130Geometry{}, {});
  JointState js;
  js.stamp_ns(5'000'000'000);
  js.position_rad({0.1, 0.3, 1.2, 0, 1.0, 0});
  std::vector<std::uint8_t> b;
  ASSERT_TRUE(dds::encode_payload<JointStatePubSubType>(js, b));
  std::map<std::string, nlohmann::json> got;
  conv.convert(
      "JointState", b, 5'000'000'000, [](const FoxgloveConverter::ChannelInfo&) { return true; },
      [&](FoxgloveConverter::Output&& o) { got[o.channel->topic] = o.message; });
  ASSERT_TRUE(got.count(channel::kRobot));
  ASSERT_TRUE(got.count(channel::kTransforms));
  EXPECT_EQ(got[channel::kRobot]["entities"][0]["cylinders"].size(), 6u);
  const auto& tf = got[channel::kTransforms]["transforms"];
  ASSERT_EQ(tf.size(), 1u);
  EXPECT_EQ(tf[0]["child_frame_id"], "tool");
  const Pose tool = Rx130Kinematics{}.forward({0.1, 0.3, 1.2, 0, 1.0, 0});
  EXPECT_NEAR(tf[0]["translation"]["x"].get<double>(), tool.position.x(), 1e-12);
  EXPECT_NEAR(tf[0]["translation"]["z"].get<double>(), tool.position.z(), 1e-12);
}
