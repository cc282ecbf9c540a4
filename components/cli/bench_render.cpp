// `manyeyes bench render`: the simulated camera array's renderer. Today's full renderer (copy
// the background, draw, a per-pixel table pass for flicker and noise) against the incremental
// one (static scene drawn once; each frame only the robot and the objects inside their
// bounds, then one fused flicker-and-noise pass), on the same scenes and frame indices in the
// same run, one camera after another; and the array as it runs live, its cameras rendered
// concurrently on the worker pool. Every pixel of both is compared (docs/performance.md).
#include <algorithm>
#include <cmath>
#include <iostream>

#include "bench.hpp"
#include "bench_util.hpp"
#include "manyeyes/cell_config.hpp"
#include "manyeyes/scene_renderer.hpp"
#include "manyeyes/worker_pool.hpp"

namespace manyeyes {
namespace {

using bench_util::median;
using bench_util::ms_since;
using bench_util::WallClock;

struct Moments {
  double sum = 0, sum2 = 0;
  long n = 0;
  void add(double x) {
    sum += x;
    sum2 += x * x;
    ++n;
  }
  double mean() const { return n ? sum / n : 0.0; }
  double stdev() const { return n > 1 ? std::sqrt(std::max(0.0, sum2 / n - mean() * mean())) : 0.0; }
};

}  // namespace

nlohmann::json bench_render(const std::string& config_path, int frame_sets, int threads, std::ostream& progress) {
  const CellConfig cell = load_cell_config(config_path);
  Rx130Kinematics kin(cell.robot.geometry);
  std::vector<SceneRenderer> renderers, noiseless;
  for (const auto& placement : cell.cameras) {
    const CameraModel m = cell.true_model(placement.id);
    renderers.emplace_back(m, cell.render.noise_sigma, cell.render.gain_flicker, cell.render.seed * 101 + placement.id,
                           cell.table_height_m);
    noiseless.emplace_back(m, 0.0, 0.0, 1, cell.table_height_m);
  }
  const std::size_t cams = renderers.size();
  // The catch: the arm following the object from above and lunging, the object on the belt.
  std::vector<Scene> scenes;
  for (int f = 0; f < frame_sets; ++f) {
    const double s = frame_sets > 1 ? static_cast<double>(f) / (frame_sets - 1) : 0.0;
    const Vec3 object(0.85, -0.35 + 0.4 * s, cell.table_height_m);
    const Vec3 tool = object + Vec3(0, 0, 0.35 - 0.25 * std::max(0.0, 2 * s - 1));
    const IkResult ik = kin.inverse({tool, tool_down_rotation()}, cell.robot.home);
    const auto robot = kin.links(ik.status == IkStatus::kOk ? ik.q : cell.robot.home);
    scenes.push_back(workcell_scene(&robot, false, {{0, object, Vec3(0, 0.09, 0), 0.035, 0.07, 30}}));
  }

  std::vector<double> full_ms, incremental_ms, array_ms;
  long pixels = 0, identical = 0, static_pixels = 0, static_identical = 0;
  Moments noise_static_full, noise_static_new, noise_dynamic_full, noise_dynamic_new;
  std::vector<double> gain_full, gain_new;
  cv::Mat full, incremental, clean;
  for (int f = 0; f < frame_sets; ++f) {
    const Scene& scene = scenes[static_cast<std::size_t>(f)];
    double t_full = 0, t_new = 0;
    for (std::size_t i = 0; i < cams; ++i) {
      const std::uint64_t index = static_cast<std::uint64_t>(f) * 64 + i;
      auto t0 = WallClock::now();
      renderers[i].render_full(scene, index, full);
      t_full += ms_since(t0);
      t0 = WallClock::now();
      const cv::Rect drawn = renderers[i].render(scene, index, incremental);
      t_new += ms_since(t0);
      noiseless[i].render_full(scene, 0, clean);
      // every pixel compared; "static" is outside the bounds drawn this frame
      double sum_full = 0, sum_new = 0, sum_clean = 0;
      for (int y = 0; y < full.rows; ++y) {
        const auto* a = full.ptr<std::uint8_t>(y);
        const auto* b = incremental.ptr<std::uint8_t>(y);
        const auto* c = clean.ptr<std::uint8_t>(y);
        for (int x = 0; x < full.cols; ++x) {
          const bool dynamic = drawn.contains(cv::Point(x, y));
          const bool same = a[x] == b[x];
          ++pixels;
          identical += same;
          if (!dynamic) {
            ++static_pixels;
            static_identical += same;
          }
          // noise: the residual against the noiseless image, where neither clips
          if (c[x] > 20 && c[x] < 235) {
            (dynamic ? noise_dynamic_full : noise_static_full).add(a[x] - c[x]);
            (dynamic ? noise_dynamic_new : noise_static_new).add(b[x] - c[x]);
          }
          sum_full += a[x];
          sum_new += b[x];
          sum_clean += c[x];
        }
      }
      gain_full.push_back(sum_full / sum_clean);
      gain_new.push_back(sum_new / sum_clean);
    }
    full_ms.push_back(t_full);
    incremental_ms.push_back(t_new);
    if (progress && (f + 1) % std::max(1, frame_sets / 10) == 0)
      progress << "  frame set " << (f + 1) << "/" << frame_sets << "\r" << std::flush;
  }
  // The array as it runs live: the cameras of a set rendered concurrently into their samples.
  WorkerPool pool(threads);
  std::vector<cv::Mat> outputs(cams);
  for (int f = 0; f < frame_sets; ++f) {
    const Scene& scene = scenes[static_cast<std::size_t>(f)];
    const auto t0 = WallClock::now();
    pool.run(cams,
             [&](std::size_t i) { renderers[i].render(scene, static_cast<std::uint64_t>(f) * 64 + i, outputs[i]); });
    array_ms.push_back(ms_since(t0));
  }
  if (progress) progress << "\n";
  auto flicker = [](const std::vector<double>& g) {
    Moments m;
    for (double x : g) m.add(x);
    return m.stdev();
  };
  const double full_med = median(full_ms), new_med = median(incremental_ms), array_med = median(array_ms);
  return {{"benchmark", "render"},
          {"config", config_path},
          {"cameras", cams},
          {"width", full.cols},
          {"height", full.rows},
          {"frame_sets", frame_sets},
          {"full_render_ms_median", full_med},
          {"incremental_render_ms_median", new_med},
          {"incremental_speedup_single_thread", full_med / new_med},
          {"array_threads", threads},
          {"array_ms_median", array_med},
          // the new renderer as the camera array runs it: incremental, the set's cameras concurrent
          {"speedup_vs_full_render", full_med / array_med},
          {"pixels_compared", pixels},
          {"pixels_identical_fraction", static_cast<double>(identical) / static_cast<double>(pixels)},
          {"static_pixels_compared", static_pixels},
          {"static_pixels_identical", static_identical == static_pixels},
          {"noise_sigma_static", {{"full", noise_static_full.stdev()}, {"incremental", noise_static_new.stdev()}}},
          {"noise_sigma_dynamic", {{"full", noise_dynamic_full.stdev()}, {"incremental", noise_dynamic_new.stdev()}}},
          {"gain_flicker_sigma", {{"full", flicker(gain_full)}, {"incremental", flicker(gain_new)}}},
          {"config_noise_sigma", cell.render.noise_sigma},
          {"config_gain_flicker", cell.render.gain_flicker}};
}

}  // namespace manyeyes
