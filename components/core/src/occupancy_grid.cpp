#include "manyeyes/occupancy_grid.hpp"

#include "manyeyes/worker_pool.hpp"

#include <algorithm>
#include <cmath>
#include <stdexcept>

#include <opencv2/imgproc.hpp>

namespace manyeyes {

void difference_mask(const cv::Mat& frame, const cv::Mat& background, int threshold, cv::Mat& mask) {
  cv::absdiff(frame, background, mask);
  cv::threshold(mask, mask, threshold, kMaskOccupied, cv::THRESH_BINARY);
}

OccupancyGrid::OccupancyGrid(const OccupancyConfig& config)
    : config_(config), origin_(config.bounds_min), voxel_(config.voxel_m) {
  const Vec3 extent = config.bounds_max - config.bounds_min;
  nx_ = static_cast<int>(std::floor(extent.x() / voxel_));
  ny_ = static_cast<int>(std::floor(extent.y() / voxel_));
  nz_ = static_cast<int>(std::floor(extent.z() / voxel_));
  if (nx_ < 1 || ny_ < 1 || nz_ < 1) throw std::invalid_argument("OccupancyGrid: empty grid");
}

Vec3 OccupancyGrid::centre_of(std::int32_t index) const {
  const int x = index % nx_, y = (index / nx_) % ny_, z = index / (nx_ * ny_);
  return origin_ + voxel_ * Vec3(x + 0.5, y + 0.5, z + 0.5);
}

CameraTable OccupancyGrid::build_table(const CameraModel& camera) const {
  CameraTable t;
  const int w = camera.intrinsics().width, h = camera.intrinsics().height;
  t.image = cv::Size(w, h);
  t.pixel.assign(voxel_count(), -1);
  for (std::size_t i = 0; i < t.pixel.size(); ++i) {
    const auto px = camera.project(centre_of(static_cast<std::int32_t>(i)));
    if (!px) continue;
    const long u = std::lround(px->x()), v = std::lround(px->y());
    if (u >= 0 && v >= 0 && u < w && v < h) t.pixel[i] = static_cast<std::int32_t>(v * w + u);
  }
  return t;
}

void OccupancyGrid::install(std::size_t slot, CameraTable table) {
  if (table.pixel.size() != voxel_count()) throw std::invalid_argument("OccupancyGrid::install: table of another grid");
  if (slot >= luts_.size()) luts_.resize(slot + 1);
  luts_[slot] = std::move(table);
}

void OccupancyGrid::remove_camera(std::size_t slot) {
  if (slot < luts_.size()) luts_[slot] = CameraTable{};
}

std::size_t OccupancyGrid::table_bytes() const {
  std::size_t n = 0;
  for (const auto& t : luts_) n += t.pixel.size() * sizeof(std::int32_t);
  return n;
}

void OccupancyGrid::carve(const std::vector<const cv::Mat*>& masks, const LinkCylinders* robot, CarveResult& out,
                          WorkerPool* pool) const {
  out.occupied.clear();
  out.regions.clear();
  out.robot_voxels_excluded = 0;
  // the cameras taking part, in slot order
  std::vector<const std::int32_t*> luts;
  std::vector<const std::uint8_t*> pixels;
  for (std::size_t s = 0; s < masks.size() && s < luts_.size(); ++s) {
    if (!masks[s] || luts_[s].pixel.empty()) continue;
    if (masks[s]->size() != luts_[s].image || masks[s]->type() != CV_8UC1 || !masks[s]->isContinuous())
      throw std::invalid_argument("OccupancyGrid::carve: mask of slot " + std::to_string(s) +
                                  " does not match its camera's image size");
    luts.push_back(luts_[s].pixel.data());
    pixels.push_back(masks[s]->ptr<std::uint8_t>());
  }
  out.cameras_used = static_cast<int>(luts.size());
  const std::size_t n = voxel_count(), cams = luts.size();
  const int need = config_.min_cameras;
  // The sweep: a voxel is dropped at the first camera that sees background through it, so
  // most voxels cost one table read and one pixel read whatever the number of cameras.
  auto sweep = [&](std::size_t from, std::size_t to, std::vector<std::int32_t>& found) {
    for (std::size_t v = from; v < to; ++v) {
      int agree = 0;
      bool empty = false;
      for (std::size_t c = 0; c < cams; ++c) {
        const std::int32_t p = luts[c][v];
        if (p < 0) continue;  // this camera does not see the voxel: it abstains
        const std::uint8_t say = pixels[c][p];
        if (say == kMaskEmpty) {
          empty = true;  // one camera sees background through it
          break;
        }
        if (say == kMaskOccupied) ++agree;  // kMaskUnknown abstains
      }
      if (!empty && agree >= need) found.push_back(static_cast<std::int32_t>(v));
    }
  };
  const std::size_t parts = pool ? static_cast<std::size_t>(pool->threads()) * 4 : 1;
  if (parts <= 1) {
    sweep(0, n, out.occupied);
  } else {
    std::vector<std::vector<std::int32_t>> found(parts);
    pool->run(parts, [&](std::size_t i) { sweep(n * i / parts, n * (i + 1) / parts, found[i]); });
    for (const auto& f : found) out.occupied.insert(out.occupied.end(), f.begin(), f.end());  // stays ascending
  }
  if (robot) {
    const double margin = config_.robot_margin_m;
    const auto parts_of_robot = robot->parts();
    auto is_robot = [&](std::int32_t v) {
      const Vec3 c = centre_of(v);
      for (const auto& l : parts_of_robot)
        if (distance_to_segment(c, l.a, l.b) < l.radius + margin) return true;
      return false;
    };
    const auto before = out.occupied.size();
    out.occupied.erase(std::remove_if(out.occupied.begin(), out.occupied.end(), is_robot), out.occupied.end());
    out.robot_voxels_excluded = static_cast<int>(before - out.occupied.size());
  }
  regions(out);
}

void OccupancyGrid::regions(CarveResult& out) const {
  // 26-connected components over the occupied voxels
  std::vector<std::int32_t> sorted = out.occupied;  // already ascending
  std::vector<char> seen(sorted.size(), 0);
  auto find = [&](std::int32_t v) -> long {
    const auto it = std::lower_bound(sorted.begin(), sorted.end(), v);
    return (it != sorted.end() && *it == v) ? it - sorted.begin() : -1;
  };
  std::vector<long> stack;
  for (std::size_t i = 0; i < sorted.size(); ++i) {
    if (seen[i]) continue;
    DetectedRegion r;
    r.bbox_min = Vec3::Constant(1e9);
    r.bbox_max = Vec3::Constant(-1e9);
    Vec3 sum = Vec3::Zero();
    stack.assign(1, static_cast<long>(i));
    seen[i] = 1;
    while (!stack.empty()) {
      const long k = stack.back();
      stack.pop_back();
      const std::int32_t v = sorted[k];
      const Vec3 c = centre_of(v);
      sum += c;
      ++r.voxels;
      r.bbox_min = r.bbox_min.cwiseMin(c - Vec3::Constant(voxel_ / 2));
      r.bbox_max = r.bbox_max.cwiseMax(c + Vec3::Constant(voxel_ / 2));
      const int x = v % nx_, y = (v / nx_) % ny_, z = v / (nx_ * ny_);
      for (int dz = -1; dz <= 1; ++dz)
        for (int dy = -1; dy <= 1; ++dy)
          for (int dx = -1; dx <= 1; ++dx) {
            const int X = x + dx, Y = y + dy, Z = z + dz;
            if ((!dx && !dy && !dz) || X < 0 || Y < 0 || Z < 0 || X >= nx_ || Y >= ny_ || Z >= nz_) continue;
            const long j = find((Z * ny_ + Y) * nx_ + X);
            if (j >= 0 && !seen[j]) {
              seen[j] = 1;
              stack.push_back(j);
            }
          }
    }
    if (r.voxels < config_.min_detection_voxels) continue;
    r.centroid = sum / r.voxels;
    r.volume_m3 = r.voxels * voxel_ * voxel_ * voxel_;
    out.regions.push_back(r);
  }
  std::sort(out.regions.begin(), out.regions.end(),
            [](const DetectedRegion& a, const DetectedRegion& b) { return a.voxels > b.voxels; });
}

}  // namespace manyeyes
