#include "manyeyes/silhouette.hpp"

#include <cmath>
#include <vector>

#include <opencv2/imgproc.hpp>

namespace manyeyes {

bool fill_cylinder(const CameraModel& camera, const Cylinder& cylinder, std::uint8_t value, cv::Mat& image) {
  constexpr int kRim = 24;
  constexpr double kPi = 3.14159265358979323846;
  const Vec3 axis = cylinder.b - cylinder.a;
  if (axis.norm() < 1e-9) return true;
  const Vec3 n = axis.normalized();
  const Vec3 u = (std::abs(n.z()) < 0.9 ? n.cross(Vec3::UnitZ()) : n.cross(Vec3::UnitX())).normalized();
  const Vec3 v = n.cross(u);
  std::vector<cv::Point> pts, hull;
  pts.reserve(2 * kRim);
  for (const Vec3& end : {cylinder.a, cylinder.b}) {
    for (int i = 0; i < kRim; ++i) {
      const double a = 2 * kPi * i / kRim;
      const auto px = camera.project(end + cylinder.radius * (std::cos(a) * u + std::sin(a) * v));
      if (!px) return false;
      // fixed point (1/16 px) keeps thin silhouettes their sub-pixel width
      pts.emplace_back(static_cast<int>(std::lround(px->x() * 16)), static_cast<int>(std::lround(px->y() * 16)));
    }
  }
  cv::convexHull(pts, hull);
  cv::fillConvexPoly(image, hull, cv::Scalar(value), cv::LINE_8, 4);
  return true;
}

void mark_robot(const CameraModel& camera, const LinkCylinders& robot, double margin_m, std::uint8_t value,
                cv::Mat& mask) {
  for (const auto& link : robot.links) {
    // lengthen each link by the margin too, so its ends are covered
    const Vec3 dir = (link.b - link.a).normalized();
    fill_cylinder(camera, {link.a - margin_m * dir, link.b + margin_m * dir, link.radius + margin_m}, value, mask);
  }
}

}  // namespace manyeyes
