#include "bench.hpp"
#include "bench_util.hpp"

#include <signal.h>
#include <sys/resource.h>
#include <sys/wait.h>
#include <unistd.h>

#include <filesystem>
#include <thread>

#include "manyeyes/dds/topics.hpp"
#include "recorder.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <iostream>

#include "manyeyes/cell_config.hpp"
#include "manyeyes/occupancy_grid.hpp"
#include "manyeyes/scene_renderer.hpp"
#include "manyeyes/silhouette.hpp"

namespace manyeyes {
namespace {

using bench_util::median;
using bench_util::ms_since;
using bench_util::WallClock;

}  // namespace

// The baseline: the same fusion rule, projecting each voxel centre through each camera model
// on every frame set instead of reading a table built once per calibration.
std::size_t carve_by_projection(const OccupancyGrid& grid, const std::vector<CameraModel>& cams,
                                const std::vector<cv::Mat>& masks, int min_cameras) {
  std::size_t occupied = 0;
  for (std::size_t v = 0; v < grid.voxel_count(); ++v) {
    const Vec3 c = grid.centre_of(static_cast<std::int32_t>(v));
    int agree = 0;
    bool empty = false;
    for (std::size_t k = 0; k < cams.size() && !empty; ++k) {
      const auto px = cams[k].project(c);
      if (!px) continue;
      const long u = std::lround(px->x()), w = std::lround(px->y());
      if (u < 0 || w < 0 || u >= masks[k].cols || w >= masks[k].rows) continue;
      const std::uint8_t say = masks[k].at<std::uint8_t>(static_cast<int>(w), static_cast<int>(u));
      if (say == kMaskEmpty)
        empty = true;
      else if (say == kMaskOccupied)
        ++agree;
    }
    if (!empty && agree >= min_cameras) ++occupied;
  }
  return occupied;
}

nlohmann::json bench_carve(const std::string& config_path, int frame_sets, bool progress) {
  const CellConfig cell = load_cell_config(config_path);
  const auto models = cell.camera_models();
  const auto robot = bench_util::arm_over(cell, Vec3(0.8, -0.1, 0.25));
  // one rendered scene per frame set: the object moving along the belt, the arm lunging
  std::vector<std::vector<cv::Mat>> sets(static_cast<std::size_t>(frame_sets));
  std::vector<std::unique_ptr<SceneRenderer>> renderers;
  for (std::size_t i = 0; i < models.size(); ++i)
    renderers.push_back(std::make_unique<SceneRenderer>(models[i], cell.render.noise_sigma, cell.render.gain_flicker,
                                                        7 + i, cell.table_height_m));
  for (int f = 0; f < frame_sets; ++f) {
    const Scene scene = bench_util::catch_scene(robot, f, cell.table_height_m);
    for (std::size_t i = 0; i < models.size(); ++i) {
      cv::Mat img, mask;
      renderers[i]->render(scene, static_cast<std::uint64_t>(f), img);
      difference_mask(img, renderers[i]->background(), cell.occupancy.diff_threshold, mask);
      mark_robot(models[i], robot, cell.occupancy.robot_mask_margin_m, kMaskUnknown, mask);
      sets[static_cast<std::size_t>(f)].push_back(mask);
    }
  }
  OccupancyGrid grid(cell.occupancy);
  const auto t_lut = WallClock::now();
  for (std::size_t i = 0; i < models.size(); ++i) grid.set_camera(i, models[i]);
  const double lut_build_ms = ms_since(t_lut);

  std::vector<double> lut_ms, baseline_ms;
  std::size_t mismatches = 0;
  CarveResult result;
  for (int f = 0; f < frame_sets; ++f) {
    const auto& masks = sets[static_cast<std::size_t>(f)];
    std::vector<const cv::Mat*> ptrs;
    for (const auto& m : masks) ptrs.push_back(&m);
    auto t0 = WallClock::now();
    grid.carve(ptrs, &robot, result);
    lut_ms.push_back(ms_since(t0));
    const std::size_t lut_occupied = result.occupied.size() + static_cast<std::size_t>(result.robot_voxels_excluded);
    t0 = WallClock::now();
    const std::size_t base_occupied = carve_by_projection(grid, models, masks, cell.occupancy.min_cameras);
    baseline_ms.push_back(ms_since(t0));
    if (base_occupied != lut_occupied) ++mismatches;
    if (progress && (f + 1) % std::max(1, frame_sets / 10) == 0)
      std::cerr << "  frame set " << (f + 1) << "/" << frame_sets << "\r" << std::flush;
  }
  if (progress) std::cerr << "\n";
  const double lut = median(lut_ms), base = median(baseline_ms);
  return {{"benchmark", "carve"},
          {"config", config_path},
          {"cameras", models.size()},
          {"voxels", grid.voxel_count()},
          {"voxel_m", grid.voxel_size()},
          {"frame_sets", frame_sets},
          {"lut_build_ms", lut_build_ms},
          {"carve_lut_ms_median", lut},
          {"carve_projection_ms_median", base},
          {"speedup", base / lut},
          {"frame_sets_per_s_lut", 1000.0 / lut},
          {"result_mismatches", mismatches}};
}

}  // namespace manyeyes

