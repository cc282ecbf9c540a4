#pragma once
// Self-calibration of the camera network (seed chapter 2): the robot carries a blinking lamp
// to known positions; each camera finds the lamp by cumulative differencing of lit and dark
// frames, and is solved from those 3D-2D pairs with Tsai's non-coplanar method, refined by
// nonlinear least squares. Pure computation: `manyeyes calibrate` drives it over DDS, the
// tests feed it rendered frames directly.
#include <optional>
#include <string>
#include <vector>

#include <opencv2/core.hpp>

#include "manyeyes/camera_model.hpp"
#include "manyeyes/cell_config.hpp"

namespace manyeyes {

// The tool positions the lamp visits: the config's grid through its box, in serpentine order
// so consecutive positions are neighbours.
std::vector<Vec3> calibration_positions(const CalibrationConfig& config);

// ---- finding the lamp ---------------------------------------------------------------------

// Sums lit-minus-dark frames of one camera at one lamp position; the lamp is what changes.
class BlinkAccumulator {
 public:
  void add(const cv::Mat& frame, bool lit);
  int lit_frames() const { return lit_; }
  int dark_frames() const { return dark_; }
  void clear();
  // mean(lit) - mean(dark), CV_32F; empty until both kinds were added
  cv::Mat difference() const;

 private:
  cv::Mat lit_sum_, dark_sum_;
  int lit_ = 0, dark_ = 0;
};

struct LampSighting {
  bool found = false;
  Eigen::Vector2d pixel = Eigen::Vector2d::Zero();  // sub-pixel centre (intensity-weighted)
  double peak = 0;                                  // largest lit-dark difference, grey levels
  int area_px = 0;
  std::string reason;  // why not found: "too faint", "touches the image border", ...
};

struct LampLocatorSettings {
  double min_peak = 40;         // grey levels a lit lamp must add to count as seen
  double max_elongation = 1.6;  // major/minor axis ratio; more means partly hidden
  int min_area_px = 3;
};

// The lamp in a lit-dark difference image: the connected blob around the peak, its weighted
// centroid; rejected when faint, cut by the image border, elongated (partly hidden behind a
// link) or accompanied by a second comparable blob.
LampSighting locate_lamp(const cv::Mat& difference, const LampLocatorSettings& settings = {});

// ---- solving one camera -------------------------------------------------------------------

struct Correspondence {
  Vec3 world = Vec3::Zero();                        // lamp centre from the controller's joints
  Eigen::Vector2d pixel = Eigen::Vector2d::Zero();  // where this camera saw it
  int pose = -1;                                    // which calibration position
  // The robot at that position (its links, from the joints) and the lamp's radius: once a
  // first fit places the camera, sightings the arm may partly cover are left out.
  std::vector<Cylinder> occluders;
  double lamp_radius = 0;
};

struct CalibrationSolution {
  bool ok = false;
  std::string reason;  // why not: too few points, nearly coplanar, did not converge
  CameraModel model;
  int points_offered = 0;
  int points_used = 0;
  double reprojection_rms_px = 0;
  double worst_residual_px = 0;
  int worst_pose = -1;
  std::vector<int> outlier_poses;
  std::vector<int> hidden_poses;  // left out: the arm may cover part of the lamp from this camera
  int iterations = 0;
  // the points left k2 unconstrained (the fit put it beyond kMaxDistortionCoefficient): the
  // model was fitted again with k1 only
  bool k2_fixed = false;
};

struct CalibrationSettings {
  int min_points = 12;
  double max_residual_px = 1.0;       // points further from the fit are dropped, then it is refit
  double min_thickness_ratio = 0.05;  // smallest/largest spread of the points: less is coplanar
  double occlusion_clearance = 1.2;   // a link this close to the lamp's sight lines (in lamp radii) may cover it
};

// Tsai's two-stage non-coplanar method for the image size (principal point first taken at the
// image centre): the radial alignment constraint gives R, Tx, Ty and the aspect linearly, then
// f and Tz; a Levenberg-Marquardt refinement of fx, fy, cx, cy, k1, k2, R and t follows.
CalibrationSolution calibrate_camera(const std::vector<Correspondence>& points, int width, int height,
                                     const CalibrationSettings& settings = {});

// ---- accuracy against a known model (the simulator's truth) --------------------------------

struct CalibrationAccuracy {
  double focal_error_pct = 0;  // worse of fx, fy
  double principal_point_error_px = 0;
  double centre_error_mm = 0;
  double ray_error_mm = 0;         // worst distance of a point 2 m away from its back-projected ray
  double distortion_error_px = 0;  // worst pixel displacement difference over the image
};

// ray_error_mm: for each probe point seen by the true camera, the point range_m along the true
// ray through its pixel, and its distance from the estimate's ray through the same pixel
// (probes: the cell's work volume, so the figure covers the image where the cell is seen).
CalibrationAccuracy compare_to_truth(const CameraModel& estimate, const CameraModel& truth,
                                     const std::vector<Vec3>& probes, double range_m = 2.0);

// A grid of probe points filling a box (nx x ny x nz).
std::vector<Vec3> probe_grid(const Vec3& lo, const Vec3& hi, int nx = 6, int ny = 6, int nz = 4);

}  // namespace manyeyes
