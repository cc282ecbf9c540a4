#include "manyeyes/scene_renderer.hpp"

#include "manyeyes/silhouette.hpp"

#include <algorithm>
#include <cmath>
#include <random>

#include <opencv2/imgproc.hpp>

namespace manyeyes {
namespace {

// Static clutter: grey rectangles scattered over the floor and walls, painted once into
// texture maps (5 mm texels on the floor, 1 cm on the walls), seeded so every camera and every
// run sees the same cell.
struct Clutter {
  static constexpr double kRoom = 4.0;  // floor and walls of a room 8 m x 8 m x 4 m
  static constexpr double kFloorTexel = 0.005, kWallTexel = 0.01;
  cv::Mat floor, walls;
  explicit Clutter(unsigned seed) {
    std::mt19937 rng(seed);
    const int nf = static_cast<int>(2 * kRoom / kFloorTexel);
    floor.create(nf, nf, CV_8UC1);
    for (int y = 0; y < nf; ++y)
      for (int x = 0; x < nf; ++x) {
        const double px = x * kFloorTexel - kRoom, py = y * kFloorTexel - kRoom;
        floor.at<std::uint8_t>(y, x) = static_cast<std::uint8_t>(150 + 20 * std::sin(px * 3.1) * std::cos(py * 2.3));
      }
    std::uniform_real_distribution<double> pos(0, 2 * kRoom), size(0.03, 0.35);
    std::uniform_int_distribution<int> grey(95, 220);
    auto patch = [&](cv::Mat& m, double texel, double u, double v, double su, double sv) {
      cv::rectangle(m, cv::Point(static_cast<int>(u / texel), static_cast<int>(v / texel)),
                    cv::Point(static_cast<int>((u + su) / texel), static_cast<int>((v + sv) / texel)),
                    cv::Scalar(grey(rng)), cv::FILLED);
    };
    for (int i = 0; i < 900; ++i) patch(floor, kFloorTexel, pos(rng), pos(rng), size(rng), size(rng));
    walls.create(static_cast<int>(kRoom / kWallTexel), static_cast<int>(4 * 2 * kRoom / kWallTexel), CV_8UC1);
    walls.setTo(cv::Scalar(115));
    std::uniform_real_distribution<double> along(0, 4 * 2 * kRoom), up(0, kRoom);
    for (int i = 0; i < 500; ++i) patch(walls, kWallTexel, along(rng), up(rng), 2 * size(rng), 2 * size(rng));
  }
  static int sample(const cv::Mat& m, double texel, double u, double v) {
    const int x = std::clamp(static_cast<int>(u / texel), 0, m.cols - 1);
    const int y = std::clamp(static_cast<int>(v / texel), 0, m.rows - 1);
    return m.at<std::uint8_t>(y, x);
  }
};

}  // namespace

SceneRenderer::SceneRenderer(const CameraModel& camera, double noise_sigma, unsigned seed, double floor_z)
    : camera_(camera), noise_sigma_(noise_sigma) {
  const auto& k = camera.intrinsics();
  const Clutter clutter(12345);  // the cell is the same for every camera
  constexpr double kRoom = Clutter::kRoom;
  background_.create(k.height, k.width, CV_8UC1);
  const Vec3 c = camera.centre();
  for (int y = 0; y < k.height; ++y) {
    auto* row = background_.ptr<std::uint8_t>(y);
    for (int x = 0; x < k.width; ++x) {
      const Vec3 d = camera.ray(Eigen::Vector2d(x, y));
      int grey = 60;  // ceiling
      if (d.z() < -1e-9) {
        const Vec3 p = c + ((floor_z - c.z()) / d.z()) * d;
        if (std::abs(p.x()) < kRoom && std::abs(p.y()) < kRoom) {
          row[x] = static_cast<std::uint8_t>(
              Clutter::sample(clutter.floor, Clutter::kFloorTexel, p.x() + kRoom, p.y() + kRoom));
          continue;
        }
      }
      // walls: where the ray leaves the room box
      double s_exit = 1e9;
      int wall = 0;
      for (int axis = 0; axis < 2; ++axis) {
        if (std::abs(d[axis]) < 1e-12) continue;
        const double s = ((d[axis] > 0 ? kRoom : -kRoom) - c[axis]) / d[axis];
        if (s > 0 && s < s_exit) {
          s_exit = s;
          wall = axis * 2 + (d[axis] > 0);
        }
      }
      const Vec3 p = c + s_exit * d;
      if (p.z() >= floor_z && p.z() < floor_z + kRoom) {
        const double along = wall * 2 * kRoom + (wall < 2 ? p.y() : p.x()) + kRoom;
        grey = Clutter::sample(clutter.walls, Clutter::kWallTexel, along, floor_z + kRoom - p.z());
      }
      row[x] = static_cast<std::uint8_t>(grey);
    }
  }
  // Gaussian noise table, larger than a frame so each frame reads it at its own offset.
  std::mt19937 rng(seed);
  std::normal_distribution<double> n(0.0, noise_sigma);
  noise_.resize(static_cast<std::size_t>(k.width) * k.height + 65536);
  for (auto& v : noise_) v = static_cast<std::int8_t>(std::clamp(std::lround(n(rng)), -127L, 127L));
}

void SceneRenderer::draw(const std::vector<ShadedCylinder>& shapes, cv::Mat& img, bool mask) const {
  const Vec3 centre = camera_.centre();
  std::vector<std::pair<double, const ShadedCylinder*>> order;
  for (const auto& s : shapes) order.push_back({-(0.5 * (s.cylinder.a + s.cylinder.b) - centre).norm(), &s});
  std::sort(order.begin(), order.end(), [](const auto& l, const auto& r) { return l.first < r.first; });  // far first

  for (const auto& [depth, s] : order) {
    (void)depth;
    fill_cylinder(camera_, s->cylinder, mask ? 255 : s->grey, img);
  }
}

void SceneRenderer::render(const std::vector<ShadedCylinder>& shapes, std::uint64_t frame_index, cv::Mat& out) const {
  background_.copyTo(out);
  draw(shapes, out, false);
  if (noise_sigma_ <= 0) return;
  const std::size_t n = static_cast<std::size_t>(out.total());
  // splitmix-style hash of the frame index picks the table offset
  std::uint64_t h = frame_index * 0x9E3779B97F4A7C15ull;
  h ^= h >> 31;
  const std::int8_t* noise = noise_.data() + (h % (noise_.size() - n));
  std::uint8_t* px = out.ptr<std::uint8_t>();
  for (std::size_t i = 0; i < n; ++i) {
    const int v = px[i] + noise[i];
    px[i] = static_cast<std::uint8_t>(v < 0 ? 0 : (v > 255 ? 255 : v));
  }
}

void SceneRenderer::silhouettes(const std::vector<ShadedCylinder>& shapes, cv::Mat& out) const {
  out = cv::Mat::zeros(background_.size(), CV_8UC1);
  draw(shapes, out, true);
}

}  // namespace manyeyes
