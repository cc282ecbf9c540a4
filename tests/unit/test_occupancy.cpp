#include <gtest/gtest.h>

#include <algorithm>

#include <opencv2/imgproc.hpp>

#include "manyeyes/cell_config.hpp"
#include "manyeyes/occupancy_builder.hpp"
#include "manyeyes/occupancy_grid.hpp"
#include "manyeyes/scene_renderer.hpp"
#include "manyeyes/silhouette.hpp"
#include "manyeyes/worker_pool.hpp"

using namespace manyeyes;

namespace {

struct Cell {
  CellConfig config = load_cell_config(std::string(MANYEYES_SOURCE_DIR) + "/config/cell.yaml");
  std::vector<CameraModel> models = config.camera_models();
  std::vector<std::unique_ptr<SceneRenderer>> renderers;
  Cell() {
    for (std::size_t i = 0; i < models.size(); ++i)
      renderers.push_back(std::make_unique<SceneRenderer>(models[i], 2.0, 0.01, 100 + i, 0.0));
  }
  // Foreground masks of the scene: the robot at `q` plus a 70 mm cylinder at `object`.
  std::vector<cv::Mat> masks(const Joints& q, const Vec3& object, bool mark = true) const {
    Rx130Kinematics kin(config.robot.geometry);
    const auto robot = kin.links(q);
    const Scene scene = workcell_scene(&robot, false, {{0, object, Vec3::Zero(), 0.035, 0.06, 30}});
    std::vector<cv::Mat> out(models.size());
    for (std::size_t i = 0; i < models.size(); ++i) {
      cv::Mat img;
      renderers[i]->render(scene, 7, img);
      difference_mask(img, renderers[i]->background(), config.occupancy.diff_threshold, out[i]);
      if (mark) mark_robot(models[i], kin.links(q), config.occupancy.robot_mask_margin_m, kMaskUnknown, out[i]);
    }
    return out;
  }
};

const Cell& cell() {
  static const Cell c;
  return c;
}

OccupancyGrid grid_with_cameras(const Cell& c) {
  OccupancyGrid grid(c.config.occupancy);
  for (std::size_t i = 0; i < c.models.size(); ++i) grid.set_camera(i, c.models[i]);
  return grid;
}

std::vector<const cv::Mat*> pointers(const std::vector<cv::Mat>& masks) {
  std::vector<const cv::Mat*> out;
  for (const auto& m : masks) out.push_back(&m);
  return out;
}

// The arm lunging: the bowl 0.2 m above the belt, inside the grid.
Joints lunging(const Cell& c) {
  Rx130Kinematics kin(c.config.robot.geometry);
  const IkResult ik = kin.inverse({Vec3(0.75, 0.15, 0.2), tool_down_rotation()}, c.config.robot.home);
  EXPECT_EQ(ik.status, IkStatus::kOk);
  return ik.q;
}

}  // namespace

TEST(OccupancyGrid, FindsTheObjectAndNotTheRobot) {
  const auto& c = cell();
  const OccupancyGrid grid = grid_with_cameras(c);
  const Vec3 object(0.85, -0.2, 0.0);
  const Joints q = lunging(c);
  const auto masks = c.masks(q, object);
  const auto ptrs = pointers(masks);
  Rx130Kinematics kin(c.config.robot.geometry);
  const auto robot = kin.links(q);
  CarveResult r;
  grid.carve(ptrs, &robot, r);
  EXPECT_EQ(r.cameras_used, 6);
  ASSERT_EQ(r.regions.size(), 1u) << "expected the object alone";
  EXPECT_LT((r.regions[0].centroid.head<2>() - object.head<2>()).norm(), 0.01);
  // a visual hull contains the object; from six views it overshoots the top by a voxel or two
  const double voxel = c.config.occupancy.voxel_m;
  EXPECT_GE(r.regions[0].bbox_max.z(), 0.06 - voxel);
  EXPECT_LE(r.regions[0].bbox_max.z(), 0.06 + 2 * voxel);
  EXPECT_EQ(r.robot_voxels_excluded, 0);  // the marked masks already keep the arm out
  // the 70 mm x 60 mm cylinder is about 230 cm^3; the hull of six views is a bit larger
  EXPECT_GT(r.regions[0].volume_m3, 150e-6);
  EXPECT_LT(r.regions[0].volume_m3, 600e-6);
}

