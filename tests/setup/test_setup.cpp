// `manyeyes calibrate` then `manyeyes collage` on the default simulated cell over real Fast
// DDS, as a user runs them, against the accuracy targets. The files they write are the cell
// state every whole-run test uses (ctest fixture cell_state).
#include <gtest/gtest.h>

#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <sstream>

#include "manyeyes/calibration_file.hpp"
#include "manyeyes/collage.hpp"
#include "support/camera_hosts.hpp"

namespace fs = std::filesystem;

namespace {

const std::string kSrc = MANYEYES_SOURCE_DIR;
const std::string kBin = MANYEYES_BINARY;
const std::string kState = (fs::temp_directory_path() / "manyeyes_cell_state").string();

std::string read(const std::string& path) {
  std::ifstream f(path);
  std::stringstream s;
  s << f.rdbuf();
  return s.str();
}

int run(const std::string& args, const std::string& log) {
  const int status = std::system((kBin + " " + args + " > " + log + " 2>&1 < /dev/null").c_str());
  return WIFEXITED(status) ? WEXITSTATUS(status) : -1;
}

}  // namespace

TEST(Setup, CalibrateThenCollageTheDefaultCellMeetTheTargets) {
  fs::remove_all(kState);
  fs::create_directories(kState);
  const std::string common = " --config " + kSrc + "/config/cell.yaml --qos " + kSrc +
                             "/qos/manyeyes_profiles.xml --domain 144 --calibration " + kState +
                             "/calibration --collage " + kState + "/collage";
  ASSERT_EQ(run("calibrate" + common + " --json " + kState + "/calibrate.json", kState + "/calibrate.log"), 0)
      << read(kState + "/calibrate.log");
  const auto cal = nlohmann::json::parse(read(kState + "/calibrate.json"));
  const std::string printed = read(kState + "/calibrate.log");
  EXPECT_NE(printed.find("== camera calibration"), std::string::npos);
  EXPECT_EQ(cal["positions"].get<int>(), 64);
  ASSERT_EQ(cal["cameras"].size(), 6u);
  for (const auto& c : cal["cameras"]) {
    SCOPED_TRACE(c.dump());
    ASSERT_TRUE(c["ok"].get<bool>());
    EXPECT_GE(c["points_used"].get<int>(), 20);
    EXPECT_LT(c["reprojection_rms_px"].get<double>(), 0.3);
    EXPECT_LT(c["focal_error_pct"].get<double>(), 0.5);
    EXPECT_LT(c["principal_point_error_px"].get<double>(), 2.0);
    EXPECT_LT(c["centre_error_mm"].get<double>(), 5.0);
    EXPECT_LT(c["ray_error_mm"].get<double>(), 3.0);
    // the file holds the measurement, in OpenCV's convention, and reads back
    const auto file = manyeyes::read_calibration_file(c["file"].get<std::string>());
    EXPECT_EQ(file.camera_id, c["camera"].get<int>());
    EXPECT_NEAR(file.model.intrinsics().fx, c["focal_px"][0].get<double>(), 1e-9);
  }

  ASSERT_EQ(run("collage" + common + " --json " + kState + "/collage.json", kState + "/collage.log"), 0)
      << read(kState + "/collage.log");
  const auto col = nlohmann::json::parse(read(kState + "/collage.json"));
  ASSERT_EQ(col["cameras"].size(), 6u);
  for (const auto& c : col["cameras"]) {
    SCOPED_TRACE(c.dump());
    ASSERT_TRUE(c["ok"].get<bool>());
    EXPECT_GE(c["revealed_correct_pct"].get<double>(), 99.5);
    EXPECT_EQ(c["robot_pixels_left"].get<long>(), 0);
    EXPECT_GT(c["revealed_pct"].get<double>(), 90.0);
    const auto images = manyeyes::read_collage(kState + "/collage", c["camera"].get<int>());
    ASSERT_TRUE(images);
    EXPECT_NEAR(cv::countNonZero(images->revealed) / static_cast<double>(images->revealed.total()) * 100,
                c["revealed_pct"].get<double>(), 1e-9);
  }
}

// The six cameras that plug in (tests/support/camera_hosts.hpp), calibrated and collaged on a
// camera host's config, as a camera added to a running cell is before it starts: the state the
// plug-in tests use.
TEST(Setup, CalibrateThenCollageTheCamerasThatPlugIn) {
  namespace t = manyeyes_test;
  fs::remove_all(t::kPlugInState);
  fs::create_directories(t::kPlugInState);
  const std::string config = t::camera_host_config("plug_in_cameras.yaml", {6, 7, 8, 9, 10, 11});
  const std::string common = " --config " + config + " --qos " + kSrc + "/qos/manyeyes_profiles.xml --domain 145" +
                             " --calibration " + t::kPlugInCalibration + " --collage " + t::kPlugInCollage;
  const std::string st = t::kPlugInState;
  ASSERT_EQ(run("calibrate" + common + " --json " + st + "/calibrate.json", st + "/calibrate.log"), 0)
      << read(st + "/calibrate.log");
  const auto cal = nlohmann::json::parse(read(st + "/calibrate.json"));
  ASSERT_EQ(cal["cameras"].size(), 6u);
  for (const auto& c : cal["cameras"]) {
    SCOPED_TRACE(c.dump());
    ASSERT_TRUE(c["ok"].get<bool>());
    EXPECT_LT(c["ray_error_mm"].get<double>(), 3.0);
  }
  ASSERT_EQ(run("collage" + common + " --json " + st + "/collage.json", st + "/collage.log"), 0)
      << read(st + "/collage.log");
  const auto col = nlohmann::json::parse(read(st + "/collage.json"));
  ASSERT_EQ(col["cameras"].size(), 6u);
  for (const auto& c : col["cameras"]) {
    SCOPED_TRACE(c.dump());
    ASSERT_TRUE(c["ok"].get<bool>());
    EXPECT_EQ(c["robot_pixels_left"].get<long>(), 0);
  }
}
