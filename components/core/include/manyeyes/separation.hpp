#pragma once
// Speed and separation monitoring (ISO/TS 15066, 5.5.4) from the protective field: the
// protective separation distance S_p and how far an occupied region is from the arm. Pure:
// the robot's supervisor feeds it the field's regions and the arm's links (docs/safety.md
// derives every term and names its source).
//
//   S_p = S_h + S_r + S_s + C + Z_d + Z_r
//   S_h = v_h (T_r + T_s)   the person's approach while the cell reacts and the arm stops
//   S_r = v_r T_r           the arm's motion while the cell reacts
//   S_s = v_r t_acc         the arm's travel in its smooth stop (Paul's case 3 over 2 t_acc)
//   C   = ceil(cbrt(k)) v   the field's detection capability: a body part thinner than that in
//                           every direction may hold fewer than the k voxel centres a region needs
//   Z_d = (sqrt 3 / 2) v + e_ray   the region's position: half a voxel diagonal, and the
//                           calibration's ray error at the field's far side
//   Z_r = v_r T_joint       the arm's position: the joint state the check uses is up to a
//                           trajectory cycle old
//   T_r = Δs + Δu_field + Δc + Δf_max   a frame period (the intrusion just after an exposure;
//                           the gap since the field before when longer),
//                           capture to the field at the robot (its contract's budget, or the
//                           sample's measured age when later), the supervisor's tick, and the
//                           motion lag before the stop's first Alter takes effect
//   T_s = 2 t_acc           the smooth stop
#include <optional>
#include <vector>

#include "manyeyes/cell_config.hpp"
#include "manyeyes/geometry.hpp"
#include "manyeyes/rx130.hpp"
#include "manyeyes/time.hpp"

namespace manyeyes {

struct SeparationTiming {
  TimeNs frame_period = 0;    // Δs: the camera_frame contract's period
  TimeNs field_budget = 0;    // capture to the field written: the protective_field contract's budget
  TimeNs dc = 0;              // Δc: the supervisor's tick
  TimeNs motion_lag_max = 0;  // Δf_max
  TimeNs stop_t_acc = 0;      // robot.stop_t_acc_ms
  TimeNs joint_period = 0;    // the joint_state contract's period
};

struct SeparationGeometry {
  double voxel_m = 0.05;      // protective_field.voxel_m
  int min_region_voxels = 2;  // protective_field.min_region_voxels
  double ray_error_m = 0;     // the calibration's reprojection error, as a distance at the far side
  double human_speed_m_s = 1.6;
};

struct ProtectiveSeparation {
  double human_speed_m_s = 0, robot_speed_m_s = 0;
  double reaction_ms = 0, stop_ms = 0;  // T_r, T_s
  double s_h = 0, s_r = 0, s_s = 0, c = 0, z_d = 0, z_r = 0;
  double total_m = 0;  // S_p
};

// `robot_speed`: v_r, the arm's speed towards the person (the monitor takes its speed, in any
// direction); `field_age`: capture to the field's reception (T_r counts it when over the budget);
// `field_gap`: capture to capture since the field before (T_r counts it when over Δs: a frame
// set that never came is time the cell was blind).
ProtectiveSeparation protective_separation(const SeparationTiming& t, const SeparationGeometry& g, double robot_speed,
                                           TimeNs field_age = 0, TimeNs field_gap = 0);

// The calibration's ray error at distance `far_m` from a camera of focal length `focal_px`.
double ray_error_m(double reprojection_rms_px, double focal_px, double far_m);

// Distance between two segments (closest points), and from a segment to a box.
double segment_distance(const Vec3& a0, const Vec3& a1, const Vec3& b0, const Vec3& b1);
double segment_box_distance(const Vec3& a, const Vec3& b, const Vec3& box_min, const Vec3& box_max);

// What a region of the field is.
enum class FieldRegion { kPart, kIntruder };
// A part: resting on the table and no larger than the target's size gate (tracker config) with
// a field voxel of slack on each side; such a thing is what the cell handles, not a person.
// Anything else that is not the arm (the field removes the arm's voxels) is an intruder.
struct PartGate {
  double table_z_m = 0, max_width_m = 0, max_height_m = 0, voxel_m = 0;
  static PartGate of(const CellConfig& cell) {
    return {cell.table_height_m, cell.tracker.target_max_width_m, cell.tracker.target_max_height_m, cell.field.voxel_m};
  }
};
FieldRegion classify_field_region(const Vec3& bbox_min, const Vec3& bbox_max, const PartGate& gate);

struct ArmSeparation {
  double distance_m = 0;  // from the region's box to the nearest link's surface (>= 0)
  int link = 0;           // which link (0: base column .. 5: tool and bowl)
};
ArmSeparation arm_separation(const LinkCylinders& arm, const Vec3& box_min, const Vec3& box_max);
// The same for an upright cylinder (the simulated intruder's truth).
ArmSeparation arm_separation(const LinkCylinders& arm, const Cylinder& body);

}  // namespace manyeyes