// Where the light arm passes in front of a light background patch the difference image
// misses it; without marking the robot's pixels unknown that camera votes "empty" and
// carves away the object the arm hides.
TEST(OccupancyGrid, ACameraMustNotVoteEmptyThroughTheRobot) {
  const auto& c = cell();
  const OccupancyGrid grid = grid_with_cameras(c);
  const Vec3 object(0.85, -0.2, 0.0);
  const Joints q = lunging(c);
  Rx130Kinematics kin(c.config.robot.geometry);
  const auto robot = kin.links(q);
  for (bool mark : {false, true}) {
    const auto masks = c.masks(q, object, mark);
    const auto ptrs = pointers(masks);
    CarveResult r;
    grid.carve(ptrs, &robot, r);
    EXPECT_EQ(r.regions.size(), mark ? 1u : 0u) << (mark ? "marked" : "unmarked");
  }
}

// Unmarked masks see the arm as foreground; the 3D link cylinders then remove it.
TEST(OccupancyGrid, TheLinkCylindersRemoveTheArmFromUnmarkedMasks) {
  const auto& c = cell();
  const OccupancyGrid grid = grid_with_cameras(c);
  const Joints q = lunging(c);
  const auto masks = c.masks(q, Vec3(0.85, -0.3, 0.0), false);
  const auto ptrs = pointers(masks);
  CarveResult without, with;
  grid.carve(ptrs, nullptr, without);
  Rx130Kinematics kin(c.config.robot.geometry);
  const auto robot = kin.links(q);
  grid.carve(ptrs, &robot, with);
  EXPECT_GT(with.robot_voxels_excluded, 100);
  EXPECT_LT(with.occupied.size(), without.occupied.size());
}

TEST(OccupancyGrid, AbsentCamerasAbstainAndMinCamerasHolds) {
  const auto& c = cell();
  auto cfg = c.config.occupancy;
  OccupancyGrid grid(cfg);
  for (std::size_t i = 0; i < c.models.size(); ++i) grid.set_camera(i, c.models[i]);
  const auto masks = c.masks(c.config.robot.home, Vec3(0.85, -0.2, 0.0));
  std::vector<const cv::Mat*> two = {&masks[0], &masks[1], nullptr, nullptr, nullptr, nullptr};
  CarveResult r;
  grid.carve(two, nullptr, r);
  EXPECT_EQ(r.cameras_used, 2);
  EXPECT_TRUE(r.occupied.empty());  // min_cameras = 3 cannot be met by two cameras
  std::vector<const cv::Mat*> four = {&masks[0], &masks[1], &masks[2], &masks[3], nullptr, nullptr};
  grid.carve(four, nullptr, r);
  EXPECT_FALSE(r.occupied.empty());
}

TEST(OccupancyGrid, RejectsAMaskOfTheWrongSize) {
  const auto& c = cell();
  OccupancyGrid grid(c.config.occupancy);
  grid.set_camera(0, c.models[0]);
  cv::Mat small(100, 100, CV_8UC1, cv::Scalar(0));
  CarveResult r;
  EXPECT_THROW(grid.carve({&small}, nullptr, r), std::invalid_argument);
}

