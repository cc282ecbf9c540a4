#include "manyeyes/silhouette.hpp"

#include <algorithm>
#include <cmath>
#include <vector>

#include <opencv2/imgproc.hpp>

namespace manyeyes {

bool fill_cylinder(const CameraModel& camera, const Cylinder& cylinder, std::uint8_t value, cv::Mat& image) {
  constexpr int kRim = 24;
  constexpr double kPi = 3.14159265358979323846;
  const Vec3 axis = cylinder.b - cylinder.a;
  const double len = axis.norm();
  if (len < 1e-9) return true;
  const Vec3 n = axis / len;
  const Vec3 u = (std::abs(n.z()) < 0.9 ? n.cross(Vec3::UnitZ()) : n.cross(Vec3::UnitX())).normalized();
  const Vec3 v = n.cross(u);
  // Through a pinhole the silhouette is the convex hull of the two end circles; lens
  // distortion bends its long sides, so a distorting camera fills it in short pieces.
  const auto& d = camera.intrinsics().distortion;
  const bool distorts = d[0] != 0 || d[1] != 0 || d[2] != 0 || d[3] != 0 || d[4] != 0;
  const int pieces = distorts ? std::max(1, static_cast<int>(std::ceil(len / kDistortedPieceM))) : 1;
  std::vector<cv::Point> pts, hull;
  pts.reserve(2 * kRim);
  for (int k = 0; k < pieces; ++k) {
    pts.clear();
    for (const Vec3 end : {cylinder.a + (len * k / pieces) * n, cylinder.a + (len * (k + 1) / pieces) * n}) {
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
  }
  return true;
}

void mark_robot(const CameraModel& camera, const LinkCylinders& robot, double margin_m, std::uint8_t value,
                cv::Mat& mask) {
  for (const auto& link : robot.parts()) {
    // lengthen each link by the margin too, so its ends are covered
    const Vec3 dir = (link.b - link.a).normalized();
    fill_cylinder(camera, {link.a - margin_m * dir, link.b + margin_m * dir, link.radius + margin_m}, value, mask);
  }
}

}  // namespace manyeyes
