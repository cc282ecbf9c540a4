#pragma once
// One calibration file per camera, in OpenCV's YAML convention (cv::FileStorage: the
// camera_matrix and distortion_coefficients nodes of OpenCV's calibration tools), plus the
// pose. The pipeline's camera models come only from these files.
#include <string>

#include "manyeyes/camera_model.hpp"

namespace manyeyes {

struct CameraCalibration {
  int camera_id = 0;
  CameraModel model;
  int points_used = 0;
  double reprojection_rms_px = 0;
  std::string calibrated_at;  // ISO 8601, UTC
  std::string method = "tsai+lm";
};

// The largest |distortion coefficient| a calibration file may hold (a larger one is no lens
// but a fit the points did not constrain).
constexpr double kMaxDistortionCoefficient = 1.0;

// <dir>/camera_<id>.yaml
std::string calibration_path(const std::string& dir, int camera_id);

// Written to a temporary file and renamed, so a reader never sees half a file.
void write_calibration_file(const std::string& path, const CameraCalibration& calibration);

// Throws InputError naming the file, the field, its value and what is allowed, for a missing
// or unreadable file, a syntax error, a missing field or a value out of range.
CameraCalibration read_calibration_file(const std::string& path);

}  // namespace manyeyes
