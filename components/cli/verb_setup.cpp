// `manyeyes calibrate` and `manyeyes collage`: the cell's measured state (docs/calibration.md).
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <CLI/CLI.hpp>
#include <atomic>
#include <chrono>
#include <cmath>
#include <condition_variable>
#include <csignal>
#include <ctime>
#include <filesystem>
#include <fstream>
#include <iomanip>
#include <iostream>
#include <optional>
#include <thread>

#include <fastdds/dds/log/Log.hpp>

#include "OccupancyMapPubSubTypes.h"
#include "bench.hpp"
#include "catch_experiment.hpp"
#include "common.hpp"
#include "evaluator.hpp"
#include "live_trial.hpp"
#include "manyeyes/assembly/cell.hpp"
#include "manyeyes/dds/contracts.hpp"
#include "manyeyes/dds/conversions.hpp"
#include "manyeyes/dds/topics.hpp"
#include "manyeyes/json_out.hpp"
#include "manyeyes/storage/mcap.hpp"
#include "procedures.hpp"
#include "recording_commands.hpp"
#include "timing_command.hpp"

namespace fs = std::filesystem;

namespace manyeyes::cli {

namespace {

int cmd_calibrate(const Common& c, bool external) {
  const auto contracts = manyeyes::dds::ContractSet::load(c.qos);
  const auto report = run_calibrate(setup_options(c, contracts, external), std::cout);
  print_calibration(report, std::cout);
  std::cout << "report: " << c.calibration << "/calibration_report.json\n";
  write_json(c.json, report);
  const int solved = report["cameras_calibrated"].get<int>();
  return solved == 0 ? 1 : (solved < static_cast<int>(report["cameras"].size()) ? 3 : 0);
}

int cmd_collage(const Common& c, bool external) {
  const auto contracts = manyeyes::dds::ContractSet::load(c.qos);
  const auto report = run_collage(setup_options(c, contracts, external), std::cout);
  print_collage(report, std::cout);
  std::cout << "report: " << c.collage << "/collage_report.json\n";
  write_json(c.json, report);
  for (const auto& cam : report["cameras"])
    if (!cam["ok"].get<bool>()) return 3;
  return 0;
}

}  // namespace

Verb add_calibrate(CLI::App& app, Common& common) {
  auto external = std::make_shared<bool>(false);
  auto* calibrate = app.add_subcommand(
      "calibrate",
      "calibrate every camera with the blinking lamp on the robot (Tsai + least squares; docs/calibration.md)");
  add_common(calibrate, common);
  add_cell_state(calibrate, common);
  calibrate->add_flag("--external", *external,
                      "drive a cell already running on the domain (default: run the simulated cell here)");
  calibrate->add_option("--json", common.json, "also write the calibration report here");
  return {calibrate, [external](const Common& c) { return cmd_calibrate(c, *external); }};
}

Verb add_collage(CLI::App& app, Common& common) {
  auto external = std::make_shared<bool>(false);
  auto* collage = app.add_subcommand(
      "collage", "assemble each camera's empty background with the robot in the cell (docs/calibration.md)");
  add_common(collage, common);
  add_cell_state(collage, common);
  collage->add_flag("--external", *external,
                    "drive a cell already running on the domain (default: run the simulated cell here)");
  collage->add_option("--json", common.json, "also write the collage report here");
  return {collage, [external](const Common& c) { return cmd_collage(c, *external); }};
}

}  // namespace manyeyes::cli
