#pragma once
// Pinhole camera with radial distortion (OpenCV's model, k1, k2, k3; no tangential terms).
#include <array>
#include <limits>
#include <optional>

#include <Eigen/Core>

#include "manyeyes/geometry.hpp"

namespace manyeyes {

struct CameraIntrinsics {
  int width = 640;
  int height = 480;
  double fx = 560.0;
  double fy = 560.0;
  double cx = 319.5;
  double cy = 239.5;
  std::array<double, 5> distortion{};  // k1, k2, p1, p2, k3
};

class CameraModel {
 public:
  CameraModel() = default;
  // x_cam = rotation * x_world + translation
  CameraModel(CameraIntrinsics k, Mat3 rotation, Vec3 translation);
  // A camera at `position` aimed at `target`, image "up" as close to world +z as possible.
  static CameraModel look_at(const CameraIntrinsics& k, const Vec3& position, const Vec3& target);

  const CameraIntrinsics& intrinsics() const { return k_; }
  const Mat3& rotation() const { return r_; }
  const Vec3& translation() const { return t_; }
  Vec3 centre() const { return -r_.transpose() * t_; }

  Vec3 to_camera(const Vec3& world) const { return r_ * world + t_; }
  // Pixel coordinates of a world point, or nothing when it is behind the camera or outside the
  // lens model's field (beyond three image radii, or where the distortion folds back).
  std::optional<Eigen::Vector2d> project(const Vec3& world) const;
  // True when the point projects inside the image and lies in front of the camera.
  bool sees(const Vec3& world) const;
  // Unit ray (world frame) through a distorted pixel; iterative undistortion.
  Vec3 ray(const Eigen::Vector2d& pixel) const;

 private:
  CameraIntrinsics k_;
  Mat3 r_ = Mat3::Identity();
  Vec3 t_ = Vec3::Zero();
  double max_r2_ = std::numeric_limits<double>::infinity();  // squared normalised radius of the field
};

}  // namespace manyeyes
