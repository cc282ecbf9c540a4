// manyeyes: the many-eyed workcell's command-line program.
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

#include "procedures.hpp"
#include "evaluator.hpp"
#include "catch_experiment.hpp"
#include "live_trial.hpp"
#include "OccupancyMapPubSubTypes.h"
#include "bench.hpp"
#include "manyeyes/json_out.hpp"
#include "manyeyes/dds/contracts.hpp"
#include "manyeyes/dds/conversions.hpp"
#include "manyeyes/dds/topics.hpp"
#include "manyeyes/storage/mcap.hpp"
#include "recording_commands.hpp"
#include "manyeyes/assembly/cell.hpp"
#include "timing_command.hpp"

namespace fs = std::filesystem;
using namespace manyeyes;

namespace {

std::atomic<bool> g_stop{false};
volatile bool g_stop_flag = false;
void on_signal(int) {
  g_stop = true;
  g_stop_flag = true;
}

struct Common {
  std::string config = "config/cell.yaml";
  std::string qos = "qos/manyeyes_profiles.xml";
  int domain = 0;
  std::string out;
  std::string json;
  std::string calibration = "var/calibration";
  std::string collage = "var/collage";
  std::string pipeline_config;  // demo: the config the pipeline components get ("" = --config)
};

// Where the measured cell state lives: calibration files and the background collage.
void add_cell_state(CLI::App* app, Common& c) {
  app->add_option("--calibration", c.calibration, "directory of the camera calibration files (manyeyes calibrate)")
      ->capture_default_str();
  app->add_option("--collage", c.collage, "directory of the background collage (manyeyes collage)")
      ->capture_default_str();
}

void add_common(CLI::App* app, Common& c, bool with_config = true) {
  if (with_config) app->add_option("--config", c.config, "cell configuration (YAML)")->capture_default_str();
  app->add_option("--qos", c.qos, "timing contracts (Fast DDS XML profiles)")->capture_default_str();
  app->add_option("--domain", c.domain, "DDS domain id")->check(CLI::Range(0, 232))->capture_default_str();
}

std::string default_run_dir() {
  const std::time_t t = std::time(nullptr);
  char buf[64];
  std::strftime(buf, sizeof buf, "runs/%Y%m%d-%H%M%S", std::localtime(&t));
  return buf;
}

std::vector<int> parse_ids(const std::string& s) {
  std::vector<int> ids;
  std::stringstream in(s);
  for (std::string tok; std::getline(in, tok, ',');) {
    try {
      std::size_t used = 0;
      const int id = std::stoi(tok, &used);
      if (used != tok.size() || id < 0) throw std::invalid_argument(tok);
      ids.push_back(id);
    } catch (const std::exception&) {
      throw InputError("--cameras", "camera id", tok, "a comma-separated list of non-negative integers");
    }
  }
  return ids;
}

void install_signals() {
  std::signal(SIGINT, on_signal);
  std::signal(SIGTERM, on_signal);
}

void sleep_s(double s) { std::this_thread::sleep_for(std::chrono::duration<double>(s)); }

// ---- run -------------------------------------------------------------------------------
std::string fixed1(double v) {
  std::ostringstream s;
  s << std::fixed << std::setprecision(1) << v;
  return s.str();
}

// The figures of `manyeyes run`: per component, its endpoints, tasks and alarms.
void print_components(const nlohmann::json& report, std::ostream& o) {
  for (const auto& [name, c] : report.items()) {
    o << name << ":\n";
    for (const auto& e : c.value("endpoints", nlohmann::json::array())) {
      o << "  " << (e["direction"] == "out" ? "out " : "in  ") << std::left << std::setw(34)
        << e["topic"].get<std::string>() << std::right << std::setw(8) << fixed1(e["rate_hz"].get<double>()) << " Hz "
        << std::setw(7) << e["samples"].get<long>() << " samples";
      if (e.contains("latency_ms"))
        o << "  latency median " << fixed1(e["latency_ms"]["median"].get<double>()) << " ms";
      o << "\n";
    }
    for (const auto& t : c.value("tasks", nlohmann::json::array()))
      o << "  task " << std::left << std::setw(12) << t["name"].get<std::string>() << std::right << " every "
        << fixed1(t["period_ms"].get<double>()) << " ms, " << t["ticks"].get<long>() << " ticks, "
        << t["overruns"].get<long>() << " overruns, max " << fixed1(t["max_exec_ms"].get<double>()) << " ms"
        << (t["realtime"].get<bool>() ? " (real-time)" : "") << "\n";
    if (c["alarms"].empty()) o << "  alarms: none\n";
    for (const auto& [kind, n] : c["alarms"].items()) o << "  alarm " << kind << ": " << n.get<long>() << "\n";
  }
}

int cmd_run(const Common& c, const std::vector<std::string>& names, const std::string& cameras, double duration,
            long long run_start, const std::string& capture_source, bool until_ended) {
  install_signals();
  SteadyClock clock;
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
  while (!g_stop) {
    sleep_s(0.05);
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

// ---- calibrate / collage -------------------------------------------------------------------
std::string num(const nlohmann::json& v, int digits) {
  if (v.is_null()) return "-";
  std::ostringstream s;
  s << std::fixed << std::setprecision(digits) << v.get<double>();
  return s.str();
}

void print_calibration(const nlohmann::json& r, std::ostream& o) {
  o << "\n== camera calibration (" << r["positions_reached"] << " of " << r["positions"] << " positions, "
    << num(r["duration_s"], 1) << " s; the seed's run took about 150 s) ==\n";
  const bool truth = r["truth"] == "simulation";
  o << std::left << std::setw(7) << "camera" << std::right << std::setw(8) << "points" << std::setw(8) << "hidden"
    << std::setw(6) << "outl" << std::setw(9) << "rms px" << std::setw(15) << "worst px (pos)";
  if (truth)
    o << std::setw(10) << "focal %" << std::setw(8) << "pp px" << std::setw(11) << "centre mm" << std::setw(9)
      << "ray mm";
  o << "  status\n";
  for (const auto& c : r["cameras"]) {
    o << std::left << std::setw(7) << c["camera"].get<int>() << std::right << std::setw(8)
      << (std::to_string(c.value("points_used", 0)) + "/" + std::to_string(c.value("points_offered", 0)))
      << std::setw(8) << c.value("points_hidden", 0) << std::setw(6) << c.value("outliers", 0);
    if (c["ok"].get<bool>()) {
      o << std::setw(9) << num(c["reprojection_rms_px"], 3) << std::setw(15)
        << (num(c["worst_residual_px"], 3) + " (" + std::to_string(c["worst_position"].get<int>()) + ")");
      if (truth)
        o << std::setw(10) << num(c.value("focal_error_pct", nlohmann::json()), 3) << std::setw(8)
          << num(c.value("principal_point_error_px", nlohmann::json()), 2) << std::setw(11)
          << num(c.value("centre_error_mm", nlohmann::json()), 2) << std::setw(9)
          << num(c.value("ray_error_mm", nlohmann::json()), 2);
      o << "  " << c["file"].get<std::string>() << "\n";
    } else {
      o << "  FAILED: " << c["reason"].get<std::string>() << "\n";
    }
  }
  if (truth)
    o << "(errors against the simulator's truth, computed for this report only; targets: focal < 0.5 %, pp < 2 px,\n"
         " centre < 5 mm, rms < 0.3 px, ray < 3 mm at 2 m)\n";
}

void print_collage(const nlohmann::json& r, std::ostream& o) {
  o << "\n== background collage (" << r["poses"] << " poses, " << num(r["duration_s"], 1) << " s) ==\n";
  const bool truth = r["truth"] == "simulation";
  o << std::left << std::setw(7) << "camera" << std::right << std::setw(10) << "revealed";
  if (truth) o << std::setw(12) << "correct" << std::setw(13) << "robot left";
  o << "  file\n";
  for (const auto& c : r["cameras"]) {
    o << std::left << std::setw(7) << c["camera"].get<int>() << std::right;
    if (!c["ok"].get<bool>()) {
      o << "  FAILED: " << c["reason"].get<std::string>() << "\n";
      continue;
    }
    o << std::setw(9) << num(c["revealed_pct"], 2) << "%";
    if (truth)
      o << std::setw(11) << num(c["revealed_correct_pct"], 2) << "%" << std::setw(13)
        << c["robot_pixels_left"].get<long>();
    o << "  " << c["background_file"].get<std::string>() << "\n";
  }
  for (const auto& c : r["skipped"]) o << "camera " << c["camera"] << ": " << c["reason"].get<std::string>() << "\n";
  if (truth)
    o << "(correct: revealed pixels within 3 noise sigma of the true empty cell, target >= 99.5 %; robot left: robot\n"
         " pixels the collage took as background, target 0; never-revealed pixels are marked in revealed_<id>.png)\n";
}

SetupOptions setup_options(const Common& c, const manyeyes::dds::ContractSet& contracts, bool external) {
  SetupOptions o;
  o.cell = load_cell_config(c.config);
  o.contracts = &contracts;
  o.domain = c.domain;
  o.calibration_dir = c.calibration;
  o.collage_dir = c.collage;
  o.simulate = !external;
  return o;
}

void print_bench_occupancy(const nlohmann::json& j, std::ostream& o) {
  o << "\n== occupancy builder, whole cell, 640x480 cameras (ms per frame set) ==\n";
  o << std::right << std::setw(8) << "cameras" << std::setw(8) << "voxel" << std::setw(10) << "voxels" << std::setw(8)
    << "threads" << std::setw(9) << "median" << std::setw(9) << "p99" << std::setw(7) << "cores" << std::setw(9)
    << "rss MB" << std::setw(11) << "tables ms" << std::setw(12) << "baseline" << std::setw(9) << "speedup"
    << std::setw(11) << "centroid" << std::setw(8) << "ghosts"
    << "\n";
  for (const auto& r : j["rows"])
    o << std::setw(8) << r["cameras"].get<int>() << std::setw(6) << num(r["voxel_cm"], 0) << "cm" << std::setw(10)
      << r["voxels"].get<long>() << std::setw(8) << r["threads"].get<int>() << std::setw(9) << num(r["median_ms"], 2)
      << std::setw(9) << num(r["p99_ms"], 2) << std::setw(7) << num(r["cpu_cores"], 2) << std::setw(9)
      << num(r["peak_rss_mb"], 0) << std::setw(11) << num(r["tables_build_ms"], 0) << std::setw(10)
      << num(r["baseline_median_ms"], 1) << "ms" << std::setw(8) << num(r["speedup_vs_baseline"], 1) << "x"
      << std::setw(9) << num(r["centroid_error_mm"], 1) << "mm" << std::setw(8) << num(r["ghost_voxels_per_set"], 1)
      << "\n";
  o << "(median, p99: OccupancyBuilder::process per frame set - differencing, robot mask, voxel sweep, regions;\n"
       " baseline: the same differencing and masks, then every voxel projected through every camera, one thread;\n"
       " centroid: worst distance of the object's region from the true centre; ghosts: occupied voxels outside\n"
       " the object per frame set)\n";
}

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

// ---- demo ------------------------------------------------------------------------------
struct Child {
  std::string label;
  pid_t pid;
};

pid_t spawn(const std::string& self, const std::vector<std::string>& args) {
  const pid_t pid = fork();
  if (pid < 0) throw std::runtime_error("fork failed");
  if (pid == 0) {
    std::vector<char*> argv;
    argv.push_back(const_cast<char*>(self.c_str()));
    for (const auto& a : args) argv.push_back(const_cast<char*>(a.c_str()));
    argv.push_back(nullptr);
    execv(self.c_str(), argv.data());
    std::perror("execv");
    _exit(127);
  }
  return pid;
}

std::string fmt1(const nlohmann::json& v, const char* unit) {
  return v.is_null() ? "n/a" : fixed1(v.get<double>()) + unit;
}

void print_summary(const nlohmann::json& r, std::ostream& o) {
  o << "\n== manyeyes catch demo ==\n";
  o << "caught:            " << (r["caught"].get<bool>() ? "YES" : "NO") << "  (lunge error "
    << fmt1(r["lunge_error_mm"], " mm") << ", tolerance " << fmt1(r["catch_tolerance_mm"], " mm") << ", touchdown at "
    << fmt1(r["touchdown_s"], " s") << ")\n";
  const auto& l = r["lags_ms"];
  o << "detection Δu:      measured " << fmt1(l["detection"]["measured"], " ms") << "  (capture to detections; budget "
    << fmt1(l["detection"]["model_max"], " ms") << ", p95 "
    << fmt1(l["detection"]["distribution"].value("p95", nlohmann::json()), " ms") << ")\n";
  o << "processing lag Δl: measured " << fmt1(l["processing"]["measured"], " ms") << "  (seed prototype model "
    << fmt1(l["processing"]["model"], " ms") << ")\n";
  o << "pickup wait Δk:    measured " << fmt1(l["pickup_wait"]["measured"], " ms")
    << "  (at most Δq = " << fmt1(l["pickup_wait"]["model_max"], " ms") << ")\n";
  o << "command (to Alter): measured " << fmt1(l["command"]["measured"], " ms")
    << "  (at most Δc = " << fmt1(l["command"]["model_max"], " ms") << ", p95 "
    << fmt1(l["command"]["distribution"].value("p95", nlohmann::json()), " ms") << ")\n";
  o << "motion lag Δf:     measured " << fmt1(l["motion"]["measured"], " ms") << "  (model "
    << fmt1(l["motion"]["model"], " ms") << ", " << l["motion"]["distribution"]["samples"] << " sample(s))\n";
  o << "tracking error:    median " << fmt1(r["tracking_error_mm"].value("median", nlohmann::json()), " mm") << "\n";
  o << "topic rates (as received by the evaluator):\n";
  for (const auto& [topic, t] : r["topics"].items()) {
    o << "  " << std::left << std::setw(34) << topic << std::right << std::setw(8) << fmt1(t["rate_hz"], " Hz");
    if (t.contains("contract_period_ms"))
      o << "  (contract " << fmt1(1000.0 / t["contract_period_ms"].get<double>(), " Hz") << ")";
    if (t.contains("latency_ms")) o << "  latency median " << fmt1(t["latency_ms"]["median"], " ms");
    o << "\n";
  }
  o << "alarms (whole run / after warm-up / of those, explained by a pause of the machine):\n";
  if (r["alarms"].empty()) o << "  none\n";
  for (const auto& [k, v] : r["alarms"].items())
    o << "  " << std::left << std::setw(28) << k << std::right << std::setw(6) << v.get<long>() << " / "
      << r["alarms_steady_state"].value(k, 0L) << " / " << r["alarms_steady_state_host_stall"].value(k, 0L) << "\n";
  if (const auto& p = r["platform"]; p.is_object()) {
    o << "machine:           " << p["cpu_model"].get<std::string>() << ", " << p["cpus"].get<int>() << " CPU(s)"
      << (p["virtual_machine"].get<bool>() ? ", a virtual machine" : "") << "\n";
    if (p["damon_on"].get<bool>())
      o << "                   the kernel's DAMON monitor is on (sampling every " << fmt1(p["damon_sample_ms"], " ms")
        << "): with --processes it delays the cell's threads (docs/performance.md)\n";
  }
  if (const auto& h = r["host_stalls"]; h.value("monitored", false)) {
    if (h["realtime"].get<bool>())
      o << "machine pauses:    " << h["count"].get<long>() << " wake-ups of a real-time probe at least "
        << fmt1(h["threshold_ms"], " ms") << " late on " << h["cpus"].get<int>() << " CPU(s), " << h["over_3ms"].get<long>()
        << " of them 3 ms or more, longest " << fmt1(h["longest_ms"], " ms") << "\n";
    else
      o << "machine pauses:    not measured (" << h["why_not_realtime"].get<std::string>()
        << "): no alarm is attributed to the machine\n";
  }
  // after the warm-up, one line per episode (a flood is one line, a single miss too)
  if (r.contains("alarm_episodes")) {
    const long steady = r["alarm_episodes_steady_state"].get<long>();
    o << "alarm episodes after warm-up: " << steady << (steady ? "" : " (a quiet cell)") << "\n";
    int shown = 0;
    for (const auto& e : r["alarm_episodes"]) {
      if (!e["steady_state"].get<bool>()) continue;
      if (++shown > 20) {
        o << "  ... (all of them in the run report)\n";
        break;
      }
      o << "  " << std::fixed << std::setprecision(2) << std::setw(6) << e["start_s"].get<double>() << " s  "
        << std::left << std::setw(10) << e["source"].get<std::string>() << " " << std::setw(30)
        << e["topic"].get<std::string>() << " " << std::setw(26) << e["kind"].get<std::string>() << std::right << " x"
        << e["events"].get<long>() << " over " << std::setprecision(0) << e["duration_ms"].get<double>()
        << " ms, worst " << std::setprecision(1) << e["worst"].get<double>()
        << (e.value("host_stall", false) ? "  (a pause of the machine)" : "") << "\n";
    }
  }
}

// A cell without its measured state gets it first, as a real one would: `manyeyes calibrate`
// when there is no calibration, `manyeyes collage` when there is no collage. Their reports.
nlohmann::json ensure_cell_state(const Common& c, const manyeyes::dds::ContractSet& contracts) {
  nlohmann::json setup = nlohmann::json::object();
  if (!calibration_exists(c.calibration)) {
    std::cout << "no calibration in " << c.calibration << ": calibrating the cameras first (manyeyes calibrate)\n";
    const auto r = run_calibrate(setup_options(c, contracts, false), std::cout);
    print_calibration(r, std::cout);
    if (r["cameras_calibrated"].get<int>() == 0) throw std::runtime_error("calibration failed for every camera");
    setup["calibration"] = r;
  }
  if (!collage_exists(c.collage)) {
    std::cout << "no background collage in " << c.collage << ": assembling it first (manyeyes collage)\n";
    const auto r = run_collage(setup_options(c, contracts, false), std::cout);
    print_collage(r, std::cout);
    setup["collage"] = r;
  }
  return setup;
}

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
  return 0;
}

int cmd_demo(const Common& c, double duration, bool processes, const std::string& kill_camera,
             const std::string& self) {
  install_signals();
  SteadyClock clock;
  const auto contracts = manyeyes::dds::ContractSet::load(c.qos);
  manyeyes::dds::RunContext run{
      load_cell_config(c.config), c.out.empty() ? default_run_dir() : c.out, {}, 0, "", c.calibration, c.collage};
  // the pipeline (occupancy, tracker, commander) may get a config without the simulator's
  // camera placements: it needs only what the cameras measured
  manyeyes::dds::RunContext pipeline_run = run;
  if (!c.pipeline_config.empty()) pipeline_run.cell = load_cell_config(c.pipeline_config);
  if (duration <= 0) duration = run.cell.demo_duration_s;
  fs::create_directories(run.run_dir);
  const nlohmann::json setup = ensure_cell_state(c, contracts);
  int kill_id = -1;
  double kill_at = 0;
  if (!kill_camera.empty()) {
    const auto at = kill_camera.find('@');
    try {
      if (at == std::string::npos) throw std::invalid_argument("no @");
      kill_id = std::stoi(kill_camera.substr(0, at));
      kill_at = std::stod(kill_camera.substr(at + 1));
    } catch (const std::exception&) {
      throw InputError("--kill-camera", "value", kill_camera, "ID@SECONDS, e.g. 2@3.0");
    }
    if (!processes)
      throw InputError("--kill-camera", "value", kill_camera, "needs --processes (a camera process to kill)");
  }
  // in one process the belt starts once the components are built (InProcessCell); component
  // processes build theirs after the world's t = 0 they are given
  InProcessCell local;
  if (processes)
    run.run_start = clock.now();
  else
    local.build(contracts, c.domain, clock, run, &pipeline_run);
  manyeyes::dds::Node eval_node("evaluator", contracts, c.domain, clock);
  const HostStallMonitor host_stalls;  // pauses of the machine, told apart from the cell's misses
  Evaluator eval(eval_node, run, Evaluator::kDefaultWarmup, &host_stalls);
  eval_node.start();

  std::vector<Child> children;
  if (processes) {
    const std::vector<std::string> base = {"--qos",         c.qos,         "--domain",    std::to_string(c.domain),
                                           "--out",         run.run_dir,   "--run-start", std::to_string(run.run_start),
                                           "--calibration", c.calibration, "--collage",   c.collage};
    auto args = [&](std::vector<std::string> a) {
      const bool pipeline = a.size() > 1 && is_pipeline_component(a[1]);
      a.insert(a.end(), {"--config", pipeline && !c.pipeline_config.empty() ? c.pipeline_config : c.config});
      a.insert(a.end(), base.begin(), base.end());
      return a;
    };
    for (const auto& name : component_names()) {
      if (name == "cameras") {
        for (const auto& cam : run.cell.cameras)
          children.push_back({"camera " + std::to_string(cam.id),
                              spawn(self, args({"run", "cameras", "--cameras", std::to_string(cam.id)}))});
      } else {
        children.push_back({name, spawn(self, args({"run", name}))});
      }
    }
    std::cout << "spawned " << children.size() << " component processes\n";
  } else {
    local.start();
  }
  std::cout << "running the catch scenario for " << duration << " s (run directory " << run.run_dir << ")\n";
  const TimeNs t0 = clock.now();
  TimeNs killed_at = 0;
  bool announced_wait = false;
  const char* extended_for = nullptr;
  std::optional<TimeNs> settle_deadline;
  double next_progress = 1.0;
  while (!g_stop) {
    sleep_s(0.02);
    eval.sample(clock.now());
    const double t = ns_to_s(clock.now() - t0);
    // A fault is injected only into a camera seen live: its frames here, and a frame set the
    // occupancy builder fused from every camera, so a lease exists that can expire.
    if (kill_id >= 0 && !killed_at && t >= kill_at) {
      const bool live = eval.frames_received(kill_id) > 0 && eval.last_set_from_every_camera().has_value();
      if (!live && !announced_wait) {
        std::cout << "  waiting for camera " << kill_id << "'s frames to reach the occupancy builder before the kill\n";
        announced_wait = true;
      }
      for (auto& ch : children)
        if (live && ch.label == "camera " + std::to_string(kill_id)) {
          ::kill(ch.pid, SIGKILL);
          killed_at = clock.now();
          std::cout << "  killed camera " << kill_id << " (pid " << ch.pid << ") at " << t << " s, after "
                    << eval.frames_received(kill_id) << " of its frames were received\n";
        }
    }
    if (t >= next_progress) {
      std::cout << "  [" << std::fixed << std::setprecision(1) << t << " s] " << eval.progress() << "\n" << std::flush;
      next_progress += 1.0;
    }
    if (t >= duration) {
      // The run ends after `duration`, but not in the middle of the catch: a cell whose
      // processes started late (--processes) or a slow machine gets up to another `duration`
      // for the touchdown, then up to 3 Δf (the contract's motion lag) for the arm to come to
      // rest so that Δf is measured. Both are reported.
      const bool down = eval.touched_down();
      if (!down && t < 2 * duration) {
        if (!extended_for) std::cout << "  waiting for the touchdown (up to " << duration << " s more)\n";
        extended_for = "touchdown";
        continue;
      }
      if (down && !eval.settled_after_touchdown()) {
        if (!settle_deadline) {
          settle_deadline = clock.now() + ms_to_ns(3 * contracts.number("alter_command", "manyeyes.motion_lag_ms"));
          extended_for = extended_for ? "touchdown_and_rest" : "rest";
          std::cout << "  waiting for the arm to come to rest after the touchdown (Δf)\n";
        }
        if (clock.now() < *settle_deadline) continue;
      }
      break;
    }
  }
  const TimeNs until = clock.now();
  eval.close();
  nlohmann::json report = eval.report_at(until);
  report["run_extended"] = extended_for ? nlohmann::json{{"for", extended_for}, {"beyond_s", ns_to_s(until - t0) - duration}}
                                        : nlohmann::json(nullptr);
  if (kill_id >= 0 && !killed_at) {
    report["fault"]["killed_camera"] = kill_id;
    report["fault"]["not_injected"] = "camera " + std::to_string(kill_id) +
                                      "'s frames never reached the occupancy builder in the run (" +
                                      std::to_string(eval.frames_received(kill_id)) + " received here)";
  }
  if (killed_at) {
    report["fault"]["killed_camera"] = kill_id;
    report["fault"]["frames_before_kill"] = eval.frames_received(kill_id);
    report["fault"]["killed_at_s"] = ns_to_s(killed_at - run.run_start);
    const auto alarm = eval.first_alarm(manyeyes::dds::alarm_kind::kLivelinessChanged, killed_at);
    report["fault"]["liveliness_alarm_after_ms"] =
        alarm ? nlohmann::json(ns_to_ms(*alarm - killed_at)) : nlohmann::json(nullptr);
    report["fault"]["lease_ms"] = contracts.role("camera_frame").reader.lease_ms;
    report["fault"]["detections_after"] = eval.detections_after(killed_at);
    report["fault"]["seconds_after"] = ns_to_s(until - killed_at);
  }
  if (processes) {
    for (auto& ch : children) ::kill(ch.pid, SIGTERM);
    int failed = 0;
    for (auto& ch : children) {
      int status = 0;
      waitpid(ch.pid, &status, 0);
      const bool killed = killed_at && ch.label == "camera " + std::to_string(kill_id);
      if (!killed && !(WIFEXITED(status) && WEXITSTATUS(status) == 0)) {
        std::cerr << "component process " << ch.label << " exited abnormally (status " << status << ")\n";
        ++failed;
      }
    }
    report["component_process_failures"] = failed;
  } else {
    local.halt();  // nothing is published after this: the counts are final
    report["components"] = local.report();
    local.stop();
  }
  const std::string map_path = run.run_dir + "/final_map.bt";
  report["map_file"] = eval.write_map(map_path) ? nlohmann::json(map_path) : nlohmann::json(nullptr);
  eval_node.stop();
  const std::string report_path = run.run_dir + "/report.json";
  report["report_file"] = report_path;
  report["calibration_dir"] = c.calibration;
  report["collage_dir"] = c.collage;
  if (!c.pipeline_config.empty()) report["pipeline_config"] = c.pipeline_config;
  if (!setup.empty()) report["setup"] = setup;
  write_json(report_path, report);
  write_json(c.json, report);
  print_summary(report, std::cout);
  std::cout << "run report: " << report_path << "\n";
  std::cout << "final map:  " << (report["map_file"].is_null() ? "(no map received)" : map_path) << "\n";
  if (!report["caught"].get<bool>()) {
    std::cout << "the object was NOT caught\n";
    return 3;
  }
  return 0;
}

// ---- alarms ----------------------------------------------------------------------------
int cmd_alarms(const Common& c, double duration) {
  install_signals();
  SteadyClock clock;
  const auto contracts = manyeyes::dds::ContractSet::load(c.qos);
  manyeyes::dds::Node node("alarm-monitor", contracts, c.domain, clock);
  std::mutex out_mutex;
  nlohmann::json all = nlohmann::json::array();
  node.reader<AlarmPubSubType>(
      manyeyes::dds::topics::alarms(), "alarm", [&](Alarm& a, const manyeyes::dds::SampleMeta&) {
        const auto t = static_cast<std::time_t>(a.stamp_ns() / 1000000000ull);
        char hms[16];
        std::strftime(hms, sizeof hms, "%H:%M:%S", std::localtime(&t));
        std::lock_guard<std::mutex> lock(out_mutex);
        std::cout << hms << "." << std::setw(3) << std::setfill('0') << (a.stamp_ns() / 1000000ull) % 1000
                  << std::setfill(' ') << "  " << std::left << std::setw(10) << a.source() << " " << std::setw(26)
                  << a.kind() << std::right << " " << (a.topic().empty() ? "-" : a.topic()) << "  measured "
                  << a.measured()
                  << (a.contract() > 0   ? "  contract " + fixed1(a.contract())
                      : a.contract() < 0 ? "  contract inf"
                                         : "")
                  << (a.count() > 1 ? "  x" + std::to_string(a.count()) : "") << "  " << a.detail() << "\n"
                  << std::flush;
        all.push_back(manyeyes::dds::to_json(a));
      });
  node.start();
  std::cerr << "manyeyes alarms: watching domain " << c.domain << (duration > 0 ? "" : " (Ctrl-C to stop)") << "\n";
  const auto t0 = std::chrono::steady_clock::now();
  while (!g_stop) {
    sleep_s(0.05);
    if (duration > 0 && std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count() >= duration) break;
  }
  node.stop();
  std::lock_guard<std::mutex> lock(out_mutex);
  write_json(c.json, {{"alarms", all}});
  return 0;
}

// ---- snapshot --------------------------------------------------------------------------
// The running cell's OctoMap (durable on its topic) written to a .bt file.
int cmd_snapshot(const Common& c, const std::string& out, double timeout_s) {
  SteadyClock clock;
  const auto contracts = manyeyes::dds::ContractSet::load(c.qos);
  manyeyes::dds::Node node("snapshot", contracts, c.domain, clock);
  std::mutex m;
  std::condition_variable got;
  std::optional<OccupancyMap> map;
  node.reader<OccupancyMapPubSubType>(manyeyes::dds::topics::occupancy_map(), "occupancy_map",
                                      [&](OccupancyMap& s, const manyeyes::dds::SampleMeta&) {
                                        std::lock_guard<std::mutex> lock(m);
                                        if (!map) map = s;
                                        got.notify_all();
                                      });
  node.start();
  {
    std::unique_lock<std::mutex> lock(m);
    got.wait_for(lock, std::chrono::duration<double>(timeout_s), [&] { return map.has_value(); });
  }
  node.stop();
  std::lock_guard<std::mutex> lock(m);
  if (!map) {
    std::cerr << "manyeyes snapshot: no map on " << manyeyes::dds::topics::occupancy_map() << " (domain " << c.domain
              << ") within " << timeout_s << " s: is the occupancy builder running?\n";
    return 1;
  }
  const std::string head = "# Octomap OcTree binary file";
  if (map->octomap_binary().size() < head.size() ||
      !std::equal(head.begin(), head.end(), map->octomap_binary().begin())) {
    std::cerr << "manyeyes snapshot: the map sample is not an OctoMap .bt stream\n";
    return 1;
  }
  if (const auto parent = fs::path(out).parent_path(); !parent.empty()) fs::create_directories(parent);
  std::ofstream f(out, std::ios::binary);
  f.write(reinterpret_cast<const char*>(map->octomap_binary().data()),
          static_cast<std::streamsize>(map->octomap_binary().size()));
  if (!f) throw std::runtime_error("cannot write " + out);
  std::cout << "wrote " << out << ": " << map->occupied_voxels() << " occupied voxels at " << map->resolution_m() * 100
            << " cm, captured " << map->capture_ns() << " ns\n";
  write_json(c.json, {{"file", out},
                      {"occupied_voxels", map->occupied_voxels()},
                      {"resolution_m", map->resolution_m()},
                      {"capture_ns", map->capture_ns()},
                      {"bytes", map->octomap_binary().size()}});
  return 0;
}

// ---- contracts -------------------------------------------------------------------------
std::string ms(double v) {
  if (std::isinf(v)) return "-";
  std::ostringstream s;
  s << v;
  return s.str();
}

int cmd_contracts(const Common& c) {
  const auto violations = manyeyes::dds::ContractSet::check(c.qos);
  nlohmann::json j;
  j["file"] = c.qos;
  j["violations"] = violations;
  if (violations.empty()) {
    const auto set = manyeyes::dds::ContractSet::load(c.qos);
    std::cout << std::left << std::setw(18) << "role" << std::right << std::setw(10) << "period" << std::setw(10)
              << "deadline" << std::setw(10) << "budget"
              << "  " << std::left << std::setw(12) << "reliability" << std::setw(10) << "history" << std::setw(16)
              << "durability"
              << "liveliness\n";
    for (const auto& [name, t] : set.roles()) {
      const auto& w = t.writer;
      const char* live[] = {"automatic", "manual_by_participant", "manual_by_topic"};
      const char* dur[] = {"volatile", "transient_local", "transient", "persistent"};
      const std::string hist = w.keep_all ? "keep_all" : "last " + std::to_string(w.depth);
      std::cout << std::left << std::setw(18) << name << std::right << std::setw(10)
                << (t.period_ms ? ms(*t.period_ms) : "event") << std::setw(10) << ms(w.deadline_ms) << std::setw(10)
                << ms(t.reader.latency_budget_ms) << "  " << std::left << std::setw(12)
                << (w.reliable ? "reliable" : "best_effort") << std::setw(10) << hist << std::setw(16)
                << dur[w.durability] << live[w.liveliness]
                << (std::isinf(w.lease_ms) ? "" : " " + ms(w.lease_ms) + " ms") << "\n";
      j["roles"][name] = {
          {"period_ms", t.period_ms ? nlohmann::json(*t.period_ms) : nlohmann::json(nullptr)},
          {"deadline_ms", std::isinf(w.deadline_ms) ? nlohmann::json(nullptr) : nlohmann::json(w.deadline_ms)},
          {"latency_budget_ms", t.reader.latency_budget_ms},
          {"reliable", w.reliable},
          {"keep_all", w.keep_all},
          {"depth", w.depth},
          {"durability", dur[w.durability]},
          {"liveliness", live[w.liveliness]},
          {"lease_ms", std::isinf(w.lease_ms) ? nlohmann::json(nullptr) : nlohmann::json(w.lease_ms)},
          {"capture_stamped", t.capture_stamped},
          {"chain", t.chain},
          {"properties", t.properties}};
    }
    std::cout << "contracts hold (" << c.qos << ")\n";
  } else {
    std::cerr << "contracts refused (" << violations.size() << " violation(s)):\n";
    for (const auto& v : violations) std::cerr << "  " << v << "\n";
  }
  write_json(c.json, j);
  return violations.empty() ? 0 : 1;
}

}  // namespace

int main(int argc, char** argv) {
  // Fast DDS warnings include a line per unmatched proxy at every shutdown; errors only
  // unless asked (MANYEYES_DDS_WARNINGS=1), as our own listeners report the QoS events.
  eprosima::fastdds::dds::Log::SetVerbosity(std::getenv("MANYEYES_DDS_WARNINGS") ? eprosima::fastdds::dds::Log::Warning
                                                                                 : eprosima::fastdds::dds::Log::Error);
  CLI::App app{"manyeyes: a camera-networked robot workcell over Fast DDS"};
  app.require_subcommand(1);
  Common common;

  auto* demo = app.add_subcommand("demo", "run the simulated catch scenario end to end and report it");
  add_common(demo, common);
  double demo_duration = 0;
  bool processes = false;
  std::string kill_camera;
  demo->add_option("--duration", demo_duration, "seconds to run (default: the config's demo_duration_s)");
  demo->add_flag("--processes", processes, "run every component (and each camera) as its own process");
  demo->add_option("--kill-camera", kill_camera,
                   "fault injection with --processes: ID@SECONDS kills that camera's process");
  demo->add_option("--out", common.out, "run directory (default runs/<date-time>)");
  add_cell_state(demo, common);
  demo->add_option("--pipeline-config", common.pipeline_config,
                   "cell configuration for the occupancy builder, tracker and commander (default --config); "
                   "it needs no camera placements, as the pipeline uses only the calibration files");
  demo->add_option("--json", common.json, "also write the run report here");

  auto* run = app.add_subcommand("run", "run components in this process until Ctrl-C (or --duration)");
  add_common(run, common);
  std::vector<std::string> names;
  std::string cameras;
  double run_duration = 0;
  long long run_start = 0;
  run->add_option("components", names, "world, robot, cameras, occupancy, tracker, commander")->required();
  run->add_option("--cameras", cameras,
                  "cameras: comma-separated camera ids to simulate (default all); capture: the one id to publish as");
  std::string capture_source;
  run->add_option("--source", capture_source, "capture component: a device index (0), a device path or a video file");
  bool until_ended = false;
  run->add_flag("--until-ended", until_ended, "stop once every component has finished (a video file has ended)");
  run->add_option("--duration", run_duration, "stop after this many seconds");
  run->add_option("--out", common.out, "run directory shared by the cell's components");
  run->add_option("--run-start", run_start, "the world's t = 0 (ns since epoch), to share it between processes");
  run->add_option("--json", common.json, "write the components' report here");
  add_cell_state(run, common);

  bool external = false;
  auto* calibrate = app.add_subcommand(
      "calibrate",
      "calibrate every camera with the blinking lamp on the robot (Tsai + least squares; docs/calibration.md)");
  add_common(calibrate, common);
  add_cell_state(calibrate, common);
  calibrate->add_flag("--external", external,
                      "drive a cell already running on the domain (default: run the simulated cell here)");
  calibrate->add_option("--json", common.json, "also write the calibration report here");
  auto* collage = app.add_subcommand(
      "collage", "assemble each camera's empty background with the robot in the cell (docs/calibration.md)");
  add_common(collage, common);
  add_cell_state(collage, common);
  collage->add_flag("--external", external,
                    "drive a cell already running on the domain (default: run the simulated cell here)");
  collage->add_option("--json", common.json, "also write the collage report here");

  auto* alarms = app.add_subcommand("alarms", "show the alarms of any running cell, one line each");
  add_common(alarms, common, false);
  double alarm_duration = 0;
  alarms->add_option("--duration", alarm_duration, "stop after this many seconds");
  alarms->add_option("--json", common.json, "write the alarms seen here");

  auto* timing = app.add_subcommand("timing", "the seed's timing model of the sensing pipeline (docs/timing.md)");
  TimingOptions timing_opt;
  std::string timing_buffering = "consecutive-double";
  timing->add_flag("--prototype", timing_opt.prototype,
                   "the seed prototype: 33 ms frames, 19 ms transfer, 30 ms processing, 14 ms display, consecutive "
                   "double buffering, beside its published figures");
  timing->add_option("--buffering", timing_buffering, "single, double or consecutive-double")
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

  auto* experiment =
      app.add_subcommand("experiment", "the seed's experiments on the simulated cell (docs/experiments.md)");
  experiment->require_subcommand(1);
  auto* catch_exp = experiment->add_subcommand(
      "catch", "Table 3.2: catch a 70 mm object at 90/135/185 mm/s with Δq 40/80 ms, then beyond the seed");
  CatchExperimentOptions catch_opt;
  std::string catch_lags = "seed";
  add_common(catch_exp, common);
  add_cell_state(catch_exp, common);
  catch_exp->add_option("--runs", catch_opt.runs, "runs per Table 3.2 cell")
      ->check(CLI::Range(1, 1000))
      ->capture_default_str();
  catch_exp->add_option("--seed", catch_opt.seed, "the first run's seed (run k: seed + k)")->capture_default_str();
  auto* catch_jobs = catch_exp->add_option("--jobs", catch_opt.jobs, "runs computed at once (simulated clock)")
                         ->check(CLI::Range(1, 64))
                         ->capture_default_str();
  auto* catch_lags_opt =
      catch_exp
          ->add_option(
              "--lags", catch_lags,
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
  auto* catch_sweep_runs =
      catch_exp->add_option("--sweep-runs", catch_opt.sweep_runs, "runs per sweep point (with --sweeps)")
          ->check(CLI::Range(1, 1000))
          ->capture_default_str();
  catch_exp->add_option("--out", common.out, "directory for the plots and the figures (default runs/<date-time>)");
  catch_exp->add_option("--json", common.json, "write the figures here (default <out>/catch_experiment.json)");

  auto* snapshot = app.add_subcommand("snapshot", "write the running cell's OctoMap to a .bt file");
  add_common(snapshot, common, false);
  std::string snapshot_out = "map.bt";
  double snapshot_timeout = 5;
  snapshot->add_option("--out", snapshot_out, "the .bt file to write")->capture_default_str();
  snapshot->add_option("--timeout", snapshot_timeout, "seconds to wait for a map")
      ->check(CLI::Range(0.1, 600.0))
      ->capture_default_str();
  snapshot->add_option("--json", common.json, "write the figures here");

  auto* contracts = app.add_subcommand("contracts", "check the timing contracts and print them as a table");
  add_common(contracts, common, false);
  contracts->add_option("--json", common.json, "write the contract table here");

  auto* bench = app.add_subcommand("bench", "benchmarks against a baseline in the same run (docs/performance.md)");
  std::string bench_name;
  int bench_sets = 30;
  double bench_seconds = 10;
  bench
      ->add_option("name", bench_name,
                   "occupancy: the occupancy builder for 3-24 cameras at 4-1 cm against per-frame projection; "
                   "carve: the default cell's carve alone; record: the recorder on a live cell; "
                   "render: the camera array's incremental renderer against the full one")
      ->required()
      ->check(CLI::IsMember({"occupancy", "carve", "record", "render"}));
  int bench_threads = 2;
  bench->add_option("--threads", bench_threads, "render: threads of the camera array's pool")
      ->check(CLI::Range(1, 64))
      ->capture_default_str();
  std::vector<int> bench_cameras = {3, 6, 12, 24};
  std::vector<double> bench_voxels = {4, 2, 1};
  bench->add_option("--cameras", bench_cameras, "occupancy: camera counts")
      ->delimiter(',')
      ->check(CLI::Range(1, 64))
      ->capture_default_str();
  bench->add_option("--voxel-cm", bench_voxels, "occupancy: voxel sizes (cm)")
      ->delimiter(',')
      ->check(CLI::Range(0.5, 20.0))
      ->capture_default_str();
  bench->add_option("--qos", common.qos, "timing contracts (record)")->capture_default_str();
  bench->add_option("--domain", common.domain, "DDS domain id (record)")->check(CLI::Range(0, 232));
  bench->add_option("--seconds", bench_seconds, "how long to record (record)")->check(CLI::Range(4.0, 600.0));
  bench->add_option("--out", common.out, "where the bench recording goes (record; default runs/bench-record)");
  bench->add_option("--config", common.config, "cell configuration (YAML)")->capture_default_str();
  bench->add_option("--frame-sets", bench_sets, "frame sets to time")
      ->check(CLI::Range(1, 10000))
      ->capture_default_str();
  bench->add_option("--json", common.json, "write the figures here");

  auto* record = app.add_subcommand("record", "record workcell topics to an MCAP file (or --recover one)");
  RecordCommand rec;
  record->add_option("--config", rec.config, "cell configuration (YAML): which cameras exist")
      ->default_val("config/cell.yaml");
  record->add_option("--qos", rec.qos, "timing contracts")->default_val("qos/manyeyes_profiles.xml");
  record->add_option("--domain", rec.domain, "DDS domain id")->check(CLI::Range(0, 232));
  record->add_option("--out", rec.out, "the MCAP file to write (default runs/<date-time>.mcap)");
  record->add_option("--topics", rec.topics, "topics or roles to record (default: every workcell topic)")
      ->delimiter(',');
  record->add_option("--duration", rec.duration, "stop after this many seconds");
  record->add_option("--zstd-level", rec.zstd_level, "chunk compression level (1 is fast; 9 for small test data)")
      ->check(CLI::Range(1, 19));
  record->add_option("--recover", rec.recover, "rebuild the summary of a file whose recorder was killed, into --out");
  record->add_option("--json", rec.json, "write the figures here");

  auto* info = app.add_subcommand("info", "summarise and check a recording: topics, types, counts, rates, QoS, gaps");
  std::string info_file;
  info->add_option("file", info_file, "the MCAP file")->required();
  info->add_option("--json", common.json, "write the summary here");

  auto* replay =
      app.add_subcommand("replay", "republish a recording on its topics with its recorded contracts and timing");
  ReplayCommand rep;
  replay->add_option("file", rep.file, "the MCAP file")->required();
  replay->add_option("--qos", rep.qos, "timing contracts")->default_val("qos/manyeyes_profiles.xml");
  replay->add_option("--domain", rep.domain, "DDS domain id")->check(CLI::Range(0, 232));
  replay->add_option("--rate", rep.rate, "playback speed factor (2 = twice as fast)")->default_val(1.0);
  replay->add_option("--start", rep.start, "skip this many seconds of the recording")->default_val(0.0);
  replay->add_flag("--loop", rep.loop, "start again at the end, until Ctrl-C");
  replay->add_flag("--as-recorded", rep.as_recorded,
                   "send payloads byte for byte, without moving their stamps to the replay's present");
  replay->add_option("--topics", rep.topics, "topics or roles to replay (default: all recorded)")->delimiter(',');
  replay->add_flag("--stepped", rep.stepped,
                   "no DDS: drive the pipeline's logic from the recording on a simulated clock (deterministic)");
  replay->add_option("--config", rep.config, "stepped: the recorded cell's configuration")->capture_default_str();
  replay->add_option("--backgrounds", rep.backgrounds,
                     "stepped: the directory with the recorded cell's background_<id>.png");
  replay->add_option("--json", rep.json, "write the figures (stepped: every output) here");

  CLI11_PARSE(app, argc, argv);
  try {
    std::string self = fs::canonical("/proc/self/exe").string();
    if (*demo) return cmd_demo(common, demo_duration, processes, kill_camera, self);
    if (*run) {
      for (const auto& n : names)
        if (n != "capture" &&
            std::find(component_names().begin(), component_names().end(), n) == component_names().end()) {
          std::cerr << "manyeyes run: unknown component '" << n
                    << "' (known: world, robot, cameras, occupancy, tracker, commander, capture)\n";
          return 2;
        }
      return cmd_run(common, names, cameras, run_duration, run_start, capture_source, until_ended);
    }
    if (*alarms) return cmd_alarms(common, alarm_duration);
    if (*calibrate) return cmd_calibrate(common, external);
    if (*collage) return cmd_collage(common, external);
    if (*contracts) return cmd_contracts(common);
    if (*snapshot) return cmd_snapshot(common, snapshot_out, snapshot_timeout);
    if (*catch_exp) {
      if (!catch_opt.sweeps && catch_sweep_runs->count() > 0)
        throw InputError("--sweep-runs", "value", std::to_string(catch_opt.sweep_runs),
                         "only with --sweeps: without them there is no sweep point to run");
      if (catch_opt.realtime && catch_lags_opt->count() > 0)
        throw InputError("--lags", "value", catch_lags,
                         "not with --realtime: a live cell's lags are the pipeline's own, measured from the stamps");
      if (catch_opt.realtime && catch_opt.sweeps)
        throw InputError("--sweeps", "flag", "set",
                         "not with --realtime: the sweeps run on the simulated clock (260 live runs would take "
                         "about 40 minutes, and a Δq of 20 ms cannot hold the detection chain's budgets)");
      if (catch_opt.realtime && catch_jobs->count() > 0)
        throw InputError("--jobs", "value", std::to_string(catch_opt.jobs),
                         "not with --realtime: live runs take the whole machine, one at a time");
      return cmd_experiment_catch(common, catch_opt, catch_lags);
    }
    if (*timing) {
      timing_opt.buffering = timing_buffering == "single"   ? Buffering::kSingle
                             : timing_buffering == "double" ? Buffering::kDouble
                                                            : Buffering::kConsecutiveDouble;
      const auto contract_set = manyeyes::dds::ContractSet::load(common.qos);
      const auto j = timing_opt.recording.empty() ? run_timing(timing_opt, contract_set, std::cout)
                                                  : run_timing_recording(timing_opt, contract_set, std::cout);
      write_json(common.json, j);
      return 0;
    }
    if (*record) {
      install_signals();
      return cmd_record(rec, g_stop_flag);
    }
    if (*info) return cmd_info(info_file, common.json);
    if (*replay) {
      install_signals();
      return cmd_replay(rep, g_stop_flag);
    }
    if (*bench && bench_name == "record") {
      std::cerr << "recording a live demo cell for " << bench_seconds << " s ...\n";
      const auto j = bench_record(self, common.config, common.qos, common.domain, bench_seconds,
                                  common.out.empty() ? "runs/bench-record" : common.out);
      std::cout << std::fixed << std::setprecision(2)
                << "record, live cell (6 cameras 640x480 at 30 Hz + every topic)\n"
                << "  " << j["mb_per_s"].get<double>() << " MB/s to disk, "
                << 100 * j["cpu_share_of_one_core"].get<double>() << "% of one core, compression "
                << j["compression_ratio"].get<double>() << "x\n"
                << "  messages " << j["messages"] << ", dropped " << j["dropped"] << ", lost in transport "
                << j["lost_in_transport"] << "\n"
                << "  baseline, the writer alone on the same messages: " << j["writer_mb_per_s_plain"].get<double>()
                << " MB/s uncompressed, " << j["writer_mb_per_s_zstd"].get<double>() << " MB/s zstd (cost "
                << j["zstd_cost_ratio"].get<double>() << "x, size " << j["zstd_size_ratio"].get<double>()
                << "x smaller)\n";
      write_json(common.json, j);
      return (j["dropped"].get<long>() == 0 && j["lost_in_transport"].get<long>() == 0) ? 0 : 1;
    }
    if (*bench && bench_name == "render") {
      const auto j = bench_render(common.config, bench_sets, bench_threads, std::cerr);
      std::cout << std::fixed << std::setprecision(2) << "render, " << j["cameras"] << " cameras " << j["width"] << "x"
                << j["height"] << ", " << j["frame_sets"] << " frame sets of the catch\n"
                << "  full renderer (today's):  " << j["full_render_ms_median"].get<double>()
                << " ms per frame set (median, one camera after another)\n"
                << "  incremental renderer:     " << j["incremental_render_ms_median"].get<double>() << " ms  -> "
                << j["incremental_speedup_single_thread"].get<double>() << "x on one thread\n"
                << "  the array, " << j["array_threads"] << " threads:      " << j["array_ms_median"].get<double>()
                << " ms  -> speed-up " << j["speedup_vs_full_render"].get<double>() << "x (as the camera array runs)\n"
                << std::setprecision(6) << "  pixels identical: " << 100 * j["pixels_identical_fraction"].get<double>()
                << " % of " << j["pixels_compared"]
                << "; static pixels identical: " << (j["static_pixels_identical"].get<bool>() ? "yes" : "NO")
                << std::setprecision(3) << "\n  noise sigma static " << j["noise_sigma_static"]["full"].get<double>()
                << " / " << j["noise_sigma_static"]["incremental"].get<double>() << ", dynamic "
                << j["noise_sigma_dynamic"]["full"].get<double>() << " / "
                << j["noise_sigma_dynamic"]["incremental"].get<double>() << " grey levels (full / incremental)"
                << "\n  gain flicker sigma " << j["gain_flicker_sigma"]["full"].get<double>() << " / "
                << j["gain_flicker_sigma"]["incremental"].get<double>() << "\n";
      write_json(common.json, j);
      return j["static_pixels_identical"].get<bool>() ? 0 : 1;
    }
    if (*bench && bench_name == "occupancy") {
      const auto j = bench_occupancy(common.config, bench_sets, bench_cameras, bench_voxels, std::cerr);
      print_bench_occupancy(j, std::cout);
      write_json(common.json, j);
      return 0;
    }
    if (*bench) {
      const auto j = bench_carve(common.config, bench_sets, true);
      std::cout << std::fixed << std::setprecision(2) << "carve, " << j["cameras"] << " cameras, " << j["voxels"]
                << " voxels of " << j["voxel_m"].get<double>() * 100 << " cm, " << bench_sets << " frame sets\n"
                << "  look-up tables (built once, " << j["lut_build_ms"].get<double>()
                << " ms): " << j["carve_lut_ms_median"].get<double>() << " ms per frame set (median), "
                << j["frame_sets_per_s_lut"].get<double>() << " frame sets/s\n"
                << "  baseline, projecting every voxel every frame set: "
                << j["carve_projection_ms_median"].get<double>() << " ms\n"
                << "  speed-up " << j["speedup"].get<double>() << "x; results that differ: " << j["result_mismatches"]
                << "\n";
      write_json(common.json, j);
      return j["result_mismatches"].get<std::size_t>() == 0 ? 0 : 1;
    }
  } catch (const manyeyes::storage::McapError& e) {
    std::cerr << "manyeyes: error: " << e.what() << "\n";
    return 2;
  } catch (const InputError& e) {
    std::cerr << "manyeyes: error: " << e.what() << "\n";
    return 2;
  } catch (const std::exception& e) {
    std::cerr << "manyeyes: error: " << e.what() << "\n";
    return 1;
  }
  return 0;
}
