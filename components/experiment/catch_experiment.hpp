#pragma once
// `manyeyes experiment catch`: the seed's Table 3.2 (a 70 mm object at about 90, 135 and
// 185 mm/s, Δq of 40 and 80 ms, ten runs per cell) with the pipeline's own classes on a
// simulated clock (catch_trial.hpp), then beyond the seed: catch rate against object speed up
// to the intercept constraint (3.6), against Δq, Δf and the number of cameras, for the seed's
// sensing lags and for ours. Fields of the JSON are documented in docs/experiments.md.
#include <functional>
#include <ostream>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "manyeyes/assembly/catch_trial.hpp"
#include "manyeyes/dds/contracts.hpp"

namespace manyeyes {

struct CatchExperimentOptions {
  int runs = 10;      // per Table 3.2 cell
  unsigned seed = 1;  // the first run's; run k of a cell uses seed + k
  int jobs = 2;       // runs computed at once
  LagModel table_lags = LagModel::kSeed;
  bool sweeps = false;        // the beyond-the-seed sweeps
  int sweep_runs = 4;         // per sweep point
  std::string strategy;       // predicted or measured (empty: the config's)
  std::string tracker_model;  // constant_velocity or constant_acceleration (empty: the config's)
  std::string plot_dir;       // where the SVG plots go (empty: none)
  bool realtime = false;      // the runs are live cells over DDS (live_trial.hpp), one at a time
  bool ablations = false;     // also the ablations with the capability model's predictions
  int ablation_runs = 30;     // per ablation point
};

// Runs one trial: the simulated clock's run_catch_trial or a live cell's run_live_catch_trial.
// `name` is unique within the experiment (a live run's directory).
using CatchTrialRunner = std::function<CatchTrialResult(const CatchTrialSpec& spec, const std::string& name)>;

// Runs `specs` `jobs` at a time (names[i] is run i's name, a live run's directory); `done` is
// called under a lock as each run finishes: its index, its result and how many have finished.
// The first run's error stops the others and is rethrown.
using TrialDone = std::function<void(std::size_t index, const CatchTrialResult& result, std::size_t finished)>;
std::vector<CatchTrialResult> run_trials(const std::vector<CatchTrialSpec>& specs,
                                         const std::vector<std::string>& names, int jobs,
                                         const CatchTrialRunner& trial, const TrialDone& done);

// The nominal timing terms from the contracts (Δs, Δq, Δc, the 16 ms cycle, Δf, the
// joint-state deadline and, for our lags, the object_detections latency budget).
TrialTiming nominal_timing(const dds::ContractSet& contracts, const CellConfig& cell, LagModel lags);

// `cameras`: how many simulated cameras the cell has (the sweep's upper end).
nlohmann::json run_catch_experiment(const CellConfig& cell, int cameras, const dds::ContractSet& contracts,
                                    const CatchExperimentOptions& options, const CatchTrialRunner& trial,
                                    std::ostream& progress);

// The table in the seed's form beside the seed's values, and the sweeps' summary.
void print_catch_experiment(const nlohmann::json& result, std::ostream& out);

}  // namespace manyeyes
