#pragma once
// Renders what one simulated camera sees: a cluttered static background (textured floor and
// walls, rendered once, through the lens distortion), the robot's link cylinders and the
// objects drawn over it in depth order, spheres (the calibration lamp) ray cast with
// occlusion and anti-aliasing, then a slight per-frame gain flicker and sensor noise.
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
  // The empty cell as this camera sees it, without noise or flicker.
  const cv::Mat& background() const { return background_; }
  const CameraModel& camera() const { return camera_; }
  // Draws the scene over the background, then flicker and noise; `frame_index` picks both so
  // a frame is reproducible. `out` is (re)allocated as CV_8UC1.
  void render(const Scene& scene, std::uint64_t frame_index, cv::Mat& out) const;
  // Only the silhouettes (255) on black: the true foreground mask, for evaluation.
  void silhouettes(const Scene& scene, cv::Mat& out) const;
  // The gain of frame `frame_index` (1 when there is no flicker).
  double gain(std::uint64_t frame_index) const;

 private:
  void draw(const Scene& scene, cv::Mat& img, bool mask) const;
  void draw_sphere(const ShadedSphere& s, const std::vector<ShadedCylinder>& occluders, cv::Mat& img, bool mask) const;
  CameraModel camera_;
  cv::Mat background_;
  std::vector<std::int8_t> noise_;
  double noise_sigma_, gain_flicker_;
};

}  // namespace manyeyes
