#pragma once
// The background collage (seed chapter 2): with the robot always in the cell, each camera's
// empty background is pieced together from frames taken with the robot in several poses. At
// each pose the robot is modelled as one cylinder per link (from the measured joint angles
// and the measured calibration); a pixel whose ray meets an inflated cylinder is hidden. The
// unhidden samples are averaged; pixels never revealed stay marked, not guessed.
#include <optional>
#include <string>
#include <vector>

#include <opencv2/core.hpp>

#include "manyeyes/camera_model.hpp"
#include "manyeyes/rx130.hpp"

namespace manyeyes {

// Each pixel's viewing ray of one camera, computed once per calibration.
class PixelRays {
 public:
  explicit PixelRays(const CameraModel& camera);
  const CameraModel& camera() const { return camera_; }
  const Vec3& at(int x, int y) const { return rays_[static_cast<std::size_t>(y) * camera_.intrinsics().width + x]; }

 private:
  CameraModel camera_;
  std::vector<Vec3> rays_;
};

// 255 where the ray of the pixel meets a robot part (links and lamp) inflated by margin_m
// (radius and both ends), 0 elsewhere.
void hidden_by_robot(const PixelRays& rays, const LinkCylinders& robot, double margin_m, cv::Mat& hidden);

class BackgroundCollage {
 public:
  BackgroundCollage(int width, int height);
  // Adds the frame's pixels where hidden == 0.
  void add(const cv::Mat& frame, const cv::Mat& hidden);
  int frames() const { return frames_; }
  // The mean of the revealed samples; 0 where a pixel was never revealed.
  cv::Mat background() const;
  // 255 where at least one frame revealed the pixel.
  cv::Mat revealed() const;
  double revealed_share() const;

 private:
  cv::Mat sum_, count_;  // CV_32F, CV_32S
  int frames_ = 0;
};

// The collage of one camera on disk: <dir>/background_<id>.png (8-bit grey) and
// <dir>/revealed_<id>.png (255 revealed, 0 never revealed).
struct CollageImages {
  cv::Mat background, revealed;
  std::string background_file;
};
std::string collage_background_path(const std::string& dir, int camera_id);
std::string collage_revealed_path(const std::string& dir, int camera_id);
// Written atomically (temporary file, then rename).
void write_collage(const std::string& dir, int camera_id, const cv::Mat& background, const cv::Mat& revealed);
// Nothing when the background file does not exist; InputError for an unreadable image, a
// missing or unreadable revealed mask, or sizes that differ.
std::optional<CollageImages> read_collage(const std::string& dir, int camera_id);

}  // namespace manyeyes
