// `manyeyes demo`: the simulated catch end to end, in one process or one per component.
#include <fcntl.h>
#include <sched.h>
#include <signal.h>
#include <sys/prctl.h>
#include <sys/wait.h>

#include <limits>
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
#include <random>
#include <set>
#include <sstream>
#include <thread>
#include <tuple>

#include <fastdds/dds/log/Log.hpp>

#include "OccupancyMapPubSubTypes.h"
#include "bench.hpp"
#include "bridge.hpp"
#include "catch_experiment.hpp"
#include "common.hpp"
#include "controller_system.hpp"
#include "evaluator.hpp"
#include "hosts.hpp"
#include "live_trial.hpp"
#include "manyeyes/assembly/cell.hpp"
#include "manyeyes/dds/contracts.hpp"
#include "manyeyes/dds/conversions.hpp"
#include "manyeyes/dds/robot_limits.hpp"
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

struct Child {
  std::string label;
  pid_t pid;
  std::string host;    // its host with --hosts ("" on this one)
  std::string report;  // the component report it writes at exit (`manyeyes run`'s JSON)
  std::vector<std::string> args = {};  // how it was started (--restart starts it again so)
};

// --join-cameras: the cameras of --config that --pipeline-config does not list, started one by
// one while the cell runs (cameras that plug in), and what became of them.
struct CameraJoins {
  double every_s = 0;  // 0: none
  std::set<int> ids;
  struct Pending {
    int id = 0;
    std::vector<std::string> args;
    std::string netns, host, report;
    std::vector<std::string> env;
  };
  std::vector<Pending> pending;                 // in the order they start
  std::vector<std::pair<int, TimeNs>> started;  // camera id, when its process was started
  int base_cameras = 0;                         // the cameras the pipeline config lists
  // when the evaluator first saw detections fused from base_cameras + k + 1 cameras, the k-th
  // joined camera counted: the next camera starts only after that (one join at a time)
  std::vector<TimeNs> seen_fused;
};

// --hosts: the cell of hosts the demo runs on, and the network faults it injects.
struct HostCell {
  std::unique_ptr<HostNet> net;
  std::vector<HostPlan> plan;
  bool discovery_server = false, firewall = false;
  double loss_percent = 0;                     // on the camera hosts' links
  double partition_s = 0, partition_at_s = 0;  // control cut from vision, once the robot follows
  // how long the run goes on after a partition ends: two participant leases (a participant
  // dropped in the cut is rediscovered within them) and the supervisor's protective clear time
  TimeNs partition_settle = 0;
  std::string baseline;     // a single-host run report to set the hops beside
  std::string offset_host;  // --clock-offset: the host whose stamps are off
  double offset_ms = 0;
};

