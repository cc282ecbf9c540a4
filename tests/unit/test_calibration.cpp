// Camera self-calibration (blinking lamp, Tsai + Levenberg-Marquardt) and the background
// collage, on frames rendered by the simulator, against the simulator's truth.
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>

#include <opencv2/imgproc.hpp>

#include "manyeyes/calibration.hpp"
#include "manyeyes/calibration_file.hpp"
#include "manyeyes/collage.hpp"
#include "manyeyes/errors.hpp"
#include "manyeyes/occupancy_grid.hpp"
#include "manyeyes/scene_renderer.hpp"
#include "manyeyes/silhouette.hpp"

using namespace manyeyes;

namespace {

const CellConfig& cell() {
  static const CellConfig c = load_cell_config(std::string(MANYEYES_SOURCE_DIR) + "/config/cell.yaml");
  return c;
}

std::vector<Vec3> work_volume() { return probe_grid(cell().occupancy.bounds_min, cell().occupancy.bounds_max); }

std::vector<Correspondence> exact_points(const CameraModel& m, const std::vector<Vec3>& world) {
  std::vector<Correspondence> out;
  for (std::size_t i = 0; i < world.size(); ++i)
    if (m.sees(world[i])) out.push_back({world[i], *m.project(world[i]), static_cast<int>(i), {}, 0.0});
  return out;
}

}  // namespace

TEST(Calibration, PositionsFillTheConfiguredGridInSerpentineOrder) {
  const auto p = calibration_positions(cell().calibration);
  ASSERT_EQ(p.size(), 64u);
  double longest = 0;
  for (std::size_t i = 1; i < p.size(); ++i) longest = std::max(longest, (p[i] - p[i - 1]).norm());
  // neighbours only: one grid step (0.3 m at most here)
  EXPECT_LT(longest, 0.31);
  for (const auto& q : p)
    for (int k = 0; k < 3; ++k) {
      EXPECT_GE(q[k], cell().calibration.box_min[k] - 1e-12);
      EXPECT_LE(q[k], cell().calibration.box_max[k] + 1e-12);
    }
}

TEST(Calibration, TsaiAndRefinementRecoverACameraFromExactPoints) {
  const CameraModel truth = cell().true_model(4);  // off-centre principal point, barrel distortion
  const auto pts = exact_points(truth, calibration_positions(cell().calibration));
  ASSERT_GE(pts.size(), 40u);
  const auto sol = calibrate_camera(pts, truth.intrinsics().width, truth.intrinsics().height);
  ASSERT_TRUE(sol.ok) << sol.reason;
  EXPECT_LT(sol.reprojection_rms_px, 1e-3);
  const auto acc = compare_to_truth(sol.model, truth, work_volume());
  EXPECT_LT(acc.focal_error_pct, 0.01);
  EXPECT_LT(acc.principal_point_error_px, 0.05);
  EXPECT_LT(acc.centre_error_mm, 0.1);
  EXPECT_LT(acc.ray_error_mm, 0.1);
  EXPECT_NEAR(sol.model.intrinsics().distortion[0], truth.intrinsics().distortion[0], 1e-3);
  EXPECT_FALSE(sol.k2_fixed);
}

// A fit that puts k2 beyond what a calibration file may hold is not written as such: it is
// fitted again with k1 alone (here the points come from a lens with k2 = -1.5), so no file is
// written that every reader would then refuse.
TEST(Calibration, AnUnconstrainedK2IsFixedRatherThanWrittenOutOfRange) {
  CameraModel truth = cell().true_model(4);
  CameraIntrinsics k = truth.intrinsics();
  k.distortion[1] = -1.5;
  truth = CameraModel(k, truth.rotation(), truth.translation());
  const auto pts = exact_points(truth, calibration_positions(cell().calibration));
  ASSERT_GE(pts.size(), 20u);
  const auto sol = calibrate_camera(pts, k.width, k.height);
  EXPECT_TRUE(sol.k2_fixed);
  ASSERT_TRUE(sol.ok) << sol.reason;  // k1 alone still fits these points within 1 px
  EXPECT_EQ(sol.model.intrinsics().distortion[1], 0.0);
  EXPECT_LE(std::abs(sol.model.intrinsics().distortion[0]), kMaxDistortionCoefficient);
  // and a lens the points do constrain keeps both terms
  const auto good = calibrate_camera(exact_points(cell().true_model(4), calibration_positions(cell().calibration)),
                                     k.width, k.height);
  ASSERT_TRUE(good.ok) << good.reason;
  EXPECT_FALSE(good.k2_fixed);
  EXPECT_NE(good.model.intrinsics().distortion[1], 0.0);
}

