#include "catch_experiment.hpp"

#include "capability_experiment.hpp"

#include "manyeyes/dds/robot_limits.hpp"

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <exception>
#include <filesystem>
#include <iomanip>
#include <mutex>
#include <random>
#include <sstream>
#include <thread>

#include "controller_system.hpp"
#include "evaluator.hpp"
#include "manyeyes/errors.hpp"
#include "manyeyes/statistics.hpp"
#include "plot.hpp"

namespace manyeyes {

namespace {

// Table 3.2 of the seed: Δq, nominal speed, mean speed range, speed stdev range (mm/s).
struct SeedRow {
  double dq_ms, speed_mm_s, mean_lo, mean_hi, stdev_lo, stdev_hi;
};
constexpr SeedRow kSeedTable[] = {
    {40, 90, 84.4, 97.4, 1.3, 3.8}, {40, 135, 129.8, 146.7, 1.7, 3.2}, {40, 185, 177.6, 195.1, 0.5, 2.6},
    {80, 90, 85.9, 95.1, 2.5, 3.7}, {80, 135, 126.1, 137.7, 1.7, 3.3}, {80, 185, 175.8, 192.8, 1.1, 2.7},
};

// One point of the experiment: a Table 3.2 cell or a sweep point, and its runs.
struct Point {
  std::string sweep;   // "table" or the swept term
  std::string series;  // the line it belongs to: the lags, and the lunge's N when not (3.5)
  double x = 0;        // the swept value
  CatchTrialSpec spec;
  int runs = 0;
  std::vector<CatchTrialResult> results;
};

double mean_of(const std::vector<double>& v) { return mean_stdev(v).mean; }

nlohmann::json summarise(const Point& p) {
  nlohmann::json j;
  int caught = 0;
  std::vector<double> speed, stdev, error, estimate, velocity, belt, dl, dk, wall, det_away, det_over;
  long without_object = 0;
  std::map<std::string, int> outcomes;
  nlohmann::json runs = nlohmann::json::array();
  for (std::size_t k = 0; k < p.results.size(); ++k) {
    const auto& r = p.results[k];
    caught += r.caught;
    ++outcomes[r.outcome];
    speed.push_back(r.speed_mean_mm_s);
    stdev.push_back(r.speed_stdev_mm_s);
    if (r.error_mm >= 0) error.push_back(r.error_mm);
    if (r.error_parts) {
      estimate.push_back(r.estimate_error_mm);
      velocity.push_back(r.velocity_error_mm);
      belt.push_back(r.belt_variation_mm);
    }
    dl.insert(dl.end(), r.processing_lag_ms.begin(), r.processing_lag_ms.end());
    dk.insert(dk.end(), r.pickup_wait_ms.begin(), r.pickup_wait_ms.end());
    wall.push_back(r.wall_s);
    det_away.insert(det_away.end(), r.detection_error_away_mm.begin(), r.detection_error_away_mm.end());
    det_over.insert(det_over.end(), r.detection_error_overhead_mm.begin(), r.detection_error_overhead_mm.end());
    without_object += r.sets_without_object;
    nlohmann::json run = r.to_json();
    run["seed"] = p.spec.seed + k;
    runs.push_back(run);
    if (!r.report_file.empty()) runs.back()["report_file"] = r.report_file;
  }
  const auto [smin, smax] = std::minmax_element(speed.begin(), speed.end());
  const auto [dmin, dmax] = std::minmax_element(stdev.begin(), stdev.end());
  j["lags"] = to_string(p.spec.timing.lags);
  j["series"] = p.series;
  j["lunge_steps"] = p.spec.lunge_steps;
  j["tracker_model"] = p.spec.tracker_model;
  j["dq_ms"] = ns_to_ms(p.spec.timing.tracking_period);
  j["df_ms"] = ns_to_ms(p.spec.timing.motion_lag);
  j["cameras"] = p.spec.cameras;
  j["nominal_speed_mm_s"] = 1e3 * p.spec.speed_m_s;
  j["speed_mm_s"] = mean_of(speed);
  j["speed_mm_s_range"] = {*smin, *smax};
  j["speed_stdev_mm_s"] = mean_of(stdev);
  j["speed_stdev_mm_s_range"] = {*dmin, *dmax};
  j["runs"] = p.results.size();
  j["caught"] = caught;
  j["catch_rate_pct"] = 100.0 * caught / static_cast<double>(p.results.size());
  j["outcomes"] = outcomes;
  j["error_mm"] = distribution_summary(error);
  j["tolerance_mm"] = p.results.front().tolerance_mm;
  // the parts of the lunge error, mean over the runs: which term dominates
  j["error_parts_mm"] = {{"estimate", mean_of(estimate)}, {"velocity", mean_of(velocity)}, {"belt", mean_of(belt)}};
  const double parts[] = {mean_of(estimate), mean_of(velocity), mean_of(belt)};
  static const char* names[] = {"estimate", "velocity", "belt"};
  // what limits the point: a failure other than a plain miss (the constraint, a lunge so
  // long the object leaves the cell) when most runs end that way, else the largest error part
  std::string limit = estimate.empty() ? "none measured" : names[std::max_element(parts, parts + 3) - parts];
  for (const auto& [outcome, count] : outcomes)
    if (outcome != "caught" && outcome != "missed" && 2 * count >= static_cast<int>(p.results.size())) limit = outcome;
  j["dominant_term"] = limit;
  j["lags_ms"] = {{"processing", distribution_summary(dl)}, {"pickup", distribution_summary(dk)}};
  j["detection_error_mm"] = {{"arm_away", distribution_summary(det_away)},
                             {"arm_overhead", distribution_summary(det_over)},
                             {"frame_sets_without_object", without_object}};
  j["wall_s_mean"] = mean_of(wall);
  j["runs_detail"] = runs;
  return j;
}

// The experiment's points: Table 3.2's six cells, then (with sweeps) speed, Δq, Δf and
// camera count for the seed's lags and ours.
std::vector<Point> experiment_points(const CellConfig& cell, int all_cameras, const dds::ContractSet& contracts,
                                     const CatchExperimentOptions& o) {
  std::vector<Point> points;
  auto point = [&](const std::string& sweep, double x, LagModel lags, double speed_mm_s, int runs) {
    Point p;
    p.sweep = sweep;
    p.x = x;
    p.runs = runs;
    p.spec.timing = nominal_timing(contracts, cell, lags);
    p.spec.speed_m_s = speed_mm_s / 1e3;
    p.spec.cameras = all_cameras;
    p.spec.strategy = o.strategy;
    p.spec.tracker_model = o.tracker_model.empty() ? cell.tracker.model : o.tracker_model;
    p.spec.lunge_steps = cell.commander.lunge_steps;
    p.spec.seed = o.seed;
    p.series = std::string(to_string(lags)) + " lags";
    return p;
  };
  for (const auto& row : kSeedTable) {
    Point p = point("table", row.speed_mm_s, o.table_lags, row.speed_mm_s, o.runs);
    p.spec.timing.tracking_period = ms_to_ns(row.dq_ms);
    points.push_back(p);
  }
  if (o.sweeps) {
    const double limit_mm_s = 1e3 * cell.robot.alter_max_step_m / ns_to_s(points[0].spec.timing.control_period);
    for (LagModel lags : {LagModel::kSeed, LagModel::kOurs}) {
      for (double f : {0.18, 0.4, 0.5, 0.6, 0.8, 0.9, 0.96, 1.02}) {
        points.push_back(point("speed", f * limit_mm_s, lags, f * limit_mm_s, o.sweep_runs));
        if (lags == LagModel::kOurs && cell.commander.lunge_steps != "smallest") {
          Point p = point("speed", f * limit_mm_s, lags, f * limit_mm_s, o.sweep_runs);
          p.spec.lunge_steps = "smallest";
          p.series = "ours lags, smallest N";
          points.push_back(p);
        }
      }
      for (double dq : {20.0, 40.0, 80.0, 160.0, 320.0}) {
        Point p = point("dq", dq, lags, 185, o.sweep_runs);
        p.spec.timing.tracking_period = ms_to_ns(dq);
        points.push_back(p);
      }
      for (double df : {130.0, 260.0, 520.0, 1040.0}) {
        Point p = point("df", df, lags, 185, o.sweep_runs);
        p.spec.timing.motion_lag = ms_to_ns(df);
        points.push_back(p);
      }
      for (int cams = std::min(3, all_cameras); cams <= all_cameras; ++cams) {
        Point p = point("cameras", cams, lags, 185, o.sweep_runs);
        p.spec.cameras = cams;
        points.push_back(p);
      }
    }
  }
  return points;
}

struct Job {
  std::size_t point;
  int run;
  CatchTrialSpec spec;
};

std::vector<Job> experiment_jobs(std::vector<Point>& points, const CatchExperimentOptions& o) {
  // the runs: each its own seed (noise and speed variation), computed `jobs` at a time
  std::vector<Job> jobs;
  for (std::size_t i = 0; i < points.size(); ++i) {
    points[i].results.resize(points[i].runs);
    for (int k = 0; k < points[i].runs; ++k) {
      CatchTrialSpec s = points[i].spec;
      s.seed = o.seed + static_cast<unsigned>(k);
      // the belt of run k of point i: the same with any --runs, so a shorter experiment repeats
      // the first runs of a longer one exactly
      std::mt19937 belt(s.seed * 7919u + static_cast<unsigned>(i) * 104729u);
      s.speed_stdev_m_s = std::uniform_real_distribution<double>(0.0005, 0.0038)(belt);  // the seed's 0.5-3.8 mm/s
      if (points[i].sweep == "table")  // "about 90 mm/s": its runs' means spread ±5 %
        s.speed_m_s *= 1.0 + std::uniform_real_distribution<double>(-0.05, 0.05)(belt);
      jobs.push_back({i, k, s});
    }
  }
  return jobs;
}

// Runs the jobs `o.jobs` at a time (one at a time live) into their points; the simulated
// seconds they covered.
double run_jobs(std::vector<Point>& points, const std::vector<Job>& jobs, const CatchExperimentOptions& o,
                const CatchTrialRunner& trial, std::ostream& progress) {
  std::vector<CatchTrialSpec> specs;
  std::vector<std::string> names;
  for (const Job& job : jobs) {
    std::ostringstream name;
    name << (points[job.point].sweep == "table" ? "table" : points[job.point].sweep) << "_" << job.point << "_dq"
         << ns_to_ms(job.spec.timing.tracking_period) << "_v" << std::lround(1e3 * points[job.point].spec.speed_m_s)
         << "_run" << job.run + 1;
    specs.push_back(job.spec);
    names.push_back(name.str());
  }
  double simulated_s = 0;
  auto results = run_trials(specs, names, o.realtime ? 1 : o.jobs, trial,
                            [&](std::size_t j, const CatchTrialResult& r, std::size_t finished) {
                              const Job& job = jobs[j];
                              const Point& p = points[job.point];
                              simulated_s += r.touchdown_s >= 0 ? r.touchdown_s : job.spec.max_s;
                              std::ostringstream line;
                              line << "[" << finished << "/" << jobs.size() << "] "
                                   << (p.sweep == "table" ? "Table 3.2" : p.sweep) << ", "
                                   << to_string(job.spec.timing.lags) << " lags, Δq "
                                   << ns_to_ms(job.spec.timing.tracking_period) << " ms, Δf "
                                   << ns_to_ms(job.spec.timing.motion_lag) << " ms, " << job.spec.cameras
                                   << " cameras, " << std::fixed << std::setprecision(0) << r.speed_mean_mm_s
                                   << " mm/s, run " << job.run + 1 << ": " << r.outcome << std::setprecision(1);
                              if (r.error_mm >= 0) line << ", error " << r.error_mm << " mm";
                              line << " (" << std::setprecision(2) << r.wall_s << " s)\n";
                              progress << line.str() << std::flush;
                            });
  for (std::size_t j = 0; j < jobs.size(); ++j) points[jobs[j].point].results[jobs[j].run] = std::move(results[j]);
  return simulated_s;
}

}  // namespace

std::vector<CatchTrialResult> run_trials(const std::vector<CatchTrialSpec>& specs,
                                         const std::vector<std::string>& names, int jobs, const CatchTrialRunner& trial,
                                         const TrialDone& done) {
  std::vector<CatchTrialResult> results(specs.size());
  std::atomic<std::size_t> next{0};
  std::mutex out_mutex;
  std::size_t finished = 0;
  std::exception_ptr failure;  // the first run's error: the others stop, and it is rethrown here
  auto worker = [&] {
    for (std::size_t j = next++; j < specs.size(); j = next++) {
      {
        std::lock_guard<std::mutex> lock(out_mutex);
        if (failure) return;
      }
      CatchTrialResult r;
      try {
        r = trial(specs[j], names[j]);
      } catch (...) {
        std::lock_guard<std::mutex> lock(out_mutex);
        if (!failure) failure = std::current_exception();
        return;
      }
      std::lock_guard<std::mutex> lock(out_mutex);
      ++finished;
      if (done) done(j, r, finished);
      results[j] = std::move(r);
    }
  };
  std::vector<std::thread> threads;
  for (int t = 0; t < std::max(1, jobs); ++t) threads.emplace_back(worker);
  for (auto& t : threads) t.join();
  if (failure) std::rethrow_exception(failure);
  return results;
}

namespace {

void write_plots(nlohmann::json& result, const nlohmann::json& sweeps, const CatchExperimentOptions& o) {
  if (o.plot_dir.empty()) return;
  {
    std::filesystem::create_directories(o.plot_dir);
    BarPlot bars;
    bars.title = "Table 3.2: catch rate per cell (" + std::string(to_string(o.table_lags)) + " lags)";
    bars.y_label = "catch rate (%)";
    PlotSeries ours{"manyeyes", {}}, seed{"seed", {}};
    for (const auto& c : result["cells"]) {
      std::ostringstream g;
      g << "Δq " << c["dq_ms"].get<double>() << ", " << std::lround(c["nominal_speed_mm_s"].get<double>());
      bars.groups.push_back(g.str());
      ours.points.emplace_back(0, c["catch_rate_pct"].get<double>());
      seed.points.emplace_back(0, 100.0);
    }
    bars.series = {ours, seed};
    const std::string table_svg = o.plot_dir + "/catch_table.svg";
    write_bar_plot(table_svg, bars);
    result["plots"]["table"] = table_svg;
    static const std::map<std::string, std::string> x_labels = {{"speed", "object speed (mm/s)"},
                                                                {"dq", "tracking period Δq (ms)"},
                                                                {"df", "motion lag Δf (ms)"},
                                                                {"cameras", "cameras"}};
    for (const auto& [name, pts] : sweeps.items()) {
      LinePlot plot;
      plot.title = "catch rate against " + x_labels.at(name);
      plot.x_label = x_labels.at(name);
      plot.y_label = "catch rate (%)";
      std::vector<std::string> names;
      for (const auto& p : pts)
        if (std::find(names.begin(), names.end(), p["series"]) == names.end()) names.push_back(p["series"]);
      for (const auto& n : names) {
        PlotSeries s{n, {}};
        for (const auto& p : pts)
          if (p["series"] == n) s.points.emplace_back(p["x"].get<double>(), p["catch_rate_pct"].get<double>());
        plot.series.push_back(s);
      }
      if (name == "speed")
        plot.markers.emplace_back(result["timing"]["intercept_limit_mm_s"].get<double>(), "d/Δc (3.6)");
      const std::string path = o.plot_dir + "/catch_vs_" + name + ".svg";
      write_line_plot(path, plot);
      result["plots"][name] = path;
    }
  }
}

}  // namespace

TrialTiming nominal_timing(const dds::ContractSet& contracts, const CellConfig& cell, LagModel lags) {
  const RobotConfig& robot = cell.robot;
  TrialTiming t;
  t.frame_period = contracts.role("camera_frame").period();       // Δs
  t.tracking_period = contracts.role("tracked_object").period();  // Δq
  t.control_period = contracts.role("alter_command").period();    // Δc
  t.controller_cycle = contracts.role("joint_state").period();    // the 16 ms trajectory cycle
  t.truth_period = contracts.role("sim_truth").period();
  t.motion_lag = dds::motion_lag(contracts, robot);  // Δf
  t.supervisor = dds::supervisor_timing(contracts, robot, cell.source_file, true);
  t.supervisor_tracking_period = t.tracking_period;
  t.supervisor_status_period = contracts.role("supervisor_status").period();
  t.supervisor_status_deadline = ms_to_ns(contracts.role("supervisor_status").reader.deadline_ms);
  t.joint_state_deadline = ms_to_ns(contracts.role("joint_state").writer.deadline_ms);
  t.lags = lags;
  // ours: capture to detections within the occupancy builder's budget (an upper bound: the
  // live runs measure 6-10 ms, see docs/timing.md)
  t.our_processing_lag = ms_to_ns(contracts.role("object_detections").reader.latency_budget_ms);
  return t;
}

nlohmann::json run_catch_experiment(const CellConfig& cell, int all_cameras, const dds::ContractSet& contracts,
                                    const CatchExperimentOptions& o, const CatchTrialRunner& trial,
                                    std::ostream& progress) {
  const auto wall0 = std::chrono::steady_clock::now();
  std::vector<Point> points = experiment_points(cell, all_cameras, contracts, o);
  const RobotConfig& robot = cell.robot;
  const TimeNs cycle = points[0].spec.timing.controller_cycle;
  if (robot.motion_lag_spread_ms >= 0 &&
      (ms_to_ns(robot.motion_lag_spread_ms) < cycle || ms_to_ns(robot.motion_lag_spread_ms) > 2 * cycle))
    throw InputError(cell.source_file, "robot.motion_lag_spread_ms", std::to_string(robot.motion_lag_spread_ms) + " ms",
                     "must be within one and two controller cycles (" + std::to_string(ns_to_ms(cycle)) + " to " +
                         std::to_string(ns_to_ms(2 * cycle)) + " ms)");
  const std::vector<Job> jobs = experiment_jobs(points, o);
  const double simulated_s = run_jobs(points, jobs, o, trial, progress);

  nlohmann::json result;
  const TrialTiming nominal = nominal_timing(contracts, cell, o.table_lags);
  result["timing"] = {{"frame_period_ms", ns_to_ms(nominal.frame_period)},
                      {"control_period_ms", ns_to_ms(nominal.control_period)},
                      {"controller_cycle_ms", ns_to_ms(nominal.controller_cycle)},
                      {"motion_lag_ms", ns_to_ms(nominal.motion_lag)},
                      {"our_processing_lag_ms", ns_to_ms(nominal.our_processing_lag)},
                      {"intercept_limit_mm_s", 1e3 * cell.robot.alter_max_step_m / ns_to_s(nominal.control_period)}};
  result["table_lags"] = to_string(o.table_lags);
  result["clock"] = o.realtime ? "real time over DDS" : "simulated";
  result["cells"] = nlohmann::json::array();
  nlohmann::json sweeps = nlohmann::json::object();
  for (std::size_t i = 0; i < points.size(); ++i) {
    nlohmann::json s = summarise(points[i]);
    if (points[i].sweep == "table") {
      const SeedRow& row = kSeedTable[i];
      s["seed"] = {{"speed_mm_s_range", {row.mean_lo, row.mean_hi}},
                   {"speed_stdev_mm_s_range", {row.stdev_lo, row.stdev_hi}},
                   {"catch_rate_pct", 100}};
      result["cells"].push_back(s);
    } else {
      s["x"] = points[i].x;
      sweeps[points[i].sweep].push_back(s);
    }
  }
  if (o.sweeps) result["sweeps"] = sweeps;
  const double wall = std::chrono::duration<double>(std::chrono::steady_clock::now() - wall0).count();
  result["runs"] = jobs.size();
  result["wall_s"] = wall;
  result["simulated_s"] = simulated_s;
  result["faster_than_real_time"] = simulated_s / wall;
  if (o.ablations)  // after the table's figures: its speed is the table's and the sweeps' alone
    result["ablations"] = run_catch_ablations(cell, contracts, o.ablation_runs, o.seed, o.jobs, trial, progress);

  write_plots(result, sweeps, o);
  return result;
}

void print_catch_experiment(const nlohmann::json& r, std::ostream& out) {
  out << "\nTable 3.2, the catch experiment (" << r["table_lags"].get<std::string>()
      << " sensing lags; seed's values in brackets)\n";
  out << "  Δq     mean speed (mm/s)                speed stdev (mm/s)           catch rate\n";
  out << std::fixed << std::setprecision(1);
  for (const auto& c : r["cells"]) {
    const auto& sr = c["seed"];
    out << "  " << std::setw(3) << std::lround(c["dq_ms"].get<double>()) << " ms  " << std::setw(5)
        << c["speed_mm_s_range"][0].get<double>() << "-" << std::setw(5) << c["speed_mm_s_range"][1].get<double>()
        << " [" << sr["speed_mm_s_range"][0].get<double>() << "-" << sr["speed_mm_s_range"][1].get<double>() << "]"
        << "     " << c["speed_stdev_mm_s_range"][0].get<double>() << "-"
        << c["speed_stdev_mm_s_range"][1].get<double>() << " [" << sr["speed_stdev_mm_s_range"][0].get<double>() << "-"
        << sr["speed_stdev_mm_s_range"][1].get<double>() << "]"
        << "        " << std::setw(5) << c["catch_rate_pct"].get<double>() << "% [100%]   (" << c["caught"].get<int>()
        << "/" << c["runs"].get<int>() << ", error max "
        << (c["error_mm"].contains("max") ? c["error_mm"]["max"].get<double>() : -1.0) << " mm of "
        << c["tolerance_mm"].get<double>() << ")\n";
  }
  if (r.contains("sweeps")) {
    out << "\nBeyond the seed (catch rate %, the term that dominates the lunge error)\n";
    for (const auto& [name, pts] : r["sweeps"].items()) {
      out << "  " << name << ":\n";
      std::vector<std::string> names;
      for (const auto& p : pts)
        if (std::find(names.begin(), names.end(), p["series"]) == names.end()) names.push_back(p["series"]);
      for (const auto& n : names) {
        out << "    " << n << ":";
        for (const auto& p : pts)
          if (p["series"] == n)
            out << "  " << std::setprecision(0) << p["x"].get<double>() << ": " << p["catch_rate_pct"].get<double>()
                << "% (" << p["dominant_term"].get<std::string>() << ")";
        out << "\n";
      }
    }
  }
  out << std::setprecision(1) << "\n"
      << r["runs"].get<int>() << " runs, " << r["simulated_s"].get<double>() << " s "
      << (r["clock"] == "simulated" ? "simulated" : "of live cell") << " in " << r["wall_s"].get<double>() << " s ("
      << std::setprecision(2) << r["faster_than_real_time"].get<double>() << "x real time)\n"
      << std::defaultfloat;
  if (r.contains("ablations")) print_catch_ablations(r["ablations"], out);
  if (r.contains("plots"))
    for (const auto& [k, v] : r["plots"].items()) out << "plot: " << v.get<std::string>() << "\n";
}

}  // namespace manyeyes