// `netns`: the network namespace (a path under /run/netns) the process joins, "" for this
// one's; `env`: NAME=VALUE pairs added to its environment.
pid_t spawn(const std::string& self, const std::vector<std::string>& args, const std::string& netns = "",
            const std::vector<std::string>& env = {}) {
  std::vector<char*> argv;
  argv.push_back(const_cast<char*>(self.c_str()));
  for (const auto& a : args) argv.push_back(const_cast<char*>(a.c_str()));
  argv.push_back(nullptr);
  std::vector<char*> envp;
  for (char** e = environ; *e; ++e) envp.push_back(*e);
  for (const auto& e : env) envp.push_back(const_cast<char*>(e.c_str()));
  envp.push_back(nullptr);
  const pid_t pid = fork();
  if (pid < 0) throw std::runtime_error("fork failed");
  if (pid == 0) {
    // a component process dies with the demo, even when the demo itself crashes (a Fast DDS
    // assertion once aborted it and left eleven components running on its domain)
    prctl(PR_SET_PDEATHSIG, SIGTERM);
    if (getppid() == 1) _exit(1);  // the demo already died before the line above
    if (!netns.empty()) {
      const int fd = open(netns.c_str(), O_RDONLY | O_CLOEXEC);
      if (fd < 0 || setns(fd, CLONE_NEWNET) != 0) {
        std::perror(netns.c_str());
        _exit(126);
      }
    }
    execve(self.c_str(), argv.data(), envp.data());
    std::perror("execve");
    _exit(127);
  }
  return pid;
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
  if (r.contains("hops") && !r["hops"].empty()) {
    const bool base = r.contains("baseline");
    o << "hops (" << r.value("hosts", 1) << " host(s), " << r.value("transport", std::string("local"))
      << "; source stamp to the reader, median / p95" << (base ? "; the single-host run's median" : "") << "):\n";
    for (const auto& [key, h] : r["hops"].items()) {
      if (h["latency_median_ms"].is_null()) continue;
      o << "  " << std::left << std::setw(30) << key << std::setw(24)
        << (h["writer_hosts"].get<std::string>() + " > " + h["reader_hosts"].get<std::string>()).substr(0, 23)
        << std::right << std::setw(9) << fmt1(h["latency_median_ms"], " ms") << " / " << std::setw(8)
        << fmt1(h["latency_p95_ms"], " ms");
      if (base) {
        const auto& b = r["baseline"]["hops"];
        o << "   " << (b.contains(key) ? fmt1(b[key]["latency_median_ms"], " ms") : std::string("n/a"));
      }
      o << "\n";
    }
  }
  if (const auto& f = r.value("network_faults", nlohmann::json::object()); !f.empty()) {
    if (f.contains("loss")) {
      const auto& ls = f["loss"];
      o << "network loss:      " << fmt1(ls["percent"], " %") << " of the camera hosts' datagrams dropped ("
        << ls["datagrams_dropped"].get<long>() << "); frames sent " << ls["frames_sent"].get<long>()
        << ", received by the occupancy builder " << ls["frames_received_by_occupancy"].get<long>() << " ("
        << fmt1(ls["frames_lost_percent"], " %") << " lost), sample_lost alarms "
        << ls["sample_lost_alarms"].get<long>() << "\n";
    }
    if (f.contains("clock_offset")) {
      const auto& k = f["clock_offset"];
      o << "clock offset:      " << k["host"].get<std::string>() << " (" << k["address"].get<std::string>()
        << ") stamped " << fmt1(k["offset_ms"], " ms") << " ahead: " << k["alarms_naming_the_host"].get<long>()
        << " clock_offset alarms named it (first at " << fmt1(k["first_at_s"], " s")
        << "); the robot's supervisor took " << k["supervisor_holds"].get<long>() << " hold(s) for them\n";
    }
    if (f.contains("partition") && f["partition"].value("injected", false)) {
      const auto& p = f["partition"];
      o << "partition:         control cut from vision for " << fmt1(p["length_s"], " s") << " at "
        << fmt1(p["cut_at_s"], " s") << ": supervisor "
        << (p["supervisor_stopped"].get<bool>() ? "stopped" : "did NOT stop") << " "
        << fmt1(p["stop_started_after_ms"], " ms") << " after (" << p["stop_cause"].dump() << "), arm at rest "
        << fmt1(p["at_rest_after_ms"], " ms") << " after (bound " << fmt1(p["bound_ms"], " ms") << "); resumed "
        << fmt1(p["resumed_after_restore_s"], " s") << " after the link returned\n";
    }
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
        << fmt1(h["threshold_ms"], " ms") << " late on " << h["cpus"].get<int>() << " CPU(s), "
        << h["over_3ms"].get<long>() << " of them 3 ms or more, longest " << fmt1(h["longest_ms"], " ms") << "\n";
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

// --kill-camera ID@SECONDS: the fault to inject (kill_id < 0: none).
struct KillPlan {
  int id = -1;
  double at_s = 0;
  // --step-clock SECONDS:MS: every process's synchronised clock (this one's too) steps by MS at
  // SECONDS after the run's t = 0, as a host's NTP or PTP step would (step_at_s < 0: none)
  double step_at_s = -1, step_ms = 0;
};

// --kill COMPONENT@SECONDS: a pipeline component's process to kill once it has been seen live.
struct ComponentKill {
  std::string name;  // occupancy, tracker or commander ("": none)
  double at_s = 0;
  // the topic its output is seen live on, and the input of the robot's supervisor it feeds
  std::string live_topic;
  WatchedInput feeds = WatchedInput::kTrack;
  TimeNs settle = 2 * kNsPerSec;  // the run goes on this long after the kill
  bool restart = false;           // --restart: started again at once, with the same arguments
};

// A fault option's TARGET@SECONDS (SECONDS >= 0, all of it a number); InputError naming the
// option, with `form` (e.g. "ID@SECONDS, e.g. 2@3.0"), when it is not that.
std::pair<std::string, double> parse_target_at(const std::string& value, const std::string& option,
                                               const std::string& form) {
  const auto at = value.find('@');
  try {
    if (at == std::string::npos || at == 0) throw std::invalid_argument("no target@");
    std::size_t used = 0;
    const double s = std::stod(value.substr(at + 1), &used);
    if (used != value.size() - at - 1 || !(s >= 0)) throw std::invalid_argument("seconds");
    return {value.substr(0, at), s};
  } catch (const std::exception&) {
    throw InputError(option, "value", value, form + " (SECONDS >= 0)");
  }
}

ComponentKill parse_component_kill(const std::string& kill, bool processes, const std::string& option = "--kill") {
  ComponentKill k;
  if (kill.empty()) return k;
  k.restart = option == "--restart";
  std::tie(k.name, k.at_s) = parse_target_at(kill, option, "COMPONENT@SECONDS, e.g. occupancy@2.0");
  if (k.name == "occupancy") {
    k.live_topic = ports::kObjectDetections.topic();
  } else if (k.name == "tracker") {
    k.live_topic = ports::kTrackedObject.topic();
  } else if (k.name == "commander") {
    k.live_topic = ports::kAlterCommand.topic();
    k.feeds = WatchedInput::kAlterStream;
  } else {
    throw InputError(option, "component", k.name, "one of occupancy, tracker, commander");
  }
  if (!processes) throw InputError(option, "value", kill, "needs --processes (a component process to kill)");
  if (k.restart) k.settle = 4 * kNsPerSec;  // time for the new process to start and the robot to follow it
  return k;
}

KillPlan parse_kill(const std::string& kill_camera, bool processes) {
  KillPlan k;
  if (kill_camera.empty()) return k;
  const auto [id, at_s] = parse_target_at(kill_camera, "--kill-camera", "ID@SECONDS, e.g. 2@3.0");
  try {
    std::size_t used = 0;
    k.id = std::stoi(id, &used);
    if (used != id.size() || k.id < 0) throw std::invalid_argument("id");
  } catch (const std::exception&) {
    throw InputError("--kill-camera", "camera id", id, "a camera id (a non-negative integer)");
  }
  k.at_s = at_s;
  if (!processes)
    throw InputError("--kill-camera", "value", kill_camera, "needs --processes (a camera process to kill)");
  return k;
}

// The report file `manyeyes run ARGS --out DIR` writes at exit.
std::string component_report_file(const std::string& run_dir, const std::vector<std::string>& run_args) {
  // run_args: {"run", NAME} or {"run", "cameras", "--cameras", ID}
  std::string f = run_dir + "/component_" + run_args[1];
  if (run_args.size() > 3 && run_args[2] == "--cameras") f += "_" + run_args[3];
  return f + ".json";
}

// Every component as its own process (each camera its own), started from this executable;
// with `hosts`, each in its host's network namespace on UDP only.
std::vector<Child> spawn_components(const Common& c, const dds::RunContext& run, const HostCell* hosts,
                                    CameraJoins* joins = nullptr) {
  const std::string self = self_path();
  const std::vector<std::string> base = {"--qos",         c.qos,         "--domain",    std::to_string(c.domain),
                                         "--out",         run.run_dir,   "--run-start", std::to_string(run.run_start),
                                         "--calibration", c.calibration, "--collage",   c.collage};
  auto args = [&](std::vector<std::string> a) {
    const bool pipeline = a.size() > 1 && is_pipeline_component(a[1]);
    a.insert(a.end(), {"--config", pipeline && !c.pipeline_config.empty() ? c.pipeline_config : c.config});
    a.insert(a.end(), base.begin(), base.end());
    if (!c.secure.empty()) a.insert(a.end(), {"--secure", c.secure});
    if (!c.clock_step.empty()) a.insert(a.end(), {"--clock-step", c.clock_step});
    return a;
  };
  auto label = [](const std::vector<std::string>& a) { return a[1] == "cameras" ? "camera " + a[3] : a[1]; };
  // a camera that plugs in later is kept for watch_demo to start
  auto deferred = [&](const std::vector<std::string>& p, const std::vector<std::string>& a, const std::string& netns,
                      const std::string& host, const std::vector<std::string>& env) {
    if (!joins || p[1] != "cameras" || !joins->ids.count(std::stoi(p[3]))) return false;
    joins->pending.push_back({std::stoi(p[3]), a, netns, host, component_report_file(run.run_dir, p), env});
    return true;
  };
  std::vector<Child> children;
  if (hosts) {
    std::vector<std::string> env;
    if (const std::string ds = hosts->net->discovery_server(); !ds.empty()) env.push_back("ROS_DISCOVERY_SERVER=" + ds);
    for (const auto& h : hosts->plan)
      for (const auto& p : h.processes) {
        auto a = args(p);
        a.insert(a.end(), {"--transport", "udp"});
        if (h.name == hosts->offset_host) a.insert(a.end(), {"--clock-offset-ms", std::to_string(hosts->offset_ms)});
        if (deferred(p, a, "/run/netns/" + hosts->net->netns(h.name), h.name, env)) continue;
        children.push_back({label(p), spawn(self, a, "/run/netns/" + hosts->net->netns(h.name), env), h.name,
                            component_report_file(run.run_dir, p), a});
      }
    std::cout << "spawned " << children.size() << " component processes on " << hosts->plan.size() << " hosts"
              << (joins && !joins->pending.empty() ? ", " + std::to_string(joins->pending.size()) + " cameras to join"
                                                   : std::string())
              << "\n";
    return children;
  }
  for (const auto& name : component_names()) {
    if (name == "cameras") {
      for (const auto& cam : run.cell.cameras) {
        const std::vector<std::string> p = {"run", "cameras", "--cameras", std::to_string(cam.id)};
        if (deferred(p, args(p), "", "", {})) continue;
        children.push_back({label(p), spawn(self, args(p)), "", component_report_file(run.run_dir, p), args(p)});
      }
    } else {
      const std::vector<std::string> p = {"run", name};
      children.push_back({name, spawn(self, args(p)), "", component_report_file(run.run_dir, p), args(p)});
    }
  }
  std::cout << "spawned " << children.size() << " component processes\n";
  return children;
}

// Per hop, from the component reports the processes wrote at exit: each topic role as its
// readers received it (latency from the writer's source stamp to the reader's reception, so
// a hop between hosts includes the network). Cameras are one hop ("camera_frame@occupancy"):
// the median of the per-camera medians, the largest p95, the samples sent and received.
nlohmann::json collect_hops(const std::vector<Child>& children) {
  struct Side {
    std::string host;
    std::vector<double> medians;
    double p95 = 0;
    long samples = 0;
    int topics = 0;
  };
  std::map<std::string, Side> in;              // role@reader
  std::map<std::string, std::string> writers;  // role -> writer host(s)
  std::map<std::string, long> sent;            // role -> samples written
  for (const auto& ch : children) {
    std::ifstream f(ch.report);
    if (!f) continue;  // a process that was killed writes none
    nlohmann::json r;
    try {
      f >> r;
    } catch (const std::exception&) {
      continue;
    }
    for (const auto& [unit, u] : r.items()) {
      if (!u.contains("endpoints")) continue;
      for (const auto& e : u["endpoints"]) {
        const std::string role = e.value("role", ""), dir = e.value("direction", "");
        if (role.empty() || role == "alarm") continue;
        if (dir == "out") {
          auto& w = writers[role];
          if (w.find(ch.host.empty() ? "local" : ch.host) == std::string::npos)
            w += (w.empty() ? "" : ",") + (ch.host.empty() ? std::string("local") : ch.host);
          sent[role] += e.value("samples", 0L);
          continue;
        }
        const std::string reader = ch.label.rfind("camera ", 0) == 0 ? "camera" : ch.label;
        auto& s = in[role + "@" + reader];
        const std::string host = ch.host.empty() ? "local" : ch.host;
        if (s.host.find(host) == std::string::npos) s.host += (s.host.empty() ? "" : ",") + host;
        s.samples += e.value("samples", 0L);
        ++s.topics;
        if (e.contains("latency_ms")) {
          s.medians.push_back(e["latency_ms"]["median"].get<double>());
          s.p95 = std::max(s.p95, e["latency_ms"]["p95"].get<double>());
        }
      }
    }
  }
  nlohmann::json hops = nlohmann::json::object();
  for (auto& [key, s] : in) {
    const std::string role = key.substr(0, key.find('@'));
    nlohmann::json h;
    h["role"] = role;
    h["reader"] = key.substr(key.find('@') + 1);
    h["reader_hosts"] = s.host;
    h["writer_hosts"] = writers.count(role) ? writers[role] : "";
    h["topics"] = s.topics;
    h["samples_received"] = s.samples;
    h["samples_sent"] = sent.count(role) ? sent[role] : 0;
    if (!s.medians.empty()) {
      std::sort(s.medians.begin(), s.medians.end());
      h["latency_median_ms"] = s.medians[s.medians.size() / 2];
      h["latency_p95_ms"] = s.p95;
    } else {
      h["latency_median_ms"] = nullptr;
      h["latency_p95_ms"] = nullptr;
    }
    hops[key] = h;
  }
  return hops;
}

// --join-cameras: per camera started while the cell ran, when (from the run's start) and on
// which host, and how long the occupancy builder took from its first frame to fusing it
// (join_ms, from its report; null: never fused).
nlohmann::json camera_joins_report(const CameraJoins& joins, const std::vector<Child>& children, TimeNs t0) {
  std::map<int, nlohmann::json> builder;  // camera id -> the occupancy builder's entry
  for (const auto& ch : children) {
    if (ch.label != "occupancy") continue;
    std::ifstream f(ch.report);
    nlohmann::json r;
    try {
      if (!f || !(f >> r)) continue;
    } catch (const std::exception&) {
      continue;  // a process killed while writing: no entry
    }
    for (const auto& [unit, u] : r.items())
      if (u.contains("component") && u["component"].contains("max_cameras"))
        for (const auto& cam : u["component"]["cameras"]) builder[cam["id"].get<int>()] = cam;
  }
  nlohmann::json out = nlohmann::json::array();
  for (const auto& [id, at] : joins.started) {
    std::string host;
    for (const auto& p : joins.pending)
      if (p.id == id) host = p.host;
    const auto b = builder.find(id);
    const std::size_t k = out.size();
    out.push_back({{"id", id},
                   {"host", host.empty() ? "local" : host},
                   {"started_s", ns_to_s(at - t0)},
                   {"seen_fused_s", k < joins.seen_fused.size() ? nlohmann::json(ns_to_s(joins.seen_fused[k] - t0))
                                                                : nlohmann::json(nullptr)},
                   {"join_ms", b != builder.end() ? b->second.value("join_ms", nlohmann::json()) : nlohmann::json()},
                   {"frames_uncalibrated", b != builder.end() ? b->second.value("frames_uncalibrated", 0L) : 0L},
                   {"seen_by_builder", b != builder.end()}});
  }
  return out;
}

// A process's CPU time so far (user and system, /proc/PID/stat), seconds; -1 if it is gone.
double process_cpu_s(pid_t pid) {
  std::ifstream f("/proc/" + std::to_string(pid) + "/stat");
  std::string text;
  if (!f || !std::getline(f, text)) return -1;
  const auto close = text.rfind(')');  // the command name may hold spaces
  if (close == std::string::npos) return -1;
  std::istringstream in(text.substr(close + 2));
  std::string field;
  unsigned long long utime = 0, stime = 0;
  for (int i = 3; i <= 15 && in >> field; ++i) {  // fields 14 and 15: utime, stime (clock ticks)
    if (i == 14) utime = std::stoull(field);
    if (i == 15) stime = std::stoull(field);
  }
  return static_cast<double>(utime + stime) / static_cast<double>(sysconf(_SC_CLK_TCK));
}

// The run as it went: when it ended, whether (and when) the fault was injected, what it was
// extended for.
struct Watched {
  TimeNs t0 = 0, until = 0, killed_at = 0, component_killed_at = 0, component_restarted_at = 0;
  TimeNs clock_stepped_at = 0;  // --step-clock: this process's clock just after its step
  TimeNs partition_at = 0, partition_end = 0;  // --partition: when control was cut from vision, and rejoined
  // each component process's CPU seconds at the belt's t = 0 and at the end (steady state)
  TimeNs cpu_from = 0, cpu_to = 0;
  std::map<std::string, std::pair<double, double>> cpu;
  std::string component_killed;
  std::string kill_waiting, component_kill_waiting;  // why a fault due was not injected yet
  const char* extended_for = nullptr;
};

// The start-up a secured cell of processes gets before the belt's t = 0 (run_demo).
constexpr double kSecureStartupS = 15;

// Samples the cell every 20 ms until `duration` (and the catch) is over or Ctrl-C, injecting
// the fault once its target has been seen live.
Watched watch_demo(Evaluator& eval, Clock& clock, const dds::ContractSet& contracts, double duration,
                   const KillPlan& kill, const ComponentKill& ckill, std::vector<Child>& children,
                   const HostCell* hosts, TimeNs eval_run_start, bool wait_for_catch = true,
                   CameraJoins* joins = nullptr) {
  Watched w;
  std::size_t joined = 0;  // cameras of `joins` started
  TimeNs last_join = 0;
  w.t0 = clock.now();
  auto cpu_snapshot = [&](bool first) {
    for (const auto& ch : children) {
      const double c = process_cpu_s(ch.pid);
      if (c < 0) continue;
      auto& [from, to] = w.cpu[ch.label];
      (first ? from : to) = c;
    }
    (first ? w.cpu_from : w.cpu_to) = clock.now();
  };
  bool announced_wait = false;
  std::optional<TimeNs> settle_deadline;
  double next_progress = 1.0;
  while (!g_stop) {
    sleep_s(0.02);
    eval.sample(clock.now());
    // the CPU window opens once every process is past its start-up: the belt's t = 0 and the
    // first track (cameras, occupancy and tracker all working), whichever is later
    if (!children.empty() && !w.cpu_from && clock.now() >= eval_run_start &&
        eval.samples_received(dds::topics::tracked_object()) > 0)
      cpu_snapshot(true);
    const double t = ns_to_s(clock.now() - w.t0);
    // the host's clock step: this process's at the time the component processes take theirs
    if (kill.step_at_s >= 0 && !w.clock_stepped_at && clock.now() >= eval_run_start + s_to_ns(kill.step_at_s)) {
      if (auto* steady = dynamic_cast<SteadyClock*>(&clock)) steady->inject_step(ms_to_ns(kill.step_ms));
      w.clock_stepped_at = clock.now();
      std::cout << "  stepped the clock by " << kill.step_ms << " ms at " << t << " s (every process of the cell)\n";
    }
    // A fault is injected only into a camera seen live: its frames here, and a frame set the
    // occupancy builder fused from every camera, so a lease exists that can expire.
    if (kill.id >= 0 && !w.killed_at && t >= kill.at_s) {
      const bool live = eval.frames_received(kill.id) > 0 && eval.last_set_from_every_camera().has_value();
      w.kill_waiting = eval.frames_received(kill.id) == 0
                           ? "camera " + std::to_string(kill.id) + "'s frames were never received"
                           : "no frame set had come from every camera (the occupancy builder's lease on camera " +
                                 std::to_string(kill.id) + " could not run out)";
      if (!live && !announced_wait) {
        std::cout << "  waiting for camera " << kill.id << "'s frames to reach the occupancy builder before the kill\n";
        announced_wait = true;
      }
      for (auto& ch : children)
        if (live && ch.label == "camera " + std::to_string(kill.id)) {
          ::kill(ch.pid, SIGKILL);
          w.killed_at = clock.now();
          std::cout << "  killed camera " << kill.id << " (pid " << ch.pid << ") at " << t << " s, after "
                    << eval.frames_received(kill.id) << " of its frames were received\n";
        }
    }
    // a component is killed only once its output has been seen live and the robot follows (its
    // supervisor runs and the tool moves)
    if (!ckill.name.empty() && !w.component_killed_at && t >= ckill.at_s) {
      const bool seen = eval.samples_received(ckill.live_topic) > 0;
      const std::string not_following = seen ? eval.why_not_following(100 * kNsPerMs) : std::string();
      const bool live = seen && not_following.empty();
      if (!seen)
        w.component_kill_waiting = ckill.name + "'s output (" + ckill.live_topic + ") was never seen live";
      else if (!not_following.empty())
        w.component_kill_waiting = "the robot was not following at the time: " + not_following;
      for (auto& ch : children)
        if (live && ch.label == ckill.name) {
          ::kill(ch.pid, SIGKILL);
          w.component_killed_at = clock.now();
          w.component_killed = ckill.name;
          std::cout << "  killed " << ckill.name << " (pid " << ch.pid << ") at " << t << " s, after "
                    << eval.samples_received(ckill.live_topic) << " samples on " << ckill.live_topic << "\n";
          if (ckill.restart && !ch.args.empty()) {
            ::waitpid(ch.pid, nullptr, 0);  // gone before its successor starts
            ch.pid = spawn(self_path(), ch.args);
            w.component_restarted_at = clock.now();
            std::cout << "  started " << ckill.name << " again (pid " << ch.pid << ") at "
                      << ns_to_s(clock.now() - w.t0) << " s\n";
          }
          break;
        }
    }
    // a partition is cut once the robot follows (its supervisor runs and the tool moves), and
    // restored after its length; the run then goes on long enough to resume
    if (hosts && hosts->partition_s > 0) {
      if (!w.partition_at && t >= hosts->partition_at_s && eval.robot_following(100 * kNsPerMs)) {
        hosts->net->set_partition("control", "vision", true);
        w.partition_at = clock.now();
        std::cout << "  cut control from vision at " << t << " s for " << hosts->partition_s << " s\n";
      } else if (w.partition_at && !w.partition_end && clock.now() - w.partition_at >= s_to_ns(hosts->partition_s)) {
        hosts->net->set_partition("control", "vision", false);
        w.partition_end = clock.now();
        std::cout << "  control and vision joined again at " << t << " s\n";
      }
    }
    // cameras that plug in: the first once the fusion's detections come, each next one once
    // the previous is counted in the detections and `every_s` has passed
    if (joins && joins->seen_fused.size() < joined &&
        eval.cameras_in_newest_set() >= joins->base_cameras + static_cast<int>(joined)) {
      joins->seen_fused.push_back(clock.now());
      std::cout << "  camera " << joins->pending[joined - 1].id << " fused (detections from "
                << eval.cameras_in_newest_set() << " cameras) at " << t << " s\n";
    }
    if (joins && joined < joins->pending.size() && joins->seen_fused.size() == joined &&
        eval.samples_received(dds::topics::object_detections()) > 0 &&
        clock.now() - std::max(last_join, w.t0) >= s_to_ns(joins->every_s)) {
      const auto& j = joins->pending[joined++];
      const pid_t pid = spawn(self_path(), j.args, j.netns, j.env);
      children.push_back({"camera " + std::to_string(j.id), pid, j.host, j.report});
      last_join = clock.now();
      joins->started.emplace_back(j.id, last_join);
      std::cout << "  started camera " << j.id << (j.host.empty() ? "" : " on " + j.host) << " at " << t
                << " s (no config of the pipeline lists it)\n";
    }
    if (t >= next_progress) {
      std::cout << "  [" << std::fixed << std::setprecision(1) << t << " s] " << eval.progress() << "\n" << std::flush;
      next_progress += 1.0;
    }
    if (t < duration) continue;
    // every camera to join is started and counted in the detections (up to another two
    // `duration`s; one not fused by then is reported with join_ms null)
    if (joins && joins->seen_fused.size() < joins->pending.size()) {
      if (t < 3 * duration) continue;
      std::cout << "  " << joins->pending.size() - joins->seen_fused.size()
                << " of the cameras to join were not counted in the detections by " << 3 * duration << " s\n";
    }
    // a component kill waits (up to another `duration`) for the robot to follow, and the run
    // then lasts until the arm has had twice the time to come to rest that the contracts allow
    if (!ckill.name.empty() && !w.component_killed_at && t < 2 * duration) continue;
    if (w.component_killed_at && clock.now() - w.component_killed_at < ckill.settle) continue;
    // a partition waits (up to another `duration`) for the robot to follow, then for the link
    // to return and the cell to have had partition_settle to rediscover and resume
    if (hosts && hosts->partition_s > 0) {
      if (!w.partition_at && t < 2 * duration) continue;
      if (w.partition_at && (!w.partition_end || clock.now() - w.partition_end < hosts->partition_settle)) continue;
    }
    // The run ends after `duration`, but not in the middle of the catch: a cell whose
    // processes started late (--processes) or a slow machine gets up to another `duration`
    // for the touchdown, then up to 3 Δf (the contract's motion lag) for the arm to come to
    // rest so that Δf is measured. Both are reported.
    if (!wait_for_catch) break;
    const bool down = eval.touched_down();
    // a restarted component takes the catch up again: it gets another `duration` for it
    if (!down && t < (w.component_restarted_at ? 3 : 2) * duration &&
        (!w.component_killed_at || w.component_restarted_at)) {
      if (!w.extended_for) std::cout << "  waiting for the touchdown (up to " << duration << " s more)\n";
      w.extended_for = "touchdown";
      continue;
    }
    if (down && !eval.settled_after_touchdown()) {
      if (!settle_deadline) {
        settle_deadline = clock.now() + ms_to_ns(3 * contracts.number("alter_command", "manyeyes.motion_lag_ms"));
        w.extended_for = w.extended_for ? "touchdown_and_rest" : "rest";
        std::cout << "  waiting for the arm to come to rest after the touchdown (Δf)\n";
      }
      if (clock.now() < *settle_deadline) continue;
    }
    break;
  }
  if (w.cpu_from) cpu_snapshot(false);
  w.until = clock.now();
  return w;
}

void report_fault(nlohmann::json& report, const Evaluator& eval, const dds::ContractSet& contracts,
                  const dds::RunContext& run, const KillPlan& kill, const Watched& w) {
  if (kill.id >= 0 && !w.killed_at) {
    report["fault"]["killed_camera"] = kill.id;
    report["fault"]["not_injected"] =
        w.kill_waiting.empty() ? "the run ended at " + std::to_string(ns_to_s(w.until - w.t0)) +
                                     " s, before the kill's time " + std::to_string(kill.at_s) + " s"
                               : w.kill_waiting + " from " + std::to_string(kill.at_s) + " s to the run's end (" +
                                     std::to_string(eval.frames_received(kill.id)) + " of its frames received here)";
  }
  if (!w.killed_at) return;
  report["fault"]["killed_camera"] = kill.id;
  report["fault"]["frames_before_kill"] = eval.frames_received(kill.id);
  report["fault"]["killed_at_s"] = ns_to_s(w.killed_at - run.run_start);
  const auto alarm = eval.first_alarm(dds::alarm_kind::kLivelinessChanged, w.killed_at);
  report["fault"]["liveliness_alarm_after_ms"] =
      alarm ? nlohmann::json(ns_to_ms(*alarm - w.killed_at)) : nlohmann::json(nullptr);
  report["fault"]["lease_ms"] = contracts.role("camera_frame").reader.lease_ms;
  report["fault"]["detections_after"] = eval.detections_after(w.killed_at);
  report["fault"]["seconds_after"] = ns_to_s(w.until - w.killed_at);
}

// safety.stale_stop: what the robot did after the component was killed, against the bound.
void report_stale_stop(nlohmann::json& report, const Evaluator& eval, const dds::ContractSet& contracts,
                       const dds::RunContext& run, const ComponentKill& ckill, const Watched& w) {
  if (ckill.name.empty()) return;
  nlohmann::json s;
  s["killed"] = ckill.name;
  if (!w.component_killed_at) {
    s["not_injected"] = w.component_kill_waiting.empty()
                            ? "the run ended at " + std::to_string(ns_to_s(w.until - w.t0)) + " s, before the kill's time " +
                                  std::to_string(ckill.at_s) + " s"
                            : w.component_kill_waiting + " (from " + std::to_string(ckill.at_s) +
                                  " s, the kill's time, to the run's end)";
    report["safety"]["stale_stop"] = s;
    return;
  }
  // with --restart the stop is judged until the new component's first Alter (then it moves again)
  const SupervisorTiming sup = dds::supervisor_timing(contracts, run.cell.robot, run.cell.source_file, true);
  TimeNs first_new = 0;  // none
  if (ckill.restart && ckill.name == "commander" && w.component_restarted_at)
    if (const auto f = eval.first_alter_from_new_writer(w.component_restarted_at)) first_new = *f;
  s.update(eval.stale_stop(w.component_killed_at, first_new ? first_new : std::numeric_limits<TimeNs>::max()));
  s["killed_at_s"] = ns_to_s(w.component_killed_at - run.run_start);
  // what may still be in flight when the process dies: the watched input's transport (its
  // latency budget), and for the occupancy builder a detection set the tracker fuses at its
  // next tick (Δq)
  const std::string role =
      ckill.feeds == WatchedInput::kAlterStream ? ports::kAlterCommand.role : ports::kTrackedObject.role;
  TimeNs upstream = ms_to_ns(contracts.role(role).reader.latency_budget_ms);
  if (ckill.name == "occupancy") upstream += contracts.role(ports::kTrackedObject.role).period();
  const StopBound b = stop_bound(dds::supervisor_timing(contracts, run.cell.robot, run.cell.source_file, true),
                                 dds::alter_step(contracts, run.cell), ckill.feeds, upstream);
  s["upstream_ms"] = b.upstream_ms;
  s["watched_input"] = b.input;
  s["bound_ms"] = b.time_ms;
  s["bound_distance_m"] = b.distance_m;
  s["d_m"] = b.max_step_m;
  s["within_bound"] =
      s["at_rest_after_ms"].get<double>() <= b.time_ms && s["max_step_m"].get<double>() <= b.max_step_m * (1 + 1e-9);
  if (ckill.restart) {
    // --restart: the new process, and the robot taking it up. The robot's supervisor runs again
    // once every input has been fresh for resume_after (its one lease for moving again), seen at
    // its next Δc tick: the commander's Alter counts are per writer, so nothing else waits
    nlohmann::json r;
    r["restarted_at_s"] = w.component_restarted_at ? nlohmann::json(ns_to_s(w.component_restarted_at - run.run_start))
                                                    : nlohmann::json(nullptr);
    r["lease_ms"] = ns_to_ms(sup.resume_after + sup.dc);
    const TimeNs first = first_new;
    const TimeNs running = first ? eval.supervisor_running_after(first - sup.dc).value_or(0) : 0;
    const TimeNs moving = first ? eval.tool_moving_again(w.component_killed_at, first).value_or(0) : 0;
    r["first_alter_s"] = first ? nlohmann::json(ns_to_s(first - run.run_start)) : nlohmann::json(nullptr);
    r["running_after_first_alter_ms"] = running ? nlohmann::json(ns_to_ms(running - first)) : nlohmann::json(nullptr);
    r["tool_moving_after_first_alter_ms"] = moving ? nlohmann::json(ns_to_ms(moving - first)) : nlohmann::json(nullptr);
    r["resumed_within_lease"] = running != 0 && running - first <= sup.resume_after + sup.dc;
    r["caught"] = eval.touched_down();
    nlohmann::json writers = nlohmann::json::array();
    for (const TimeNs t : eval.alter_writers_first()) writers.push_back(ns_to_s(t - run.run_start));
    r["alter_writers_first_s"] = writers;
    s["restart"] = r;
  }
  report["safety"]["stale_stop"] = s;
}

// Ends the component processes; those that did not exit cleanly (but the killed camera).
int end_children(std::vector<Child>& children, const KillPlan& kill, const Watched& w) {
  for (auto& ch : children) ::kill(ch.pid, SIGTERM);
  int failed = 0;
  for (auto& ch : children) {
    int status = 0;
    waitpid(ch.pid, &status, 0);
    const bool killed = (w.killed_at && ch.label == "camera " + std::to_string(kill.id)) ||
                        (w.component_killed_at && ch.label == w.component_killed);
    if (!killed && !(WIFEXITED(status) && WEXITSTATUS(status) == 0)) {
      std::cerr << "component process " << ch.label << " exited abnormally (status " << status << ")\n";
      ++failed;
    }
  }
  return failed;
}

// The count an nftables table's counter rule shows ("counter packets N bytes M"), 0 if none.
long nft_counter(const std::string& netns, const std::string& table) {
  FILE* p = popen(("ip netns exec " + netns + " nft list table ip " + table + " 2>/dev/null").c_str(), "r");
  if (!p) return 0;
  std::string text;
  char buf[256];
  while (fgets(buf, sizeof buf, p)) text += buf;
  pclose(p);
  long n = 0;
  for (std::size_t at = text.find("packets "); at != std::string::npos; at = text.find("packets ", at + 1))
    n += std::atol(text.c_str() + at + 8);
  return n;
}

// network_faults.clock_offset: the clock_offset alarms the cell raised, and which of them
// named the offset host by its address.
nlohmann::json clock_offset_report(const HostCell& hosts, const Evaluator& eval, const std::vector<Child>& children) {
  nlohmann::json j;
  j["host"] = hosts.offset_host;
  j["offset_ms"] = hosts.offset_ms;
  const std::string address = hosts.net->address(hosts.offset_host);
  j["address"] = address;
  const auto alarms = eval.alarms_of_kind(dds::alarm_kind::kClockOffset.name);
  long naming = 0;
  std::set<std::string> sources;
  std::optional<double> first_s;
  for (const auto& a : alarms) {
    if (a.detail.find(" at " + address + " ") == std::string::npos) continue;
    ++naming;
    sources.insert(a.source);
    if (!first_s || a.at_s < *first_s) first_s = a.at_s;
  }
  j["alarms"] = static_cast<long>(alarms.size());
  j["alarms_naming_the_host"] = naming;
  j["raised_by"] = sources;
  j["first_at_s"] = first_s ? nlohmann::json(*first_s) : nlohmann::json(nullptr);
  j["example"] = alarms.empty() ? nlohmann::json(nullptr) : nlohmann::json(alarms.front().detail);
  j["detected"] = naming > 0;
  // the declared reaction (hold), as the robot's supervisor counted it (its component report)
  long holds = 0;
  for (const auto& ch : children) {
    if (ch.label != "robot") continue;
    std::ifstream f(ch.report);
    nlohmann::json r;
    try {
      if (f) f >> r;
    } catch (const std::exception&) {
    }
    const auto key = std::string("hold ") + dds::alarm_kind::kClockOffset.name;
    if (r.contains("robot") && r["robot"].contains("component") && r["robot"]["component"].contains("supervisor"))
      holds = r["robot"]["component"]["supervisor"].value("reactions", nlohmann::json::object()).value(key, 0L);
  }
  j["supervisor_holds"] = holds;
  return j;
}

// The report's cell of hosts (docs/run-report.md, "hosts"): the layout, the hops beside a
// single-host run's, and what the network faults did.
void report_hosts(nlohmann::json& report, const HostCell& hosts, const Evaluator& eval,
                  const dds::ContractSet& contracts, const dds::RunContext& run, const Watched& w,
                  const std::vector<Child>& children) {
  report["discovery"] = hosts.discovery_server ? "server" : "multicast";
  if (hosts.discovery_server) report["discovery_server"] = hosts.net->discovery_server();
  report["firewall"] = hosts.firewall;
  nlohmann::json layout = nlohmann::json::array();
  for (const auto& h : hosts.plan) {
    nlohmann::json procs = nlohmann::json::array();
    for (const auto& p : h.processes) procs.push_back(p[1] == "cameras" ? "camera " + p[3] : p[1]);
    layout.push_back({{"host", h.name}, {"address", hosts.net->address(h.name)}, {"processes", procs}});
  }
  layout.push_back({{"host", HostNet::kMonitor},
                    {"address", hosts.net->address(HostNet::kMonitor)},
                    {"processes", hosts.discovery_server ? nlohmann::json{"evaluator", "discovery server"}
                                                         : nlohmann::json{"evaluator"}}});
  report["host_layout"] = layout;
  if (!hosts.baseline.empty()) {
    std::ifstream f(hosts.baseline);
    nlohmann::json b;
    if (!f)
      throw InputError(hosts.baseline, "(file)", "(unreadable)", "a run report of a single-host demo --processes");
    try {
      f >> b;
    } catch (const std::exception&) {
      throw InputError(hosts.baseline, "(json)", "(does not parse)", "a run report (report.json)");
    }
    if (!b.contains("hops") || b.value("hosts", 0) != 1)
      throw InputError(hosts.baseline, "hops", "(missing, or not a single-host run)",
                       "the report of `manyeyes demo --processes` (it has hops and hosts: 1)");
    report["baseline"] = {{"report_file", hosts.baseline}, {"hops", b["hops"]}};
  }
  if (hosts.loss_percent > 0) {
    nlohmann::json loss;
    loss["percent"] = hosts.loss_percent;
    long dropped = 0;
    for (const auto& h : hosts.plan)
      if (h.name.rfind("cameras", 0) == 0) dropped += nft_counter(hosts.net->netns(h.name), "manyeyes_loss");
    loss["datagrams_dropped"] = dropped;
    const auto& hop = report["hops"].value("camera_frame@occupancy", nlohmann::json::object());
    const long sent = hop.value("samples_sent", 0L), received = hop.value("samples_received", 0L);
    loss["frames_sent"] = sent;
    loss["frames_received_by_occupancy"] = received;
    loss["frames_lost"] = sent - received;
    loss["frames_lost_percent"] = sent > 0 ? 100.0 * static_cast<double>(sent - received) / sent : 0.0;
    loss["sample_lost_alarms"] = report["alarms"].value(dds::alarm_kind::kSampleLost.name, 0L);
    report["network_faults"]["loss"] = loss;
  }
  if (!hosts.offset_host.empty()) report["network_faults"]["clock_offset"] = clock_offset_report(hosts, eval, children);
  if (hosts.partition_s > 0) {
    nlohmann::json p;
    p["between"] = {"control", "vision"};
    p["length_s"] = hosts.partition_s;
    p["injected"] = w.partition_at != 0;
    if (w.partition_at) {
      p["cut_at_s"] = ns_to_s(w.partition_at - run.run_start);
      p["restored_at_s"] = w.partition_end ? nlohmann::json(ns_to_s(w.partition_end - run.run_start)) : nullptr;
      // the arm while the link was down (it moves again once the cell resumes)
      const nlohmann::json stop = eval.stale_stop(w.partition_at, w.partition_end ? w.partition_end : w.until);
      for (const char* k :
           {"supervisor_stopped", "stop_started_after_ms", "stop_cause", "at_rest_after_ms", "max_step_m"})
        p[k] = stop[k];
      p["moving_at_cut"] = stop["moving_at_kill"];
      // the bound of a stale track (the tracker's output stops reaching control): its lease,
      // Δc, Paul's stop, plus the transport of what was in flight
      const StopBound b = stop_bound(dds::supervisor_timing(contracts, run.cell.robot, run.cell.source_file, true),
                                     dds::alter_step(contracts, run.cell), WatchedInput::kTrack,
                                     ms_to_ns(contracts.role(ports::kTrackedObject.role).reader.latency_budget_ms));
      p["bound_ms"] = b.time_ms;
      p["at_rest_within_bound"] = stop["at_rest_after_ms"].get<double>() <= b.time_ms;
      // the supervisor's first return to running after the link came back
      p["resumed_after_restore_s"] = nullptr;
      if (w.partition_end) {
        const double restored = ns_to_s(w.partition_end - run.run_start);
        for (const auto& c : eval.supervisor_report().value("changes", nlohmann::json::array()))
          if (c["at_s"].is_number() && c["at_s"].get<double>() >= restored && c["state"] == "running") {
            p["resumed_after_restore_s"] = c["at_s"].get<double>() - restored;
            break;
          }
      }
    }
    report["network_faults"]["partition"] = p;
  }
}

// The measured cell state the run used, as its page shows it (report.json
// calibration_summary and collage_summary: the setup reports' figures).
void add_setup_summaries(nlohmann::json& report, const Common& c) {
  for (const auto& [key, file] :
       {std::pair<std::string, std::string>{"calibration_summary", c.calibration + "/calibration_report.json"},
        {"collage_summary", c.collage + "/collage_report.json"}}) {
    std::ifstream in(file);
    if (!in) continue;
    const nlohmann::json j = nlohmann::json::parse(in, nullptr, false);
    if (!j.is_discarded()) report[key] = report::scalar_view(j);
  }
}

// One run of the cell (in one process or one per component); returns its report, written to
// <run dir>/report.json. `intrusion`: the run has an intruder, and the report's
// safety.intrusion measures the stop against S_p with these figures.
nlohmann::json run_demo(const Common& c, const dds::ContractSet& contracts, dds::RunContext run,
                        dds::RunContext pipeline_run, double duration, bool processes, const KillPlan& kill,
                        const ComponentKill& ckill, const std::optional<FieldWatch>& intrusion,
                        HostCell* hosts = nullptr, CameraJoins* joins = nullptr) {
  SteadyClock clock;
  fs::create_directories(run.run_dir);
  if (hosts) {
    // the evaluator watches from a host of its own, over UDP like every other
    hosts->net->enter(HostNet::kMonitor);
    dds::set_transport(dds::Transport::kUdp);
    if (const std::string ds = hosts->net->discovery_server(); !ds.empty())
      setenv("ROS_DISCOVERY_SERVER", ds.c_str(), 1);
    if (hosts->loss_percent > 0)
      for (const auto& h : hosts->plan)
        if (h.name.rfind("cameras", 0) == 0) hosts->net->set_loss(h.name, hosts->loss_percent);
    processes = true;
  }
  // in one process the belt starts once the components are built (InProcessCell); component
  // processes build theirs after the world's t = 0 they are given
  InProcessCell local;
  // Under DDS Security every pair of participants authenticates (PKI-DH) and exchanges keys
  // before data flows: 8-11 s for the cell's 14 participants on 2 cores (measured here), so the
  // belt's t = 0 is that much later (the object waits at its start until then) and the run as
  // long.
  const double secure_startup_s = processes && !c.secure.empty() ? kSecureStartupS : 0;
  duration += secure_startup_s;
  if (processes)
    run.run_start = clock.now() + s_to_ns(secure_startup_s);
  else
    local.build(contracts, c.domain, clock, run, &pipeline_run);
  dds::Node eval_node("evaluator", contracts, c.domain, clock);
  // a Foxglove bridge beside the cell, on its own participant like any other viewer
  std::unique_ptr<dds::Node> bridge_node;
  std::unique_ptr<Bridge> bridge;
  if (c.bridge_port >= 0) {
    BridgeOptions bo;
    bo.server.port = c.bridge_port;
    bridge_node = std::make_unique<dds::Node>("bridge", contracts, c.domain, clock);
    bridge = std::make_unique<Bridge>(*bridge_node, run.cell, bo);
    bridge_node->start();
    bridge->start();
    std::cout << "Foxglove bridge: ws://localhost:" << bridge->port() << " (docs/viewing.md)" << std::endl;
  }
  if (hosts) hosts->partition_settle = 2 * eval_node.participant_lease() + s_to_ns(run.cell.robot.protective_clear_s);
  const HostStallMonitor host_stalls;  // pauses of the machine, told apart from the cell's misses
  Evaluator eval(eval_node, run, Evaluator::kDefaultWarmup, &host_stalls);
  eval_node.start();
  std::vector<Child> children;
  if (processes)
    children = spawn_components(c, run, hosts, joins);
  else
    local.start();
  std::cout << "running the catch scenario for " << duration << " s (run directory " << run.run_dir << ")\n";
  const Watched w =
      watch_demo(eval, clock, contracts, duration, kill, ckill, children, hosts, run.run_start, !intrusion, joins);
  eval.close();
  nlohmann::json report = eval.report_at(w.until);
  report["run_extended"] =
      w.extended_for ? nlohmann::json{{"for", w.extended_for}, {"beyond_s", ns_to_s(w.until - w.t0) - duration}}
                     : nlohmann::json(nullptr);
  report_fault(report, eval, contracts, run, kill, w);
  report["safety"]["supervisor"] = eval.supervisor_report();
  report_stale_stop(report, eval, contracts, run, ckill, w);
  if (kill.step_at_s >= 0) {
    // --step-clock: who alarmed the step, and what the robot's supervisor did after it (its
    // declared reaction holds it for resume_after; periodic tasks never stall)
    nlohmann::json cs;
    cs["step_ms"] = kill.step_ms;
    cs["at_s"] = kill.step_at_s;
    cs["stepped"] = w.clock_stepped_at != 0;
    if (w.clock_stepped_at) {
      // stamps from either side of a step do not compare: any clock_step alarm of the run
      cs["alarmed"] = eval.first_alarm(dds::alarm_kind::kClockStep.name, 0).has_value();
      nlohmann::json after = nlohmann::json::array();
      for (const auto& ch : report["safety"]["supervisor"].value("changes", nlohmann::json::array()))
        if (!ch["at_s"].is_null() && ch["at_s"].get<double>() >= ns_to_s(w.clock_stepped_at - run.run_start) - 0.5)
          after.push_back(ch);
      cs["supervisor_after"] = after;
      cs["caught"] = report.value("caught", false);
    }
    report["safety"]["clock_step"] = cs;
  }
  if (intrusion) report["safety"]["intrusion"] = eval.intrusion_report(intrusion->timing, intrusion->geometry);
  if (processes) {
    report["component_process_failures"] = end_children(children, kill, w);
    report["hops"] = collect_hops(children);
    if (joins && joins->every_s > 0) report["camera_joins"] = camera_joins_report(*joins, children, w.t0);
    report["participant_lease_ms"] = ns_to_ms(eval_node.participant_lease());
    // CPU per component process from the belt's t = 0 to the end (the camera processes summed)
    nlohmann::json cpu = nlohmann::json::object();
    const double window = ns_to_s(w.cpu_to - w.cpu_from);
    for (const auto& [label, use] : w.cpu) {
      if (window <= 0 || use.second < use.first) continue;
      const std::string key = label.rfind("camera ", 0) == 0 ? "cameras" : label;
      cpu[key] = cpu.value(key, 0.0) + (use.second - use.first) / window;
    }
    report["process_cpu_per_s"] = cpu;
    report["process_cpu_window_s"] = window;
    report["hosts"] = hosts ? static_cast<int>(hosts->plan.size()) : 1;
    report["transport"] = dds::transport_name(dds::transport());
    if (hosts) report_hosts(report, *hosts, eval, contracts, run, w, children);
  } else {
    local.halt();  // nothing is published after this: the counts are final
    report["components"] = local.report();
    local.stop();
  }
  if (bridge) {
    bridge_node->stop();
    bridge->stop();
    report["bridge"] = bridge->report();
  }
  const std::string map_path = run.run_dir + "/final_map.bt";
  report["map_file"] = eval.write_map(map_path) ? nlohmann::json(map_path) : nlohmann::json(nullptr);
  eval_node.stop();
  const std::string report_path = run.run_dir + "/report.json";
  report["report_file"] = report_path;
  report["secure"] = !c.secure.empty();
  if (secure_startup_s > 0) report["secure_startup_s"] = secure_startup_s;
  if (!c.secure.empty()) report["security_dir"] = c.secure;
  report["calibration_dir"] = c.calibration;
  report["collage_dir"] = c.collage;
  if (!c.pipeline_config.empty()) report["pipeline_config"] = c.pipeline_config;
  add_setup_summaries(report, c);
  write_json(report_path, report);
  report::write_run_page(report_path, report);
  return report;
}

// The seeded entry path of intruder run `seed`: from beyond one side of the protective field
// (the -y or +y side, or the +x side in front of the belt) towards the belt, entering while the
// robot follows the object.
IntruderSpec intruder_path(const CellConfig& cell, unsigned seed) {
  std::mt19937 rng(seed * 7919u + 3u);
  std::uniform_real_distribution<double> u(0, 1);
  IntruderSpec i = cell.intruder;  // speed, size, dwell: the config's (or the defaults)
  i.set = true;
  const double margin = 0.35;  // it starts this far outside the field
  const auto& lo = cell.field.bounds_min;
  const auto& hi = cell.field.bounds_max;
  const int side = static_cast<int>(seed % 3);
  if (side == 2) {  // +x, in front of the belt
    const double y0 = -0.6 + 1.2 * u(rng), y1 = -0.4 + 0.8 * u(rng);
    i.from = Vec3(hi.x() + margin, y0, 0);
    i.to = Vec3(cell.occupancy.bounds_max.x() + 0.1, y1, 0);
  } else {
    const double sign = side == 0 ? -1 : 1;
    const double x0 = 0.4 + 1.0 * u(rng), x1 = 0.5 + 0.8 * u(rng);
    i.from = Vec3(x0, sign * (std::max(-lo.y(), hi.y()) + margin), 0);
    i.to = Vec3(x1, sign * (std::max(-cell.occupancy.bounds_min.y(), cell.occupancy.bounds_max.y()) + 0.05), 0);
  }
  i.bottom_z_m = 0.2 + 0.2 * u(rng);
  i.enter_s = 2.0 + 1.0 * u(rng);
  return i;
}

// --hosts and the network options that need it.
struct HostOptions {
  int hosts = 0;  // 0: this host only
  bool discovery_server = false, firewall = false;
  int mtu = 9000;
  double loss_percent = 0;
  std::string partition, baseline, clock_offset;
};

std::unique_ptr<HostCell> make_host_cell(const HostOptions& o, const Common& c, const dds::RunContext& run) {
  auto needs_hosts = [&](const char* option, bool given) {
    if (given && o.hosts == 0) throw InputError(option, "value", "(given)", "needs --hosts N");
  };
  needs_hosts("--discovery-server", o.discovery_server);
  needs_hosts("--firewall", o.firewall);
  needs_hosts("--loss", o.loss_percent > 0);
  needs_hosts("--partition", !o.partition.empty());
  needs_hosts("--baseline", !o.baseline.empty());
  needs_hosts("--clock-offset", !o.clock_offset.empty());
  if (o.hosts == 0) return nullptr;
  auto cell = std::make_unique<HostCell>();
  std::vector<int> ids;
  for (const auto& cam : run.cell.cameras) ids.push_back(cam.id);
  cell->plan = host_layout(o.hosts, ids);
  cell->discovery_server = o.discovery_server;
  cell->firewall = o.firewall;
  cell->loss_percent = o.loss_percent;
  cell->baseline = o.baseline;
  if (!o.partition.empty()) {
    const auto [len, at] = parse_target_at(o.partition, "--partition", "SECONDS@AT, e.g. 1.0@3.0");
    try {
      std::size_t used = 0;
      cell->partition_s = std::stod(len, &used);
      if (used != len.size() || !(cell->partition_s > 0 && cell->partition_s <= 60)) throw std::invalid_argument(len);
    } catch (const std::exception&) {
      throw InputError("--partition", "seconds", len, "a length of 0 to 60 s");
    }
    cell->partition_at_s = at;
    if (o.hosts < 3)
      throw InputError("--partition", "--hosts", std::to_string(o.hosts), "3 or more (control and vision apart)");
  }
  std::vector<std::string> names;
  for (const auto& h : cell->plan) names.push_back(h.name);
  if (!o.clock_offset.empty()) {
    const auto eq = o.clock_offset.find('=');
    std::string known;
    for (const auto& n : names) known += (known.empty() ? "" : ", ") + n;
    if (eq == std::string::npos || std::find(names.begin(), names.end(), o.clock_offset.substr(0, eq)) == names.end())
      throw InputError("--clock-offset", "host", o.clock_offset.substr(0, eq), "HOST=MS with HOST one of " + known);
    cell->offset_host = o.clock_offset.substr(0, eq);
    try {
      std::size_t used = 0;
      const std::string ms = o.clock_offset.substr(eq + 1);
      cell->offset_ms = std::stod(ms, &used);
      if (used != ms.size() || !(std::abs(cell->offset_ms) <= 10000)) throw std::invalid_argument(ms);
    } catch (const std::exception&) {
      throw InputError("--clock-offset", "milliseconds", o.clock_offset.substr(eq + 1), "-10000 to 10000");
    }
  }
  HostNetOptions net;
  net.mtu = o.mtu;
  net.firewall = o.firewall;
  net.discovery_server = o.discovery_server;
  net.rules_dir = run.run_dir;
  cell->net = std::make_unique<HostNet>(c.domain, names, net);
  std::cout << "a cell of " << o.hosts << " hosts (network namespaces on a bridge, MTU " << o.mtu << ", "
            << (o.discovery_server ? "a discovery server" : "multicast discovery")
            << (o.firewall ? ", nftables with docs/deployment.md's ports" : "") << "):\n"
            << cell->net->describe();
  return cell;
}

int cmd_demo(const Common& c, double duration, bool processes, const std::string& kill_camera,
             const std::string& kill_component, const std::string& restart_component, bool intruder, int runs,
             unsigned seed, const HostOptions& ho, double join_every_s) {
  install_signals();
  const auto contracts = dds::ContractSet::load(c.qos);
  dds::RunContext run{
      load_cell_config(c.config), c.out.empty() ? default_run_dir() : c.out, {}, 0, "", c.calibration, c.collage};
  // the pipeline (occupancy, tracker, commander) may get a config without the simulator's
  // camera placements: it needs only what the cameras measured
  dds::RunContext pipeline_run = run;
  if (!c.pipeline_config.empty()) pipeline_run.cell = load_cell_config(c.pipeline_config);
  if (duration <= 0) duration = run.cell.demo_duration_s;
  if (intruder && processes)
    throw InputError("--intruder", "value", "with --processes", "runs in one process (leave out --processes)");
  if (intruder && !run.cell.field.enabled)
    throw InputError(c.config, "protective_field.enabled", "false",
                     "true: the intruder demo measures the field's stop");
  if (!intruder && runs != 1) throw InputError("--runs", "value", std::to_string(runs), "1 without --intruder");
  CameraJoins joins;
  joins.every_s = join_every_s;
  if (join_every_s > 0) {
    if (!processes && ho.hosts == 0)
      throw InputError("--join-cameras", "value", std::to_string(join_every_s),
                       "needs --processes or --hosts (a process per camera to start)");
    std::set<int> listed;
    for (const auto& cam : pipeline_run.cell.cameras) listed.insert(cam.id);
    joins.base_cameras = static_cast<int>(listed.size());
    for (const auto& cam : run.cell.cameras)
      if (!listed.count(cam.id)) joins.ids.insert(cam.id);
    if (joins.ids.empty())
      throw InputError("--join-cameras", "--pipeline-config", c.pipeline_config.empty() ? "(none)" : c.pipeline_config,
                       "a pipeline config listing fewer cameras than --config (the others are the ones that join)");
    if (static_cast<int>(run.cell.cameras.size()) > pipeline_run.cell.occupancy.max_cameras)
      throw InputError(c.pipeline_config, "occupancy.max_cameras",
                       std::to_string(pipeline_run.cell.occupancy.max_cameras),
                       "at least the " + std::to_string(run.cell.cameras.size()) + " cameras of " + c.config);
  }
  KillPlan kill = parse_kill(kill_camera, processes);
  if (!c.clock_step.empty()) std::tie(kill.step_at_s, kill.step_ms) = parse_clock_step(c.clock_step, "--step-clock");
  if (!kill_component.empty() && !restart_component.empty())
    throw InputError("--restart", "value", restart_component, "not with --kill: one component fault a run");
  const ComponentKill ckill = restart_component.empty()
                                  ? parse_component_kill(kill_component, processes)
                                  : parse_component_kill(restart_component, processes, "--restart");
  if (ho.hosts && intruder) throw InputError("--intruder", "value", "with --hosts", "runs on one host");
  if (ho.hosts && c.bridge_port >= 0)
    throw InputError("--bridge", "value", std::to_string(c.bridge_port),
                     "not with --hosts: the demo watches from the monitor host's network namespace, which no viewer "
                     "outside reaches; run `manyeyes bridge --transport udp` on a host of the cell (docs/viewing.md)");
  if (ho.hosts && (kill.id >= 0 || !ckill.name.empty()))
    throw InputError("--hosts", "value", std::to_string(ho.hosts), "without --kill, --restart and --kill-camera");
  // the hosts first: whoever may not build them is told before anything else is done
  const std::unique_ptr<HostCell> hosts = make_host_cell(ho, c, run);
  fs::create_directories(run.run_dir);
  const nlohmann::json setup = ensure_cell_state(c, contracts);  // calibrate and collage, unsecured
  apply_secure(c.secure);
  if (!intruder) {
    nlohmann::json report =
        run_demo(c, contracts, run, pipeline_run, duration, processes, kill, ckill, std::nullopt, hosts.get(), &joins);
    if (!setup.empty()) report["setup"] = setup;
    write_json(report["report_file"].get<std::string>(), report);
    report::write_run_page(report["report_file"].get<std::string>(), report);
    write_json(c.json, report);
    print_summary(report, std::cout);
    std::cout << "run report: " << report["report_file"].get<std::string>() << "\n";
    std::cout << "final map:  "
              << (report["map_file"].is_null() ? "(no map received)" : report["map_file"].get<std::string>()) << "\n";
    if (!report["caught"].get<bool>()) {
      std::cout << "the object was NOT caught\n";
      return 3;
    }
    return 0;
  }
  // --intruder: `runs` seeded runs, each with its own entry path, each its own run directory
  const FieldWatch field = field_watch(contracts, run.cell, c.calibration);
  nlohmann::json summary;
  summary["runs"] = nlohmann::json::array();
  int in_time = 0, done = 0;
  for (int k = 0; k < runs && !g_stop; ++k) {
    dds::RunContext r = run;
    r.cell.intruder = intruder_path(run.cell, seed + static_cast<unsigned>(k));
    r.run_dir = run.run_dir + "/intruder_" + std::to_string(k);
    dds::RunContext p = pipeline_run;
    p.cell.intruder = r.cell.intruder;
    const IntruderPath path{r.cell.intruder};
    // on until the intruder has gone, the protective stop's clear time has run and the cell
    // has had a lease to resume in
    const double d = std::max(duration, path.leaves_s() + run.cell.robot.protective_clear_s + 2.0);
    std::cout << "intruder run " << k + 1 << " of " << runs << " (seed " << seed + k << "): from ("
              << r.cell.intruder.from.x() << ", " << r.cell.intruder.from.y() << ") to (" << r.cell.intruder.to.x()
              << ", " << r.cell.intruder.to.y() << ") m at " << r.cell.intruder.speed_m_s << " m/s, entering at "
              << r.cell.intruder.enter_s << " s\n";
    nlohmann::json report = run_demo(c, contracts, r, p, d, false, kill, ckill, field);
    const auto& in = report["safety"]["intrusion"];
    nlohmann::json row = in;
    row["seed"] = seed + k;
    row["from_m"] = {r.cell.intruder.from.x(), r.cell.intruder.from.y(), r.cell.intruder.bottom_z_m};
    row["to_m"] = {r.cell.intruder.to.x(), r.cell.intruder.to.y(), r.cell.intruder.bottom_z_m};
    row["speed_m_s"] = r.cell.intruder.speed_m_s;
    row["report_file"] = report["report_file"];
    row["caught"] = report["caught"];
    const bool ok = in.value("stopped_in_time", false);
    in_time += ok;
    ++done;
    auto m = [](const nlohmann::json& v) {  // metres to the millimetre
      if (v.is_null()) return std::string("n/a");
      std::ostringstream o;
      o << std::fixed << std::setprecision(3) << v.get<double>() << " m";
      return o.str();
    };
    std::cout << "  " << (ok ? "stopped in time" : "NOT stopped in time") << ": within S_p = "
              << m(in.contains("required_separation_m") ? in["required_separation_m"]["total_m"] : nlohmann::json())
              << " at " << fmt1(in.value("within_required_at_s", nlohmann::json()), " s") << "; protective stop "
              << fmt1(in.value("stop_reaction_ms", nlohmann::json()), " ms") << " after that, at rest "
              << fmt1(in.value("at_rest_after_ms", nlohmann::json()), " ms") << " after (bound T_r + T_s "
              << fmt1(in.value("bound_ms", nlohmann::json()), " ms") << "); nearest approach "
              << m(in.value("min_separation_m", nlohmann::json())) << "; resumed "
              << fmt1(in.value("resumed_after_clear_s", nlohmann::json()), " s") << " after it was clear of S_p\n";
    summary["runs"].push_back(row);
  }
  summary["runs_done"] = done;
  summary["stopped_in_time"] = in_time;
  summary["all_stopped_in_time"] = done == runs && in_time == runs;
  nlohmann::json report;
  report["safety"]["intrusion"] = summary;
  report["run_dir"] = run.run_dir;
  if (!setup.empty()) report["setup"] = setup;
  const std::string report_path = run.run_dir + "/report.json";
  report["report_file"] = report_path;
  write_json(report_path, report);
  report::write_page(report::page_path_for(report_path),
                     report::experiment_page("manyeyes intruder runs", report,
                                             {{"Runs",
                                               "/safety/intrusion/runs",
                                               {{"seed", "/seed"},
                                                {"speed (m/s)", "/speed_m_s"},
                                                {"min separation (m)", "/min_separation_m"},
                                                {"required S_p (m)", "/required_separation_m/total_m"},
                                                {"stop reaction (ms)", "/stop_reaction_ms"},
                                                {"stopped in time", "/stopped_in_time"},
                                                {"caught", "/caught"}}}},
                                             {}));
  write_json(c.json, report);
  std::cout << "\n== manyeyes intruder demo ==\nstopped in time: " << in_time << " of " << runs
            << " runs (at rest within T_r + T_s of the intruder coming within S_p)\nrun report: " << report_path
            << "\n";
  return summary["all_stopped_in_time"].get<bool>() ? 0 : 4;
}

}  // namespace

Verb add_demo(CLI::App& app, Common& common) {
  struct Options {
    double duration = 0;
    bool processes = false;
    std::string kill_camera, kill, restart;
    bool intruder = false;
    int runs = 0;  // 0: 10 with --intruder, else 1
    unsigned seed = 1;
    HostOptions hosts;
    double join_cameras_s = 0;
  };
  auto o = std::make_shared<Options>();
  auto* demo = app.add_subcommand("demo", "run the simulated catch scenario end to end and report it");
  add_common(demo, common);
  demo->add_option("--duration", o->duration, "seconds to run (default: the config's demo_duration_s)");
  demo->add_flag("--intruder", o->intruder,
                 "seeded runs, each with a simulated intruder on its own entry path: the report's "
                 "safety.intrusion says whether the robot stopped within what S_p allows (exit 4 if not)");
  demo->add_option("--runs", o->runs, "with --intruder: how many runs (default 10)")->check(CLI::Range(1, 1000));
  demo->add_option("--seed", o->seed, "with --intruder: the first run's seed (default 1)");
  demo->add_flag("--processes", o->processes, "run every component (and each camera) as its own process");
  demo->add_option("--kill-camera", o->kill_camera,
                   "fault injection with --processes: ID@SECONDS kills that camera's process");
  demo->add_option("--kill", o->kill,
                   "fault injection with --processes: COMPONENT@SECONDS kills occupancy, tracker or commander once "
                   "its output has been seen live; the report's safety.stale_stop says how the robot came to rest");
  demo->add_option("--restart", o->restart,
                   "fault injection with --processes: COMPONENT@SECONDS kills occupancy, tracker or commander as "
                   "--kill does and starts it again at once; the report's safety.stale_stop.restart says when the "
                   "robot took the new one up");
  demo->add_option("--step-clock", common.clock_step,
                   "fault injection: SECONDS:MS, the host's clock steps by MS (negative: back) at SECONDS after the "
                   "belt's t = 0, in every process of the cell; the report's safety.clock_step says who alarmed it "
                   "and what the robot did");
  demo->add_option("--hosts", o->hosts.hosts,
                   "run the cell on N hosts (2-5; root only): network namespaces on a bridge, UDP only, placed as "
                   "docs/deployment.md does; the report gives the per-hop latencies")
      ->check(CLI::Range(2, 5));
  demo->add_flag("--discovery-server", o->hosts.discovery_server,
                 "with --hosts: a discovery server (fastdds discovery) instead of multicast discovery");
  demo->add_flag("--firewall", o->hosts.firewall,
                 "with --hosts: each host behind nftables that pass only docs/deployment.md's ports");
  demo->add_option("--mtu", o->hosts.mtu, "with --hosts: the links' MTU (bytes)")->capture_default_str();
  demo->add_option("--loss", o->hosts.loss_percent,
                   "with --hosts: drop this percentage of the camera hosts' UDP datagrams at random (nftables)")
      ->check(CLI::Range(0.0, 100.0));
  demo->add_option("--partition", o->hosts.partition,
                   "with --hosts: SECONDS@AT cuts control from vision for SECONDS once the robot follows, after AT");
  demo->add_option("--clock-offset", o->hosts.clock_offset,
                   "with --hosts: HOST=MS stamps everything on that host MS ahead of the others' clocks (fault "
                   "injection; namespaces share one clock); the report's network_faults.clock_offset says who saw it");
  demo->add_option("--baseline", o->hosts.baseline,
                   "with --hosts: a single-host `demo --processes` report whose hops the report sets beside");
  demo->add_option("--out", common.out, "run directory (default runs/<date-time>)");
  add_cell_state(demo, common);
  demo->add_option("--pipeline-config", common.pipeline_config,
                   "cell configuration for the occupancy builder, tracker and commander (default --config); "
                   "it needs no camera placements, as the pipeline uses only the calibration files");
  demo->add_option("--join-cameras", o->join_cameras_s,
                   "with --processes or --hosts: the cameras of --config that --pipeline-config does not list plug "
                   "in while the cell runs, one every SECONDS once detections come; the report's camera_joins says "
                   "when each joined")
      ->check(CLI::Range(0.1, 60.0));
  demo->add_option("--json", common.json, "also write the run report here");
  demo->add_option("--bridge", common.bridge_port,
                   "serve the cell to Foxglove on this WebSocket port while it runs (docs/viewing.md; 0: any free "
                   "port)")
      ->check(CLI::Range(0, 65535));
  add_secure(demo, common.secure);
  return {demo, [o](const Common& c) {
            const int runs = o->runs > 0 ? o->runs : (o->intruder ? 10 : 1);
            return cmd_demo(c, o->duration, o->processes, o->kill_camera, o->kill, o->restart, o->intruder, runs,
                            o->seed, o->hosts, o->join_cameras_s);
          }};
}

}  // namespace manyeyes::cli
