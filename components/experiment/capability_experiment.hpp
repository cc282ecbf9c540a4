#pragma once
// `manyeyes experiment capability`: the capability model (capability.hpp, docs/capability.md)
// against the simulated cell. Per task (catch, scoop, trap) a calibration set on the nominal belt
// measures what the model does not derive (the detections' error with the arm away, the pickup
// wait, the stretch the tool hides the object, the residual error); then validation sets over
// the three motion kinds, both end effectors, Δq and Δf choices each compare the model's predicted
// success rate with the observed one and its 95 % interval. Fields: docs/capability.md.
#include <ostream>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "catch_experiment.hpp"

namespace manyeyes {

struct CapabilityExperimentOptions {
  int runs = 60;              // per validation set
  int calibration_runs = 30;  // per task and calibration speed
  unsigned seed = 1;
  int jobs = 2;
  std::string plot_dir;           // the capability maps (SVG); empty: none
  std::vector<std::string> only;  // run only these validation sets (empty: all)
};

// The validation sets' names, in order (the `--sets` choices).
std::vector<std::string> capability_set_names();

nlohmann::json run_capability_experiment(const CellConfig& cell, const dds::ContractSet& contracts,
                                         const CapabilityExperimentOptions& options, const CatchTrialRunner& trial,
                                         std::ostream& progress);

void print_capability_experiment(const nlohmann::json& result, std::ostream& out);

// The ablations of `experiment catch --ablations` (docs/experiments.md): the catch at 135 mm/s
// planned with Δf = 0, with Δl = 0 (no eq. 3.1), with a Δf 30 ms long and short of the
// controller's, and on belts drawn like the seed's; `runs` each, beside the model's predictions
// (its catch calibration runs with them).
nlohmann::json run_catch_ablations(const CellConfig& cell, const dds::ContractSet& contracts, int runs, unsigned seed,
                                   int jobs, const CatchTrialRunner& trial, std::ostream& progress);
void print_catch_ablations(const nlohmann::json& ablations, std::ostream& out);

// Wilson's 95 % interval of a success rate, in %.
std::pair<double, double> wilson_interval_pct(int successes, int runs);

}  // namespace manyeyes
