#pragma once
// `manyeyes calibrate` and `manyeyes collage`: one start command each, over DDS.
#include <iosfwd>
#include <string>

#include <nlohmann/json.hpp>

#include "manyeyes/cell_config.hpp"
#include "manyeyes/dds/contracts.hpp"

namespace manyeyes {

struct SetupOptions {
  CellConfig cell;
  const dds::ContractSet* contracts = nullptr;
  int domain = 0;
  std::string calibration_dir = "var/calibration";
  std::string collage_dir = "var/collage";
  // true: run the simulated cell (an empty world, the robot, the cameras) in this process;
  // false: drive a cell already running on the domain (real hardware or `manyeyes run`).
  bool simulate = true;
};

// Drives the lamp through the calibration positions, solves every camera, writes
// camera_<id>.yaml and calibration_report.json into the calibration directory. The report
// (docs/calibration.md) has one entry per camera; in simulation also the errors against the
// simulator's truth (for the report only: the files hold only what was measured).
nlohmann::json run_calibrate(const SetupOptions& options, std::ostream& progress);

// Drives the robot through the collage positions and writes background_<id>.png and
// revealed_<id>.png into the collage directory, from the calibration files only.
nlohmann::json run_collage(const SetupOptions& options, std::ostream& progress);

// The calibration directory holds a finished calibration (calibration_report.json).
bool calibration_exists(const std::string& calibration_dir);
bool collage_exists(const std::string& collage_dir);

}  // namespace manyeyes
