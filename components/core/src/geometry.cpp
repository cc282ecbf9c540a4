#include "manyeyes/geometry.hpp"

#include <algorithm>
#include <cmath>

namespace manyeyes {

void alter_angles(const Mat3& r, double& rx, double& ry, double& rz) {
  // R = Rx(a) Ry(b) Rz(c):  r02 = sin b,  r12 = -sin a cos b,  r22 = cos a cos b,
  //                         r01 = -cos b sin c, r00 = cos b cos c.
  ry = std::asin(std::clamp(r(0, 2), -1.0, 1.0));
  if (std::abs(r(0, 2)) < 1.0 - 1e-12) {
    rx = std::atan2(-r(1, 2), r(2, 2));
    rz = std::atan2(-r(0, 1), r(0, 0));
  } else {  // gimbal lock: only rx + rz (or rx - rz) is defined; put it all in rx
    rz = 0.0;
    rx = std::atan2(r(2, 1), r(1, 1));
  }
}

double distance_to_segment(const Vec3& p, const Vec3& a, const Vec3& b) {
  const Vec3 ab = b - a;
  const double len2 = ab.squaredNorm();
  const double s = len2 > 0 ? std::clamp((p - a).dot(ab) / len2, 0.0, 1.0) : 0.0;
  return (a + s * ab - p).norm();
}

}  // namespace manyeyes
