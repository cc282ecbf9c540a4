#pragma once
// Image-space silhouettes of cylinders: the renderer draws the robot and the objects with
// them, and the occupancy builder marks where the robot hides the background.
#include <cstdint>

#include <opencv2/core.hpp>

#include "manyeyes/camera_model.hpp"
#include "manyeyes/rx130.hpp"

namespace manyeyes {

// Longest piece of a cylinder filled as one convex polygon by a distorting camera.
constexpr double kDistortedPieceM = 0.08;

// Fills the perspective silhouette of a cylinder (the convex hull of its two end circles,
// exact for a pinhole camera) with `value`. Returns false when part of it is behind the camera.
// `touched`, when given, grows to include every pixel the fill may have changed.
bool fill_cylinder(const CameraModel& camera, const Cylinder& cylinder, std::uint8_t value, cv::Mat& image,
                   cv::Rect* touched = nullptr);

// Sets to `value` every pixel where the robot (its links and lamp), inflated by `margin_m`, may be seen.
void mark_robot(const CameraModel& camera, const LinkCylinders& robot, double margin_m, std::uint8_t value,
                cv::Mat& mask);

}  // namespace manyeyes
