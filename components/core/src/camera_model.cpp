#include "manyeyes/camera_model.hpp"

#include <algorithm>
#include <cmath>
#include <limits>

namespace manyeyes {

CameraModel::CameraModel(CameraIntrinsics k, Mat3 rotation, Vec3 translation) : k_(k), r_(rotation), t_(translation) {
  // The lens model holds within the image and a margin beyond it; past that a radial
  // polynomial with k1 < 0 folds back (a point far outside the view would land inside the
  // image) and a point near the image plane lands millions of pixels away. The field ends
  // where the distorted radius stops growing, or at three times the image's corner radius.
  double corner = 0;
  for (const double u : {0.0, k_.width - 1.0})
    for (const double v : {0.0, k_.height - 1.0})
      corner = std::max(corner, std::hypot((u - k_.cx) / k_.fx, (v - k_.cy) / k_.fy));
  const auto& d = k_.distortion;
  const double step = corner / 1000, limit = 3 * corner;
  double r = 0;
  for (;;) {
    const double next = r + step, r2 = next * next;
    const double grows = 1 + 3 * d[0] * r2 + 5 * d[1] * r2 * r2 + 7 * d[4] * r2 * r2 * r2;  // d(r radial)/dr
    const double distorted = next * (1 + d[0] * r2 + d[1] * r2 * r2 + d[4] * r2 * r2 * r2);
    if (grows <= 0 || next > 100 * corner) break;
    r = next;
    if (distorted >= limit) break;
  }
  max_r2_ = r * r;
}

CameraModel CameraModel::look_at(const CameraIntrinsics& k, const Vec3& position, const Vec3& target) {
  const Vec3 z = (target - position).normalized();  // optical axis
  Vec3 up = Vec3::UnitZ();
  if (std::abs(z.dot(up)) > 0.999) up = Vec3::UnitX();
  const Vec3 x = z.cross(up).normalized();  // image right
  const Vec3 y = z.cross(x);                // image down
  Mat3 r;
  r.row(0) = x.transpose();
  r.row(1) = y.transpose();
  r.row(2) = z.transpose();
  return CameraModel(k, r, -r * position);
}

std::optional<Eigen::Vector2d> CameraModel::project(const Vec3& world) const {
  const Vec3 c = to_camera(world);
  if (c.z() <= 1e-6) return std::nullopt;
  const double x = c.x() / c.z(), y = c.y() / c.z();
  const double r2 = x * x + y * y;
  if (r2 > max_r2_) return std::nullopt;  // outside the lens model's field
  const auto& d = k_.distortion;
  const double radial = 1 + d[0] * r2 + d[1] * r2 * r2 + d[4] * r2 * r2 * r2;
  const double xd = x * radial + 2 * d[2] * x * y + d[3] * (r2 + 2 * x * x);
  const double yd = y * radial + d[2] * (r2 + 2 * y * y) + 2 * d[3] * x * y;
  return Eigen::Vector2d(k_.fx * xd + k_.cx, k_.fy * yd + k_.cy);
}

bool CameraModel::sees(const Vec3& world) const {
  const auto p = project(world);
  return p && p->x() >= -0.5 && p->y() >= -0.5 && p->x() < k_.width - 0.5 && p->y() < k_.height - 0.5;
}

Vec3 CameraModel::ray(const Eigen::Vector2d& pixel) const {
  const double xd = (pixel.x() - k_.cx) / k_.fx, yd = (pixel.y() - k_.cy) / k_.fy;
  double x = xd, y = yd;
  const auto& d = k_.distortion;
  for (int i = 0; i < 20; ++i) {  // fixed-point undistortion, converges for mild distortion
    const double r2 = x * x + y * y;
    const double radial = 1 + d[0] * r2 + d[1] * r2 * r2 + d[4] * r2 * r2 * r2;
    const double dx = 2 * d[2] * x * y + d[3] * (r2 + 2 * x * x);
    const double dy = d[2] * (r2 + 2 * y * y) + 2 * d[3] * x * y;
    x = (xd - dx) / radial;
    y = (yd - dy) / radial;
  }
  return (r_.transpose() * Vec3(x, y, 1.0)).normalized();
}

}  // namespace manyeyes