namespace {
// A flat grid and a block grid of the same cell, with the same cameras.
struct TwoGrids {
  OccupancyGrid flat, blocks;
  TwoGrids(const Cell& c, OccupancyConfig oc) : flat(with_flat(oc, true)), blocks(with_flat(oc, false)) {
    for (std::size_t i = 0; i < c.models.size(); ++i) {
      flat.set_camera(i, c.models[i]);
      blocks.set_camera(i, c.models[i]);
    }
  }
  static OccupancyConfig with_flat(OccupancyConfig oc, bool flat) {
    oc.flat_tables = flat;
    return oc;
  }
};

// Masks of random rectangles of foreground and of the robot's abstention on background, and
// specks of either: blocks whose footprints are all background, all foreground, and mixed.
// With `ground` kMaskOccupied the rectangles are holes of background instead: most voxels are
// then occupied, and most blocks mixed.
std::vector<cv::Mat> random_masks(const Cell& c, unsigned seed, int rectangles, double specks,
                                  std::uint8_t ground = kMaskEmpty) {
  cv::RNG rng(seed);
  std::vector<cv::Mat> out;
  for (const auto& m : c.models) {
    cv::Mat mask(m.intrinsics().height, m.intrinsics().width, CV_8UC1, cv::Scalar(ground));
    for (int k = 0; k < rectangles; ++k) {
      const int x = rng.uniform(0, mask.cols), y = rng.uniform(0, mask.rows);
      const cv::Rect r(x, y, rng.uniform(1, 120), rng.uniform(1, 120));
      const std::uint8_t fill = rng.uniform(0, 4) == 0 ? kMaskUnknown
                                : ground == kMaskEmpty ? kMaskOccupied
                                                       : kMaskEmpty;
      mask(r & cv::Rect(0, 0, mask.cols, mask.rows)).setTo(fill);
    }
    for (int k = 0; k < specks * mask.total(); ++k)
      mask.at<std::uint8_t>(rng.uniform(0, mask.rows), rng.uniform(0, mask.cols)) =
          rng.uniform(0, 2) ? kMaskOccupied : kMaskUnknown;
    out.push_back(mask);
  }
  return out;
}
}  // namespace

// The coarse-to-fine carve keeps exactly the voxels the flat sweep keeps, on rendered scenes
// (the arm over the object, away from it) and on masks made to defeat the blocks' summaries,
// with one thread and with two, at the live cell's 1.5 cm (its grid does not divide into
// blocks: the last ones are clipped) and at 2 cm.
TEST(OccupancyGrid, TheBlockCarveKeepsExactlyTheFlatSweepsVoxels) {
  const auto& c = cell();
  Rx130Kinematics kin(c.config.robot.geometry);
  WorkerPool pool(2);
  // the work area, and the whole cell at 3 cm: there the cameras see only parts of some blocks
  for (const double voxel : {0.015, 0.02, 0.03}) {
    SCOPED_TRACE(voxel);
    OccupancyConfig oc = c.config.occupancy;
    oc.voxel_m = voxel;
    if (voxel == 0.03) {
      oc.bounds_min = Vec3(-0.7, -1.0, 0.0);
      oc.bounds_max = Vec3(1.5, 1.0, 1.5);
    }
    const TwoGrids g(c, oc);
    ASSERT_NE(g.blocks.size_x() % OccupancyGrid::kBlock, 0) << "the test wants clipped blocks";
    const Joints q = lunging(c);
    const auto robot = kin.links(q);
    std::vector<std::vector<cv::Mat>> sets = {c.masks(q, Vec3(0.85, -0.3, 0.0)), c.masks(q, Vec3(0.75, 0.15, 0.0)),
                                              c.masks(c.config.robot.home, Vec3(0.6, 0.4, 0.0), false)};
    for (unsigned seed = 1; seed <= 3; ++seed) sets.push_back(random_masks(c, seed, 40, 0.0));
    sets.push_back(random_masks(c, 9, 10, 0.02));                 // specks: few blocks are all background
    sets.push_back(random_masks(c, 11, 30, 0.0, kMaskOccupied));  // holes of background in foreground
    long occupied = 0;
    for (std::size_t k = 0; k < sets.size(); ++k) {
      SCOPED_TRACE(k);
      const auto ptrs = pointers(sets[k]);
      CarveResult flat, blocks, two;
      g.flat.carve(ptrs, &robot, flat);
      g.blocks.carve(ptrs, &robot, blocks);
      g.blocks.carve(ptrs, &robot, two, &pool);
      EXPECT_EQ(blocks.occupied, flat.occupied);
      EXPECT_EQ(two.occupied, flat.occupied);
      EXPECT_EQ(blocks.robot_voxels_excluded, flat.robot_voxels_excluded);
      ASSERT_EQ(blocks.regions.size(), flat.regions.size());
      for (std::size_t i = 0; i < flat.regions.size(); ++i) EXPECT_EQ(blocks.regions[i].voxels, flat.regions[i].voxels);
      EXPECT_EQ(two.blocks_swept, blocks.blocks_swept);
      occupied += static_cast<long>(flat.occupied.size());
      // a rendered scene leaves most blocks to be carved away whole
      if (k < 3 && voxel < 0.03) {
        EXPECT_LT(blocks.blocks_swept, static_cast<long>(g.blocks.block_count()) / 5)
            << blocks.blocks_swept << " of " << g.blocks.block_count() << " blocks swept";
      }
    }
    EXPECT_GT(occupied, 1000) << "the sets must occupy voxels for the comparison to mean anything";
    // a camera missing from the set abstains in both
    auto ptrs = pointers(sets[0]);
    ptrs[2] = nullptr;
    CarveResult flat, blocks;
    g.flat.carve(ptrs, &robot, flat);
    g.blocks.carve(ptrs, &robot, blocks);
    EXPECT_EQ(blocks.occupied, flat.occupied);
  }
}

