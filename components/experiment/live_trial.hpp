#pragma once
// One run of the catch experiment in real time over Fast DDS: the workcell's components as
// `manyeyes demo` runs them (world, rendered cameras, occupancy builder, tracker, commander,
// simulated controller), each on its own participant, watched by the evaluator, on a cell and
// a contract set made for the run:
//
//   - the contracts are the experiment's file with the run's Δq (the tracked_object period,
//     its deadlines and leases in the same ratio) and Δf (alter_command manyeyes.motion_lag_ms)
//     written in, checked like any contract file, and kept with the run (contracts.xml);
//   - the cell is the experiment's with the run's object, belt speed and variation, sensor
//     noise seed, tracker model, commander strategy and the first N cameras.
//
// The sensing lags are the live pipeline's, measured from the samples' stamps. A run is seeded
// (belt, noise) but not repeatable to the sample: thread and network timing vary.
#include <atomic>
#include <ostream>
#include <stdexcept>
#include <string>

#include "manyeyes/assembly/catch_trial.hpp"
#include "manyeyes/cell_config.hpp"

namespace manyeyes {

struct LiveCatchCell {
  CellConfig cell;
  std::string qos_path;  // the contracts each run's are derived from
  int domain = 0;
  std::string calibration_dir, collage_dir;
  std::string work_dir;              // each run's contracts.xml and report.json go to <work_dir>/<run name>/
  double startup_s = 1.0;            // the cell's start-up (discovery, first track) the object's approach allows for
  std::ostream* progress = nullptr;  // a line a second while a run goes (none when null)
  const std::atomic<bool>* stop = nullptr;  // set (Ctrl-C): the run ends now and throws Interrupted
};

struct Interrupted : std::runtime_error {
  Interrupted() : std::runtime_error("interrupted: the experiment stopped before its last run") {}
};

// Runs until the bowl touches down, the object leaves the cell or spec.max_s of real time
// (Interrupted when live.stop is set first: the cell is shut down cleanly).
// Throws InputError when the run's contracts cannot hold (e.g. a Δq shorter than the
// detection chain's budgets) or the cell state is missing.
CatchTrialResult run_live_catch_trial(const LiveCatchCell& live, const CatchTrialSpec& spec,
                                      const std::string& run_name);

}  // namespace manyeyes
