#pragma once
// Kinematics of an RX-130-like six-axis arm (docs/robot.md gives the geometry and its source).
//
// Joint conventions (all zero = arm straight up, tool pointing up):
//   q1 rotates about the world z axis at the base;
//   q2 (shoulder) and q3 (elbow) rotate about the arm's horizontal axis, measured from vertical;
//   q4 rolls the forearm, q5 bends the wrist, q6 rolls the flange (spherical wrist).
// The tool point (the bowl's rim centre) lies tool_length beyond the flange on its z axis.
#include <array>
#include <optional>
#include <string>
#include <vector>

#include "manyeyes/geometry.hpp"

namespace manyeyes {

using Joints = std::array<double, 6>;

struct Rx130Geometry {
  double shoulder_height_m = 0.550;  // base plane to the q2 axis
  double upper_arm_m = 0.625;        // q2 axis to q3 axis
  double forearm_m = 0.625;          // q3 axis to the wrist centre
  double wrist_to_flange_m = 0.110;  // wrist centre to the flange face
  double tool_length_m = 0.150;      // flange to the tool point
  // Link radii for the cylinder model used by the renderer and the occupancy mask.
  double base_radius_m = 0.16;
  double upper_arm_radius_m = 0.11;
  double forearm_radius_m = 0.08;
  double wrist_radius_m = 0.06;
  double tool_radius_m = 0.045;  // the 90 mm bowl
  // The calibration lamp (the seed's blinking bulb) on a retractable stalk on the bowl's
  // axis: its centre in the tool frame (tool z points out of the bowl), 12 cm beyond the rim
  // where the cameras above see past the bowl. It is out only while calibrating.
  Vec3 lamp_offset_m = Vec3(0.0, 0.0, 0.12);
  double lamp_radius_m = 0.015;
  // Joint limits, radians (RX-130 datasheet values, rounded).
  Joints lower = {{-2.79, -2.40, -2.49, -4.71, -1.83, -4.71}};
  Joints upper = {{2.79, 2.40, 2.49, 4.71, 2.09, 4.71}};
};

// The six cylinders (base column, upper arm, forearm, wrist, flange, tool) at joints q, and
// the lamp: a sphere, enclosed for masking by a short cylinder along the tool axis.
struct LinkCylinders {
  std::array<Cylinder, 6> links;
  Vec3 lamp_centre = Vec3::Zero();
  double lamp_radius = 0;
  bool lamp_out = false;  // the stalk is extended (calibration)
  // Every part that hides the background: the links, and the lamp when it is out.
  std::vector<Cylinder> parts() const;
};

enum class IkStatus { kOk, kOutOfReach, kJointLimit };
const char* to_string(IkStatus s);

struct IkResult {
  IkStatus status = IkStatus::kOk;
  Joints q{};
  std::string detail;
};

class Rx130Kinematics {
 public:
  explicit Rx130Kinematics(Rx130Geometry geometry = {}) : g_(geometry) {}
  const Rx130Geometry& geometry() const { return g_; }

  Pose forward(const Joints& q) const;
  LinkCylinders links(const Joints& q, bool lamp_out = false) const;
  // Of the up to eight closed-form solutions, the one within limits nearest to `seed`.
  IkResult inverse(const Pose& tool, const Joints& seed) const;
  bool within_limits(const Joints& q) const;

 private:
  Rx130Geometry g_;
};

// Tool pointing straight down (tool z axis = -world z), the pose the catch uses.
Mat3 tool_down_rotation();

}  // namespace manyeyes
