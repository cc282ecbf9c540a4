// `manyeyes bench latency`: the live cell from a frame set's capture stamp to the first Alter
// that carries it, stage by stage, beside each stage's floor measured alone on the same
// machine in the same run; and the commander's Δc task's punctuality over the run
// (docs/performance.md, "Capture to command").
#include <sys/wait.h>

#include <algorithm>
#include <condition_variable>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <iomanip>
#include <iostream>
#include <mutex>
#include <thread>

#include "bench_util.hpp"
#include "common.hpp"
#include "manyeyes/cell_config.hpp"
#include "manyeyes/dds/contracts.hpp"
#include "manyeyes/dds/node.hpp"
#include "manyeyes/dds/topics.hpp"
#include "manyeyes/json_out.hpp"
#include "manyeyes/occupancy_builder.hpp"
#include "manyeyes/scene_renderer.hpp"
#include "manyeyes/worker_pool.hpp"

namespace fs = std::filesystem;

namespace manyeyes::cli {

namespace {

using bench_util::ms_since;
using bench_util::WallClock;

struct Spread {
  double median = 0, p99 = 0;
  long samples = 0;
};

Spread spread(std::vector<double> v) {
  Spread s;
  if (v.empty()) return s;
  std::sort(v.begin(), v.end());
  s.samples = static_cast<long>(v.size());
  s.median = v[v.size() / 2];
  s.p99 = v[std::min(v.size() - 1, v.size() * 99 / 100)];
  return s;
}

nlohmann::json spread_json(const Spread& s) {
  return {{"median_ms", s.median}, {"p99_ms", s.p99}, {"samples", s.samples}};
}

// Sets one after another (`period` 0), or one per frame period with the machine idle in
// between, as the cell runs them: a set's tables and frames are then no longer warm in the
// caches from the set before.
class Pace {
 public:
  explicit Pace(TimeNs period) : period_(period), next_(period ? (clock_.now() / period + 1) * period : 0) {}
  void wait() {
    if (!period_) return;
    clock_.sleep_until(next_);
    next_ += period_;
  }

