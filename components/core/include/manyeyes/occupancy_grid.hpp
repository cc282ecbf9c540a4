#pragma once
// The 3D occupancy grid of the cell, carved as a visual hull from difference images.
//
// Fusion: a voxel is occupied when at least min_cameras cameras see it and every camera that
// sees it reports foreground where it projects; a camera that does not see a voxel (outside
// its image, or absent from this frame set) abstains, and so does one whose pixel is where
// the robot may be seen (kMaskUnknown): behind the robot it cannot tell what is there, and
// the robot's own pixels say nothing about objects. Counting those as "empty" carves away
// an object the arm hides; counting them as "occupied" grows phantom hulls around the arm. Voxels within robot_margin
// of the robot's link cylinders are the robot and are excluded. The voxel -> pixel look-up table depends only on the
// calibration and is built once per camera model (the seed's one-difference-one-look-up per pixel).
#include <cstdint>
#include <optional>
#include <vector>

#include <opencv2/core.hpp>

#include "manyeyes/camera_model.hpp"
#include "manyeyes/cell_config.hpp"
#include "manyeyes/rx130.hpp"

namespace manyeyes {

struct DetectedRegion {
  Vec3 centroid = Vec3::Zero();
  Vec3 bbox_min = Vec3::Zero();
  Vec3 bbox_max = Vec3::Zero();
  double volume_m3 = 0;
  int voxels = 0;
};

struct CarveResult {
  std::vector<std::int32_t> occupied;   // voxel indices
  std::vector<DetectedRegion> regions;  // largest first
  int cameras_used = 0;
  int robot_voxels_excluded = 0;
};

// Mask values: what one camera says about the voxels that project on a pixel.
constexpr std::uint8_t kMaskEmpty = 0;       // background seen: no voxel on this ray is occupied
constexpr std::uint8_t kMaskUnknown = 128;   // the robot may hide this pixel: abstain
constexpr std::uint8_t kMaskOccupied = 255;  // foreground seen

// Foreground mask: kMaskOccupied where |frame - background| > threshold, else kMaskEmpty.
void difference_mask(const cv::Mat& frame, const cv::Mat& background, int threshold, cv::Mat& mask);

// The voxel -> pixel table of one camera (pixel index, or -1 where the camera does not see
// the voxel centre). It depends only on the calibration: built once per camera model, off the
// hot path, then installed.
struct CameraTable {
  std::vector<std::int32_t> pixel;
  cv::Size image;
};

class WorkerPool;

class OccupancyGrid {
 public:
  explicit OccupancyGrid(const OccupancyConfig& config);

  int size_x() const { return nx_; }
  int size_y() const { return ny_; }
  int size_z() const { return nz_; }
  std::size_t voxel_count() const { return static_cast<std::size_t>(nx_) * ny_ * nz_; }
  double voxel_size() const { return voxel_; }
  Vec3 centre_of(std::int32_t index) const;

  // The table of a camera model for this grid; const and thread-safe (build it anywhere).
  CameraTable build_table(const CameraModel& camera) const;
  // Installs a table (cheap: a move); set_camera builds and installs in one go.
  void install(std::size_t slot, CameraTable table);
  void set_camera(std::size_t slot, const CameraModel& camera) { install(slot, build_table(camera)); }
  void remove_camera(std::size_t slot);
  bool has_camera(std::size_t slot) const { return slot < luts_.size() && !luts_[slot].pixel.empty(); }
  std::size_t camera_slots() const { return luts_.size(); }
  std::size_t table_bytes() const;

  // masks[slot] is the foreground mask of that camera (nullptr: absent this frame set). With a
  // pool the voxel sweep is split over its threads (same result).
  void carve(const std::vector<const cv::Mat*>& masks, const LinkCylinders* robot, CarveResult& out,
             WorkerPool* pool = nullptr) const;

 private:
  void regions(CarveResult& out) const;
  OccupancyConfig config_;
  Vec3 origin_;
  double voxel_;
  int nx_, ny_, nz_;
  std::vector<CameraTable> luts_;  // per slot
};

}  // namespace manyeyes