// The one-pass difference is OpenCV's absdiff, threshold and masked set done one after the
// other, on any width (the vector loop's tail) and on a view into a larger image.
TEST(OccupancyGrid, TheOnePassDifferenceIsTheThreeOpenCvSteps) {
  cv::RNG rng(5);
  for (const cv::Size size : {cv::Size(640, 480), cv::Size(641, 3), cv::Size(7, 5)}) {
    cv::Mat frame(size, CV_8UC1), background(size, CV_8UC1), unrevealed(size, CV_8UC1);
    rng.fill(frame, cv::RNG::UNIFORM, 0, 256);
    rng.fill(background, cv::RNG::UNIFORM, 0, 256);
    rng.fill(unrevealed, cv::RNG::UNIFORM, 0, 2);
    unrevealed *= 255;
    for (const int threshold : {0, 25, 254}) {
      cv::Mat expected, got;
      cv::absdiff(frame, background, expected);
      cv::threshold(expected, expected, threshold, kMaskOccupied, cv::THRESH_BINARY);
      difference_mask(frame, background, threshold, got);
      EXPECT_EQ(cv::countNonZero(expected != got), 0) << size << " threshold " << threshold;
      expected.setTo(kMaskUnknown, unrevealed);
      difference_mask(frame, background, threshold, got, &unrevealed);
      EXPECT_EQ(cv::countNonZero(expected != got), 0) << size << " threshold " << threshold << ", unrevealed";
    }
  }
  cv::Mat big(100, 120, CV_8UC1, cv::Scalar(0)), back(100, 120, CV_8UC1, cv::Scalar(0)), got;
  big(cv::Rect(10, 10, 50, 50)).setTo(200);
  difference_mask(big(cv::Rect(5, 5, 70, 70)), back(cv::Rect(5, 5, 70, 70)), 25, got);
  EXPECT_EQ(cv::countNonZero(got), 50 * 50);
  cv::Mat colour(10, 10, CV_8UC3);
  EXPECT_THROW(difference_mask(colour, colour, 25, got), std::invalid_argument);
  EXPECT_THROW(difference_mask(big, back, 300, got), std::invalid_argument);
}

// One byte per voxel per camera and a header per block, against the flat table's four bytes.
TEST(OccupancyGrid, TheBlockTablesCostUnderHalfTheFlatOnes) {
  const auto& c = cell();
  const TwoGrids g(c, c.config.occupancy);
  EXPECT_LE(2 * g.blocks.table_bytes(), g.flat.table_bytes())
      << g.blocks.table_bytes() << " bytes against " << g.flat.table_bytes();
  // a table of the other kind is refused
  OccupancyConfig oc = c.config.occupancy;
  OccupancyGrid blocks(oc);
  oc.flat_tables = true;
  const OccupancyGrid flat(oc);
  EXPECT_THROW(blocks.install(0, flat.build_table(c.models[0])), std::invalid_argument);
}

