#include "manyeyes/separation.hpp"

#include <algorithm>
#include <cmath>
#include <limits>

namespace manyeyes {

ProtectiveSeparation protective_separation(const SeparationTiming& t, const SeparationGeometry& g, double robot_speed,
                                           TimeNs field_age, TimeNs field_gap) {
  ProtectiveSeparation p;
  p.human_speed_m_s = g.human_speed_m_s;
  p.robot_speed_m_s = robot_speed;
  // T_r = Δs + Δu_field + Δc + Δf_max
  const TimeNs reaction =
      std::max(t.frame_period, field_gap) + std::max(t.field_budget, field_age) + t.dc + t.motion_lag_max;
  const TimeNs stop = 2 * t.stop_t_acc;  // T_s
  p.reaction_ms = ns_to_ms(reaction);
  p.stop_ms = ns_to_ms(stop);
  p.s_h = g.human_speed_m_s * ns_to_s(reaction + stop);
  p.s_r = robot_speed * ns_to_s(reaction);
  p.s_s = robot_speed * ns_to_s(t.stop_t_acc);  // case 3: mean speed v/2 over 2 t_acc
  p.c = std::ceil(std::cbrt(static_cast<double>(g.min_region_voxels)) - 1e-9) * g.voxel_m;
  p.z_d = 0.5 * std::sqrt(3.0) * g.voxel_m + g.ray_error_m;
  p.z_r = robot_speed * ns_to_s(t.joint_period);
  p.total_m = p.s_h + p.s_r + p.s_s + p.c + p.z_d + p.z_r;
  return p;
}

double ray_error_m(double reprojection_rms_px, double focal_px, double far_m) {
  return focal_px > 0 ? reprojection_rms_px * far_m / focal_px : 0;
}

double segment_distance(const Vec3& a0, const Vec3& a1, const Vec3& b0, const Vec3& b1) {
  // closest points of two segments (clamped parameters, each fixed in turn)
  const Vec3 d1 = a1 - a0, d2 = b1 - b0, r = a0 - b0;
  const double a = d1.squaredNorm(), e = d2.squaredNorm(), f = d2.dot(r);
  double s = 0, u = 0;
  if (a <= 1e-18 && e <= 1e-18) return r.norm();
  if (a <= 1e-18) {
    u = std::clamp(f / e, 0.0, 1.0);
  } else {
    const double c = d1.dot(r);
    if (e <= 1e-18) {
      s = std::clamp(-c / a, 0.0, 1.0);
    } else {
      const double b = d1.dot(d2), denom = a * e - b * b;
      s = denom > 1e-18 ? std::clamp((b * f - c * e) / denom, 0.0, 1.0) : 0.0;
      u = (b * s + f) / e;
      if (u < 0) {
        u = 0;
        s = std::clamp(-c / a, 0.0, 1.0);
      } else if (u > 1) {
        u = 1;
        s = std::clamp((b - c) / a, 0.0, 1.0);
      }
    }
  }
  return ((a0 + d1 * s) - (b0 + d2 * u)).norm();
}

namespace {
double point_box_distance(const Vec3& p, const Vec3& lo, const Vec3& hi) {
  return (p.cwiseMax(lo).cwiseMin(hi) - p).norm();
}
}  // namespace

double segment_box_distance(const Vec3& a, const Vec3& b, const Vec3& lo, const Vec3& hi) {
  // The distance along the segment is convex (a convex set's distance function on a line):
  // golden-section search finds its minimum to well under a millimetre.
  auto f = [&](double s) { return point_box_distance(a + (b - a) * s, lo, hi); };
  double l = 0, r = 1;
  const double g = 0.5 * (std::sqrt(5.0) - 1);
  double x1 = r - g * (r - l), x2 = l + g * (r - l), f1 = f(x1), f2 = f(x2);
  for (int i = 0; i < 40; ++i) {
    if (f1 <= f2) {
      r = x2;
      x2 = x1;
      f2 = f1;
      x1 = r - g * (r - l);
      f1 = f(x1);
    } else {
      l = x1;
      x1 = x2;
      f1 = f2;
      x2 = l + g * (r - l);
      f2 = f(x2);
    }
  }
  return std::min({f(0), f(1), f1, f2});
}

FieldRegion classify_field_region(const Vec3& lo, const Vec3& hi, const PartGate& gate) {
  const double v = gate.voxel_m;
  const Vec3 size = hi - lo;
  const bool on_table = lo.z() <= gate.table_z_m + v;
  const bool part_sized = std::max(size.x(), size.y()) <= gate.max_width_m + 2 * v && size.z() <= gate.max_height_m + v;
  return on_table && part_sized ? FieldRegion::kPart : FieldRegion::kIntruder;
}

ArmSeparation arm_separation(const LinkCylinders& arm, const Vec3& lo, const Vec3& hi) {
  ArmSeparation best{std::numeric_limits<double>::infinity(), 0};
  for (std::size_t i = 0; i < arm.links.size(); ++i) {
    const auto& l = arm.links[i];
    const double d = std::max(0.0, segment_box_distance(l.a, l.b, lo, hi) - l.radius);
    if (d < best.distance_m) best = {d, static_cast<int>(i)};
  }
  return best;
}

ArmSeparation arm_separation(const LinkCylinders& arm, const Cylinder& body) {
  ArmSeparation best{std::numeric_limits<double>::infinity(), 0};
  for (std::size_t i = 0; i < arm.links.size(); ++i) {
    const auto& l = arm.links[i];
    const double d = std::max(0.0, segment_distance(l.a, l.b, body.a, body.b) - l.radius - body.radius);
    if (d < best.distance_m) best = {d, static_cast<int>(i)};
  }
  return best;
}

}  // namespace manyeyes
