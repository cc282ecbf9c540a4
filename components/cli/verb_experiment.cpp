// `manyeyes experiment catch`: Table 3.2 and the sweeps beyond it (docs/experiments.md).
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
#include "capability_experiment.hpp"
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
#include "report_page.hpp"
#include "timing_command.hpp"

namespace fs = std::filesystem;

namespace manyeyes::cli {

namespace {
// <out>/report.html: the experiment's figures, tables and plots (name -> SVG file)
void write_experiment_page(const std::string& out, const std::string& title, const nlohmann::json& j,
                           const std::vector<report::Table>& tables, const nlohmann::json& plots) {
  std::map<std::string, std::string> files;
  for (const auto& [name, path] : plots.items())
    if (path.is_string()) files[name] = path.get<std::string>();
  const std::string page = out + "/report.html";
  report::write_page(page, report::experiment_page(title, j, tables, files));
  std::cout << "report page: " << page << "\n";
}
}  // namespace

namespace {

int cmd_experiment_catch(const Common& c, CatchExperimentOptions o, const std::string& lags) {
  if (o.realtime) install_signals();
  const auto contracts = manyeyes::dds::ContractSet::load(c.qos);
  const CellConfig cell = load_cell_config(c.config);
  o.table_lags = o.realtime ? LagModel::kMeasured : (lags == "ours" ? LagModel::kOurs : LagModel::kSeed);
  const std::string out = c.out.empty() ? default_run_dir() : c.out;
  fs::create_directories(out);
  o.plot_dir = out;
  const nlohmann::json setup = ensure_cell_state(c, contracts);
  std::unique_ptr<CatchCell> catch_cell;
  CatchTrialRunner trial;
  int cameras = 0;
  for (const auto& p : cell.cameras) cameras += p.placed;
  if (o.realtime) {
    LiveCatchCell live;
    live.cell = cell;
    live.qos_path = c.qos;
    live.domain = c.domain;
    live.calibration_dir = c.calibration;
    live.collage_dir = c.collage;
    live.work_dir = out + "/runs";
    live.progress = &std::cerr;
    live.stop = &g_stop;
    std::cout << "catch experiment: in real time over DDS on domain " << c.domain << ", each run a live cell (" << out
              << "/runs/<run>/: its contracts and report), calibration " << c.calibration << ", collage " << c.collage
              << "\n";
    trial = [live](const CatchTrialSpec& spec, const std::string& name) {
      if (g_stop) throw Interrupted();
      return run_live_catch_trial(live, spec, name);
    };
  } else {
    std::cout << "catch experiment: the pipeline's classes on a simulated clock, calibration " << c.calibration
              << ", collage " << c.collage << ", " << o.jobs << " runs at a time\n";
    catch_cell = std::make_unique<CatchCell>(cell, c.calibration, c.collage);
    cameras = static_cast<int>(catch_cell->cameras().size());
    trial = [&catch_cell](const CatchTrialSpec& spec, const std::string&) {
      return run_catch_trial(*catch_cell, spec);
    };
  }
  nlohmann::json j = run_catch_experiment(cell, cameras, contracts, o, trial, std::cerr);
  if (!setup.empty()) j["setup"] = setup;
  j["calibration_dir"] = c.calibration;
  j["collage_dir"] = c.collage;
  print_catch_experiment(j, std::cout);
  write_json(c.json.empty() ? out + "/catch_experiment.json" : c.json, j);
  if (c.json.empty()) std::cout << "figures: " << out << "/catch_experiment.json\n";
  std::vector<report::Table> tables{{"Table 3.2",
                                     "/cells",
                                     {{"speed (mm/s)", "/nominal_speed_mm_s"},
                                      {"Δq (ms)", "/dq_ms"},
                                      {"lags", "/lags"},
                                      {"runs", "/runs"},
                                      {"caught", "/caught"},
                                      {"catch rate %", "/catch_rate_pct"},
                                      {"seed's rate %", "/seed/catch_rate_pct"},
                                      {"error median (mm)", "/error_mm/median"},
                                      {"error p95 (mm)", "/error_mm/p95"}}}};
  const nlohmann::json sweeps = j.value("sweeps", nlohmann::json::object());
  for (const auto& [sweep, points] : sweeps.items())
    tables.push_back({"Sweep: " + sweep,
                      "/sweeps/" + sweep,
                      {{"x", "/x"},
                       {"lags", "/lags"},
                       {"runs", "/runs"},
                       {"catch rate %", "/catch_rate_pct"},
                       {"error median (mm)", "/error_mm/median"}}});
  tables.push_back({"Ablations beside the capability model",
                    "/ablations/points",
                    {{"point", "/name"},
                     {"runs", "/runs"},
                     {"predicted %", "/predicted_pct"},
                     {"observed %", "/observed_pct"},
                     {"dominant term", "/dominant"}}});
  write_experiment_page(out, "manyeyes catch experiment", j, tables, j.value("plots", nlohmann::json::object()));
  return 0;
}

int cmd_experiment_capability(const Common& c, CapabilityExperimentOptions o) {
  const auto contracts = manyeyes::dds::ContractSet::load(c.qos);
  const CellConfig cell = load_cell_config(c.config);
  const std::string out = c.out.empty() ? default_run_dir() : c.out;
  fs::create_directories(out);
  o.plot_dir = out;
  const nlohmann::json setup = ensure_cell_state(c, contracts);
  std::cout << "capability experiment: the capability model (docs/capability.md) against the pipeline's classes on a "
               "simulated clock, calibration "
            << c.calibration << ", collage " << c.collage << ", " << o.jobs << " runs at a time\n";
  const CatchCell catch_cell(cell, c.calibration, c.collage);
  const CatchTrialRunner trial = [&catch_cell](const CatchTrialSpec& spec, const std::string&) {
    return run_catch_trial(catch_cell, spec);
  };
  nlohmann::json j = run_capability_experiment(cell, contracts, o, trial, std::cerr);
  if (!setup.empty()) j["setup"] = setup;
  print_capability_experiment(j, std::cout);
  write_json(c.json.empty() ? out + "/capability_experiment.json" : c.json, j);
  if (c.json.empty()) std::cout << "figures: " << out << "/capability_experiment.json\n";
  write_experiment_page(out, "manyeyes capability experiment", j,
                        {{"Validation sets",
                          "/sets",
                          {{"set", "/name"},
                           {"task", "/task"},
                           {"motion", "/motion"},
                           {"runs", "/runs"},
                           {"predicted %", "/predicted_pct"},
                           {"observed %", "/observed_pct"},
                           {"agrees", "/agrees"},
                           {"dominant term", "/dominant"}}}},
                        j.value("maps", nlohmann::json::object()));
  return 0;
}

}  // namespace

Verb add_experiment(CLI::App& app, Common& common) {
  struct Options {
    CatchExperimentOptions catch_opt;
    std::string lags = "seed";
    CLI::Option *jobs = nullptr, *lags_opt = nullptr, *sweep_runs = nullptr, *ablation_runs = nullptr;
  };
  auto o = std::make_shared<Options>();
  auto& catch_opt = o->catch_opt;
  auto* experiment =
      app.add_subcommand("experiment", "the seed's experiments on the simulated cell (docs/experiments.md)");
  experiment->require_subcommand(1);
  auto* catch_exp = experiment->add_subcommand(
      "catch", "Table 3.2: catch a 70 mm object at 90/135/185 mm/s with Δq 40/80 ms, then beyond the seed");
  add_common(catch_exp, common);
  add_cell_state(catch_exp, common);
  catch_exp->add_option("--runs", catch_opt.runs, "runs per Table 3.2 cell")
      ->check(CLI::Range(1, 1000))
      ->capture_default_str();
  catch_exp->add_option("--seed", catch_opt.seed, "the first run's seed (run k: seed + k)")->capture_default_str();
  o->jobs = catch_exp->add_option("--jobs", catch_opt.jobs, "runs computed at once (simulated clock)")
                ->check(CLI::Range(1, 64))
                ->capture_default_str();
  o->lags_opt =
      catch_exp
          ->add_option(
              "--lags", o->lags,
              "the table's sensing lags on the simulated clock: seed (the prototype's 23 Hz, Δl ~151 ms) or ours")
          ->check(CLI::IsMember({"seed", "ours"}))
          ->capture_default_str();
  catch_exp->add_flag("--realtime", catch_opt.realtime,
                      "run the table in real time over DDS: each run a live cell (every component on its own "
                      "participant, the run's Δq as a generated contract set) on --domain; the lags are measured");
  catch_exp
      ->add_option("--strategy", catch_opt.strategy, "lunge strategy: predicted or measured (default: the config's)")
      ->check(CLI::IsMember({"predicted", "measured"}));
  catch_exp
      ->add_option("--tracker-model", catch_opt.tracker_model,
                   "constant_velocity or constant_acceleration (default: the config's)")
      ->check(CLI::IsMember({"constant_velocity", "constant_acceleration"}));
  catch_exp->add_flag("--sweeps", catch_opt.sweeps,
                      "also sweep object speed (to the 3.6 limit), Δq, Δf and camera count, seed's lags and ours");
  catch_exp->add_flag("--ablations", catch_opt.ablations,
                      "also the ablations (plan with Δf = 0, Δl = 0, Δf 30 ms off; seed-like belts) beside the "
                      "capability model's predictions (docs/capability.md)");
  o->ablation_runs = catch_exp->add_option("--ablation-runs", catch_opt.ablation_runs, "runs per ablation point")
                         ->check(CLI::Range(5, 1000))
                         ->capture_default_str();
  o->sweep_runs = catch_exp->add_option("--sweep-runs", catch_opt.sweep_runs, "runs per sweep point (with --sweeps)")
                      ->check(CLI::Range(1, 1000))
                      ->capture_default_str();
  catch_exp->add_option("--out", common.out, "directory for the plots and the figures (default runs/<date-time>)");
  catch_exp->add_option("--json", common.json, "write the figures here (default <out>/catch_experiment.json)");

  auto capability_opt = std::make_shared<CapabilityExperimentOptions>();
  auto* cap = experiment->add_subcommand(
      "capability",
      "the capability model against the cell: catch, scoop and trap over belt, accelerating and fan-blown objects, "
      "rigid and flexible tools, Δq and Δf choices (docs/capability.md)");
  add_common(cap, common);
  add_cell_state(cap, common);
  cap->add_option("--runs", capability_opt->runs, "runs per validation set")
      ->check(CLI::Range(1, 10000))
      ->capture_default_str();
  cap->add_option("--calibration-runs", capability_opt->calibration_runs,
                  "runs per task and belt speed (135, 185 mm/s) in the calibration sets")
      ->check(CLI::Range(5, 10000))
      ->capture_default_str();
  cap->add_option("--seed", capability_opt->seed, "the first run's seed")->capture_default_str();
  cap->add_option("--jobs", capability_opt->jobs, "runs computed at once")
      ->check(CLI::Range(1, 64))
      ->capture_default_str();
  cap->add_option("--sets", capability_opt->only, "run only these validation sets (default: all)")
      ->delimiter(',')
      ->check(CLI::IsMember(capability_set_names()));
  cap->add_option("--out", common.out, "directory for the maps and the figures (default runs/<date-time>)");
  cap->add_option("--json", common.json, "write the figures here (default <out>/capability_experiment.json)");

  return {experiment, [o, cap, capability_opt](const Common& c) {
            if (cap->parsed()) return cmd_experiment_capability(c, *capability_opt);
            const auto& opt = o->catch_opt;
            if (!opt.sweeps && o->sweep_runs->count() > 0)
              throw InputError("--sweep-runs", "value", std::to_string(opt.sweep_runs),
                               "only with --sweeps: without them there is no sweep point to run");
            if (opt.realtime && o->lags_opt->count() > 0)
              throw InputError(
                  "--lags", "value", o->lags,
                  "not with --realtime: a live cell's lags are the pipeline's own, measured from the stamps");
            if (!opt.ablations && o->ablation_runs->count() > 0)
              throw InputError("--ablation-runs", "value", std::to_string(opt.ablation_runs),
                               "only with --ablations: without them there is no ablation to run");
            if (opt.realtime && opt.ablations)
              throw InputError("--ablations", "flag", "set",
                               "not with --realtime: the ablations and their model run on the simulated clock");
            if (opt.realtime && opt.sweeps)
              throw InputError("--sweeps", "flag", "set",
                               "not with --realtime: the sweeps run on the simulated clock (260 live runs would take "
                               "about 40 minutes, and a Δq of 20 ms cannot hold the detection chain's budgets)");
            if (opt.realtime && o->jobs->count() > 0)
              throw InputError("--jobs", "value", std::to_string(opt.jobs),
                               "not with --realtime: live runs take the whole machine, one at a time");
            return cmd_experiment_catch(c, opt, o->lags);
          }};
}

}  // namespace manyeyes::cli
