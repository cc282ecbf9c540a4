#pragma once
// Renders what one simulated camera sees: a cluttered static background (textured floor and
// walls, rendered once, through the lens distortion), the robot's link cylinders and the
// objects drawn over it in depth order, spheres (the calibration lamp) ray cast with
// occlusion and anti-aliasing, then a slight per-frame gain flicker and sensor noise.
//
// render() is incremental: the static scene is drawn once per camera into a canvas, each
// frame draws only the robot and the objects into it (inside their image bounds), applies
// flicker and noise in one fused pass straight into the output, and restores the bounds it
// drew. render_full() is the same image the direct way (copy the background, draw, a
// per-pixel table pass): the reference the incremental one is checked and benchmarked against.
#include <cstdint>
#include <vector>

#include <opencv2/core.hpp>

#include "manyeyes/camera_model.hpp"
#include "manyeyes/world_model.hpp"

namespace manyeyes {

struct ShadedCylinder {
  Cylinder cylinder;
  std::uint8_t grey = 128;
};

struct ShadedSphere {
  Vec3 centre = Vec3::Zero();
  double radius = 0;
  std::uint8_t grey = 128;
};

struct Scene {
  std::vector<ShadedCylinder> cylinders;
  std::vector<ShadedSphere> spheres;  // drawn last; any cylinder in front hides them
};

// The calibration lamp's grey level, lit and dark.
constexpr std::uint8_t kLampLit = 250, kLampDark = 95;

// The workcell as the simulated cameras see it: the robot's links (if known), its lamp, and
// the objects.
Scene workcell_scene(const LinkCylinders* robot, bool lamp_lit, const std::vector<ObjectState>& objects);

class SceneRenderer {
 public:
  // gain_flicker: standard deviation of the per-frame gain (0.01 = 1 %).
  SceneRenderer(const CameraModel& camera, double noise_sigma, double gain_flicker, unsigned seed, double floor_z);
  // A copy draws on a canvas of its own (cv::Mat copies share pixels).
  SceneRenderer(const SceneRenderer& other);
  SceneRenderer& operator=(const SceneRenderer& other);
  SceneRenderer(SceneRenderer&&) = default;
  SceneRenderer& operator=(SceneRenderer&&) = default;
  // The empty cell as this camera sees it, without noise or flicker.
  const cv::Mat& background() const { return background_; }
  const CameraModel& camera() const { return camera_; }
  // Draws the scene over the background, then flicker and noise; `frame_index` picks both so
  // a frame is reproducible. `out` is (re)allocated as CV_8UC1 unless it already is one of
  // the image's size (it may wrap a sample's buffer). One thread at a time per renderer (the
  // canvas); returns the bounds drawn this frame (empty: nothing moved into view).
  cv::Rect render(const Scene& scene, std::uint64_t frame_index, cv::Mat& out);
  // The same frame the direct way, pixel for pixel; thread-safe.
  void render_full(const Scene& scene, std::uint64_t frame_index, cv::Mat& out) const;
  // Only the silhouettes (255) on black: the true foreground mask, for evaluation.
  void silhouettes(const Scene& scene, cv::Mat& out) const;
  // The gain of frame `frame_index` (1 when there is no flicker).
  double gain(std::uint64_t frame_index) const;

 private:
  void draw(const Scene& scene, cv::Mat& img, bool mask, cv::Rect* touched = nullptr) const;
  void draw_sphere(const ShadedSphere& s, const std::vector<ShadedCylinder>& occluders, cv::Mat& img, bool mask,
                   cv::Rect* touched) const;
  // Flicker and noise of frame `frame_index` from `src` into `dst` (same size, CV_8UC1).
  void sense(const cv::Mat& src, std::uint64_t frame_index, cv::Mat& dst) const;
  CameraModel camera_;
  cv::Mat background_;
  cv::Mat canvas_;  // the background, plus this frame's drawing while render() runs
  std::vector<std::int8_t> noise_;
  double noise_sigma_, gain_flicker_;
};

}  // namespace manyeyes
