#include "bench.hpp"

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

using Clock = std::chrono::steady_clock;

double ms_since(Clock::time_point t0) { return std::chrono::duration<double, std::milli>(Clock::now() - t0).count(); }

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

double median(std::vector<double> v) {
  std::sort(v.begin(), v.end());
  return v[v.size() / 2];
}

}  // namespace

nlohmann::json bench_carve(const std::string& config_path, int frame_sets, bool progress) {
  const CellConfig cell = load_cell_config(config_path);
  const auto models = cell.camera_models();
  Rx130Kinematics kin(cell.robot.geometry);
  const IkResult ik = kin.inverse({Vec3(0.8, -0.1, 0.25), tool_down_rotation()}, cell.robot.home);
  const auto robot = kin.links(ik.status == IkStatus::kOk ? ik.q : cell.robot.home);
  // one rendered scene per frame set: the object moving along the belt, the arm lunging
  std::vector<std::vector<cv::Mat>> sets(static_cast<std::size_t>(frame_sets));
  std::vector<std::unique_ptr<SceneRenderer>> renderers;
  for (std::size_t i = 0; i < models.size(); ++i)
    renderers.push_back(
        std::make_unique<SceneRenderer>(models[i], cell.render.noise_sigma, 7 + i, cell.table_height_m));
  for (int f = 0; f < frame_sets; ++f) {
    const Vec3 obj(0.85, -0.3 + 0.003 * f, cell.table_height_m);
    std::vector<ShadedCylinder> shapes;
    for (const auto& l : robot.links) shapes.push_back({l, 230});
    shapes.push_back({{obj, obj + Vec3(0, 0, 0.06), 0.035}, 30});
    for (std::size_t i = 0; i < models.size(); ++i) {
      cv::Mat img, mask;
      renderers[i]->render(shapes, static_cast<std::uint64_t>(f), img);
      difference_mask(img, renderers[i]->background(), cell.occupancy.diff_threshold, mask);
      mark_robot(models[i], robot, cell.occupancy.robot_mask_margin_m, kMaskUnknown, mask);
      sets[static_cast<std::size_t>(f)].push_back(mask);
    }
  }
  OccupancyGrid grid(cell.occupancy);
  const auto t_lut = Clock::now();
  for (std::size_t i = 0; i < models.size(); ++i) grid.set_camera(i, models[i]);
  const double lut_build_ms = ms_since(t_lut);

  std::vector<double> lut_ms, baseline_ms;
  std::size_t mismatches = 0;
  CarveResult result;
  for (int f = 0; f < frame_sets; ++f) {
    const auto& masks = sets[static_cast<std::size_t>(f)];
    std::vector<const cv::Mat*> ptrs;
    for (const auto& m : masks) ptrs.push_back(&m);
    auto t0 = Clock::now();
    grid.carve(ptrs, &robot, result);
    lut_ms.push_back(ms_since(t0));
    const std::size_t lut_occupied = result.occupied.size() + static_cast<std::size_t>(result.robot_voxels_excluded);
    t0 = Clock::now();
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
