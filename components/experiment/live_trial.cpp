#include "live_trial.hpp"

#include "report_page.hpp"

#include <algorithm>
#include <chrono>
#include <filesystem>
#include <iomanip>
#include <thread>

#include "evaluator.hpp"
#include "manyeyes/assembly/cell.hpp"
#include "manyeyes/dds/contracts.hpp"
#include "manyeyes/json_out.hpp"

namespace manyeyes {

namespace {

// The experiment's cell with the run's scene in it.
CellConfig run_cell(const LiveCatchCell& live, const CatchTrialSpec& spec) {
  CellConfig cell = live.cell;
  CatchTrialSpec s = spec;
  s.startup_s = live.startup_s;
  const CatchScenario scenario = catch_scenario(cell, s);
  cell.objects = {scenario.object};
  cell.commander = scenario.commander;
  cell.tracker = scenario.tracker;
  cell.render.seed = spec.seed;
  cell.robot.motion_lag_ms = -1;  // Δf is the run's contract
  if (spec.cameras > 0) {
    std::vector<CameraPlacement> kept;
    for (const auto& c : cell.cameras)
      if (c.placed && static_cast<int>(kept.size()) < spec.cameras) kept.push_back(c);
    cell.cameras = kept;
  }
  return cell;
}

long number_or(const nlohmann::json& j, const char* key, long fallback) {
  return j.contains(key) && j[key].is_number() ? j[key].get<long>() : fallback;
}

}  // namespace

CatchTrialResult run_live_catch_trial(const LiveCatchCell& live, const CatchTrialSpec& spec,
                                      const std::string& run_name) {
  const auto wall0 = std::chrono::steady_clock::now();
  const std::string dir = live.work_dir + "/" + run_name;
  std::filesystem::create_directories(dir);

  // the run's contracts: Δq and Δf written into a copy of the experiment's file
  dds::ContractEdit edit;
  edit.periods_ms["tracked_object"] = ns_to_ms(spec.timing.tracking_period);
  {
    std::ostringstream df;
    df << ns_to_ms(spec.timing.motion_lag);
    edit.properties[{"alter_command", "manyeyes.motion_lag_ms"}] = df.str();
  }
  const std::string contracts_path = dir + "/contracts.xml";
  dds::ContractSet::write_edited(live.qos_path, edit, contracts_path);
  const auto contracts = dds::ContractSet::load(contracts_path);

  SteadyClock clock;
  dds::RunContext run{run_cell(live, spec), dir, {}, 0, "", live.calibration_dir, live.collage_dir};
  CatchTrialResult out;
  out.tolerance_mm =
      1e3 * task_region(run.cell.task("catch"), run.cell.objects.front().radius_m, EffectorConfig{}).half_x_m;
  InProcessCell cell;
  cell.build(contracts, live.domain, clock, run);  // the belt starts once the components are built
  dds::Node eval_node("evaluator", contracts, live.domain, clock);
  Evaluator eval(eval_node, run);
  eval_node.start();
  cell.start();

  const double object_r = run.cell.objects.front().radius_m;
  std::string ended;
  double next_progress = 1.0;
  for (;;) {
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
    const double t = ns_to_s(clock.now() - run.run_start);
    if (live.progress && t >= next_progress) {
      *live.progress << "  " << run_name << " [" << std::fixed << std::setprecision(1) << t << " s] " << eval.progress()
                     << "\n"
                     << std::defaultfloat << std::flush;
      next_progress += 1.0;
    }
    if (eval.touched_down()) break;
    if (live.stop && live.stop->load()) break;
    if (const auto p = eval.object_position(); p && p->y() - object_r > run.cell.occupancy.bounds_max.y()) {
      ended = "object left the cell";
      break;
    }
    if (t >= spec.max_s) break;
  }
  const TimeNs until = clock.now();
  const bool interrupted = live.stop && live.stop->load() && !eval.touched_down();
  eval.close();
  nlohmann::json report = eval.report_at(until);
  const nlohmann::json components = cell.report();
  clock.stop();  // the run's own clock: wakes every task now rather than at its next tick
  cell.stop();
  const auto& commander = components["commander"]["component"];
  const auto& robot = components["robot"]["component"];
  // the plan that committed the lunge: the newest whose Alters could still move the arm before
  // touchdown (Δf before it), and not before the lunge began
  std::optional<Evaluator::LungeErrorParts> parts;
  if (const TimeNs lunge = number_or(commander, "lunge_start_ns", 0); lunge > 0 && !report["touchdown_s"].is_null()) {
    const TimeNs touchdown = run.run_start + s_to_ns(report["touchdown_s"].get<double>());
    parts = eval.lunge_error_parts(std::max(lunge, touchdown - spec.timing.motion_lag));
  }
  out.processing_lag_ms = eval.processing_lags_ms();
  out.pickup_wait_ms = eval.pickup_waits_ms();
  eval_node.stop();
  if (interrupted) throw Interrupted();

  out.caught = report["caught"].get<bool>();
  if (!report["lunge_error_mm"].is_null()) {
    out.error_mm = report["lunge_error_mm"].get<double>();
    out.touchdown_s = report["touchdown_s"].get<double>();
    out.outcome = out.caught ? "caught" : "missed";
  }
  const auto& speed = report["object_speed_mm_s"];
  if (speed.value("samples", 0) > 0) {
    out.speed_mean_mm_s = speed["mean"].get<double>();
    out.speed_stdev_mm_s = speed["stdev"].get<double>();
  }
  out.alters = number_or(commander, "alters_sent", 0);
  out.replans = number_or(commander, "replans", 0);
  out.constraint_violations = number_or(commander, "constraint_violations", 0);
  out.lunges_deferred = number_or(commander, "lunges_deferred", 0);
  out.impact_sigma_mm = commander.value("impact_sigma_mm", 0.0);
  out.phase_at_end = commander.value("phase", "");
  out.alters_rejected = number_or(robot, "alters_rejected", 0);
  for (const auto& a : report["alarm_log"])
    if (a.value("kind", "") == "alter_rejected") {
      out.first_rejection = a.value("detail", "");
      break;
    }
  if (const auto it = report["topics"].find("manyeyes/occupancy/detections"); it != report["topics"].end())
    out.frame_sets = (*it)["samples"].get<long>();
  out.error_parts = parts.has_value();
  if (parts) {
    out.estimate_error_mm = parts->estimate_mm;
    out.velocity_error_mm = parts->velocity_mm;
    out.belt_variation_mm = parts->belt_mm;
    out.impact_in_ms = parts->impact_in_ms;
  }
  if (out.outcome.empty())
    out.outcome = out.constraint_violations > 0 ? "constraint (3.6)" : (ended.empty() ? "no touchdown" : ended);

  report["components"] = components;
  report["contracts_file"] = contracts_path;
  report["calibration_dir"] = live.calibration_dir;
  report["collage_dir"] = live.collage_dir;
  out.report_file = dir + "/report.json";
  write_json(out.report_file, report);
  report::write_run_page(out.report_file, report);
  out.wall_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - wall0).count();
  return out;
}

}  // namespace manyeyes
