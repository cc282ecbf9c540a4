// The simulated cameras' renderer: the incremental path (canvas, bounds, fused sensor pass)
// gives the full renderer's image pixel for pixel, frame after frame, whatever moved before.
#include <gtest/gtest.h>

#include <random>

#include "manyeyes/cell_config.hpp"
#include "manyeyes/rx130.hpp"
#include "manyeyes/scene_renderer.hpp"
#include "manyeyes/sensor_response.hpp"

using namespace manyeyes;

namespace {

const CellConfig& cell() {
  static const CellConfig c = load_cell_config(std::string(MANYEYES_SOURCE_DIR) + "/config/cell.yaml");
  return c;
}

long differing(const cv::Mat& a, const cv::Mat& b) { return cv::countNonZero(a != b); }

}  // namespace

TEST(SensorResponse, TheFusedPassEqualsTheRoundedTableForEveryGainAndLevel) {
  std::mt19937 rng(5);
  std::vector<std::uint8_t> src(256 * 255);
  std::vector<std::int8_t> noise(src.size());
  for (std::size_t i = 0; i < src.size(); ++i) {
    src[i] = static_cast<std::uint8_t>(i % 256);
    noise[i] = static_cast<std::int8_t>(static_cast<int>(i / 256) - 127);  // every level with every noise value
  }
  std::uniform_real_distribution<double> gains(0.9, 1.1);
  int fixed = 0;
  std::vector<std::uint8_t> out(src.size());
  for (int k = 0; k < 2000; ++k) {
    const double g = k == 0 ? 1.0 : gains(rng);
    const SensorResponse r(g);
    fixed += r.fixed_point();
    r.apply(src.data(), noise.data(), out.data(), src.size());
    for (std::size_t i = 0; i < src.size(); ++i) {
      const int lit = static_cast<int>(std::clamp(std::lround(g * src[i]), 0L, 255L)) + noise[i];
      ASSERT_EQ(out[i], std::clamp(lit, 0, 255))
          << "gain " << g << " level " << int(src[i]) << " noise " << int(noise[i]);
    }
  }
  // the fast path is the rule, the table the exception
  EXPECT_GT(fixed, 1900);
}

TEST(SceneRenderer, IncrementalFramesEqualTheFullRenderFrameAfterFrame) {
  const CellConfig& c = cell();
  Rx130Kinematics kin(c.robot.geometry);
  std::mt19937 rng(11);
  std::uniform_real_distribution<double> x(0.5, 1.2), y(-0.5, 0.5), up(0.15, 0.6);
  for (const auto& placement : c.cameras) {
    SceneRenderer r(c.true_model(placement.id), c.render.noise_sigma, c.render.gain_flicker, 3 + placement.id,
                    c.table_height_m);
    cv::Mat full, incremental;
    for (int f = 0; f < 40; ++f) {
      // the arm anywhere over the belt, lamp out (lit or dark) or in, an object or none
      const Vec3 obj(x(rng), y(rng), c.table_height_m);
      const IkResult ik = kin.inverse({obj + Vec3(0, 0, up(rng)), tool_down_rotation()}, c.robot.home);
      const auto robot = kin.links(ik.status == IkStatus::kOk ? ik.q : c.robot.home, f % 3 != 0);
      std::vector<ObjectState> objects;
      if (f % 4 != 1) objects.push_back({0, obj, Vec3::Zero(), 0.035, 0.06, 30});
      const Scene scene = f % 7 == 6 ? Scene{} : workcell_scene(&robot, f % 2 == 0, objects);
      const std::uint64_t index = static_cast<std::uint64_t>(f) * 64 + placement.id;
      r.render_full(scene, index, full);
      const cv::Rect drawn = r.render(scene, index, incremental);
      ASSERT_EQ(differing(full, incremental), 0) << "camera " << placement.id << " frame " << f;
      if (scene.cylinders.empty()) {
        EXPECT_TRUE(drawn.empty());
      }
    }
    // after all that, an empty scene is the background under noise: nothing left behind
    r.render_full({}, 999, full);
    r.render({}, 999, incremental);
    EXPECT_EQ(differing(full, incremental), 0) << "camera " << placement.id;
  }
}

TEST(SceneRenderer, RendersIntoACallersBufferAndCopiesDrawOnTheirOwnCanvas) {
  const CellConfig& c = cell();
  Rx130Kinematics kin(c.robot.geometry);
  const auto robot = kin.links(c.robot.home);
  const Scene scene = workcell_scene(&robot, false, {});
  SceneRenderer a(c.true_model(0), c.render.noise_sigma, c.render.gain_flicker, 1, c.table_height_m);
  std::vector<std::uint8_t> buffer(static_cast<std::size_t>(a.background().total()));
  cv::Mat wrapped(a.background().rows, a.background().cols, CV_8UC1, buffer.data());
  a.render(scene, 5, wrapped);
  EXPECT_EQ(wrapped.data, buffer.data());  // written in place, not reallocated
  SceneRenderer b = a;
  cv::Mat from_b, full;
  b.render(scene, 6, from_b);
  a.render({}, 6, wrapped);  // a's canvas is not b's
  a.render_full({}, 6, full);
  EXPECT_EQ(differing(full, wrapped), 0);
  b.render_full(scene, 6, full);
  EXPECT_EQ(differing(full, from_b), 0);
}
