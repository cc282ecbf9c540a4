#include "manyeyes/silhouette.hpp"

#include <algorithm>
#include <array>
#include <cmath>
#include <vector>

#include <opencv2/imgproc.hpp>

namespace manyeyes {

bool fill_cylinder(const CameraModel& camera, const Cylinder& cylinder, std::uint8_t value, cv::Mat& image,
                   cv::Rect* touched) {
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
  // the rim's directions, once: every cylinder of every frame uses the same 24
  static const std::array<std::pair<double, double>, kRim> rim = [] {
    std::array<std::pair<double, double>, kRim> r{};
    for (int i = 0; i < kRim; ++i) r[i] = {std::cos(2 * kPi * i / kRim), std::sin(2 * kPi * i / kRim)};
    return r;
  }();
  // Ring k is the circle at len * k / pieces along the axis; neighbouring pieces share one.
  // A rim point the camera cannot project (behind it, or outside its lens model's field) is
  // left out: the piece is filled from the points it has, and the call returns false.
  bool all_projected = true;
  auto project_ring = [&](int k, std::vector<cv::Point>& out) {
    out.clear();
    const Vec3 end = cylinder.a + (len * k / pieces) * n;
    for (int i = 0; i < kRim; ++i) {
      const auto px = camera.project(end + cylinder.radius * (rim[i].first * u + rim[i].second * v));
      if (!px) {
        all_projected = false;
        continue;
      }
      // fixed point (1/16 px) keeps thin silhouettes their sub-pixel width
      out.emplace_back(static_cast<int>(std::lround(px->x() * 16)), static_cast<int>(std::lround(px->y() * 16)));
    }
  };
  // kept between calls: a frame set's silhouettes allocate nothing once warm
  thread_local std::vector<cv::Point> near, far, pts, hull;
  project_ring(0, far);
  for (int k = 0; k < pieces; ++k) {
    near.swap(far);  // this piece's near ring: the last one's far ring
    project_ring(k + 1, far);
    pts.assign(near.begin(), near.end());
    pts.insert(pts.end(), far.begin(), far.end());
    if (pts.size() < 3) continue;
    cv::convexHull(pts, hull);
    cv::fillConvexPoly(image, hull, cv::Scalar(value), cv::LINE_8, 4);
    if (touched) {
      // the hull's bounds in whole pixels (coordinates are in 1/16 px), one pixel of margin
      const cv::Rect b = cv::boundingRect(hull);
      const cv::Rect px(cv::Point((b.x >> 4) - 1, (b.y >> 4) - 1),
                        cv::Point(((b.x + b.width + 15) >> 4) + 2, ((b.y + b.height + 15) >> 4) + 2));
      const cv::Rect clipped = px & cv::Rect(0, 0, image.cols, image.rows);
      if (!clipped.empty()) *touched = touched->empty() ? clipped : (*touched | clipped);
    }
  }
  return all_projected;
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
