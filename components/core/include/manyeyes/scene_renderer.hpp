#pragma once
// Renders what one simulated camera sees: a cluttered static background (textured floor and
// walls, rendered once), the robot's link cylinders and the objects drawn over it in depth
// order, then sensor noise.
#include <cstdint>
#include <vector>

#include <opencv2/core.hpp>

#include "manyeyes/camera_model.hpp"

namespace manyeyes {

struct ShadedCylinder {
  Cylinder cylinder;
  std::uint8_t grey = 128;
};

class SceneRenderer {
 public:
  SceneRenderer(const CameraModel& camera, double noise_sigma, unsigned seed, double floor_z);
  // The empty cell as this camera sees it, without noise.
  const cv::Mat& background() const { return background_; }
  // Draws the shapes over the background and adds noise; `frame_index` picks the noise so a
  // frame is reproducible. `out` is (re)allocated as CV_8UC1.
  void render(const std::vector<ShadedCylinder>& shapes, std::uint64_t frame_index, cv::Mat& out) const;
  // Only the silhouettes (255) on black: the true foreground mask, for evaluation.
  void silhouettes(const std::vector<ShadedCylinder>& shapes, cv::Mat& out) const;

 private:
  void draw(const std::vector<ShadedCylinder>& shapes, cv::Mat& img, bool mask) const;
  CameraModel camera_;
  cv::Mat background_;
  std::vector<std::int8_t> noise_;
  double noise_sigma_;
};

}  // namespace manyeyes
