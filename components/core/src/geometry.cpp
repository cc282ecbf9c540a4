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

double ray_hit_sphere(const Vec3& o, const Vec3& d, const Vec3& centre, double radius) {
  const Vec3 oc = o - centre;
  const double b = oc.dot(d);
  const double disc = b * b - (oc.squaredNorm() - radius * radius);
  if (disc < 0) return -1;
  const double root = std::sqrt(disc);
  if (-b - root > 0) return -b - root;
  return -b + root > 0 ? -b + root : -1;
}

double ray_hit_cylinder(const Vec3& o, const Vec3& d, const Cylinder& c) {
  const Vec3 axis = c.b - c.a;
  const double len = axis.norm();
  if (len < 1e-12) return -1;
  const Vec3 n = axis / len;
  double best = -1;
  auto take = [&best](double s) {
    if (s > 0 && (best < 0 || s < best)) best = s;
  };
  // the side: |(o + s d - a) x n| = r, with the foot of the hit inside [0, len]
  const Vec3 w = o - c.a;
  const Vec3 dp = d - d.dot(n) * n, wp = w - w.dot(n) * n;
  const double qa = dp.squaredNorm(), qb = 2 * dp.dot(wp), qc = wp.squaredNorm() - c.radius * c.radius;
  if (qa > 1e-18) {
    const double disc = qb * qb - 4 * qa * qc;
    if (disc >= 0) {
      const double root = std::sqrt(disc);
      for (const double s : {(-qb - root) / (2 * qa), (-qb + root) / (2 * qa)}) {
        const double h = (w + s * d).dot(n);
        if (h >= 0 && h <= len) take(s);
      }
    }
  }
  // the end discs
  const double dn = d.dot(n);
  if (std::abs(dn) > 1e-12) {
    for (const Vec3* end : {&c.a, &c.b}) {
      const double s = (*end - o).dot(n) / dn;
      if ((o + s * d - *end).squaredNorm() <= c.radius * c.radius) take(s);
    }
  }
  return best;
}

}  // namespace manyeyes
