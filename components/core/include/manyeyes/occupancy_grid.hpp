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
//
// The carve is coarse to fine: the grid is cut into blocks of kBlock^3 voxels, and a block is
// carved away whole when one camera sees every voxel of it and its mask is background over the
// block's whole pixel footprint (checked on a per-frame summary of the mask in kTile x kTile
// tiles). Only the blocks left are swept voxel by voxel, by the same rule: the result is the
// flat sweep's, voxel for voxel. A table costs about one byte per voxel per camera (see
// CameraTable) against the flat table's four.
// The flat table (a 32-bit pixel per voxel per camera, every voxel swept) is kept as the
// benchmark's baseline and the tests' reference (OccupancyConfig::flat_tables).
#include <array>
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

// What a carve keeps between frame sets so it allocates nothing once warm (the masks' tile
// summaries and the per-part voxel lists); owned by the caller with its CarveResult.
struct CarveScratch {
  std::vector<std::vector<std::uint32_t>> tiles;  // per camera taking part: its two tile integrals
  std::vector<std::vector<std::int32_t>> found;   // per part of the sweep
  std::vector<long> swept, swept_voxels;          // per part: blocks and voxels swept voxel by voxel
};

struct CarveResult {
  std::vector<std::int32_t> occupied;   // voxel indices, ascending
  std::vector<DetectedRegion> regions;  // largest first
  int cameras_used = 0;
  int robot_voxels_excluded = 0;
  long blocks_swept = 0;  // blocks left after their footprints (the rest carved away whole)
  long voxels_swept = 0;  // voxels swept one by one (their eighths left after their footprints)
  CarveScratch scratch;
};

// Mask values: what one camera says about the voxels that project on a pixel.
constexpr std::uint8_t kMaskEmpty = 0;       // background seen: no voxel on this ray is occupied
constexpr std::uint8_t kMaskUnknown = 128;   // the robot may hide this pixel: abstain
constexpr std::uint8_t kMaskOccupied = 255;  // foreground seen

// Foreground mask: kMaskOccupied where |frame - background| > threshold, else kMaskEmpty; and
// kMaskUnknown where `unrevealed` (the collage never saw the background there) is set. One
// pass over the images; `mask` is reused when it has the size.
void difference_mask(const cv::Mat& frame, const cv::Mat& background, int threshold, cv::Mat& mask,
                     const cv::Mat* unrevealed = nullptr);

// The voxel -> pixel table of one camera. It depends only on the calibration: built once per
// camera model, off the hot path, then installed.
//
// Per block, the projection of its voxel centres is taken as affine in the voxel's place in the
// block (16.16 fixed point, so the build and the sweep compute it bit for bit alike), and each
// voxel stores only its pixel's difference from that, 4 bits a coordinate in one byte: the
// pixel is exact. A block whose differences do not fit (very near a camera) keeps 32-bit pixels.
struct CameraTable {
  static constexpr std::uint8_t kUnseen = 0x88;  // a voxel centre the camera does not see
  static constexpr std::uint32_t kNotWide = 0xffffffffu;
  enum class Coverage : std::uint8_t { kNone, kSome, kAll };
  // Where a block (or an eighth of one) projects: the mask tiles its voxels' pixels fall in,
  // and whether the camera sees all of its voxels, some or none.
  struct Footprint {
    std::uint16_t tile_x0 = 0, tile_y0 = 0, tile_x1 = 0, tile_y1 = 0;  // inclusive
    Coverage coverage = Coverage::kNone;
  };
  struct Block {
    // the pixel of local voxel (x, y, z): floor((u0 + x ux + y uy + z uz) / 2^16) plus its
    // stored difference, likewise v
    std::int32_t u0 = 0, ux = 0, uy = 0, uz = 0, v0 = 0, vx = 0, vy = 0, vz = 0;
    Footprint whole;
    // its eighths (x, y, z each below or from kBlock / 2; index x + 2 y + 4 z), tried before
    // their voxels
    std::array<Footprint, 8> eighth;
    std::uint32_t wide_at = kNotWide;  // its voxels' 32-bit pixels in `wide` (-1: unseen)
  };
  cv::Size image;
  std::vector<Block> blocks;        // per block of the grid
  std::vector<std::uint8_t> delta;  // per voxel, block by block: (du << 4 | dv), each -7..7
  std::vector<std::int32_t> wide;   // per voxel of the wide blocks
  std::vector<std::int32_t> pixel;  // the flat baseline: per voxel, pixel index or -1
  bool empty() const { return blocks.empty() && pixel.empty(); }
  std::size_t bytes() const;
};

class WorkerPool;

class OccupancyGrid {
 public:
  static constexpr int kBlock = 8;  // voxels along a block's edge
  static constexpr int kTile = 8;   // pixels along a mask summary tile's edge
  static constexpr std::size_t kMaxCarveCameras = 64;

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
  bool has_camera(std::size_t slot) const { return slot < luts_.size() && !luts_[slot].empty(); }
  bool flat_tables() const { return config_.flat_tables; }
  std::size_t camera_slots() const { return luts_.size(); }
  std::size_t table_bytes() const;

  // masks[slot] is the foreground mask of that camera (nullptr: absent this frame set). With a
  // pool the voxel sweep is split over its threads (same result).
  void carve(const std::vector<const cv::Mat*>& masks, const LinkCylinders* robot, CarveResult& out,
             WorkerPool* pool = nullptr) const;

  std::size_t block_count() const { return block_first_.size() - 1; }

 private:
  struct Camera;   // one taking part in a carve
  struct Cameras;  // those taking part, in slot order
  CameraTable build_flat_table(const CameraModel& camera) const;
  std::int32_t pixel_of(const CameraModel& camera, std::int32_t voxel, int width, int height) const;
  void sweep_flat(const Cameras& cams, std::size_t from, std::size_t to, std::vector<std::int32_t>& found) const;
  void sweep_blocks(const Cameras& cams, std::size_t from, std::size_t to, std::vector<std::int32_t>& found,
                    long& swept, long& swept_voxels) const;
  void regions(CarveResult& out) const;
  OccupancyConfig config_;
  Vec3 origin_;
  double voxel_;
  int nx_, ny_, nz_;
  int bx_, by_, bz_;                      // blocks along each axis (the last ones clipped)
  std::vector<std::size_t> block_first_;  // per block: its first voxel in the block-major order; one past the end last
  std::vector<CameraTable> luts_;         // per slot
};

}  // namespace manyeyes