// The builder (what the occupancy component runs per frame set) gives the same regions as the
// steps done by hand, and names a camera whose frame does not fit its background.
TEST(OccupancyBuilder, MatchesTheStepsByHandAndSkipsMismatchedFrames) {
  const auto& c = cell();
  Rx130Kinematics kin(c.config.robot.geometry);
  const Joints q = lunging(c);
  const auto robot = kin.links(q);
  const Vec3 object(0.85, -0.2, 0.0);
  const Scene scene = workcell_scene(&robot, false, {{0, object, Vec3::Zero(), 0.035, 0.06, 30}});
  OccupancyBuilder builder(c.config.occupancy);
  std::vector<cv::Mat> frames(c.models.size());
  std::vector<const cv::Mat*> ptrs;
  for (std::size_t i = 0; i < c.models.size(); ++i) {
    builder.set_camera(i, c.models[i]);
    builder.set_background(i, c.renderers[i]->background().clone());
    c.renderers[i]->render(scene, 7, frames[i]);
    ptrs.push_back(&frames[i]);
  }
  CarveResult built;
  EXPECT_TRUE(builder.process(ptrs, &robot, built).empty());
  const auto masks = c.masks(q, object);
  CarveResult by_hand;
  grid_with_cameras(c).carve(pointers(masks), &robot, by_hand);
  ASSERT_EQ(built.regions.size(), 1u);
  ASSERT_EQ(by_hand.regions.size(), 1u);
  EXPECT_EQ(built.occupied, by_hand.occupied);
  cv::Mat small(10, 10, CV_8UC1, cv::Scalar(0));
  ptrs[2] = &small;
  const auto skipped = builder.process(ptrs, &robot, built);
  ASSERT_EQ(skipped.size(), 1u);
  EXPECT_EQ(skipped[0], 2u);
}

// Against the truth at 2 cm: the object's region centroid within 10 mm of the true centre,
// the robot never detected, ghost voxels (occupied, empty in truth) counted and reported; the
// same with two threads, voxel for voxel.
TEST(OccupancyBuilder, AccuracyAgainstTruthAtTwoCentimetres) {
  const auto& c = cell();
  OccupancyConfig oc = c.config.occupancy;
  oc.voxel_m = 0.02;
  OccupancyBuilder one(oc);
  oc.threads = 2;
  OccupancyBuilder two(oc);
  for (std::size_t i = 0; i < c.models.size(); ++i)
    for (auto* b : {&one, &two}) {
      b->set_camera(i, c.models[i]);
      b->set_background(i, c.renderers[i]->background().clone());
    }
  Rx130Kinematics kin(c.config.robot.geometry);
  long ghosts = 0, object_voxels = 0;
  double worst = 0;
  const std::vector<std::pair<Vec3, Vec3>> cases = {
      {Vec3(0.85, -0.30, 0.0), Vec3(0.85, -0.3, 0.36)},  // following 30 cm above
      {Vec3(0.85, 0.00, 0.0), Vec3(0.85, 0.0, 0.15)},    // the bowl coming down over it
      {Vec3(1.05, 0.25, 0.0), Vec3(0.70, -0.3, 0.45)},   // the arm elsewhere
      {Vec3(0.60, 0.40, 0.0), Vec3(0.95, 0.2, 0.30)}};
  std::uint64_t frame = 100;
  for (const auto& [object, tool] : cases) {
    const IkResult ik = kin.inverse({tool, tool_down_rotation()}, c.config.robot.home);
    ASSERT_EQ(ik.status, IkStatus::kOk);
    const auto robot = kin.links(ik.q);
    const Scene scene = workcell_scene(&robot, false, {{0, object, Vec3::Zero(), 0.035, 0.06, 30}});
    std::vector<cv::Mat> frames(c.models.size());
    std::vector<const cv::Mat*> ptrs;
    for (std::size_t i = 0; i < c.models.size(); ++i) {
      c.renderers[i]->render(scene, frame++, frames[i]);
      ptrs.push_back(&frames[i]);
    }
    CarveResult r1, r2;
    one.process(ptrs, &robot, r1);
    two.process(ptrs, &robot, r2);
    EXPECT_EQ(r1.occupied, r2.occupied);
    ASSERT_EQ(r1.regions.size(), 1u) << "object at " << object.transpose() << ": the robot must not be detected";
    const Vec3 centre = object + Vec3(0, 0, 0.03);
    const double e = (r1.regions[0].centroid - centre).norm();
    worst = std::max(worst, e);
    EXPECT_LT(e, 0.010) << "object at " << object.transpose();
    const double grow = 0.87 * oc.voxel_m;  // half a voxel diagonal
    for (const auto v : r1.occupied) {
      const Vec3 d = one.grid().centre_of(v) - object;
      const bool inside = std::hypot(d.x(), d.y()) < 0.035 + grow && d.z() > -grow && d.z() < 0.06 + grow;
      ghosts += !inside;
      object_voxels += inside;
    }
  }
  RecordProperty("worst_centroid_error_mm", std::to_string(worst * 1e3));
  RecordProperty("ghost_voxels", std::to_string(ghosts));
  std::cerr << "2 cm: worst centroid error " << worst * 1e3 << " mm, " << ghosts << " ghost voxels beside "
            << object_voxels << " object voxels over " << cases.size() << " frame sets\n";
  // a six-camera hull of a 70 mm cylinder overestimates it a little; never by a second object
  EXPECT_LT(ghosts, object_voxels);
}