TEST(Calibration, DropsAnOutlierAndNamesIt) {
  const CameraModel truth = cell().true_model(0);
  auto pts = exact_points(truth, calibration_positions(cell().calibration));
  pts[7].pixel += Eigen::Vector2d(4.0, -3.0);  // a sighting of something else
  const auto sol = calibrate_camera(pts, truth.intrinsics().width, truth.intrinsics().height);
  ASSERT_TRUE(sol.ok) << sol.reason;
  ASSERT_EQ(sol.outlier_poses.size(), 1u);
  EXPECT_EQ(sol.outlier_poses[0], pts[7].pose);
  EXPECT_EQ(sol.points_used, static_cast<int>(pts.size()) - 1);
  EXPECT_LT(compare_to_truth(sol.model, truth, work_volume()).centre_error_mm, 0.5);
}

TEST(Calibration, RefusesTooFewAndCoplanarPointsSayingWhy) {
  const CameraModel truth = cell().true_model(1);
  auto pts = exact_points(truth, calibration_positions(cell().calibration));
  const std::vector<Correspondence> few(pts.begin(), pts.begin() + 9);
  const auto a = calibrate_camera(few, 640, 480);
  EXPECT_FALSE(a.ok);
  EXPECT_NE(a.reason.find("only 9 positions"), std::string::npos) << a.reason;
  // one layer of the grid: every point at the same height
  CalibrationConfig flat = cell().calibration;
  flat.grid = {6, 6, 1};
  const auto b = calibrate_camera(exact_points(truth, calibration_positions(flat)), 640, 480);
  EXPECT_FALSE(b.ok);
  EXPECT_NE(b.reason.find("coplanar"), std::string::npos) << b.reason;
}

