// The command line's shared pieces (common.hpp).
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
#include "manyeyes/dds/security.hpp"
#include "manyeyes/dds/topics.hpp"
#include "manyeyes/json_out.hpp"
#include "manyeyes/storage/mcap.hpp"
#include "procedures.hpp"
#include "recording_commands.hpp"
#include "timing_command.hpp"

namespace fs = std::filesystem;

namespace manyeyes::cli {

std::atomic<bool> g_stop{false};
volatile bool g_stop_flag = false;

namespace {
void on_signal(int) {
  g_stop = true;
  g_stop_flag = true;
}
}  // namespace

std::string self_path() { return fs::canonical("/proc/self/exe").string(); }

// Where the measured cell state lives: calibration files and the background collage.
void add_cell_state(CLI::App* app, Common& c) {
  app->add_option("--calibration", c.calibration, "directory of the camera calibration files (manyeyes calibrate)")
      ->capture_default_str();
  app->add_option("--collage", c.collage, "directory of the background collage (manyeyes collage)")
      ->capture_default_str();
}

void add_common(CLI::App* app, Common& c, bool with_config) {
  if (with_config) app->add_option("--config", c.config, "cell configuration (YAML)")->capture_default_str();
  app->add_option("--qos", c.qos, "timing contracts (Fast DDS XML profiles)")->capture_default_str();
  app->add_option("--domain", c.domain, "DDS domain id")->check(CLI::Range(0, 232))->capture_default_str();
  add_transport(app, c.transport);
}

void add_secure(CLI::App* app, std::string& dir) {
  app->add_option("--secure", dir,
                  "DDS Security: authenticate, check permissions and sign with the files `manyeyes security init DIR` "
                  "made (docs/deployment.md)");
}

void apply_secure(const std::string& dir) {
  if (dir.empty()) return;
  if (!fs::is_directory(dir))
    throw InputError(dir, "--secure", "(not a directory)", "a directory made by `manyeyes security init DIR`");
  dds::set_security_dir(dir);
}

void add_transport(CLI::App* app, std::string& transport) {
  app->add_option("--transport", transport,
                  "local: shared memory and data-sharing with components on this host, UDP to others; udp: UDPv4 "
                  "only, for one host of several (docs/deployment.md)")
      ->check(CLI::IsMember({"local", "udp"}))
      ->capture_default_str();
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
      if (e.contains("loaned"))  // a camera frame's writer: on loan (no copy) or serialized (one)
        o << "  " << e["loaned"].get<long>() << " on loan, " << e["serialized"].get<long>() << " serialized";
      if (e.contains("paths")) {  // a camera frame's reader: how they came, and the copies that cost
        for (const auto& [path, n] : e["paths"].items())
          if (n.get<long>() > 0) o << "  " << n.get<long>() << " by " << path;
        o << " (" << fixed1(e["path_copies_per_sample"].get<double>()) << " copies each)";
      }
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

std::string fmt1(const nlohmann::json& v, const char* unit) {
  return v.is_null() ? "n/a" : fixed1(v.get<double>()) + unit;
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

std::pair<double, double> parse_clock_step(const std::string& v, const std::string& option) {
  const auto colon = v.find(':');
  try {
    if (colon == std::string::npos) throw std::invalid_argument("no colon");
    std::size_t a = 0, b = 0;
    const double at = std::stod(v.substr(0, colon), &a), ms = std::stod(v.substr(colon + 1), &b);
    if (a != colon || b != v.size() - colon - 1 || !(at >= 0) || !(std::abs(ms) >= 10 && std::abs(ms) <= 60000))
      throw std::invalid_argument("range");
    return {at, ms};
  } catch (const std::exception&) {
    throw InputError(option, "value", v,
                     "SECONDS:MS, SECONDS >= 0 after the run's t = 0 and MS from 10 to 60000 either way (e.g. 3:-1000)");
  }
}

}  // namespace manyeyes::cli