// ---- bench record ------------------------------------------------------------------------

namespace manyeyes {

using bench_util::cpu_seconds;

nlohmann::json bench_record(const std::string& self, const std::string& config, const std::string& qos, int domain,
                            double seconds, const std::string& out_dir) {
  namespace fs = std::filesystem;
  fs::create_directories(out_dir);
  const std::string file = out_dir + "/bench.mcap";
  SteadyClock clock;
  const auto contracts = dds::ContractSet::load(qos);
  const CellConfig cell = load_cell_config(config);
  dds::Node node("recorder", contracts, domain, clock);
  RecordOptions opt;
  opt.path = file;
  opt.topics = dds::topics::workcell(cell);
  nlohmann::json j;
  {
    Recorder recorder(node, opt);
    node.start();
    const pid_t pid = fork();
    if (pid == 0) {
      const std::string d = std::to_string(domain), dur = std::to_string(seconds + 1);
      const std::string run_dir = out_dir + "/demo";
      const std::string log = out_dir + "/demo.log";
      if (FILE* f = std::fopen(log.c_str(), "w")) {  // the cell's own output is not the benchmark's
        dup2(fileno(f), 1);
        dup2(fileno(f), 2);
      }
      execl(self.c_str(), self.c_str(), "demo", "--config", config.c_str(), "--qos", qos.c_str(), "--domain", d.c_str(),
            "--duration", dur.c_str(), "--out", run_dir.c_str(), static_cast<char*>(nullptr));
      _exit(127);
    }
    std::this_thread::sleep_for(std::chrono::seconds(2));  // the cell's start-up
    const double cpu0 = cpu_seconds();
    const auto t0 = WallClock::now();
    const auto bytes0 = recorder.file_bytes();
    std::this_thread::sleep_for(std::chrono::duration<double>(seconds - 2));
    const double wall = std::chrono::duration<double>(WallClock::now() - t0).count();
    const double cpu = cpu_seconds() - cpu0;
    const auto bytes1 = recorder.file_bytes();
    int status = 0;
    waitpid(pid, &status, 0);
    node.stop();
    recorder.stop();
    const auto rep = recorder.report();
    const auto alarms = node.alarms().counts();
    j = {{"benchmark", "record"},
         {"seconds_measured", wall},
         {"mb_per_s", (bytes1 - bytes0) / 1e6 / wall},
         {"cpu_share_of_one_core", cpu / wall},
         {"compression_ratio", rep["compression_ratio"]},
         {"messages", rep["messages"]},
         {"dropped", rep["dropped"]},
         {"lost_in_transport", alarms.count("sample_lost") ? alarms.at("sample_lost") : 0},
         {"file_bytes", rep["file_bytes"]},
         {"demo_exit_status", WIFEXITED(status) ? WEXITSTATUS(status) : -1}};
  }
  // baseline: the writer alone on the same messages, zstd against no compression
  std::vector<storage::Message> messages;
  std::vector<storage::Channel> channels;
  std::map<std::uint16_t, storage::Schema> schemas;
  storage::McapReader(file).read([&](const storage::Message& m, const storage::Channel& c, const storage::Schema* s) {
    messages.push_back(m);
    if (s) schemas[c.schema_id] = *s;
    if (std::none_of(channels.begin(), channels.end(), [&](const auto& x) { return x.id == c.id; }))
      channels.push_back(c);
  });
  auto write_all = [&](bool compress) {
    storage::WriterOptions w;
    w.compress = compress;
    const auto t = WallClock::now();
    storage::McapWriter writer(out_dir + (compress ? "/zstd.mcap" : "/plain.mcap"), w);
    std::map<std::uint16_t, std::uint16_t> sid, cid;
    for (const auto& [id, s] : schemas) sid[id] = writer.add_schema(s.name, s.encoding, s.data);
    for (const auto& c : channels)
      cid[c.id] = writer.add_channel(sid[c.schema_id], c.topic, c.message_encoding, c.metadata);
    for (auto m : messages) {
      m.channel_id = cid[m.channel_id];
      writer.write(m);
    }
    writer.close();
    return std::make_pair(std::chrono::duration<double>(WallClock::now() - t).count(), writer.bytes_written());
  };
  const auto [t_plain, b_plain] = write_all(false);
  const auto [t_zstd, b_zstd] = write_all(true);
  std::uint64_t payload = 0;
  for (const auto& m : messages) payload += m.data.size();
  j["writer_mb_per_s_plain"] = payload / 1e6 / t_plain;
  j["writer_mb_per_s_zstd"] = payload / 1e6 / t_zstd;
  j["zstd_cost_ratio"] = t_zstd / t_plain;
  j["zstd_size_ratio"] = static_cast<double>(b_plain) / static_cast<double>(b_zstd);
  fs::remove(out_dir + "/zstd.mcap");
  fs::remove(out_dir + "/plain.mcap");
  return j;
}

}  // namespace manyeyes
