#include "manyeyes/calibration_file.hpp"

#include <cmath>
#include <cstdio>
#include <filesystem>
#include <sstream>

#include <opencv2/core.hpp>

#include "manyeyes/errors.hpp"

namespace manyeyes {

std::string calibration_path(const std::string& dir, int camera_id) {
  return dir + "/camera_" + std::to_string(camera_id) + ".yaml";
}

void write_calibration_file(const std::string& path, const CameraCalibration& c) {
  const auto& k = c.model.intrinsics();
  const std::string tmp = path + ".tmp.yaml";
  {
    cv::FileStorage fs(tmp, cv::FileStorage::WRITE);
    if (!fs.isOpened())
      throw InputError(path, "(file)", "(cannot write)", "the calibration directory must be writable");
    fs << "camera_id" << c.camera_id;
    fs << "image_width" << k.width << "image_height" << k.height;
    const cv::Mat km = (cv::Mat_<double>(3, 3) << k.fx, 0, k.cx, 0, k.fy, k.cy, 0, 0, 1);
    fs << "camera_matrix" << km;
    cv::Mat d(1, 5, CV_64F);
    for (int i = 0; i < 5; ++i) d.at<double>(i) = k.distortion[i];
    fs << "distortion_coefficients" << d;
    cv::Mat r(3, 3, CV_64F), t(3, 1, CV_64F);
    for (int i = 0; i < 9; ++i) r.at<double>(i / 3, i % 3) = c.model.rotation()(i / 3, i % 3);
    for (int i = 0; i < 3; ++i) t.at<double>(i) = c.model.translation()[i];
    fs.writeComment("pose: x_camera = rotation_world_to_camera * x_world + translation_world_to_camera (metres)");
    fs << "rotation_world_to_camera" << r << "translation_world_to_camera" << t;
    fs << "points_used" << c.points_used << "reprojection_rms_px" << c.reprojection_rms_px;
    fs << "calibrated_at" << c.calibrated_at << "method" << c.method;
  }
  std::filesystem::rename(tmp, path);
}

namespace {

class Fields {
 public:
  Fields(const cv::FileStorage& fs, std::string file) : fs_(fs), file_(std::move(file)) {}

  cv::FileNode node(const std::string& name) const {
    cv::FileNode n = fs_[name];
    if (n.empty()) throw InputError(file_, name, "(missing)", "every calibration file has " + name);
    return n;
  }
  double number(const std::string& name, double lo, double hi) const {
    return check(name, real(node(name), name), lo, hi);
  }
  cv::Mat matrix(const std::string& name, int rows, int cols) const {
    cv::FileNode n = node(name);
    cv::Mat m;
    try {
      n >> m;
    } catch (const cv::Exception&) {
    }
    if (m.empty() || m.total() != static_cast<std::size_t>(rows * cols) || m.channels() != 1) {
      std::ostringstream s;
      s << (m.empty() ? "(not a matrix)" : std::to_string(m.rows) + "x" + std::to_string(m.cols));
      throw InputError(file_, name, s.str(),
                       "must be an OpenCV matrix of " + std::to_string(rows) + "x" + std::to_string(cols) + " numbers");
    }
    m.convertTo(m, CV_64F);
    m = m.reshape(1, rows);
    for (int i = 0; i < rows * cols; ++i)
      if (!std::isfinite(m.at<double>(i / cols, i % cols)))
        throw InputError(file_, name + "[" + std::to_string(i) + "]", "(not finite)", "must be a finite number");
    return m;
  }
  double check(const std::string& name, double v, double lo, double hi) const {
    if (!std::isfinite(v) || v < lo || v > hi) {
      std::ostringstream s, r;
      s << v;
      r << "must be in [" << lo << ", " << hi << "]";
      throw InputError(file_, name, s.str(), r.str());
    }
    return v;
  }

 private:
  double real(const cv::FileNode& n, const std::string& name) const {
    if (!n.isReal() && !n.isInt()) throw InputError(file_, name, "(not a number)", "must be a number");
    return static_cast<double>(n);
  }
  const cv::FileStorage& fs_;
  std::string file_;
};

}  // namespace

CameraCalibration read_calibration_file(const std::string& path) {
  if (!std::filesystem::exists(path))
    throw InputError(path, "(file)", "(missing)", "run `manyeyes calibrate` to write it");
  cv::FileStorage fs;
  try {
    if (!fs.open(path, cv::FileStorage::READ))
      throw InputError(path, "(file)", "(unreadable)", "an OpenCV YAML calibration file written by manyeyes calibrate");
  } catch (const cv::Exception& e) {
    throw InputError(path, "(syntax)", "(not OpenCV YAML)", std::string("could not be parsed: ") + e.err);
  }
  const Fields f(fs, path);
  CameraCalibration c;
  c.camera_id = static_cast<int>(f.number("camera_id", 0, 63));
  CameraIntrinsics k;
  k.width = static_cast<int>(f.number("image_width", 16, 4096));
  k.height = static_cast<int>(f.number("image_height", 16, 4096));
  const cv::Mat km = f.matrix("camera_matrix", 3, 3);
  k.fx = f.check("camera_matrix[0][0] (fx)", km.at<double>(0, 0), 1, 1e5);
  k.fy = f.check("camera_matrix[1][1] (fy)", km.at<double>(1, 1), 1, 1e5);
  k.cx = f.check("camera_matrix[0][2] (cx)", km.at<double>(0, 2), 0, k.width - 1);
  k.cy = f.check("camera_matrix[1][2] (cy)", km.at<double>(1, 2), 0, k.height - 1);
  const cv::Mat d = f.matrix("distortion_coefficients", 1, 5);
  for (int i = 0; i < 5; ++i)
    k.distortion[i] = f.check("distortion_coefficients[" + std::to_string(i) + "]", d.at<double>(0, i),
                              -kMaxDistortionCoefficient, kMaxDistortionCoefficient);
  const cv::Mat rm = f.matrix("rotation_world_to_camera", 3, 3);
  const cv::Mat tm = f.matrix("translation_world_to_camera", 3, 1);
  Mat3 r;
  Vec3 t;
  for (int i = 0; i < 9; ++i) r(i / 3, i % 3) = rm.at<double>(i / 3, i % 3);
  for (int i = 0; i < 3; ++i)
    t[i] = f.check("translation_world_to_camera[" + std::to_string(i) + "]", tm.at<double>(i, 0), -100, 100);
  const double ortho = (r.transpose() * r - Mat3::Identity()).cwiseAbs().maxCoeff();
  if (ortho > 1e-6 || r.determinant() < 0) {
    std::ostringstream s;
    s << "|R^T R - I| = " << ortho << ", det = " << r.determinant();
    throw InputError(path, "rotation_world_to_camera", s.str(), "must be a rotation (orthonormal, det +1, to 1e-6)");
  }
  c.model = CameraModel(k, r, t);
  c.points_used = static_cast<int>(f.number("points_used", 0, 1e6));
  c.reprojection_rms_px = f.number("reprojection_rms_px", 0, 1e3);
  if (!fs["calibrated_at"].empty()) c.calibrated_at = static_cast<std::string>(fs["calibrated_at"]);
  if (!fs["method"].empty()) c.method = static_cast<std::string>(fs["method"]);
  return c;
}

}  // namespace manyeyes
