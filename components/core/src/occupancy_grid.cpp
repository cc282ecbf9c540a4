#include "manyeyes/occupancy_grid.hpp"

#include "manyeyes/worker_pool.hpp"

#include <algorithm>
#include <array>
#include <cmath>
#include <cstring>
#include <stdexcept>

#include <Eigen/Cholesky>
#include <opencv2/core/hal/intrin.hpp>
#include <opencv2/imgproc.hpp>

namespace manyeyes {

void difference_mask(const cv::Mat& frame, const cv::Mat& background, int threshold, cv::Mat& mask,
                     const cv::Mat* unrevealed) {
  if (frame.type() != CV_8UC1 || background.type() != CV_8UC1 || frame.size() != background.size())
    throw std::invalid_argument("difference_mask: frame and background must be 8-bit grey images of one size");
  if (unrevealed && (unrevealed->type() != CV_8UC1 || unrevealed->size() != frame.size()))
    throw std::invalid_argument("difference_mask: the unrevealed mask must be 8-bit and the frame's size");
  if (threshold < 0 || threshold > 255)
    throw std::invalid_argument("difference_mask: threshold " + std::to_string(threshold) + " outside 0-255");
  mask.create(frame.size(), CV_8UC1);  // reused: no allocation once it has the size
  // One pass: difference, threshold and the collage's unrevealed pixels together, each pixel
  // read once from each image and written once.
  const int cols = frame.cols;
  const std::uint8_t t = static_cast<std::uint8_t>(threshold);
  for (int y = 0; y < frame.rows; ++y) {
    const std::uint8_t* f = frame.ptr<std::uint8_t>(y);
    const std::uint8_t* b = background.ptr<std::uint8_t>(y);
    const std::uint8_t* u = unrevealed ? unrevealed->ptr<std::uint8_t>(y) : nullptr;
    std::uint8_t* m = mask.ptr<std::uint8_t>(y);
    int x = 0;
#if CV_SIMD
    const int lanes = cv::v_uint8::nlanes;
    const cv::v_uint8 vt = cv::vx_setall_u8(t), unknown = cv::vx_setall_u8(kMaskUnknown);
    for (; x + lanes <= cols; x += lanes) {
      cv::v_uint8 out = cv::v_absdiff(cv::vx_load(f + x), cv::vx_load(b + x)) > vt;  // 0xff: foreground
      if (u) out = cv::v_select(cv::vx_load(u + x), unknown, out);
      cv::v_store(m + x, out);
    }
#endif
    for (; x < cols; ++x) {
      const int d = f[x] > b[x] ? f[x] - b[x] : b[x] - f[x];
      m[x] = u && u[x] ? kMaskUnknown : d > t ? kMaskOccupied : kMaskEmpty;
    }
  }
}

std::size_t CameraTable::bytes() const {
  return blocks.size() * sizeof(Block) + delta.size() + wide.size() * sizeof(std::int32_t) +
         pixel.size() * sizeof(std::int32_t);
}

OccupancyGrid::OccupancyGrid(const OccupancyConfig& config)
    : config_(config), origin_(config.bounds_min), voxel_(config.voxel_m) {
  const Vec3 extent = config.bounds_max - config.bounds_min;
  nx_ = static_cast<int>(std::floor(extent.x() / voxel_));
  ny_ = static_cast<int>(std::floor(extent.y() / voxel_));
  nz_ = static_cast<int>(std::floor(extent.z() / voxel_));
  if (nx_ < 1 || ny_ < 1 || nz_ < 1) throw std::invalid_argument("OccupancyGrid: empty grid");
  bx_ = (nx_ + kBlock - 1) / kBlock;
  by_ = (ny_ + kBlock - 1) / kBlock;
  bz_ = (nz_ + kBlock - 1) / kBlock;
  block_first_.reserve(static_cast<std::size_t>(bx_) * by_ * bz_ + 1);
  std::size_t first = 0;
  for (int kz = 0; kz < bz_; ++kz)
    for (int ky = 0; ky < by_; ++ky)
      for (int kx = 0; kx < bx_; ++kx) {
        block_first_.push_back(first);
        first += static_cast<std::size_t>(std::min(kBlock, nx_ - kx * kBlock)) * std::min(kBlock, ny_ - ky * kBlock) *
                 std::min(kBlock, nz_ - kz * kBlock);
      }
  block_first_.push_back(first);
}

Vec3 OccupancyGrid::centre_of(std::int32_t index) const {
  const int x = index % nx_, y = (index / nx_) % ny_, z = index / (nx_ * ny_);
  return origin_ + voxel_ * Vec3(x + 0.5, y + 0.5, z + 0.5);
}

namespace {
// The voxels of block b in the order its table stores them: z, then y, then x (x fastest);
// visit(local index, voxel index, x, y, z in the block).
template <typename Visit>
void for_block_voxels(int b, int bx, int by, int nx, int ny, int nz, int edge, Visit&& visit) {
  const int kx = b % bx, ky = (b / bx) % by, kz = b / (bx * by);
  const int x0 = kx * edge, y0 = ky * edge, z0 = kz * edge;
  const int x1 = std::min(nx, x0 + edge), y1 = std::min(ny, y0 + edge), z1 = std::min(nz, z0 + edge);
  std::size_t local = 0;
  for (int z = z0; z < z1; ++z)
    for (int y = y0; y < y1; ++y) {
      std::int32_t v = static_cast<std::int32_t>((static_cast<std::size_t>(z) * ny + y) * nx + x0);
      for (int x = x0; x < x1; ++x, ++v) visit(local++, v, x - x0, y - y0, z - z0);
    }
}

// The block's affine pixel at local (x, y, z), before the voxel's stored difference.
inline std::int32_t affine_u(const CameraTable::Block& b, int x, int y, int z) {
  return static_cast<std::int32_t>((static_cast<std::int64_t>(b.u0) + x * b.ux + y * b.uy + z * b.uz) >> 16);
}
inline std::int32_t affine_v(const CameraTable::Block& b, int x, int y, int z) {
  return static_cast<std::int32_t>((static_cast<std::int64_t>(b.v0) + x * b.vx + y * b.vy + z * b.vz) >> 16);
}
inline std::int32_t fixed(double x) { return static_cast<std::int32_t>(std::lround(x * 65536.0)); }
}  // namespace

std::int32_t OccupancyGrid::pixel_of(const CameraModel& camera, std::int32_t voxel, int w, int h) const {
  const auto px = camera.project(centre_of(voxel));
  if (!px) return -1;
  const long u = std::lround(px->x()), v = std::lround(px->y());
  return u >= 0 && v >= 0 && u < w && v < h ? static_cast<std::int32_t>(v * w + u) : -1;
}

CameraTable OccupancyGrid::build_flat_table(const CameraModel& camera) const {
  CameraTable t;
  const int w = camera.intrinsics().width, h = camera.intrinsics().height;
  t.image = cv::Size(w, h);
  t.pixel.resize(voxel_count());
  for (std::size_t i = 0; i < t.pixel.size(); ++i) t.pixel[i] = pixel_of(camera, static_cast<std::int32_t>(i), w, h);
  return t;
}

namespace {
// The tiles and the coverage of a set of voxels, grown one voxel's pixel at a time.
struct FootprintBuilder {
  int u0 = 1 << 30, v0 = 1 << 30, u1 = -1, v1 = -1;
  std::size_t voxels = 0, seen = 0;
  void add(std::int32_t pixel, int width) {
    ++voxels;
    if (pixel < 0) return;
    ++seen;
    u0 = std::min(u0, pixel % width);
    u1 = std::max(u1, pixel % width);
    v0 = std::min(v0, pixel / width);
    v1 = std::max(v1, pixel / width);
  }
  CameraTable::Footprint done(int tile) const {
    CameraTable::Footprint f;
    if (seen == 0) return f;  // kNone
    f.coverage = seen == voxels ? CameraTable::Coverage::kAll : CameraTable::Coverage::kSome;
    f.tile_x0 = static_cast<std::uint16_t>(u0 / tile);
    f.tile_x1 = static_cast<std::uint16_t>(u1 / tile);
    f.tile_y0 = static_cast<std::uint16_t>(v0 / tile);
    f.tile_y1 = static_cast<std::uint16_t>(v1 / tile);
    return f;
  }
};
constexpr int kHalf = OccupancyGrid::kBlock / 2;
inline int eighth_of(int x, int y, int z) { return (x >= kHalf) + 2 * (y >= kHalf) + 4 * (z >= kHalf); }
}  // namespace

CameraTable OccupancyGrid::build_table(const CameraModel& camera) const {
  if (config_.flat_tables) return build_flat_table(camera);
  CameraTable t;
  const int w = camera.intrinsics().width, h = camera.intrinsics().height;
  t.image = cv::Size(w, h);
  t.blocks.resize(block_count());
  t.delta.assign(voxel_count(), CameraTable::kUnseen);
  std::vector<std::int32_t> px;
  for (std::size_t b = 0; b < block_count(); ++b) {
    px.clear();
    FootprintBuilder whole;
    std::array<FootprintBuilder, 8> eighth;

    for_block_voxels(static_cast<int>(b), bx_, by_, nx_, ny_, nz_, kBlock,
                     [&](std::size_t, std::int32_t voxel, int x, int y, int z) {
                       const std::int32_t p = pixel_of(camera, voxel, w, h);
                       px.push_back(p);
                       whole.add(p, w);
                       eighth[eighth_of(x, y, z)].add(p, w);
                     });
    CameraTable::Block& blk = t.blocks[b];
    blk.whole = whole.done(kTile);
    for (int e = 0; e < 8; ++e) blk.eighth[e] = eighth[e].done(kTile);
    if (whole.seen == 0) continue;  // kNone
    // The affine: least squares over the pixels of the voxels the camera sees (the fit only
    // keeps the differences small; they are what makes each pixel exact).
    Eigen::Matrix4d normal = Eigen::Matrix4d::Zero();
    Eigen::Vector4d rhs_u = Eigen::Vector4d::Zero(), rhs_v = Eigen::Vector4d::Zero();
    for_block_voxels(static_cast<int>(b), bx_, by_, nx_, ny_, nz_, kBlock,
                     [&](std::size_t i, std::int32_t, int x, int y, int z) {
                       if (px[i] < 0) return;
                       const Eigen::Vector4d a(1.0, x, y, z);
                       normal += a * a.transpose();
                       rhs_u += a * static_cast<double>(px[i] % w);
                       rhs_v += a * static_cast<double>(px[i] / w);
                     });
    // a block the camera sees along fewer than three axes leaves the others free: held at 0
    normal.diagonal().array() += 1e-9;
    const auto solver = normal.ldlt();
    const Eigen::Vector4d fu = solver.solve(rhs_u), fv = solver.solve(rhs_v);
    bool fits = fu.allFinite() && fv.allFinite() && std::abs(fu[0]) < 30000 && std::abs(fv[0]) < 30000 &&
                fu.tail<3>().cwiseAbs().maxCoeff() < 30000 && fv.tail<3>().cwiseAbs().maxCoeff() < 30000;
    if (fits) {
      blk.u0 = fixed(fu[0] + 0.5);  // + 0.5: the floor in affine_u rounds to the nearest
      blk.v0 = fixed(fv[0] + 0.5);
      blk.ux = fixed(fu[1]);
      blk.uy = fixed(fu[2]);
      blk.uz = fixed(fu[3]);
      blk.vx = fixed(fv[1]);
      blk.vy = fixed(fv[2]);
      blk.vz = fixed(fv[3]);
      const std::size_t first = block_first_[b];
      for_block_voxels(static_cast<int>(b), bx_, by_, nx_, ny_, nz_, kBlock,
                       [&](std::size_t i, std::int32_t, int x, int y, int z) {
                         if (!fits || px[i] < 0) return;
                         const int du = px[i] % w - affine_u(blk, x, y, z), dv = px[i] / w - affine_v(blk, x, y, z);
                         if (du < -7 || du > 7 || dv < -7 || dv > 7) {
                           fits = false;
                           return;
                         }
                         t.delta[first + i] = static_cast<std::uint8_t>(((du & 0xf) << 4) | (dv & 0xf));
                       });
    }
    if (!fits) {  // its pixels whole
      std::fill(t.delta.begin() + static_cast<long>(block_first_[b]),
                t.delta.begin() + static_cast<long>(block_first_[b + 1]), CameraTable::kUnseen);
      blk.wide_at = static_cast<std::uint32_t>(t.wide.size());
      t.wide.insert(t.wide.end(), px.begin(), px.end());
    }
  }
  return t;
}

void OccupancyGrid::install(std::size_t slot, CameraTable table) {
  const bool fits = config_.flat_tables ? table.pixel.size() == voxel_count()
                                        : table.blocks.size() == block_count() && table.delta.size() == voxel_count();
  if (!fits) throw std::invalid_argument("OccupancyGrid::install: table of another grid");
  if (slot >= luts_.size()) luts_.resize(slot + 1);
  luts_[slot] = std::move(table);
}

void OccupancyGrid::remove_camera(std::size_t slot) {
  if (slot < luts_.size()) luts_[slot] = CameraTable{};
}

std::size_t OccupancyGrid::table_bytes() const {
  std::size_t n = 0;
  for (const auto& t : luts_) n += t.bytes();
  return n;
}

struct OccupancyGrid::Camera {
  const CameraTable* table;
  const std::uint8_t* mask;
  // integrals over the mask's tiles, (tiles_x + 1) per row: tiles holding a pixel that is not
  // background, and tiles holding a foreground pixel
  const std::uint32_t* busy = nullptr;
  const std::uint32_t* foreground = nullptr;
  int stride = 0;
  static std::uint32_t count(const std::uint32_t* integral, int stride, const CameraTable::Footprint& b) {
    const std::uint32_t* top = integral + static_cast<std::size_t>(b.tile_y0) * stride;
    const std::uint32_t* bottom = integral + static_cast<std::size_t>(b.tile_y1 + 1) * stride;
    return bottom[b.tile_x1 + 1] - bottom[b.tile_x0] - top[b.tile_x1 + 1] + top[b.tile_x0];
  }
  std::uint32_t busy_tiles(const CameraTable::Footprint& b) const { return count(busy, stride, b); }
  std::uint32_t foreground_tiles(const CameraTable::Footprint& b) const { return count(foreground, stride, b); }
};

struct OccupancyGrid::Cameras {
  std::array<Camera, kMaxCarveCameras> at{};
  std::size_t n = 0;
  const Camera* begin() const { return at.data(); }
  const Camera* end() const { return at.data() + n; }
};

namespace {
// The integrals over kTile x kTile tiles of "a pixel of this tile is not background" and "a
// pixel of it is foreground", in one pass. kMaskEmpty is 0, kMaskUnknown 0x80, kMaskOccupied
// 0xff: a word of pixels holds a non-background pixel when it is not 0, and a foreground one
// when any of its bytes has the low bit.
void tile_integrals(const cv::Mat& mask, int tile, std::vector<std::uint32_t>& busy,
                    std::vector<std::uint32_t>& foreground) {
  static_assert(kMaskEmpty == 0 && (kMaskUnknown & 1) == 0 && (kMaskOccupied & 1) == 1, "the mask codes' bits");
  const int w = mask.cols, h = mask.rows, tw = (w + tile - 1) / tile, th = (h + tile - 1) / tile;
  const std::size_t size = static_cast<std::size_t>(tw + 1) * (th + 1);
  busy.assign(size, 0);
  foreground.assign(size, 0);
  constexpr std::uint64_t kLow = 0x0101010101010101ull;
  for (int ty = 0; ty < th; ++ty) {
    std::uint32_t* b = busy.data() + static_cast<std::size_t>(ty + 1) * (tw + 1);
    std::uint32_t* f = foreground.data() + static_cast<std::size_t>(ty + 1) * (tw + 1);
    const int y1 = std::min(h, (ty + 1) * tile);
    for (int y = ty * tile; y < y1; ++y) {
      const std::uint8_t* p = mask.ptr<std::uint8_t>(y);
      int tx = 0;
      if (tile == 8)
        for (; (tx + 1) * 8 <= w; ++tx) {
          std::uint64_t word;
          std::memcpy(&word, p + tx * 8, 8);
          b[tx + 1] |= word != 0;
          f[tx + 1] |= (word & kLow) != 0;
        }
      for (; tx < tw; ++tx)
        for (int x = tx * tile; x < std::min(w, (tx + 1) * tile); ++x) {
          b[tx + 1] |= p[x] != kMaskEmpty;
          f[tx + 1] |= p[x] == kMaskOccupied;
        }
    }
    // prefix sums: along the row, then down from the row above
    const std::size_t above = static_cast<std::size_t>(ty) * (tw + 1);
    std::uint32_t run_b = 0, run_f = 0;
    for (int tx = 0; tx < tw; ++tx) {
      run_b += b[tx + 1];
      run_f += f[tx + 1];
      b[tx + 1] = run_b + busy[above + tx + 1];
      f[tx + 1] = run_f + foreground[above + tx + 1];
    }
  }
}
}  // namespace

void OccupancyGrid::sweep_flat(const Cameras& cams, std::size_t from, std::size_t to,
                               std::vector<std::int32_t>& found) const {
  // a voxel is dropped at the first camera that sees background through it
  const int need = config_.min_cameras;
  for (std::size_t v = from; v < to; ++v) {
    int agree = 0;
    bool empty = false;
    for (const Camera& c : cams) {
      const std::int32_t p = c.table->pixel[v];
      if (p < 0) continue;  // this camera does not see the voxel: it abstains
      const std::uint8_t say = c.mask[p];
      if (say == kMaskEmpty) {
        empty = true;  // one camera sees background through it
        break;
      }
      if (say == kMaskOccupied) ++agree;  // kMaskUnknown abstains
    }
    if (!empty && agree >= need) found.push_back(static_cast<std::int32_t>(v));
  }
}

void OccupancyGrid::sweep_blocks(const Cameras& cams, std::size_t from, std::size_t to,
                                 std::vector<std::int32_t>& found, long& swept, long& swept_voxels) const {
  const int need = config_.min_cameras;
  // a camera that may see into the block, and where its voxels' pixels are
  struct Active {
    const Camera* camera;
    const CameraTable::Block* block;
    const std::uint8_t* delta;  // or, for a wide block,
    const std::int32_t* wide;
  };
  std::array<Active, kMaxCarveCameras> active{};
  std::array<const Active*, kMaxCarveCameras> looking{};
  // one camera seeing all of it and background over all of its footprint carves it away
  auto carved_whole = [](const Camera& c, const CameraTable::Footprint& f) {
    return f.coverage == CameraTable::Coverage::kAll && c.busy_tiles(f) == 0;
  };
  for (std::size_t b = from; b < to; ++b) {
    std::size_t n = 0;
    int seeing_foreground = 0;
    bool empty = false;
    for (const Camera& c : cams) {
      const CameraTable::Block& blk = c.table->blocks[b];
      if (blk.whole.coverage == CameraTable::Coverage::kNone) continue;
      if (carved_whole(c, blk.whole)) {
        empty = true;
        break;
      }
      seeing_foreground += c.foreground_tiles(blk.whole) > 0;
      active[n++] = blk.wide_at == CameraTable::kNotWide
                        ? Active{&c, &blk, c.table->delta.data() + block_first_[b], nullptr}
                        : Active{&c, &blk, nullptr, c.table->wide.data() + blk.wide_at};
    }
    // No voxel of it can gather `need` cameras agreeing when fewer than that see foreground
    // anywhere over it (behind the robot every camera abstains: this skips its hull).
    if (empty || seeing_foreground < need) continue;
    ++swept;
    const int kx = static_cast<int>(b) % bx_, ky = (static_cast<int>(b) / bx_) % by_,
              kz = static_cast<int>(b) / (bx_ * by_);
    const int x0 = kx * kBlock, y0 = ky * kBlock, z0 = kz * kBlock;
    const int ex = std::min(kBlock, nx_ - x0), ey = std::min(kBlock, ny_ - y0), ez = std::min(kBlock, nz_ - z0);
    for (int e = 0; e < 8; ++e) {
      const int lx0 = (e & 1) * kHalf, ly0 = ((e >> 1) & 1) * kHalf, lz0 = (e >> 2) * kHalf;
      const int lx1 = std::min(ex, lx0 + kHalf), ly1 = std::min(ey, ly0 + kHalf), lz1 = std::min(ez, lz0 + kHalf);
      if (lx0 >= lx1 || ly0 >= ly1 || lz0 >= lz1) continue;  // a clipped block has fewer eighths
      std::size_t m = 0;
      int eighth_foreground = 0;
      empty = false;
      std::array<double, kMaxCarveCameras> busy{};  // the share of its footprint's tiles not background
      for (std::size_t k = 0; k < n; ++k) {
        const CameraTable::Footprint& f = active[k].block->eighth[e];
        if (f.coverage == CameraTable::Coverage::kNone) continue;
        const std::uint32_t tiles = active[k].camera->busy_tiles(f);
        if (tiles == 0 && f.coverage == CameraTable::Coverage::kAll) {
          empty = true;
          break;
        }
        eighth_foreground += active[k].camera->foreground_tiles(f) > 0;
        // the camera most likely to see background through a voxel is asked first (the rule
        // does not depend on the order, its cost does)
        const double share = static_cast<double>(tiles) / ((f.tile_x1 - f.tile_x0 + 1) * (f.tile_y1 - f.tile_y0 + 1));
        std::size_t at = m++;
        for (; at > 0 && busy[at - 1] > share; --at) {
          busy[at] = busy[at - 1];
          looking[at] = looking[at - 1];
        }
        busy[at] = share;
        looking[at] = &active[k];
      }
      if (empty || eighth_foreground < need) continue;
      swept_voxels += (lx1 - lx0) * (ly1 - ly0) * (lz1 - lz0);
      // what each looking camera needs per voxel, in the order they are asked
      struct Ask {
        const std::uint8_t* mask;
        const std::uint8_t* delta;  // or, for a wide block,
        const std::int32_t* wide;
        std::int64_t row_u, row_v;  // the affine at this row's x = 0, 16.16
        std::int32_t ux, vx, width;
      };
      std::array<Ask, kMaxCarveCameras> ask;
      for (std::size_t k = 0; k < m; ++k) {
        const Active& a = *looking[k];
        ask[k] = {a.camera->mask, a.delta, a.wide, 0, 0, a.block->ux, a.block->vx, a.camera->table->image.width};
      }
      for (int z = lz0; z < lz1; ++z)
        for (int y = ly0; y < ly1; ++y) {
          for (std::size_t k = 0; k < m; ++k) {
            const CameraTable::Block& blk = *looking[k]->block;
            ask[k].row_u = static_cast<std::int64_t>(blk.u0) + static_cast<std::int64_t>(y) * blk.uy +
                           static_cast<std::int64_t>(z) * blk.uz;
            ask[k].row_v = static_cast<std::int64_t>(blk.v0) + static_cast<std::int64_t>(y) * blk.vy +
                           static_cast<std::int64_t>(z) * blk.vz;
          }
          std::int32_t v =
              static_cast<std::int32_t>((static_cast<std::size_t>(z0 + z) * ny_ + (y0 + y)) * nx_ + (x0 + lx0));
          std::size_t i = (static_cast<std::size_t>(z) * ey + y) * ex + lx0;
          for (int x = lx0; x < lx1; ++x, ++v, ++i) {
            int agree = 0;
            bool seen_empty = false;
            for (std::size_t k = 0; k < m; ++k) {
              const Ask& a = ask[k];
              std::int32_t p;
              if (a.delta) {
                const std::uint8_t d = a.delta[i];
                if (d == CameraTable::kUnseen) continue;  // this camera abstains
                // the nibbles sign-extended, added to the block's affine pixel (affine_u/v)
                const int du = static_cast<std::int8_t>(d) >> 4;
                const int dv = static_cast<std::int8_t>(static_cast<std::uint8_t>(d << 4)) >> 4;
                const auto u = static_cast<std::int32_t>((a.row_u + static_cast<std::int64_t>(x) * a.ux) >> 16);
                const auto w = static_cast<std::int32_t>((a.row_v + static_cast<std::int64_t>(x) * a.vx) >> 16);
                p = (w + dv) * a.width + u + du;
              } else {
                p = a.wide[i];
                if (p < 0) continue;
              }
              const std::uint8_t say = a.mask[p];
              if (say == kMaskEmpty) {  // one camera sees background through it
                seen_empty = true;
                break;
              }
              if (say == kMaskOccupied) ++agree;  // kMaskUnknown abstains
            }
            if (!seen_empty && agree >= need) found.push_back(v);
          }
        }
    }
  }
}

void OccupancyGrid::carve(const std::vector<const cv::Mat*>& masks, const LinkCylinders* robot, CarveResult& out,
                          WorkerPool* pool) const {
  out.occupied.clear();
  out.regions.clear();
  out.robot_voxels_excluded = 0;
  out.blocks_swept = 0;
  out.voxels_swept = 0;
  // the cameras taking part, in slot order
  Cameras cams;
  for (std::size_t s = 0; s < masks.size() && s < luts_.size(); ++s) {
    if (!masks[s] || luts_[s].empty()) continue;
    if (masks[s]->size() != luts_[s].image || masks[s]->type() != CV_8UC1 || !masks[s]->isContinuous())
      throw std::invalid_argument("OccupancyGrid::carve: mask of slot " + std::to_string(s) +
                                  " does not match its camera's image size");
    if (cams.n == kMaxCarveCameras)
      throw std::invalid_argument("OccupancyGrid::carve: more than " + std::to_string(kMaxCarveCameras) +
                                  " cameras; at most that many are fused");
    cams.at[cams.n++] = {&luts_[s], masks[s]->ptr<std::uint8_t>()};
  }
  out.cameras_used = static_cast<int>(cams.n);
  CarveScratch& scratch = out.scratch;
  if (!config_.flat_tables) {
    if (scratch.tiles.size() < 2 * cams.n) scratch.tiles.resize(2 * cams.n);
    std::size_t k = 0;
    for (std::size_t s = 0; s < masks.size() && s < luts_.size(); ++s) {
      if (!masks[s] || luts_[s].empty()) continue;
      tile_integrals(*masks[s], kTile, scratch.tiles[2 * k], scratch.tiles[2 * k + 1]);
      cams.at[k].busy = scratch.tiles[2 * k].data();
      cams.at[k].foreground = scratch.tiles[2 * k + 1].data();
      cams.at[k].stride = (masks[s]->cols + kTile - 1) / kTile + 1;
      ++k;
    }
  }
  const std::size_t units = config_.flat_tables ? voxel_count() : block_count();
  const std::size_t parts = pool ? static_cast<std::size_t>(pool->threads()) * 4 : 1;
  if (scratch.found.size() < parts) scratch.found.resize(parts);
  scratch.swept.assign(parts, 0);
  scratch.swept_voxels.assign(parts, 0);
  auto& swept = scratch.swept;
  auto part = [&](std::size_t i) {
    scratch.found[i].clear();
    const std::size_t from = units * i / parts, to = units * (i + 1) / parts;
    if (config_.flat_tables)
      sweep_flat(cams, from, to, scratch.found[i]);
    else
      sweep_blocks(cams, from, to, scratch.found[i], swept[i], scratch.swept_voxels[i]);
  };
  if (parts <= 1)
    part(0);
  else
    pool->run(parts, part);
  for (std::size_t i = 0; i < parts; ++i) {
    out.occupied.insert(out.occupied.end(), scratch.found[i].begin(), scratch.found[i].end());
    out.blocks_swept += swept[i];
    out.voxels_swept += scratch.swept_voxels[i];
  }
  // the flat sweep's parts are in order; blocks are not in voxel order
  if (!config_.flat_tables) std::sort(out.occupied.begin(), out.occupied.end());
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
