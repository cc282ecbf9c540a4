#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>

#include "manyeyes/cell_config.hpp"
#include "manyeyes/errors.hpp"

using namespace manyeyes;

namespace {

std::string write_config(const std::string& name, const std::string& text) {
  const auto path = std::filesystem::temp_directory_path() / ("manyeyes_test_" + name + ".yaml");
  std::ofstream(path) << text;
  return path.string();
}

const char* kCamera = "cameras:\n  - {id: 0, position_m: [2, 0, 2.5], look_at_m: [0.8, 0, 0.1]}\n";

// The message must name the file, the field and the allowed range.
void expect_error(const std::string& name, const std::string& text, const std::string& field,
                  const std::string& allowed) {
  const auto path = write_config(name, text);
  try {
    load_cell_config(path);
    FAIL() << "accepted a bad config: " << text;
  } catch (const InputError& e) {
    const std::string msg = e.what();
    EXPECT_NE(msg.find(path), std::string::npos) << msg;
    EXPECT_EQ(e.field(), field) << msg;
    EXPECT_NE(msg.find(allowed), std::string::npos) << msg;
  }
}

}  // namespace

TEST(CellConfig, TheShippedConfigLoads) {
  const auto c = load_cell_config(std::string(MANYEYES_SOURCE_DIR) + "/config/cell.yaml");
  EXPECT_EQ(c.cameras.size(), 6u);
  ASSERT_EQ(c.objects.size(), 1u);
  EXPECT_DOUBLE_EQ(c.objects[0].radius_m, 0.035);
}

TEST(CellConfig, UnknownKeysAreErrors) {
  expect_error("unknown", std::string(kCamera) + "occupancy: {voxel_size: 0.02}\n", "occupancy.voxel_size",
               "allowed keys");
}

TEST(CellConfig, OutOfRangeValuesNameTheRange) {
  expect_error("range", std::string(kCamera) + "occupancy: {voxel_m: 0.0001}\n", "occupancy.voxel_m",
               "must be in [0.002, 0.5]");
  expect_error("focal", "cameras:\n  - {id: 0, position_m: [2, 0, 2.5], look_at_m: [0.8, 0, 0.1], focal_px: -3}\n",
               "cameras[0].focal_px", "must be in [50, 5000]");
  expect_error("renderthreads", std::string(kCamera) + "render: {threads: 0}\n", "render.threads",
               "must be in [1, 64]");
  EXPECT_EQ(load_cell_config(write_config("renderthreads_ok", std::string(kCamera) + "render: {threads: 3}\n"))
                .render.threads,
            3);
}

// occupancy.max_cameras: the cameras fused at most, the config's and those that plug in.
TEST(CellConfig, TheMaximumOfCamerasHoldsTheConfigsAndAtMost32) {
  expect_error("maxcams", std::string(kCamera) + "occupancy: {max_cameras: 40, min_cameras: 1}\n",
               "occupancy.max_cameras", "must be in [1, 32]");
  EXPECT_EQ(load_cell_config(write_config("maxcams_default", std::string(kCamera) + "occupancy: {min_cameras: 1}\n"))
                .occupancy.max_cameras,
            12);
  EXPECT_EQ(load_cell_config(std::string(MANYEYES_SOURCE_DIR) + "/config/cell.yaml").occupancy.max_cameras, 12);
}

TEST(CellConfig, StructuralErrors) {
  expect_error("nocams", "objects: []\n", "cameras", "at least one camera");
  expect_error("dupids",
               "cameras:\n  - {id: 1, position_m: [2, 0, 2.5], look_at_m: [0, 0, 0]}\n"
               "  - {id: 1, position_m: [0, 2, 2.5], look_at_m: [0, 0, 0]}\n",
               "cameras[1].id", "unique");
  expect_error("notnum", std::string(kCamera) + "render: {noise_sigma: loud}\n", "render.noise_sigma", "a number");
  expect_error("mincams", std::string(kCamera) + "occupancy: {min_cameras: 3}\n", "occupancy.min_cameras",
               "at most the number of cameras");
  expect_error("syntax", "cameras: [\n", "(syntax)", "not valid YAML");
}

TEST(CellConfig, MissingFile) { EXPECT_THROW(load_cell_config("/nonexistent/cell.yaml"), InputError); }