// Unseen is occupied in the protective field: with the frames of four of the six cameras
// absent, fewer than min_cameras cameras are left to agree on the part, so a carve in which
// the absent cameras abstain loses it and the robot would take its space for free. The field
// counts each absent camera's whole view as foreground: every voxel of the full field stays
// occupied, and the absent cameras are named.
TEST(OccupancyBuilder, TheFieldCountsWhatOnlyAnAbsentCameraSeesAsOccupied) {
  const auto& c = cell();
  Rx130Kinematics kin(c.config.robot.geometry);
  const Joints q = lunging(c);
  const auto robot = kin.links(q);
  const Scene scene = workcell_scene(&robot, false, {{0, Vec3(0.85, -0.2, 0.0), Vec3::Zero(), 0.035, 0.06, 30}});
  OccupancyBuilder builder(c.config.occupancy, c.config.field_grid());
  std::vector<cv::Mat> frames(c.models.size());
  std::vector<const cv::Mat*> ptrs;
  for (std::size_t i = 0; i < c.models.size(); ++i) {
    builder.set_camera(i, c.models[i]);
    builder.set_background(i, c.renderers[i]->background().clone());
    c.renderers[i]->render(scene, 7, frames[i]);
    ptrs.push_back(&frames[i]);
  }
  CarveResult result, all, partial;
  builder.process(ptrs, &robot, result);
  EXPECT_TRUE(builder.carve_field(&robot, all).empty()) << "every camera carved";
  ASSERT_FALSE(all.occupied.empty()) << "the part is not in the full field";
  ASSERT_GT(c.config.field.min_cameras, 2);
  for (std::size_t i = 2; i < ptrs.size(); ++i) ptrs[i] = nullptr;  // only cameras 0 and 1 carve
  builder.process(ptrs, &robot, result);
  const std::vector<std::size_t> unseen = builder.carve_field(&robot, partial);
  EXPECT_EQ(unseen, (std::vector<std::size_t>{2, 3, 4, 5}));
  EXPECT_TRUE(std::includes(partial.occupied.begin(), partial.occupied.end(), all.occupied.begin(), all.occupied.end()))
      << all.occupied.size() << " voxels in the full field, " << partial.occupied.size()
      << " with four cameras absent: some of the full field's are free";
  EXPECT_FALSE(partial.regions.empty());
}
