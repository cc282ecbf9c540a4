// `manyeyes alarms`, `manyeyes snapshot` and `manyeyes contracts`: looking at a cell and its contracts.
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
#include "controller_system.hpp"

#include <fastdds/dds/log/Log.hpp>

#include "OccupancyMapPubSubTypes.h"
#include "SupervisorStatusPubSubTypes.h"
#include "bench.hpp"
#include "catch_experiment.hpp"
#include "common.hpp"
#include "evaluator.hpp"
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
#include "timing_command.hpp"

namespace fs = std::filesystem;

namespace manyeyes::cli {

namespace {

// ---- alarms ----------------------------------------------------------------------------
int cmd_alarms(const Common& c, double duration) {
  install_signals();
  SteadyClock clock;
  const auto contracts = manyeyes::dds::ContractSet::load(c.qos);
  manyeyes::dds::Node node("alarm-monitor", contracts, c.domain, clock);
  std::mutex out_mutex;
  auto reaction_of = [&](const std::string& kind) -> std::string {
    const auto it = contracts.reactions().find(kind);
    return it == contracts.reactions().end() ? "unknown kind" : to_string(it->second);
  };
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
                  << (a.count() > 1 ? "  x" + std::to_string(a.count()) : "") << "  reaction " << reaction_of(a.kind())
                  << "  " << a.detail() << "\n"
                  << std::flush;
        auto j = manyeyes::dds::to_json(a);
        j["reaction"] = reaction_of(a.kind());
        all.push_back(j);
      });
  // what the reactions did: the robot's supervisor, at each change of its state
  std::string last_state;
  node.reader<SupervisorStatusPubSubType>(
      manyeyes::dds::topics::supervisor_status(), "supervisor_status",
      [&](SupervisorStatus& st, const manyeyes::dds::SampleMeta&) {
        std::lock_guard<std::mutex> lock(out_mutex);
        if (st.state() == last_state) return;
        std::cout << "robot supervisor: " << (last_state.empty() ? "(first heard)" : last_state) << " -> " << st.state()
                  << " (" << st.cause() << ")\n"
                  << std::flush;
        all.push_back({{"supervisor_state", st.state()}, {"cause", st.cause()}, {"stamp_ns", st.stamp_ns()}});
        last_state = st.state();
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
    // what the robot's supervisor does about each alarm kind (docs/safety.md)
    std::cout << "\nalarm reactions (the robot's supervisor):\n";
    std::map<std::string, std::vector<std::string>> by_reaction;
    for (const auto& [kind, r] : set.reactions()) {
      by_reaction[to_string(r)].push_back(kind);
      j["reactions"][kind] = to_string(r);
    }
    for (const auto& [r, kinds] : by_reaction) {
      std::cout << "  " << std::left << std::setw(16) << r << std::right;
      for (std::size_t i = 0; i < kinds.size(); ++i) std::cout << (i ? ", " : "") << kinds[i];
      std::cout << "\n";
    }
    // the stop the supervisor makes when an input goes stale, bounded from d, Δc and Δf
    const CellConfig cell = load_cell_config(c.config);
    const double d = manyeyes::dds::alter_step(set, cell);
    const SupervisorTiming st = manyeyes::dds::supervisor_timing(set, cell.robot, cell.source_file, true);
    std::cout << "\nstop bounds (a stale input to the tool at rest; d = " << fixed1(d * 1e3)
              << " mm, Δc = " << ms(ns_to_ms(st.dc)) << " ms, Δf_max = " << ms(ns_to_ms(st.motion_lag_max))
              << " ms, stop blend 2 t_acc = " << ms(ns_to_ms(2 * st.stop_t_acc)) << " ms):\n";
    std::cout << "  " << std::left << std::setw(16) << "input" << std::right << std::setw(10) << "lease" << std::setw(8)
              << "tick" << std::setw(8) << "blend" << std::setw(8) << "Δf_max" << std::setw(10) << "time"
              << std::setw(12) << "distance" << std::setw(10) << "max step\n";
    j["stop_bounds"] = nlohmann::json::array();
    for (const auto in :
         {WatchedInput::kAlterStream, WatchedInput::kJointState, WatchedInput::kTrack, WatchedInput::kField}) {
      const StopBound b = stop_bound(st, d, in);
      std::cout << "  " << std::left << std::setw(16) << b.input << std::right << std::setw(7) << ms(b.lease_ms)
                << " ms" << std::setw(8) << ms(b.tick_ms) << std::setw(8) << ms(b.blend_ms) << std::setw(8)
                << ms(b.motion_lag_ms) << std::setw(7) << ms(b.time_ms) << " ms" << std::setw(9)
                << fixed1(b.distance_m * 1e3) << " mm" << std::setw(7) << fixed1(b.max_step_m * 1e3) << " mm\n";
      j["stop_bounds"].push_back({{"input", b.input},
                                  {"lease_ms", b.lease_ms},
                                  {"tick_ms", b.tick_ms},
                                  {"blend_ms", b.blend_ms},
                                  {"motion_lag_max_ms", b.motion_lag_ms},
                                  {"bound_ms", b.time_ms},
                                  {"distance_m", b.distance_m},
                                  {"max_step_m", b.max_step_m}});
    }
    // the protective separation distance at the arm's fastest (ISO/TS 15066; separation.hpp)
    FieldWatch fw;
    std::string ray_from = "the calibration in " + c.calibration;
    if (!calibration_exists(c.calibration)) ray_from = "no calibration in " + c.calibration + ": e_ray taken as 0";
    try {
      fw = field_watch(set, cell, c.calibration);
    } catch (const InputError& e) {
      fw = field_watch(set, cell, 0.0);
      ray_from = std::string("a calibration file unreadable (") + e.what() + "): e_ray taken as 0";
    }
    const double v_max = std::sqrt(3.0) * d / ns_to_s(st.dc);
    const ProtectiveSeparation sp = protective_separation(fw.timing, fw.geometry, v_max);
    std::cout << "\nprotective separation distance S_p at the arm's fastest (v_r = " << fixed1(v_max * 1e3)
              << " mm/s, v_h = " << fixed1(sp.human_speed_m_s * 1e3) << " mm/s; " << ray_from << "):\n"
              << "  T_r = Δs + field budget + Δc + Δf_max = " << ms(sp.reaction_ms)
              << " ms, T_s = 2 t_acc = " << ms(sp.stop_ms) << " ms\n"
              << "  S_h " << fixed1(sp.s_h * 1e3) << " + S_r " << fixed1(sp.s_r * 1e3) << " + S_s "
              << fixed1(sp.s_s * 1e3) << " + C " << fixed1(sp.c * 1e3) << " + Z_d " << fixed1(sp.z_d * 1e3) << " + Z_r "
              << fixed1(sp.z_r * 1e3) << " = " << fixed1(sp.total_m * 1e3)
              << " mm (the supervisor uses the arm's speed at the time)\n";
    j["protective_separation"] = manyeyes::dds::separation_json(sp);
    j["protective_separation"]["ray_error_m"] = fw.geometry.ray_error_m;
    std::cout << "contracts hold (" << c.qos << ")\n";
  } else {
    std::cerr << "contracts refused (" << violations.size() << " violation(s)):\n";
    for (const auto& v : violations) std::cerr << "  " << v << "\n";
  }
  write_json(c.json, j);
  return violations.empty() ? 0 : 1;
}

}  // namespace