// The whole method on rendered frames: the robot carries the lamp through the 64 positions,
// each camera sums lit minus dark frames (noise, gain flicker, distortion, clutter, the arm
// hiding the lamp from some cameras at some positions), finds the lamp and is solved.
TEST(Calibration, RenderedBlinkingLampMeetsTheAccuracyTargets) {
  const CellConfig& c = cell();
  Rx130Kinematics kin(c.robot.geometry);
  std::vector<SceneRenderer> renderers;
  for (const auto& cam : c.cameras)
    renderers.emplace_back(c.true_model(cam.id), c.render.noise_sigma, c.render.gain_flicker, 11 + cam.id, 0.0);
  std::vector<std::vector<Correspondence>> points(c.cameras.size());
  Joints seed = c.robot.home;
  int pose = 0, skipped = 0;
  std::uint64_t frame = 0;
  for (const Vec3& p : calibration_positions(c.calibration)) {
    const IkResult ik = kin.inverse({p, tool_down_rotation()}, seed);
    ASSERT_EQ(ik.status, IkStatus::kOk) << p.transpose();
    seed = ik.q;
    const auto robot = kin.links(ik.q, true);
    for (std::size_t i = 0; i < renderers.size(); ++i) {
      BlinkAccumulator acc;
      cv::Mat img;
      for (int k = 0; k < 2 * c.calibration.frames_per_state; ++k) {
        renderers[i].render(workcell_scene(&robot, k % 2 == 0, {}), frame++, img);
        acc.add(img, k % 2 == 0);
      }
      const LampSighting s = locate_lamp(acc.difference());
      if (s.found)
        points[i].push_back({robot.lamp_centre, s.pixel, pose,
                             std::vector<Cylinder>(robot.links.begin(), robot.links.end()), robot.lamp_radius});
      else {
        ++skipped;
        if (getenv("MANYEYES_VERBOSE")) std::cerr << "camera " << i << " pose " << pose << ": " << s.reason << "\n";
      }
    }
    ++pose;
  }
  EXPECT_GT(skipped, 0) << "the arm should hide the lamp from some camera somewhere";
  for (std::size_t i = 0; i < renderers.size(); ++i) {
    const auto sol = calibrate_camera(points[i], 640, 480);
    ASSERT_TRUE(sol.ok) << "camera " << c.cameras[i].id << ": " << sol.reason;
    const auto acc = compare_to_truth(sol.model, renderers[i].camera(), work_volume());
    SCOPED_TRACE("camera " + std::to_string(c.cameras[i].id) + ": " + std::to_string(sol.points_used) + " points (" +
                 std::to_string(sol.hidden_poses.size()) + " partly hidden), rms " +
                 std::to_string(sol.reprojection_rms_px) + " px, focal " + std::to_string(acc.focal_error_pct) +
                 " %, pp " + std::to_string(acc.principal_point_error_px) + " px, centre " +
                 std::to_string(acc.centre_error_mm) + " mm, ray " + std::to_string(acc.ray_error_mm) + " mm");
    EXPECT_GE(sol.points_used, 20);
    std::cerr << "camera " << c.cameras[i].id << ": " << sol.points_used << " points, " << sol.hidden_poses.size()
              << " hidden, rms " << sol.reprojection_rms_px << " focal % " << acc.focal_error_pct << " pp "
              << acc.principal_point_error_px << " centre " << acc.centre_error_mm << " ray " << acc.ray_error_mm
              << "\n";
    EXPECT_LT(sol.reprojection_rms_px, 0.3);
    EXPECT_LT(acc.focal_error_pct, 0.5);
    EXPECT_LT(acc.principal_point_error_px, 2.0);
    EXPECT_LT(acc.centre_error_mm, 5.0);
    EXPECT_LT(acc.ray_error_mm, 3.0);
  }
}

TEST(Calibration, LocatorRejectsFaintBorderAndTwinBlobs) {
  cv::Mat d = cv::Mat::zeros(100, 120, CV_32F);
  EXPECT_NE(locate_lamp(d).reason.find("too faint"), std::string::npos);
  cv::circle(d, {60, 50}, 4, cv::Scalar(150), cv::FILLED);
  const auto ok = locate_lamp(d);
  ASSERT_TRUE(ok.found) << ok.reason;
  EXPECT_NEAR(ok.pixel.x(), 60, 0.05);
  EXPECT_NEAR(ok.pixel.y(), 50, 0.05);
  cv::circle(d, {20, 20}, 4, cv::Scalar(150), cv::FILLED);
  EXPECT_NE(locate_lamp(d).reason.find("two bright blobs"), std::string::npos);
  cv::Mat e = cv::Mat::zeros(100, 120, CV_32F);
  cv::circle(e, {1, 50}, 4, cv::Scalar(150), cv::FILLED);
  EXPECT_NE(locate_lamp(e).reason.find("border"), std::string::npos);
  cv::Mat half = cv::Mat::zeros(100, 120, CV_32F);
  cv::ellipse(half, {60, 50}, {8, 3}, 0, 0, 360, cv::Scalar(150), cv::FILLED);
  EXPECT_NE(locate_lamp(half).reason.find("elongated"), std::string::npos);
}

