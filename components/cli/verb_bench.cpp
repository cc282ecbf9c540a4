// `manyeyes bench`: benchmarks against a baseline in the same run (docs/performance.md).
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
#include "manyeyes/dds/topics.hpp"
#include "manyeyes/json_out.hpp"
#include "manyeyes/storage/mcap.hpp"
#include "procedures.hpp"
#include "recording_commands.hpp"
#include "timing_command.hpp"

namespace fs = std::filesystem;

namespace manyeyes::cli {

namespace {

struct Options {
  std::string name;
  int sets = 30;
  double seconds = 10;
  int threads = 2;
  std::vector<int> cameras = {3, 6, 12, 24};
  std::vector<double> voxels = {4, 2, 1};
};

void print_bench_occupancy(const nlohmann::json& j, std::ostream& o) {
  o << "\n== occupancy builder, whole cell, 640x480 cameras (ms per frame set) ==\n";
  o << std::right << std::setw(8) << "cameras" << std::setw(8) << "voxel" << std::setw(10) << "voxels" << std::setw(8)
    << "threads" << std::setw(9) << "median" << std::setw(9) << "p99" << std::setw(7) << "cores" << std::setw(9)
    << "rss MB" << std::setw(10) << "tables MB" << std::setw(11) << "tables ms" << std::setw(10) << "flat"
    << std::setw(9) << "vs flat" << std::setw(8) << "diff" << std::setw(8) << "robot" << std::setw(8) << "carve"
    << std::setw(9) << "vs flat" << std::setw(11) << "identical" << std::setw(12) << "baseline" << std::setw(9)
    << "speedup" << std::setw(11) << "centroid" << std::setw(8) << "ghosts"
    << "\n";
  for (const auto& r : j["rows"])
    o << std::setw(8) << r["cameras"].get<int>() << std::setw(6) << num(r["voxel_cm"], 0) << "cm" << std::setw(10)
      << r["voxels"].get<long>() << std::setw(8) << r["threads"].get<int>() << std::setw(9) << num(r["median_ms"], 2)
      << std::setw(9) << num(r["p99_ms"], 2) << std::setw(7) << num(r["cpu_cores"], 2) << std::setw(9)
      << num(r["peak_rss_mb"], 0) << std::setw(10) << num(r["tables_mb"], 1) << std::setw(11)
      << num(r["tables_build_ms"], 0) << std::setw(8) << num(r["table_median_ms"], 2) << "ms" << std::setw(8)
      << num(r["speedup_vs_table"], 1) << "x" << std::setw(8) << num(r["difference_median_ms"], 2) << std::setw(8)
      << num(r["robot_mask_median_ms"], 2) << std::setw(8) << num(r["carve_median_ms"], 2) << std::setw(8)
      << num(r["carve_speedup_vs_table"], 1) << "x" << std::setw(11)
      << (r["voxels_identical"].get<bool>() ? "yes" : "NO") << std::setw(10) << num(r["baseline_median_ms"], 1) << "ms"
      << std::setw(8) << num(r["speedup_vs_baseline"], 1) << "x" << std::setw(9) << num(r["centroid_error_mm"], 1)
      << "mm" << std::setw(8) << num(r["ghost_voxels_per_set"], 1) << "\n";
  o << "(median, p99: OccupancyBuilder::process per frame set - differencing, robot mask, the coarse-to-fine carve,\n"
       " regions; flat: the same builder with the flat voxel tables, every voxel swept, same threads, its own\n"
       " process; diff, robot, carve: the differencing of the set's frames, the robot's silhouettes, the carve\n"
       " alone (ms), and the carve against the flat one's;\n"
       " identical: every frame set's occupied voxels equal to the flat carve's; baseline: the same\n"
       " differencing and masks, then every voxel projected through every camera, one thread; centroid: worst\n"
       " distance of the object's region from the true centre; ghosts: occupied voxels outside the object per\n"
       " frame set)\n";
}

int bench_record_verb(const Options& o, const Common& common) {
  std::cerr << "recording a live demo cell for " << o.seconds << " s ...\n";
  const auto j = bench_record(self_path(), common.config, common.qos, common.domain, o.seconds,
                              common.out.empty() ? "runs/bench-record" : common.out);
  std::cout << std::fixed << std::setprecision(2) << "record, live cell (6 cameras 640x480 at 30 Hz + every topic)\n"
            << "  " << j["mb_per_s"].get<double>() << " MB/s to disk, "
            << 100 * j["cpu_share_of_one_core"].get<double>() << "% of one core, compression "
            << j["compression_ratio"].get<double>() << "x\n"
            << "  messages " << j["messages"] << ", dropped " << j["dropped"] << ", lost in transport "
            << j["lost_in_transport"] << "\n"
            << "  baseline, the writer alone on the same messages: " << j["writer_mb_per_s_plain"].get<double>()
            << " MB/s uncompressed, " << j["writer_mb_per_s_zstd"].get<double>() << " MB/s zstd (cost "
            << j["zstd_cost_ratio"].get<double>() << "x, size " << j["zstd_size_ratio"].get<double>() << "x smaller)\n";
  write_json(common.json, j);
  return (j["dropped"].get<long>() == 0 && j["lost_in_transport"].get<long>() == 0) ? 0 : 1;
}

int bench_render_verb(const Options& o, const Common& common) {
  const auto j = bench_render(common.config, o.sets, o.threads, std::cerr);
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

int bench_occupancy_verb(const Options& o, const Common& common) {
  const auto j = bench_occupancy(common.config, o.sets, o.cameras, o.voxels, std::cerr);
  print_bench_occupancy(j, std::cout);
  write_json(common.json, j);
  // the block carve must be the flat one, voxel for voxel
  for (const auto& r : j["rows"])
    if (!r["voxels_identical"].get<bool>()) {
      std::cerr << "bench occupancy: " << r["cameras"] << " cameras at " << r["voxel_cm"] << " cm, " << r["threads"]
                << " thread(s): the block carve's voxels differ from the flat table carve's\n";
      return 1;
    }
  return 0;
}

int bench_carve_verb(const Options& o, const Common& common) {
  const auto j = bench_carve(common.config, o.sets, true);
  std::cout << std::fixed << std::setprecision(2) << "carve, " << j["cameras"] << " cameras, " << j["voxels"]
            << " voxels of " << j["voxel_m"].get<double>() * 100 << " cm, " << o.sets << " frame sets\n"
            << "  look-up tables (built once, " << j["lut_build_ms"].get<double>()
            << " ms): " << j["carve_lut_ms_median"].get<double>() << " ms per frame set (median), "
            << j["frame_sets_per_s_lut"].get<double>() << " frame sets/s\n"
            << "  baseline, projecting every voxel every frame set: " << j["carve_projection_ms_median"].get<double>()
            << " ms\n"
            << "  speed-up " << j["speedup"].get<double>() << "x; results that differ: " << j["result_mismatches"]
            << "\n";
  write_json(common.json, j);
  return j["result_mismatches"].get<std::size_t>() == 0 ? 0 : 1;
}

}  // namespace

Verb add_bench(CLI::App& app, Common& common) {
  auto o = std::make_shared<Options>();
  auto* bench = app.add_subcommand("bench", "benchmarks against a baseline in the same run (docs/performance.md)");
  bench
      ->add_option("name", o->name,
                   "occupancy: the occupancy builder for 3-24 cameras at 4-1 cm against per-frame projection; "
                   "carve: the default cell's carve alone; record: the recorder on a live cell; "
                   "render: the camera array's incremental renderer against the full one; security: the cell of "
                   "processes unsecured and under DDS Security, hop latencies and CPU side by side; latency: the "
                   "live cell from capture to the first Alter, stage by stage, against each stage's floor measured "
                   "alone, and the commander's 250 Hz task's period jitter; frames: the camera frames' copies and "
                   "capture-to-reception with the cameras in the builder's process and in their own")
      ->required()
      ->check(CLI::IsMember({"occupancy", "carve", "record", "render", "security", "latency", "frames"}));
  bench->add_option("--threads", o->threads, "render: threads of the camera array's pool")
      ->check(CLI::Range(1, 64))
      ->capture_default_str();
  bench->add_option("--cameras", o->cameras, "occupancy: camera counts")
      ->delimiter(',')
      ->check(CLI::Range(1, 64))
      ->capture_default_str();
  bench->add_option("--voxel-cm", o->voxels, "occupancy: voxel sizes (cm)")
      ->delimiter(',')
      ->check(CLI::Range(0.5, 20.0))
      ->capture_default_str();
  bench->add_option("--qos", common.qos, "timing contracts (record, security, latency, frames)")->capture_default_str();
  bench->add_option("--domain", common.domain, "DDS domain id (record, security, latency, frames)")
      ->check(CLI::Range(0, 232));
  auto* seconds_opt =
      bench
          ->add_option("--seconds", o->seconds,
                       "how long to record (record), or to run each cell (security, latency, frames; latency defaults "
                       "to 60, frames to 20)")
          ->check(CLI::Range(4.0, 600.0));
  bench->add_option("--out", common.out,
                    "where the runs go (record: runs/bench-record, security: runs/bench-security, latency: "
                    "runs/bench-latency, frames: runs/bench-frames)");
  bench->add_option("--config", common.config, "cell configuration (YAML)")->capture_default_str();
  bench->add_option("--frame-sets", o->sets, "frame sets to time")->check(CLI::Range(1, 10000))->capture_default_str();
  bench->add_option("--json", common.json, "write the figures here");
  add_cell_state(bench, common);
  return {bench, [o, seconds_opt](const Common& c) {
            const bool seconds_given = seconds_opt->count() > 0;
            if (o->name == "security") return bench_security_verb(c, o->seconds);
            if (o->name == "latency") return bench_latency_verb(c, seconds_given ? o->seconds : 60.0);
            if (o->name == "frames") return bench_frames_verb(c, seconds_given ? o->seconds : 20.0);
            if (o->name == "record") return bench_record_verb(*o, c);
            if (o->name == "render") return bench_render_verb(*o, c);
            if (o->name == "occupancy") return bench_occupancy_verb(*o, c);
            return bench_carve_verb(*o, c);
          }};
}

}  // namespace manyeyes::cli
