#pragma once
#include <Eigen/Geometry>

namespace manyeyes {

using Vec3 = Eigen::Vector3d;
using Mat3 = Eigen::Matrix3d;

inline Mat3 rot_x(double a) { return Eigen::AngleAxisd(a, Vec3::UnitX()).toRotationMatrix(); }
inline Mat3 rot_y(double a) { return Eigen::AngleAxisd(a, Vec3::UnitY()).toRotationMatrix(); }
inline Mat3 rot_z(double a) { return Eigen::AngleAxisd(a, Vec3::UnitZ()).toRotationMatrix(); }

// The horizontal part of a vector (z = 0): catch errors are measured across the belt.
inline Vec3 horizontal(Vec3 v) {
  v.z() = 0;
  return v;
}

// A tool pose in the world frame.
struct Pose {
  Vec3 position = Vec3::Zero();
  Mat3 rotation = Mat3::Identity();
};

// The rotation an Alter command carries: the controller applies Rx, then Ry, then Rz about
// the world axes, i.e. R_inc = Rx(rx) * Ry(ry) * Rz(rz), and R_goal <- R_inc * R_goal.
inline Mat3 alter_rotation(double rx, double ry, double rz) { return rot_x(rx) * rot_y(ry) * rot_z(rz); }

// Decomposes R_inc into the Alter order (inverse of alter_rotation). Planning uses
// yaw-pitch-roll; an increment is R_i * R_(i-1)^T, decomposed here, never a YPR difference.
void alter_angles(const Mat3& r_inc, double& rx, double& ry, double& rz);

// A line segment with a radius: the robot's links and the cell's objects.
struct Cylinder {
  Vec3 a;
  Vec3 b;
  double radius = 0.0;
};

// Distance from point p to the segment ab.
double distance_to_segment(const Vec3& p, const Vec3& a, const Vec3& b);

// Ray casting (the collage's hidden-pixel test, the lamp's occlusion): the distance s > 0
// along the unit ray origin + s * dir to the first hit, or a negative value for no hit.
// The cylinder is closed by its two end discs.
double ray_hit_cylinder(const Vec3& origin, const Vec3& dir, const Cylinder& c);
double ray_hit_sphere(const Vec3& origin, const Vec3& dir, const Vec3& centre, double radius);

}  // namespace manyeyes
