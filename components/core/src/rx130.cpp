#include "manyeyes/rx130.hpp"

#include <algorithm>
#include <cmath>
#include <limits>

namespace manyeyes {
namespace {

constexpr double kPi = 3.14159265358979323846;

double wrap_near(double a, double ref) {
  // the representative of a (mod 2 pi) closest to ref: wrist joints span more than 2 pi
  while (a - ref > kPi) a -= 2 * kPi;
  while (a - ref < -kPi) a += 2 * kPi;
  return a;
}

struct Frames {
  Mat3 r1, r2, r3, r6;
  Vec3 shoulder, elbow, wrist, flange, tool;
};

Frames frames(const Rx130Geometry& g, const Joints& q) {
  Frames f;
  f.r1 = rot_z(q[0]);
  f.r2 = f.r1 * rot_y(q[1]);
  f.r3 = f.r2 * rot_y(q[2]);
  f.r6 = f.r3 * rot_z(q[3]) * rot_y(q[4]) * rot_z(q[5]);
  f.shoulder = Vec3(0, 0, g.shoulder_height_m);
  f.elbow = f.shoulder + f.r2 * Vec3(0, 0, g.upper_arm_m);
  f.wrist = f.elbow + f.r3 * Vec3(0, 0, g.forearm_m);
  f.flange = f.wrist + f.r6 * Vec3(0, 0, g.wrist_to_flange_m);
  f.tool = f.flange + f.r6 * Vec3(0, 0, g.tool_length_m);
  return f;
}

}  // namespace

const char* to_string(IkStatus s) {
  switch (s) {
    case IkStatus::kOk:
      return "ok";
    case IkStatus::kOutOfReach:
      return "out of reach";
    case IkStatus::kJointLimit:
      return "joint limit";
  }
  return "?";
}

Mat3 tool_down_rotation() { return rot_y(kPi); }

Pose Rx130Kinematics::forward(const Joints& q) const {
  const Frames f = frames(g_, q);
  return Pose{f.tool, f.r6};
}

LinkCylinders Rx130Kinematics::links(const Joints& q, bool lamp_out) const {
  const Frames f = frames(g_, q);
  LinkCylinders c;
  c.links[0] = {Vec3(0, 0, 0), f.shoulder, g_.base_radius_m};
  c.links[1] = {f.shoulder, f.elbow, g_.upper_arm_radius_m};
  c.links[2] = {f.elbow, f.wrist, g_.forearm_radius_m};
  c.links[3] = {f.wrist, f.flange, g_.wrist_radius_m};
  // the bowl: a short wide cylinder ending at the tool point
  c.links[4] = {f.flange, f.flange + f.r6 * Vec3(0, 0, 0.5 * g_.tool_length_m), 0.03};
  c.links[5] = {f.flange + f.r6 * Vec3(0, 0, 0.5 * g_.tool_length_m), f.tool, g_.tool_radius_m};
  c.lamp_centre = f.tool + f.r6 * g_.lamp_offset_m;
  c.lamp_radius = g_.lamp_radius_m;
  c.lamp_out = lamp_out;
  return c;
}

std::vector<Cylinder> LinkCylinders::parts() const {
  std::vector<Cylinder> p(links.begin(), links.end());
  if (lamp_out) {
    const Vec3 up = (links[5].a - links[5].b).normalized();  // along the tool axis
    // the bulb and its stalk up to the rim
    p.push_back({lamp_centre - lamp_radius * up, links[5].b, lamp_radius});
  }
  return p;
}

bool Rx130Kinematics::within_limits(const Joints& q) const {
  for (int i = 0; i < 6; ++i)
    if (q[i] < g_.lower[i] - 1e-9 || q[i] > g_.upper[i] + 1e-9) return false;
  return true;
}

IkResult Rx130Kinematics::inverse(const Pose& tool, const Joints& seed) const {
  const Mat3& r = tool.rotation;
  const Vec3 wrist = tool.position - r * Vec3(0, 0, g_.wrist_to_flange_m + g_.tool_length_m);
  const double a = g_.upper_arm_m, b = g_.forearm_m;
  const double radial = std::hypot(wrist.x(), wrist.y());
  const double height = wrist.z() - g_.shoulder_height_m;
  const double d2 = radial * radial + height * height;
  const double c3 = (d2 - a * a - b * b) / (2 * a * b);
  IkResult out;
  if (c3 > 1.0 + 1e-12 || c3 < -1.0 - 1e-12) {
    out.status = IkStatus::kOutOfReach;
    out.detail = "wrist centre " + std::to_string(std::sqrt(d2)) + " m from the shoulder, reach is " +
                 std::to_string(a + b) + " m";
    return out;
  }
  const double q3_mag = std::acos(std::clamp(c3, -1.0, 1.0));

  double best_cost = std::numeric_limits<double>::infinity();
  bool any_reachable = false;
  for (int front = 0; front < 2; ++front) {
    // q1 facing the wrist, or turned away with the arm leaning back over the base
    const double q1 = wrap_near(std::atan2(wrist.y(), wrist.x()) + (front ? kPi : 0.0), seed[0]);
    const double rr = front ? -radial : radial;
    for (int elbow = 0; elbow < 2; ++elbow) {
      const double q3 = elbow ? -q3_mag : q3_mag;
      const double q2 = std::atan2(rr, height) - std::atan2(b * std::sin(q3), a + b * std::cos(q3));
      const Mat3 r3 = rot_z(q1) * rot_y(q2) * rot_y(q3);
      const Mat3 w = r3.transpose() * r;  // = Rz(q4) Ry(q5) Rz(q6)
      for (int flip = 0; flip < 2; ++flip) {
        double q4, q5, q6;
        const double s5 = std::hypot(w(0, 2), w(1, 2));
        if (s5 < 1e-9) {  // wrist singular: keep q4 where it was
          q5 = 0.0;
          q4 = seed[3];
          q6 = std::atan2(w(1, 0), w(0, 0)) - q4;
          if (flip) continue;
        } else if (!flip) {
          q5 = std::atan2(s5, w(2, 2));
          q4 = std::atan2(w(1, 2), w(0, 2));
          q6 = std::atan2(w(2, 1), -w(2, 0));
        } else {
          q5 = std::atan2(-s5, w(2, 2));
          q4 = std::atan2(-w(1, 2), -w(0, 2));
          q6 = std::atan2(-w(2, 1), w(2, 0));
        }
        Joints q = {q1, wrap_near(q2, seed[1]), wrap_near(q3, seed[2]), wrap_near(q4, seed[3]),
                    q5, wrap_near(q6, seed[5])};
        any_reachable = true;
        if (!within_limits(q)) continue;
        double cost = 0;
        for (int i = 0; i < 6; ++i) cost += (q[i] - seed[i]) * (q[i] - seed[i]);
        if (cost < best_cost) {
          best_cost = cost;
          out.q = q;
        }
      }
    }
  }
  if (!std::isfinite(best_cost)) {
    out.status = any_reachable ? IkStatus::kJointLimit : IkStatus::kOutOfReach;
    out.detail = "no solution within the joint limits";
  }
  return out;
}

}  // namespace manyeyes