Verb add_alarms(CLI::App& app, Common& common) {
  auto duration = std::make_shared<double>(0);
  auto* alarms = app.add_subcommand("alarms", "show the alarms of any running cell, one line each");
  add_common(alarms, common, false);
  alarms->add_option("--duration", *duration, "stop after this many seconds");
  alarms->add_option("--json", common.json, "write the alarms seen here");
  add_secure(alarms, common.secure);
  return {alarms, [duration](const Common& c) {
            apply_secure(c.secure);
            return cmd_alarms(c, *duration);
          }};
}

Verb add_snapshot(CLI::App& app, Common& common) {
  auto out = std::make_shared<std::string>("map.bt");
  auto timeout = std::make_shared<double>(5);
  auto* snapshot = app.add_subcommand("snapshot", "write the running cell's OctoMap to a .bt file");
  add_common(snapshot, common, false);
  snapshot->add_option("--out", *out, "the .bt file to write")->capture_default_str();
  snapshot->add_option("--timeout", *timeout, "seconds to wait for a map")
      ->check(CLI::Range(0.1, 600.0))
      ->capture_default_str();
  snapshot->add_option("--json", common.json, "write the figures here");
  return {snapshot, [out, timeout](const Common& c) { return cmd_snapshot(c, *out, *timeout); }};
}

Verb add_contracts(CLI::App& app, Common& common) {
  auto* contracts = app.add_subcommand("contracts", "check the timing contracts and print them as a table");
  add_common(contracts, common, true);
  add_cell_state(contracts, common);  // the calibration: its ray error is part of S_p
  contracts->add_option("--json", common.json,
                        "write the contract table, the alarm reactions, the stop bounds and S_p here");
  return {contracts, [](const Common& c) { return cmd_contracts(c); }};
}

}  // namespace manyeyes::cli