TEST(CalibrationFile, RoundTripsAndNamesTheBadField) {
  const std::string dir = std::filesystem::temp_directory_path() / "manyeyes_calfile_test";
  std::filesystem::create_directories(dir);
  CameraCalibration c;
  c.camera_id = 3;
  c.model = cell().true_model(3);
  c.points_used = 50;
  c.reprojection_rms_px = 0.07;
  c.calibrated_at = "2026-12-14T00:00:00Z";
  const std::string path = calibration_path(dir, 3);
  write_calibration_file(path, c);
  const auto back = read_calibration_file(path);
  EXPECT_EQ(back.camera_id, 3);
  EXPECT_NEAR(back.model.intrinsics().fx, c.model.intrinsics().fx, 1e-9);
  EXPECT_NEAR(back.model.intrinsics().distortion[1], c.model.intrinsics().distortion[1], 1e-12);
  EXPECT_LT((back.model.centre() - c.model.centre()).norm(), 1e-9);
  std::string text;
  {
    std::ifstream in(path);
    text.assign(std::istreambuf_iterator<char>(in), {});
  }
  EXPECT_NE(text.find("camera_matrix: !!opencv-matrix"), std::string::npos);  // OpenCV's convention
  auto expect_error = [&](const std::string& content, const std::string& field) {
    const std::string bad = dir + "/bad.yaml";
    std::ofstream(bad) << content;
    try {
      read_calibration_file(bad);
      ADD_FAILURE() << "accepted a file with a bad " << field;
    } catch (const InputError& e) {
      EXPECT_EQ(e.file(), bad);
      EXPECT_NE(e.field().find(field), std::string::npos) << e.what();
    }
  };
  auto replace = [&](const std::string& from, const std::string& to) {
    std::string t = text;
    const auto at = t.find(from);
    EXPECT_NE(at, std::string::npos) << from;
    return t.replace(at, from.size(), to);
  };
  expect_error(replace("camera_matrix", "camera_matrx"), "camera_matrix");
  expect_error(replace("image_width: 640", "image_width: -3"), "image_width");
  expect_error(replace("distortion_coefficients: !!opencv-matrix\n   rows: 1\n   cols: 5",
                       "distortion_coefficients: !!opencv-matrix\n   rows: 1\n   cols: 4"),
               "distortion_coefficients");
  expect_error(text.substr(0, text.size() / 2) + "\n  ]: [\n", "(syntax)");
  expect_error("", "(");
  try {
    read_calibration_file(dir + "/camera_9.yaml");
    ADD_FAILURE();
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("manyeyes calibrate"), std::string::npos);
  }
  std::filesystem::remove_all(dir);
}

namespace {

struct CollageRun {
  std::vector<SceneRenderer> renderers;
  std::vector<BackgroundCollage> collages;
  long robot_pixels_left = 0;
};

// The collage as `manyeyes collage` builds it: at each configured position, frames with the
// robot standing still, hidden pixels from ray casting the link cylinders.
const CollageRun& collage_run() {
  static const CollageRun run = [] {
    const CellConfig& c = cell();
    CollageRun r;
    Rx130Kinematics kin(c.robot.geometry);
    std::vector<PixelRays> rays;
    for (const auto& cam : c.cameras) {
      r.renderers.emplace_back(c.true_model(cam.id), c.render.noise_sigma, c.render.gain_flicker, 31 + cam.id, 0.0);
      r.collages.emplace_back(cam.intrinsics.width, cam.intrinsics.height);
      rays.emplace_back(c.true_model(cam.id));
    }
    Joints seed = c.robot.home;
    std::uint64_t frame = 0;
    for (const Vec3& p : c.collage.positions) {
      const IkResult ik = kin.inverse({p, tool_down_rotation()}, seed);
      EXPECT_EQ(ik.status, IkStatus::kOk) << p.transpose();
      seed = ik.q;
      const auto robot = kin.links(ik.q);
      const Scene scene = workcell_scene(&robot, false, {});
      for (std::size_t i = 0; i < r.renderers.size(); ++i) {
        cv::Mat hidden, truth, img;
        hidden_by_robot(rays[i], robot, c.collage.margin_m, hidden);
        r.renderers[i].silhouettes(scene, truth);
        r.robot_pixels_left += cv::countNonZero(truth & (hidden == 0));
        for (int k = 0; k < c.collage.frames_per_pose; ++k) {
          r.renderers[i].render(scene, frame++, img);
          r.collages[i].add(img, hidden);
        }
      }
    }
    return r;
  }();
  return run;
}

}  // namespace