 private:
  SteadyClock clock_;
  TimeNs period_, next_;
};

// The arm lunging over the belt.
LinkCylinders lunge_pose(const CellConfig& cell) { return bench_util::arm_over(cell, Vec3(0.85, -0.2, 0.3)); }

// The camera array's work for one frame set alone: every camera rendered by the array's pool,
// as CameraArraySystem::capture does (capture stamp to the last frame handed to its writer).
Spread render_floor(const CellConfig& cell, int sets, TimeNs period, std::vector<std::vector<cv::Mat>>& frames) {
  const LinkCylinders robot = lunge_pose(cell);
  std::vector<SceneRenderer> renderers;
  for (const auto& c : cell.cameras)
    if (c.placed)
      renderers.emplace_back(cell.true_model(c.id), cell.render.noise_sigma, cell.render.gain_flicker, 7 + c.id,
                             cell.table_height_m);
  WorkerPool pool(cell.render.threads);
  std::vector<cv::Mat> images(renderers.size());
  std::vector<double> ms;
  Pace pace(period);
  for (int f = -1; f < sets; ++f) {  // one set untimed: the canvases are made on the first
    const Scene scene = bench_util::catch_scene(robot, std::max(f, 0), cell.table_height_m);
    pace.wait();
    const auto t0 = WallClock::now();
    pool.run(renderers.size(),
             [&](std::size_t k) { renderers[k].render(scene, static_cast<std::uint64_t>(f + 1) * 64 + k, images[k]); });
    if (f >= 0) ms.push_back(ms_since(t0));
    if (f >= 0 && static_cast<int>(frames.size()) < 8) {
      frames.emplace_back();
      for (const auto& m : images) frames.back().push_back(m.clone());
    }
  }
  return spread(ms);
}

// The occupancy builder's work for one frame set alone (differencing, robot mask, carve,
// regions), with the cell's grid and threads: Δu without any waiting.
Spread carve_floor(const CellConfig& cell, int sets, TimeNs period, const std::vector<std::vector<cv::Mat>>& frames) {
  const LinkCylinders robot = lunge_pose(cell);
  OccupancyBuilder builder(cell.occupancy);
  std::size_t slot = 0;
  for (const auto& c : cell.cameras) {
    if (!c.placed) continue;
    builder.set_camera(slot, cell.true_model(c.id));
    SceneRenderer r(cell.true_model(c.id), 0, 0, 1, cell.table_height_m);
    builder.set_background(slot++, r.background().clone());
  }
  CarveResult result;
  std::vector<double> ms;
  Pace pace(period);
  for (int f = -1; f < sets; ++f) {  // one untimed: masks and scratch are made on the first
    const auto& set = frames[static_cast<std::size_t>(std::max(f, 0)) % frames.size()];
    std::vector<const cv::Mat*> ptrs;
    for (const auto& m : set) ptrs.push_back(&m);
    pace.wait();
    const auto t0 = WallClock::now();
    builder.process(ptrs, &robot, result);
    if (f >= 0) ms.push_back(ms_since(t0));
  }
  return spread(ms);
}

// One 640x480 frame from a writer to a reader, nothing else running: the camera_frame role's
// QoS, two participants in this process as in the demo's cell (intraprocess delivery).
Spread transport_floor(const Common& c, const CellConfig& cell, int frames, long& lost, std::ostream& progress) {
  SteadyClock clock;
  const auto contracts = dds::ContractSet::load(c.qos);
  const int camera = cell.cameras.front().id;
  const auto& placement = cell.cameras.front().intrinsics;
  dds::Node tx("bench_camera", contracts, c.domain, clock), rx("bench_occupancy", contracts, c.domain, clock);
  std::mutex m;
  std::condition_variable cv;
  std::vector<double> ms;
  long received = 0;
  auto& reader = rx.reader<PlainCameraFramePubSubType>(dds::topics::camera_frame(camera), "camera_frame",
                                                       [&](PlainCameraFrame&, const dds::SampleMeta& meta) {
                                                         std::lock_guard<std::mutex> lock(m);
                                                         ms.push_back(meta.latency_ms());
                                                         ++received;
                                                         cv.notify_all();
                                                       });
  auto& w = tx.writer<PlainCameraFramePubSubType>(dds::topics::camera_frame(camera), "camera_frame");
  tx.start();
  rx.start();
  std::unique_ptr<PlainCameraFrame> owned(new PlainCameraFrame);
  PlainCameraFrame& frame = *owned;
  frame.camera_id(static_cast<uint32_t>(camera));
  frame.width(static_cast<uint32_t>(placement.width));
  frame.height(static_cast<uint32_t>(placement.height));
  frame.step(static_cast<uint32_t>(placement.width));
  frame.pixel_count(static_cast<std::size_t>(placement.width) * placement.height);
  std::memset(frame.pixels(), 40, frame.pixel_count());
  // matched on both sides (the writer may see the match before the reader does), within the
  // participant lease: a participant that is there is discovered within it
  const TimeNs lease = tx.participant_lease();
  const TimeNs match_by = clock.now() + lease;
  auto matched = [&] { return w.matched() > 0 && reader.stats().matched.load() > 0; };
  while (!matched() && clock.now() < match_by) std::this_thread::sleep_for(std::chrono::milliseconds(5));
  if (!matched())
    throw std::runtime_error(
        "bench latency: the transport floor's reader did not match its writer within the "
        "participant lease (" +
        std::to_string(ns_to_ms(lease)) + " ms, domain " + std::to_string(c.domain) + ")");
  const TimeNs period = contracts.role("camera_frame").period();
  TimeNs next = (clock.now() / period + 1) * period;
  for (int k = 0; k <= frames; ++k) {  // the first untimed: buffers are made on it
    clock.sleep_until(next);
    next += period;
    frame.frame_index(static_cast<unsigned long long>(k));
    const TimeNs t = clock.now();
    frame.capture_ns(static_cast<unsigned long long>(t));
    std::unique_lock<std::mutex> lock(m);
    const long before = received;
    lock.unlock();
    w.write(frame, t);
    lock.lock();
    // best effort: a frame that does not come within a period is lost, not waited for
    cv.wait_for(lock, std::chrono::nanoseconds(period), [&] { return received > before; });
    if (k == 0) ms.clear();
  }
  {
    std::unique_lock<std::mutex> lock(m);
    cv.wait_for(lock, std::chrono::nanoseconds(4 * period), [&] { return received >= frames + 1; });
    progress << "  transport: " << received << " of " << frames + 1 << " frames received\n";
    lost = frames + 1 - received;
  }
  tx.stop();
  rx.stop();
  return spread(ms);
}

// The copies of a frame's pixels from the camera's renderer to the carver, from the cell's own
// counts (docs/performance.md, "copies per frame"): the writer's (none on a loan, one when it
// serializes), the path's (sample_path.hpp: 0 by data-sharing, 1 intraprocess, 2 across a
// transport), the reader's (none: taken on loan) and the assembler's (its one copy into a set).
nlohmann::json frame_copies(const nlohmann::json& components) {
  long written = 0, loaned = 0, taken = 0, fused = 0;
  double path_copies = 0;
  nlohmann::json paths = nlohmann::json::object();
  for (const auto& [name, comp] : components.items())
    for (const auto& e : comp.value("endpoints", nlohmann::json::array())) {
      if (e.value("role", "") != "camera_frame") continue;
      if (e.value("direction", "") == "out" && e.contains("loaned")) {
        written += e["samples"].get<long>();
        loaned += e["loaned"].get<long>();
      }
      if (name == "occupancy" && e.value("direction", "") == "in" && e.contains("paths")) {
        for (const auto& [path, n] : e["paths"].items()) {
          paths[path] = paths.value(path, 0L) + n.get<long>();
          taken += n.get<long>();
        }
        path_copies += e["path_copies_per_sample"].get<double>() * e["samples"].get<long>();
      }
    }
  if (!written || !taken)
    throw std::runtime_error("bench latency: the cell's report has no camera frames written or taken by the builder");
  fused = components["occupancy"]["component"].value("frames_copied", 0L);
  const double writer = static_cast<double>(written - loaned) / written, transport = path_copies / taken,
               assembler = static_cast<double>(fused) / taken;
  return {{"writer", writer},
          {"transport", transport},
          {"reader", 0.0},
          {"assembler", assembler},
          {"total", writer + transport + assembler},
          {"frames_written", written},
          {"frames_on_loan", loaned},
          {"frames_taken", taken},
          {"paths", paths}};
}

nlohmann::json read_report(const std::string& path) {
  std::ifstream f(path);
  if (!f) throw std::runtime_error("bench latency: " + path + " was not written (see the log beside it)");
  return nlohmann::json::parse(f);
}

// A component histogram of the report (duration_summary) as median/p99.
Spread from_histogram(const nlohmann::json& component, const std::string& key, const std::string& what) {
  if (!component.contains(key) || component[key].value("samples", 0L) == 0)
    throw std::runtime_error("bench: the cell's report has no " + key + " samples (" + what + ")");
  const auto& h = component[key];
  return {h["median_ms"].get<double>(), h["p99_ms"].get<double>(), h["samples"].get<long>()};
}

Spread from_distribution(const nlohmann::json& d, const std::string& what) {
  if (!d.is_object() || d.value("samples", 0L) == 0)
    throw std::runtime_error("bench latency: the cell's report has no samples of " + what);
  return {d["median"].get<double>(), d["p99"].get<double>(), d["samples"].get<long>()};
}

}  // namespace

int bench_latency_verb(const Common& c, double seconds) {
  const std::string out = c.out.empty() ? "runs/bench-latency" : c.out;
  fs::create_directories(out);
  const CellConfig cell = load_cell_config(c.config);
  const auto contracts = dds::ContractSet::load(c.qos);
  std::ostream& progress = std::cerr;
  progress << "bench latency: the floors, each stage alone\n";
  const TimeNs ds = contracts.role("camera_frame").period();  // Δs
  std::vector<std::vector<cv::Mat>> frames, unused;
  const Spread render_b2b = render_floor(cell, 60, 0, frames);
  const Spread render = render_floor(cell, 60, ds, unused);
  progress << "  render of a frame set (" << cell.cameras.size() << " cameras, " << cell.render.threads
           << " threads): " << render.median << " ms one per Δs, " << render_b2b.median << " ms back to back\n";
  const Spread carve_b2b = carve_floor(cell, 60, 0, frames);
  const Spread carve = carve_floor(cell, 60, ds, frames);
  progress << "  carve of a frame set: " << carve.median << " ms one per Δs, " << carve_b2b.median
           << " ms back to back\n";
  long transport_lost = 0;
  const Spread transport = transport_floor(c, cell, 120, transport_lost, progress);
  progress << "  one 640x480 frame, writer to reader: " << transport.median << " ms\n";
  const double dq = ns_to_ms(contracts.role("tracked_object").period());
  const double dc = ns_to_ms(contracts.role("alter_command").period());

  progress << "bench latency: the live cell for " << seconds << " s (demo, its log in " << out << "/demo.log)\n";
  const std::string dir = out + "/cell";
  fs::remove_all(dir);
  const std::string cmd = "'" + self_path() + "' demo --config '" + c.config + "' --qos '" + c.qos + "' --domain " +
                          std::to_string(c.domain) + " --calibration '" + c.calibration + "' --collage '" + c.collage +
                          "' --duration " + std::to_string(seconds) + " --out '" + dir + "' --json '" + out +
                          "/cell.json' > '" + out + "/demo.log' 2>&1";
  const int status = std::system(cmd.c_str());
  const nlohmann::json r = read_report(out + "/cell.json");
  if (!r.contains("components") || !r["components"].contains("occupancy") || !r["components"].contains("commander"))
    throw std::runtime_error("bench latency: " + out +
                             "/cell.json has no component reports (an in-process demo writes them)");
  const nlohmann::json& occ = r["components"]["occupancy"]["component"];

  nlohmann::json j;
  j["benchmark"] = "latency";
  j["config"] = c.config;
  j["seconds"] = seconds;
  j["platform"] = r.value("platform", nlohmann::json::object());
  j["caught"] = r.value("caught", false);
  j["demo_exit_status"] = WIFEXITED(status) ? WEXITSTATUS(status) : -1;
  j["floors"] = {{"render", spread_json(render)},
                 {"render_back_to_back", spread_json(render_b2b)},
                 {"transport", spread_json(transport)},
                 {"transport_frames_lost", transport_lost},
                 {"carve", spread_json(carve)},
                 {"carve_back_to_back", spread_json(carve_b2b)},
                 {"tracker_period_ms", dq},
                 {"commander_period_ms", dc}};
  // each stage from the capture stamp; its floor the sum of what it must contain, each measured
  // alone: one set per Δs (the floor), and back to back (warm caches: a lower bound the cell,
  // with 33 ms of other work between its sets, does not meet)
  struct Floor {
    double paced, back_to_back;
  };
  const Floor reception{render.median + transport.median, render_b2b.median + transport.median};
  const Floor carved{reception.paced + carve.median, reception.back_to_back + carve_b2b.median};
  const auto plus = [](Floor f, double wait) { return Floor{f.paced + wait, f.back_to_back + wait}; };
  struct Stage {
    const char* name;
    Spread measured;
    Floor floor;
    const char* floor_terms;
  };
  const Stage stages[] = {
      {"capture_to_reception", from_histogram(occ, "capture_to_reception", "frames at the occupancy builder"),
       reception, "render + transport"},
      {"capture_to_set_released", from_histogram(occ, "capture_to_set_released", "frame sets released"), reception,
       "render + transport"},
      {"capture_to_carve_start", from_histogram(occ, "capture_to_carve_start", "frame sets taken by the carver"),
       reception, "render + transport"},
      {"capture_to_carve_done", from_histogram(occ, "capture_to_carve_done", "frame sets carved"), carved,
       "render + transport + carve"},
      {"capture_to_detections", from_histogram(occ, "capture_to_detections_written", "detections written"), carved,
       "render + transport + carve"},
      {"capture_to_track", from_distribution(r["stages_ms"]["capture_to_track"], "fresh tracked estimates"),
       plus(carved, dq), "render + transport + carve + Δq (the tracker's tick)"},
      {"capture_to_first_alter",
       from_distribution(r["stages_ms"]["capture_to_first_alter"], "first Alters after a fresh estimate"),
       plus(carved, dq + dc), "render + transport + carve + Δq + Δc (the commander's tick)"},
  };
  std::cout << "\n== capture to command, the live cell (" << seconds << " s) against each stage's floor ==\n"
            << std::left << std::setw(26) << "stage" << std::right << std::setw(10) << "median" << std::setw(10)
            << "p99" << std::setw(10) << "floor" << std::setw(11) << "p99/floor" << std::setw(9) << "samples"
            << "   floor terms\n";
  for (const auto& s : stages) {
    const double ratio = s.floor.paced > 0 ? s.measured.p99 / s.floor.paced : 0.0;
    j["stages"][s.name] = {
        {"median_ms", s.measured.median},
        {"p99_ms", s.measured.p99},
        {"samples", s.measured.samples},
        {"floor_ms", s.floor.paced},
        {"p99_over_floor", ratio},
        {"floor_back_to_back_ms", s.floor.back_to_back},
        {"p99_over_floor_back_to_back", s.floor.back_to_back > 0 ? s.measured.p99 / s.floor.back_to_back : 0.0},
        {"floor_terms", s.floor_terms}};
    std::cout << std::left << std::setw(26) << s.name << std::right << std::fixed << std::setprecision(2)
              << std::setw(10) << s.measured.median << std::setw(10) << s.measured.p99 << std::setw(10) << s.floor.paced
              << std::setw(10) << ratio << "x" << std::setw(9) << s.measured.samples << "   " << s.floor_terms << "\n";
  }
  std::cout << "floors (median, alone): render " << render.median << " ms, transport " << transport.median
            << " ms, carve " << carve.median << " ms; Δq " << dq << " ms, Δc " << dc << " ms\n";

  j["copies_per_frame"] = frame_copies(r["components"]);
  const auto& cp = j["copies_per_frame"];
  std::cout << "copies of a frame's pixels, camera to carve: " << cp["total"].get<double>() << " (writer "
            << cp["writer"].get<double>() << ", transport " << cp["transport"].get<double>() << ", reader "
            << cp["reader"].get<double>() << ", assembler " << cp["assembler"].get<double>() << "); "
            << cp["frames_on_loan"].get<long>() << " of " << cp["frames_written"].get<long>() << " frames on loan\n";

  // the commander's Δc task
  nlohmann::json task;
  for (const auto& t : r["components"]["commander"].value("tasks", nlohmann::json::array()))
    if (std::abs(t.value("period_ms", 0.0) - dc) < 1e-6) task = t;
  if (task.is_null())
    throw std::runtime_error("bench latency: the commander's report has no task of period Δc = " + std::to_string(dc) +
                             " ms");
  // overruns after the warm-up, from the cell's own alarms (the task's count covers the start-up too)
  long steady_overruns = 0, steady_overruns_paused = 0;
  for (const auto& e : r.value("alarm_episodes", nlohmann::json::array()))
    if (e.value("source", "") == "commander" && e.value("topic", "") == task["name"].get<std::string>() &&
        e.value("kind", "") == "period_overrun" && e.value("steady_state", false)) {
      steady_overruns += e.value("events", 0L);
      // every event of the episode inside a pause of the machine at least as long as its excess
      if (e.value("host_stall", false)) steady_overruns_paused += e.value("events", 0L);
    }
  j["commander"] = {{"task", task["name"]},
                    {"overruns_steady_state", steady_overruns},
                    {"overruns_steady_state_host_stall", steady_overruns_paused},
                    {"warmup_s", r.value("warmup_s", 0.0)},
                    {"period_ms", task["period_ms"]},
                    {"realtime", task["realtime"]},
                    {"ticks", task["ticks"]},
                    {"overruns", task["overruns"]},
                    {"period_jitter_p99_ms", task["period_jitter_p99_ms"]},
                    {"period_jitter_max_ms", task["period_jitter_max_ms"]},
                    {"release_late_p99_ms", task["release_late_p99_ms"]},
                    {"release_late_max_ms", task["release_late_max_ms"]},
                    {"max_exec_ms", task["max_exec_ms"]}};
  std::cout << "commander, task " << task["name"].get<std::string>() << " every " << dc << " ms"
            << (task["realtime"].get<bool>() ? " (SCHED_FIFO)" : " (normal priority: real-time refused)") << ": "
            << task["ticks"].get<long>() << " ticks, " << task["overruns"].get<long>() << " overruns ("
            << steady_overruns << " after the warm-up, " << steady_overruns_paused
            << " of them inside a pause of the machine), period jitter p99 "
            << task["period_jitter_p99_ms"].get<double>() << " ms (max " << task["period_jitter_max_ms"].get<double>()
            << "), wake-up late p99 " << task["release_late_p99_ms"].get<double>() << " ms\n";
  // pauses of the machine over the run (host_stalls): what a p99 or an overrun may owe to the VM
  const nlohmann::json hs = r.value("host_stalls", nlohmann::json::object());
  j["host_stalls"] = {{"count", hs.value("count", 0L)},
                      {"over_3ms", hs.value("over_3ms", 0L)},
                      {"longest_ms", hs.value("longest_ms", 0.0)},
                      {"total_ms", hs.value("total_ms", 0.0)}};
  std::cout << "pauses of the machine (one CPU held over 1 ms): " << hs.value("count", 0L) << ", over 3 ms "
            << hs.value("over_3ms", 0L) << ", longest " << hs.value("longest_ms", 0.0) << " ms\n";
  std::cout << "caught: " << (j["caught"].get<bool>() ? "yes" : "NO") << "\n";
  write_json(c.json, j);
  // a cell that did not catch did not run the chain to the end: its figures are not the cell's
  return j["caught"].get<bool>() ? 0 : 1;
}

// `bench frames`: the camera frames' way to the occupancy builder, the cameras in the builder's
// process (intraprocess delivery, the writer serializes) and in a process of their own on this
// host (data-sharing, the camera renders into its writer's loan), one cell after the other for
// `seconds` each. Copies per frame and the builder's stages from the capture stamp, with the
// two-process run's over the one-process run's (docs/performance.md).
int bench_frames_verb(const Common& c, double seconds) {
  const std::string out = c.out.empty() ? "runs/bench-frames" : c.out;
  fs::create_directories(out);
  std::ostream& progress = std::cerr;
  const std::string common_args = " --config '" + c.config + "' --qos '" + c.qos + "' --domain " +
                                  std::to_string(c.domain) + " --calibration '" + c.calibration + "' --collage '" +
                                  c.collage + "' --duration " + std::to_string(seconds);
  struct Layout {
    const char* name;
    std::vector<std::string> processes;  // the components of each process, run at once
  };
  const Layout layouts[] = {{"one_process", {"world robot cameras occupancy"}},
                            {"two_processes", {"cameras", "world robot occupancy"}}};
  nlohmann::json j;
  j["benchmark"] = "frames";
  j["config"] = c.config;
  j["seconds"] = seconds;
  bool all_ran = true;
  for (const auto& layout : layouts) {
    progress << "bench frames: " << layout.name << " (" << seconds << " s; logs in " << out << ")\n";
    std::vector<std::thread> runs;
    std::vector<int> status(layout.processes.size(), -1);
    std::vector<std::string> reports;
    for (std::size_t p = 0; p < layout.processes.size(); ++p) {
      const std::string base = out + "/" + layout.name + "_" + std::to_string(p);
      reports.push_back(base + ".json");
      fs::remove(reports.back());
      const std::string cmd = "'" + self_path() + "' run " + layout.processes[p] + common_args + " --out '" + base +
                              "' --json '" + base + ".json' > '" + base + ".log' 2>&1";
      runs.emplace_back([cmd, &status, p] { status[p] = std::system(cmd.c_str()); });
    }
    for (auto& t : runs) t.join();
    nlohmann::json components = nlohmann::json::object();
    for (std::size_t p = 0; p < reports.size(); ++p) {
      if (!(WIFEXITED(status[p]) && WEXITSTATUS(status[p]) == 0)) {
        all_ran = false;
        progress << "bench frames: `run " << layout.processes[p] << "` failed (its log: " << out << "/" << layout.name
                 << "_" << p << ".log)\n";
      }
      const nlohmann::json report = read_report(reports[p]);
      for (const auto& [name, comp] : report.items()) components[name] = comp;
    }
    if (!components.contains("occupancy"))
      throw std::runtime_error("bench frames: " + std::string(layout.name) + ": no occupancy report");
    const auto& occ = components["occupancy"]["component"];
    nlohmann::json r;
    r["processes"] = layout.processes;
    r["copies_per_frame"] = frame_copies(components);
    for (const auto& [key, what] : {std::pair<const char*, const char*>{"capture_to_reception", "frames received"},
                                    {"capture_to_set_released", "frame sets released"},
                                    {"capture_to_detections_written", "detections written"}})
      r["stages"][key] = spread_json(from_histogram(occ, key, what));
    long overwritten = 0;
    for (const auto& e : components["occupancy"].value("endpoints", nlohmann::json::array()))
      if (e.value("role", "") == "camera_frame" && e.value("direction", "") == "in")
        overwritten += e.value("overwritten", 0L);
    r["frames_overwritten"] = overwritten;
    j["layouts"][layout.name] = r;
  }
  const auto& one = j["layouts"]["one_process"];
  const auto& two = j["layouts"]["two_processes"];
  std::cout << "\n== camera frames to the occupancy builder (" << seconds << " s each) ==\n"
            << std::left << std::setw(16) << "layout" << std::right << std::setw(8) << "copies" << std::setw(9)
            << "on loan" << std::setw(16) << "reception med" << std::setw(8) << "p99" << std::setw(18)
            << "set released p99" << std::setw(16) << "detections p99" << std::setw(13) << "overwritten"
            << "\n";
  for (const char* name : {"one_process", "two_processes"}) {
    const auto& r = j["layouts"][name];
    const auto& cp = r["copies_per_frame"];
    std::cout << std::left << std::setw(16) << name << std::right << std::fixed << std::setprecision(2) << std::setw(8)
              << cp["total"].get<double>() << std::setw(9)
              << (std::to_string(cp["frames_on_loan"].get<long>() * 100 /
                                 std::max(1L, cp["frames_written"].get<long>())) +
                  "%")
              << std::setw(13) << r["stages"]["capture_to_reception"]["median_ms"].get<double>() << " ms"
              << std::setw(8) << r["stages"]["capture_to_reception"]["p99_ms"].get<double>() << std::setw(15)
              << r["stages"]["capture_to_set_released"]["p99_ms"].get<double>() << " ms" << std::setw(13)
              << r["stages"]["capture_to_detections_written"]["p99_ms"].get<double>() << " ms" << std::setw(13)
              << r["frames_overwritten"].get<long>() << "\n";
  }
  const auto ratio = [&](const char* stage, const char* q) {
    const double base = one["stages"][stage][q].get<double>();
    return base > 0 ? two["stages"][stage][q].get<double>() / base : 0.0;
  };
  j["two_over_one"] = {{"capture_to_reception_median", ratio("capture_to_reception", "median_ms")},
                       {"capture_to_reception_p99", ratio("capture_to_reception", "p99_ms")},
                       {"capture_to_detections_p99", ratio("capture_to_detections_written", "p99_ms")},
                       {"copies", two["copies_per_frame"]["total"].get<double>() /
                                      std::max(1e-9, one["copies_per_frame"]["total"].get<double>())}};
  std::cout << "two processes over one: reception median "
            << j["two_over_one"]["capture_to_reception_median"].get<double>() << "x, p99 "
            << j["two_over_one"]["capture_to_reception_p99"].get<double>() << "x; detections p99 "
            << j["two_over_one"]["capture_to_detections_p99"].get<double>() << "x; copies "
            << j["two_over_one"]["copies"].get<double>() << "x\n";
  write_json(c.json, j);
  return all_ran ? 0 : 1;
}

}  // namespace manyeyes::cli
