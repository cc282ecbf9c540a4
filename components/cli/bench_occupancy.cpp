// `manyeyes bench occupancy`: the occupancy builder's per-frame-set work (differencing, robot
// mask, voxel sweep, regions) on generated frames, for 3 to 24 cameras and 4 to 1 cm voxels
// over the whole cell, one and two threads, against the same builder with the flat voxel
// tables (every voxel swept) and the baseline that projects every voxel through every camera
// on every frame set (docs/performance.md).
#include <sys/resource.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <iomanip>
#include <iostream>
#include <sstream>

#include "bench.hpp"
#include "bench_util.hpp"
#include "manyeyes/occupancy_builder.hpp"
#include "manyeyes/scene_renderer.hpp"
#include "manyeyes/silhouette.hpp"

namespace manyeyes {
namespace {

using bench_util::cpu_seconds;
using bench_util::ms_since;
using bench_util::WallClock;

double percentile(std::vector<double> v, double q) {
  std::sort(v.begin(), v.end());
  return v[std::min(v.size() - 1, static_cast<std::size_t>(q * (v.size() - 1) + 0.5))];
}

// The whole cell (seed chapter 2): x -0.7..1.5, y -1..1, z 0..1.5 m.
const Vec3 kCellMin(-0.7, -1.0, 0.0), kCellMax(1.5, 1.0, 1.5);

// n cameras on the cube frame (0.5 m beyond the cell, 1 m above it): two thirds spread along
// the top rectangle, the rest on the vertical edges and sides at mid height, all aimed at the
// work area.
std::vector<CameraModel> frame_cameras(int n) {
  std::vector<CameraModel> out;
  const double x0 = -1.2, x1 = 2.0, y0 = -1.5, y1 = 1.5, top = 2.5, mid = 1.25;
  const int n_top = (2 * n + 2) / 3, n_side = n - n_top;
  auto on_rectangle = [&](double s, double z) {  // s in [0, 1): along the perimeter
    const double w = x1 - x0, h = y1 - y0, p = s * 2 * (w + h);
    if (p < w) return Vec3(x0 + p, y0, z);
    if (p < w + h) return Vec3(x1, y0 + (p - w), z);
    if (p < 2 * w + h) return Vec3(x1 - (p - w - h), y1, z);
    return Vec3(x0, y1 - (p - 2 * w - h), z);
  };
  CameraIntrinsics k;
  k.fx = k.fy = 520;
  k.cx = 321.0;
  k.cy = 238.0;
  k.distortion = {-0.09, 0.012, 0, 0, 0};
  const Vec3 aim(0.5, 0.0, 0.4);
  for (int i = 0; i < n_top; ++i) out.push_back(CameraModel::look_at(k, on_rectangle((i + 0.5) / n_top, top), aim));
  for (int i = 0; i < n_side; ++i) out.push_back(CameraModel::look_at(k, on_rectangle((i + 0.25) / n_side, mid), aim));
  return out;
}

struct FrameSets {
  std::vector<CameraModel> cameras;
  std::vector<cv::Mat> backgrounds;
  std::vector<std::vector<cv::Mat>> frames;  // [set][camera]
  std::vector<Vec3> object;                  // true centre of the object per set
  LinkCylinders robot;
};

FrameSets generate(const CellConfig& cell, int cameras, int sets) {
  FrameSets fs;
  fs.cameras = frame_cameras(cameras);
  fs.robot = bench_util::arm_over(cell, Vec3(0.8, -0.1, 0.35));
  std::vector<SceneRenderer> renderers;
  for (int i = 0; i < cameras; ++i) {
    renderers.emplace_back(fs.cameras[i], cell.render.noise_sigma, cell.render.gain_flicker, 17 + i, 0.0);
    fs.backgrounds.push_back(renderers.back().background());
  }
  for (int f = 0; f < sets; ++f) {
    fs.object.push_back(bench_util::belt_object(f, 0.0) + Vec3(0, 0, 0.03));
    const Scene scene = bench_util::catch_scene(fs.robot, f, 0.0);
    fs.frames.emplace_back();
    for (int i = 0; i < cameras; ++i) {
      cv::Mat img;
      renderers[i].render(scene, static_cast<std::uint64_t>(f * 64 + i), img);
      fs.frames.back().push_back(img);
    }
  }
  return fs;
}

// FNV-1a over a frame set's occupied voxels: the flat and the block carve compare by it.
std::uint64_t voxels_hash(const std::vector<std::int32_t>& v) {
  std::uint64_t h = 1469598103934665603ull;
  for (const auto x : v) {
    h ^= static_cast<std::uint32_t>(x);
    h *= 1099511628211ull;
  }
  h ^= v.size();
  return h * 1099511628211ull;
}

// One configuration, measured in a child process so its peak memory is its own: the block
// carve, or with `flat` the flat table carve it is held against.
nlohmann::json measure(const CellConfig& cell, const FrameSets& fs, double voxel_m, int threads, int baseline_sets,
                       bool flat) {
  OccupancyConfig oc = cell.occupancy;
  oc.voxel_m = voxel_m;
  oc.bounds_min = kCellMin;
  oc.bounds_max = kCellMax;
  oc.threads = threads;
  oc.flat_tables = flat;
  oc.min_cameras = std::min<int>(oc.min_cameras, static_cast<int>(fs.cameras.size()));
  OccupancyBuilder builder(oc);
  const auto t_tables = WallClock::now();
  for (std::size_t i = 0; i < fs.cameras.size(); ++i) {
    builder.set_camera(i, fs.cameras[i]);
    builder.set_background(i, fs.backgrounds[i]);
  }
  const double tables_ms = ms_since(t_tables);
  // The frames were made before this process was forked: its first read of each page would
  // fault it into this process (about 6 us a page on this VM), which a live builder, reading
  // frames from buffers it keeps, never pays. Read every frame once before timing.
  std::uint64_t touched = 0;
  for (const auto& set : fs.frames)
    for (const auto& m : set)
      for (int y = 0; y < m.rows; ++y)
        for (int x = 0; x < m.cols; x += 4096) touched += m.ptr<std::uint8_t>(y)[x];
  volatile std::uint64_t keep = touched;
  (void)keep;
  // and one frame set untimed: the builder's masks and the carve's scratch are made on the first
  {
    std::vector<const cv::Mat*> ptrs;
    for (const auto& m : fs.frames[0]) ptrs.push_back(&m);
    CarveResult warm;
    builder.process(ptrs, &fs.robot, warm);
  }
  std::vector<double> ms;
  double cpu = 0, wall = 0, centroid_error = 0;
  long ghosts = 0, robot_regions = 0, swept = 0, swept_voxels = 0;
  std::vector<double> carve_ms;
  CarveResult carve_only;
  nlohmann::json hashes = nlohmann::json::array();
  CarveResult r;
  for (std::size_t f = 0; f < fs.frames.size(); ++f) {
    std::vector<const cv::Mat*> ptrs;
    for (const auto& m : fs.frames[f]) ptrs.push_back(&m);
    const double c0 = cpu_seconds();
    const auto t0 = WallClock::now();
    builder.process(ptrs, &fs.robot, r);
    ms.push_back(ms_since(t0));
    hashes.push_back(std::to_string(voxels_hash(r.occupied)));
    swept += r.blocks_swept;
    swept_voxels += r.voxels_swept;
    // the carve alone, again on the masks the builder made (same threads, warm scratch)
    const auto t1 = WallClock::now();
    builder.grid().carve(builder.last_masks(), &fs.robot, carve_only, builder.pool());
    carve_ms.push_back(ms_since(t1));
    if (carve_only.occupied != r.occupied) throw std::logic_error("bench occupancy: a carve repeated differs");
    cpu += cpu_seconds() - c0;
    wall += ms.back() / 1e3;
    // against the truth: the object is the region nearest its centre; every other occupied
    // voxel outside the object (grown by half a voxel diagonal) is a ghost
    const Vec3 truth = fs.object[f];
    double best = 1e9;
    for (const auto& reg : r.regions) best = std::min(best, (reg.centroid - truth).norm());
    centroid_error = std::max(centroid_error, best);
    const double grow = 0.87 * voxel_m;
    for (const auto v : r.occupied) {
      const Vec3 c = builder.grid().centre_of(v);
      const Vec3 d = c - (truth - Vec3(0, 0, 0.03));
      const bool inside = std::hypot(d.x(), d.y()) < 0.035 + grow && d.z() > -grow && d.z() < 0.06 + grow;
      ghosts += !inside;
    }
    for (const auto& reg : r.regions)
      if ((reg.centroid - truth).norm() > 0.1) ++robot_regions;
  }
  // The differencing of a set alone: as the builder meets the frames (each set's first touch
  // after the others, from memory), and again at once (from the caches). Their floor is the
  // bytes: a frame and a background read and a mask written per camera.
  // Then the robot's silhouettes into those masks, alone.
  std::vector<double> diff_cold, diff_warm, robot_mask;
  {
    std::vector<cv::Mat> masks(fs.cameras.size());
    for (std::size_t f = 0; f < fs.frames.size(); ++f) {
      for (int pass = 0; pass < 2; ++pass) {
        const auto t0 = WallClock::now();
        for (std::size_t i = 0; i < fs.cameras.size(); ++i)
          difference_mask(fs.frames[f][i], fs.backgrounds[i], oc.diff_threshold, masks[i]);
        (pass == 0 ? diff_cold : diff_warm).push_back(ms_since(t0));
      }
      const auto t0 = WallClock::now();
      for (std::size_t i = 0; i < fs.cameras.size(); ++i)
        mark_robot(fs.cameras[i], fs.robot, oc.robot_mask_margin_m, kMaskUnknown, masks[i]);
      robot_mask.push_back(ms_since(t0));
    }
  }
  // the baseline, on the masks the builder used (fewer sets: it is slow)
  std::vector<double> base_ms;
  long mismatches = 0;
  if (threads == 1 && baseline_sets > 0) {
    for (int f = 0; f < baseline_sets && f < static_cast<int>(fs.frames.size()); ++f) {
      // like for like: the baseline also differences and masks, then sweeps by projection
      const auto t0 = WallClock::now();
      std::vector<cv::Mat> masks;
      for (std::size_t i = 0; i < fs.cameras.size(); ++i) {
        cv::Mat m;
        difference_mask(fs.frames[f][i], fs.backgrounds[i], oc.diff_threshold, m);
        mark_robot(fs.cameras[i], fs.robot, oc.robot_mask_margin_m, kMaskUnknown, m);
        masks.push_back(m);
      }
      const std::size_t n = carve_by_projection(builder.grid(), fs.cameras, masks, oc.min_cameras);
      base_ms.push_back(ms_since(t0));
      std::vector<const cv::Mat*> ptrs;
      for (const auto& m : masks) ptrs.push_back(&m);
      CarveResult lut;
      builder.grid().carve(ptrs, &fs.robot, lut);
      if (n != lut.occupied.size() + static_cast<std::size_t>(lut.robot_voxels_excluded)) ++mismatches;
    }
  }
  rusage u{};
  getrusage(RUSAGE_SELF, &u);  // before the flat grid below: the row's memory is its own
  // The carve alone against the flat table carve, set by set and in turn on the same masks,
  // so both see the same machine at the same moment (this VM's speed wanders by tens of
  // percent between processes): their ratio is the row's carve_speedup_vs_table.
  std::vector<double> inter_blocks, inter_flat;
  long inter_differ = 0;
  if (!flat) {
    OccupancyConfig foc = oc;
    foc.flat_tables = true;
    OccupancyGrid flat_grid(foc);
    for (std::size_t i = 0; i < fs.cameras.size(); ++i) flat_grid.set_camera(i, fs.cameras[i]);
    CarveResult a, b;
    for (std::size_t f = 0; f < fs.frames.size(); ++f) {
      std::vector<const cv::Mat*> ptrs;
      for (const auto& m : fs.frames[f]) ptrs.push_back(&m);
      builder.process(ptrs, &fs.robot, r);
      for (int k = 0; k < 3; ++k) {
        const auto t0 = WallClock::now();
        builder.grid().carve(builder.last_masks(), &fs.robot, a, builder.pool());
        inter_blocks.push_back(ms_since(t0));
        const auto t1 = WallClock::now();
        flat_grid.carve(builder.last_masks(), &fs.robot, b, builder.pool());
        inter_flat.push_back(ms_since(t1));
      }
      inter_differ += a.occupied != b.occupied;
    }
  }
  nlohmann::json j{{"cameras", fs.cameras.size()},
                   {"voxel_cm", voxel_m * 100},
                   {"voxels", builder.grid().voxel_count()},
                   {"threads", threads},
                   {"frame_sets", fs.frames.size()},
                   {"median_ms", percentile(ms, 0.5)},
                   {"p99_ms", percentile(ms, 0.99)},
                   {"cpu_cores", wall > 0 ? cpu / wall : 0.0},
                   {"peak_rss_mb", u.ru_maxrss / 1024.0},
                   {"tables_mb", builder.grid().table_bytes() / 1048576.0},
                   {"tables_build_ms", tables_ms},
                   {"centroid_error_mm", centroid_error * 1e3},
                   {"ghost_voxels_per_set", static_cast<double>(ghosts) / fs.frames.size()},
                   {"robot_regions", robot_regions},
                   {"difference_median_ms", percentile(diff_cold, 0.5)},
                   {"difference_warm_median_ms", percentile(diff_warm, 0.5)},
                   {"robot_mask_median_ms", percentile(robot_mask, 0.5)},
                   {"carve_median_ms", percentile(carve_ms, 0.5)},
                   {"carve_p99_ms", percentile(carve_ms, 0.99)},
                   {"voxel_hashes", hashes}};
  if (!flat) {
    j["blocks"] = builder.grid().block_count();
    j["blocks_swept_per_set"] = static_cast<double>(swept) / fs.frames.size();
    j["voxels_swept_per_set"] = static_cast<double>(swept_voxels) / fs.frames.size();
    j["carve_in_turn_median_ms"] = percentile(inter_blocks, 0.5);
    j["table_carve_in_turn_median_ms"] = percentile(inter_flat, 0.5);
    j["carve_in_turn_speedup_vs_table"] = percentile(inter_flat, 0.5) / percentile(inter_blocks, 0.5);
    j["carve_in_turn_sets_differing"] = inter_differ;
  }
  if (!base_ms.empty()) {
    j["baseline_median_ms"] = percentile(base_ms, 0.5);
    j["baseline_sweep_mismatches"] = mismatches;
  }
  return j;
}

nlohmann::json in_child(const std::function<nlohmann::json()>& fn) {
  int fd[2];
  if (pipe(fd) != 0) throw std::runtime_error("bench occupancy: pipe failed");
  const pid_t pid = fork();
  if (pid < 0) throw std::runtime_error("bench occupancy: fork failed");
  if (pid == 0) {
    close(fd[0]);
    std::string s;
    try {
      s = fn().dump();
    } catch (const std::exception& e) {
      s = nlohmann::json{{"error", e.what()}}.dump();
    }
    std::size_t off = 0;
    while (off < s.size()) {
      const ssize_t w = write(fd[1], s.data() + off, s.size() - off);
      if (w <= 0) break;
      off += static_cast<std::size_t>(w);
    }
    close(fd[1]);
    _exit(0);
  }
  close(fd[1]);
  std::string s;
  char buf[4096];
  for (ssize_t n; (n = read(fd[0], buf, sizeof buf)) > 0;) s.append(buf, static_cast<std::size_t>(n));
  close(fd[0]);
  int status = 0;
  waitpid(pid, &status, 0);
  if (s.empty())
    throw std::runtime_error("bench occupancy: a measurement process died (status " + std::to_string(status) + ")");
  auto j = nlohmann::json::parse(s);
  if (j.contains("error")) throw std::runtime_error("bench occupancy: " + j["error"].get<std::string>());
  return j;
}

}  // namespace

nlohmann::json bench_occupancy(const std::string& config_path, int frame_sets, const std::vector<int>& cameras,
                               const std::vector<double>& voxels_cm, std::ostream& progress) {
  const CellConfig cell = load_cell_config(config_path);
  // OpenCV's own worker pool off: the builder's threads are what is measured, and that pool
  // does not survive the fork of each measurement process
  cv::setNumThreads(0);
  nlohmann::json rows = nlohmann::json::array();
  for (const int n : cameras) {
    progress << "generating " << frame_sets << " frame sets of " << n << " cameras ...\n" << std::flush;
    const FrameSets fs = generate(cell, n, frame_sets);
    for (const double cm : voxels_cm) {
      // the projecting baseline once per configuration, with one thread; the flat table carve
      // at each thread count, each in its own process
      nlohmann::json one = in_child([&] { return measure(cell, fs, cm / 100, 1, 3, false); });
      nlohmann::json two = in_child([&] { return measure(cell, fs, cm / 100, 2, 0, false); });
      const nlohmann::json flat_one = in_child([&] { return measure(cell, fs, cm / 100, 1, 0, true); });
      const nlohmann::json flat_two = in_child([&] { return measure(cell, fs, cm / 100, 2, 0, true); });
      for (auto [row, flat] : {std::pair{&one, &flat_one}, std::pair{&two, &flat_two}}) {
        nlohmann::json& r = *row;
        r["speedup_vs_baseline"] = one["baseline_median_ms"].get<double>() / r["median_ms"].get<double>();
        r["baseline_median_ms"] = one["baseline_median_ms"];
        r["table_median_ms"] = (*flat)["median_ms"];
        r["table_p99_ms"] = (*flat)["p99_ms"];
        r["speedup_vs_table"] = (*flat)["median_ms"].get<double>() / r["median_ms"].get<double>();
        r["table_carve_median_ms"] = (*flat)["carve_median_ms"];
        r["carve_speedup_vs_table"] = (*flat)["carve_median_ms"].get<double>() / r["carve_median_ms"].get<double>();
        r["table_tables_mb"] = (*flat)["tables_mb"];
        r["tables_vs_table"] = r["tables_mb"].get<double>() / (*flat)["tables_mb"].get<double>();
        r["table_peak_rss_mb"] = (*flat)["peak_rss_mb"];
        r["voxels_identical"] =
            r["voxel_hashes"] == (*flat)["voxel_hashes"] && r["carve_in_turn_sets_differing"].get<long>() == 0;
        r.erase("voxel_hashes");
        std::ostringstream line;
        line << "  " << std::setw(2) << n << " cameras, " << cm << " cm, " << r["threads"]
             << " thread(s): " << std::fixed << std::setprecision(2) << r["median_ms"].get<double>() << " ms median, "
             << r["p99_ms"].get<double>() << " ms p99; flat table " << r["table_median_ms"].get<double>() << " ms ("
             << r["speedup_vs_table"].get<double>() << "x); the carve alone " << r["carve_median_ms"].get<double>()
             << " ms against " << r["table_carve_median_ms"].get<double>() << " ("
             << r["carve_speedup_vs_table"].get<double>() << "x; in turn in one process "
             << r["carve_in_turn_speedup_vs_table"].get<double>() << "x), voxels "
             << (r["voxels_identical"].get<bool>() ? "identical" : "DIFFER") << "\n";
        progress << line.str() << std::flush;
        rows.push_back(r);
      }
    }
  }
  return {{"benchmark", "occupancy"},
          {"config", config_path},
          {"cell_min_m", {kCellMin.x(), kCellMin.y(), kCellMin.z()}},
          {"cell_max_m", {kCellMax.x(), kCellMax.y(), kCellMax.z()}},
          {"image", "640x480"},
          {"rows", rows}};
}

}  // namespace manyeyes