TEST(Collage, RevealedPixelsAreTheEmptyCellAndNoRobotIsLeftIn) {
  const auto& run = collage_run();
  EXPECT_EQ(run.robot_pixels_left, 0);
  for (std::size_t i = 0; i < run.collages.size(); ++i) {
    const cv::Mat bg = run.collages[i].background(), revealed = run.collages[i].revealed();
    cv::Mat diff;
    cv::absdiff(bg, run.renderers[i].background(), diff);
    // "within the noise": 3 sigma of one frame's sensor noise
    const double tolerance = 3 * cell().render.noise_sigma;
    const int good = cv::countNonZero((diff <= tolerance) & revealed);
    const int total = cv::countNonZero(revealed);
    SCOPED_TRACE("camera " + std::to_string(i));
    EXPECT_GE(static_cast<double>(good) / total, 0.995);
    EXPECT_GT(run.collages[i].revealed_share(), 0.95);  // only what the robot's base always covers stays unseen
    EXPECT_LT(run.collages[i].revealed_share(), 1.0);
    // never revealed is marked, not guessed
    EXPECT_EQ(cv::countNonZero(bg & (revealed == 0)), 0);
  }
}

TEST(Collage, DifferenceImagingFindsTheObjectsWithIoUAbove95Percent) {
  const auto& run = collage_run();
  const CellConfig& c = cell();
  Rx130Kinematics kin(c.robot.geometry);
  const IkResult ik = kin.inverse({c.collage.positions[1], tool_down_rotation()}, c.robot.home);
  ASSERT_EQ(ik.status, IkStatus::kOk);
  const auto robot = kin.links(ik.q);
  for (const Vec3& at : {Vec3(0.85, -0.3, 0.0), Vec3(0.85, 0.0, 0.0), Vec3(1.0, 0.25, 0.0)}) {
    const std::vector<ObjectState> object = {{0, at, Vec3::Zero(), 0.035, 0.06, 30}};
    int seen = 0;
    for (std::size_t i = 0; i < run.renderers.size(); ++i) {
      cv::Mat img, fg, truth, robot_px;
      run.renderers[i].render_full(workcell_scene(&robot, false, object), 999 + i, img);
      difference_mask(img, run.collages[i].background(), c.occupancy.diff_threshold, fg);
      fg &= run.collages[i].revealed();
      // the robot's own pixels are not objects: the builder masks them the same way
      robot_px = cv::Mat::zeros(img.size(), CV_8UC1);
      mark_robot(run.renderers[i].camera(), robot, c.occupancy.robot_mask_margin_m, 255, robot_px);
      fg.setTo(0, robot_px);
      run.renderers[i].silhouettes(workcell_scene(nullptr, false, object), truth);
      truth.setTo(0, robot_px);
      const double inter = cv::countNonZero(fg & truth), uni = cv::countNonZero(fg | truth);
      if (cv::countNonZero(truth) < 50) continue;  // the arm hides it from this camera
      ++seen;
      EXPECT_GE(inter / uni, 0.95) << "camera " << i << " object at " << at.transpose();
    }
    EXPECT_GE(seen, 4) << at.transpose();
  }
}

TEST(Lamp, TheBlinkScheduleSaysLitOrDarkAndWhichFramesAreSafe) {
  LampSchedule s;
  EXPECT_FALSE(s.lit(5));
  EXPECT_TRUE(s.steady(5, 1));
  s.mode = LampSchedule::Mode::kBlink;
  s.origin = 1000;
  s.half_period = 100;
  EXPECT_FALSE(s.lit(999));
  EXPECT_TRUE(s.lit(1000));
  EXPECT_TRUE(s.lit(1099));
  EXPECT_FALSE(s.lit(1100));
  EXPECT_TRUE(s.lit(1250));
  // frames within the guard of a switch are not classified
  EXPECT_FALSE(s.steady(1003, 5));
  EXPECT_FALSE(s.steady(1097, 5));
  EXPECT_TRUE(s.steady(1050, 5));
  EXPECT_FALSE(s.steady(998, 5));
}
