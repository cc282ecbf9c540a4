// `manyeyes timing`: the seed's timing model, or a recorded run's timing (docs/timing.md).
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

Verb add_timing(CLI::App& app, Common& common) {
  struct Options {
    TimingOptions timing;
    std::string buffering = "consecutive-double";
  };
  auto o = std::make_shared<Options>();
  auto& timing_opt = o->timing;
  auto* timing = app.add_subcommand("timing", "the seed's timing model of the sensing pipeline (docs/timing.md)");
  timing->add_flag("--prototype", timing_opt.prototype,
                   "the seed prototype: 33 ms frames, 19 ms transfer, 30 ms processing, 14 ms display, consecutive "
                   "double buffering, beside its published figures");
  timing->add_option("--buffering", o->buffering, "single, double or consecutive-double")
      ->check(CLI::IsMember({"single", "double", "consecutive-double"}))
      ->capture_default_str();
  timing->add_option("--frame-ms", timing_opt.stages.frame_ms, "Δs")
      ->check(CLI::Range(1.0, 10000.0))
      ->capture_default_str();
  timing->add_option("--transfer-ms", timing_opt.stages.transfer_ms, "grabber to host")
      ->check(CLI::Range(0.0, 10000.0))
      ->capture_default_str();
  timing->add_option("--processing-ms", timing_opt.stages.processing_ms, "occupancy and tracking")
      ->check(CLI::Range(0.0, 10000.0))
      ->capture_default_str();
  timing->add_option("--display-ms", timing_opt.stages.display_ms, "display")
      ->check(CLI::Range(0.0, 10000.0))
      ->capture_default_str();
  timing->add_option("--images", timing_opt.images, "images to simulate")
      ->check(CLI::Range(2, 10000))
      ->capture_default_str();
  timing->add_option("--svg", timing_opt.svg, "write the timing diagram (SVG) here");
  timing
      ->add_option("--recording", timing_opt.recording,
                   "measure and draw a recorded run (MCAP with object_detections and tracked_object) "
                   "instead of the model")
      ->check(CLI::ExistingFile);
  timing->add_option("--qos", common.qos, "timing contracts (the other terms)")->capture_default_str();
  timing->add_option("--json", common.json, "write the figures here");
  return {timing, [o](const Common& c) {
            auto opt = o->timing;
            opt.buffering = o->buffering == "single"   ? Buffering::kSingle
                            : o->buffering == "double" ? Buffering::kDouble
                                                       : Buffering::kConsecutiveDouble;
            const auto contract_set = dds::ContractSet::load(c.qos);
            const auto j = opt.recording.empty() ? run_timing(opt, contract_set, std::cout)
                                                 : run_timing_recording(opt, contract_set, std::cout);
            write_json(c.json, j);
            return 0;
          }};
}

}  // namespace manyeyes::cli
