// `manyeyes run`: components of the cell in this process, until Ctrl-C or --duration.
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

int cmd_run(const Common& c, const std::vector<std::string>& names, const std::string& cameras, double duration,
            long long run_start, const std::string& capture_source, bool until_ended, double clock_offset_ms,
            const std::string& clock_step) {
  double step_at_s = -1, step_ms = 0;  // none
  if (!clock_step.empty()) std::tie(step_at_s, step_ms) = parse_clock_step(clock_step, "--clock-step");
  install_signals();
  SteadyClock clock(ms_to_ns(clock_offset_ms));
  const auto contracts = manyeyes::dds::ContractSet::load(c.qos);
  manyeyes::dds::RunContext run{load_cell_config(c.config),
                                c.out.empty() ? default_run_dir() : c.out,
                                cameras.empty() ? std::vector<int>{} : parse_ids(cameras),
                                run_start > 0 ? static_cast<TimeNs>(run_start) : clock.now(),
                                capture_source,
                                c.calibration,
                                c.collage};
  ComponentGroup p;
  for (const auto& n : names) p.add(n, contracts, c.domain, clock, run);
  p.start();
  std::cerr << "manyeyes run: " << names.size() << " component(s) on domain " << c.domain << ", run directory "
            << run.run_dir << (duration > 0 ? "" : "; Ctrl-C to stop") << "\n";
  const auto t0 = std::chrono::steady_clock::now();
  bool stepped = false;
  while (!g_stop) {
    sleep_s(0.05);
    // the fault, once: every reading of the synchronised clock from now on is off by it
    if (step_at_s >= 0 && !stepped && clock.now() >= run.run_start + s_to_ns(step_at_s)) {
      clock.inject_step(ms_to_ns(step_ms));
      stepped = true;
      std::cerr << "manyeyes run: stepped the clock by " << step_ms << " ms\n";
    }
    if (duration > 0 && std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count() >= duration) break;
    if (until_ended && p.finished()) break;
  }
  const auto report = p.report();
  p.stop();
  print_components(report, std::cout);
  std::string json = c.json;
  if (json.empty()) {
    std::string joined;
    for (const auto& n : names) joined += (joined.empty() ? "" : "+") + n;
    json = run.run_dir + "/component_" + joined + (cameras.empty() ? "" : "_" + cameras) + ".json";
  }
  write_json(json, report);
  return 0;
}

}  // namespace

Verb add_run(CLI::App& app, Common& common) {
  struct Options {
    std::vector<std::string> names;
    std::string cameras, capture_source;
    double duration = 0;
    long long run_start = 0;
    bool until_ended = false;
    double clock_offset_ms = 0;
    std::string clock_step;
  };
  auto o = std::make_shared<Options>();
  auto* run = app.add_subcommand("run", "run components in this process until Ctrl-C (or --duration)");
  add_common(run, common);
  run->add_option("components", o->names, "world, robot, cameras, occupancy, tracker, commander")->required();
  run->add_option("--cameras", o->cameras,
                  "cameras: comma-separated camera ids to simulate (default all); capture: the one id to publish as");
  run->add_option("--source", o->capture_source,
                  "capture component: a device index (0), a device path or a video file");
  run->add_flag("--until-ended", o->until_ended, "stop once every component has finished (a video file has ended)");
  run->add_option("--duration", o->duration, "stop after this many seconds");
  run->add_option("--out", common.out, "run directory shared by the cell's components");
  run->add_option("--run-start", o->run_start, "the world's t = 0 (ns since epoch), to share it between processes");
  run->add_option("--json", common.json, "write the components' report here");
  run->add_option("--clock-offset-ms", o->clock_offset_ms,
                  "fault injection: stamp everything this far ahead (negative: behind) of the host's clock, as a host "
                  "whose clock is off would (the readers on other hosts raise clock_offset)")
      ->check(CLI::Range(-10000.0, 10000.0));
  run->add_option("--clock-step", o->clock_step,
                  "fault injection: SECONDS:MS, step this process's clock by MS (negative: back) at SECONDS after the "
                  "run's t = 0, as NTP or PTP would; its nodes alarm clock_step and every periodic task goes on");
  add_cell_state(run, common);
  add_secure(run, common.secure);
  return {run, [o](const Common& c) {
            apply_secure(c.secure);
            for (const auto& n : o->names)
              if (n != "capture" &&
                  std::find(component_names().begin(), component_names().end(), n) == component_names().end()) {
                std::cerr << "manyeyes run: unknown component '" << n
                          << "' (known: world, robot, cameras, occupancy, tracker, commander, capture)\n";
                return 2;
              }
            return cmd_run(c, o->names, o->cameras, o->duration, o->run_start, o->capture_source, o->until_ended,
                           o->clock_offset_ms, o->clock_step);
          }};
}

}  // namespace manyeyes::cli