TEST(CellConfig, CameraSectionsAndTheSetUpCommandsAreChecked) {
  // a key given twice is not silently resolved
  expect_error("twice", std::string(kCamera) + "render: {noise_sigma: 1}\nrender: {noise_sigma: 2}\n", "render",
               "each key may appear once");
  // a real camera is listed by id; a simulated one needs both placement fields
  const auto real = load_cell_config(write_config("real", "cameras:\n  - {id: 3}\n"));
  EXPECT_FALSE(real.cameras[0].placed);
  EXPECT_THROW(real.true_model(3), InputError);
  expect_error("half", "cameras:\n  - {id: 0, position_m: [2, 0, 2.5]}\n", "cameras[0].look_at_m",
               "position_m and look_at_m go together");
  expect_error(
      "pp", "cameras:\n  - {id: 0, position_m: [2, 0, 2.5], look_at_m: [0.8, 0, 0.1], principal_point_px: [700, 3]}\n",
      "cameras[0].principal_point_px[0]", "must be in [0, 639]");
  expect_error("grid", std::string(kCamera) + "calibration: {grid: [4, 0, 4]}\n", "calibration.grid[1]",
               "must be in [1, 20]");
  expect_error("box", std::string(kCamera) + "calibration: {box_min_m: [1, 0, 0], box_max_m: [0.5, 1, 1]}\n",
               "calibration.box_max_m[0]", "must exceed box_min_m[0]");
  expect_error("poses", std::string(kCamera) + "collage: {positions_m: [[1, 0, 0.5]]}\n", "collage.positions_m",
               "at least two");
  expect_error("flicker", std::string(kCamera) + "render: {gain_flicker: 0.5}\n", "render.gain_flicker",
               "must be in [0, 0.2]");
}

TEST(CellConfig, BeltVariationAndLungeStepsAreChecked) {
  const auto ok =
      write_config("belt", std::string(kCamera) +
                               "objects:\n  - {start_m: [0.85, -0.3, 0], velocity_m_s: [0, 0.09, 0], "
                               "speed_stdev_m_s: 0.003, speed_seed: 4}\ncommander: {lunge_steps: smallest}\n");
  const auto c = load_cell_config(ok);
  EXPECT_DOUBLE_EQ(c.objects[0].speed_stdev_m_s, 0.003);
  EXPECT_EQ(c.objects[0].speed_seed, 4u);
  EXPECT_EQ(c.commander.lunge_steps, "smallest");
  expect_error("beltstdev", std::string(kCamera) + "objects:\n  - {start_m: [0, 0, 0], speed_stdev_m_s: 0.5}\n",
               "objects[0].speed_stdev_m_s", "must be in [0, 0.1]");
  expect_error("beltseed", std::string(kCamera) + "objects:\n  - {start_m: [0, 0, 0], speed_seed: 1.5}\n",
               "objects[0].speed_seed", "integer");
  expect_error("lungesteps", std::string(kCamera) + "commander: {lunge_steps: fewest}\n", "commander.lunge_steps",
               "'eq_3_5' or 'smallest'");
}

TEST(CellConfig, TheProtectiveFieldAndTheIntruderAreChecked) {
  const std::string field = std::string(kCamera) + "protective_field: {min_cameras: 1, ";
  expect_error("field_voxel", field + "voxel_m: 0.001}\n", "protective_field.voxel_m", "must be in [0.01, 0.25]");
  expect_error("field_bounds", field + "bounds_min_m: [0, 0, 0], bounds_max_m: [1, 0.02, 1]}\n",
               "protective_field.bounds_max_m[1]", "at least one voxel");
  expect_error("field_margin", field + "robot_margin_m: 0.01}\n", "protective_field.robot_margin_m",
               "half a voxel's diagonal");
  expect_error("field_cameras", std::string(kCamera) + "protective_field: {min_cameras: 2}\n",
               "protective_field.min_cameras", "at most the number of cameras");
  expect_error("field_enabled", field + "enabled: maybe}\n", "protective_field.enabled", "true or false");
  expect_error("intruder_speed", std::string(kCamera) + "intruder: {speed_m_s: 0}\n", "intruder.speed_m_s",
               "must be in (0.01, 5]");
  expect_error("intruder_path", std::string(kCamera) + "intruder: {from_m: [1, 1, 0], to_m: [1, 1, 0.5]}\n",
               "intruder.to_m", "must differ from from_m in x or y");
  expect_error("intruder_key", std::string(kCamera) + "intruder: {entry_s: 2}\n", "intruder.entry_s", "allowed keys");
  const CellConfig ok = load_cell_config(
      write_config("field_ok", std::string(kCamera) + "protective_field: {min_cameras: 1, voxel_m: 0.1}\n"
                                                      "intruder: {enter_s: 1.5, speed_m_s: 1.0}\n"));
  EXPECT_DOUBLE_EQ(ok.field_grid().voxel_m, 0.1);
  EXPECT_EQ(ok.field_grid().min_cameras, 1);
  EXPECT_TRUE(ok.intruder.set);
  EXPECT_DOUBLE_EQ(ok.intruder.enter_s, 1.5);
}
