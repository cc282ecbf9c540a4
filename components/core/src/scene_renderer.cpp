#include "manyeyes/scene_renderer.hpp"

#include "manyeyes/sensor_response.hpp"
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

SceneRenderer::SceneRenderer(const CameraModel& camera, double noise_sigma, double gain_flicker, unsigned seed,
                             double floor_z)
    : camera_(camera), noise_sigma_(noise_sigma), gain_flicker_(gain_flicker) {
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
  canvas_ = background_.clone();
}

SceneRenderer::SceneRenderer(const SceneRenderer& other)
    : camera_(other.camera_),
      background_(other.background_),
      canvas_(other.canvas_.clone()),
      noise_(other.noise_),
      noise_sigma_(other.noise_sigma_),
      gain_flicker_(other.gain_flicker_) {}

SceneRenderer& SceneRenderer::operator=(const SceneRenderer& other) {
  if (this != &other) {
    camera_ = other.camera_;
    background_ = other.background_;
    canvas_ = other.canvas_.clone();
    noise_ = other.noise_;
    noise_sigma_ = other.noise_sigma_;
    gain_flicker_ = other.gain_flicker_;
  }
  return *this;
}

namespace {
std::uint64_t mix(std::uint64_t h) {  // splitmix64 finaliser
  h ^= h >> 30;
  h *= 0xBF58476D1CE4E5B9ull;
  h ^= h >> 27;
  h *= 0x94D049BB133111EBull;
  return h ^ (h >> 31);
}
}  // namespace

Scene workcell_scene(const LinkCylinders* robot, bool lamp_lit, const std::vector<ObjectState>& objects) {
  Scene scene;
  if (robot) {
    for (std::size_t i = 0; i < robot->links.size(); ++i)
      scene.cylinders.push_back({robot->links[i], static_cast<std::uint8_t>(i == 5 ? 200 : 230)});
    if (robot->lamp_out)  // its stalk is a few millimetres thick: not drawn
      scene.spheres.push_back({robot->lamp_centre, robot->lamp_radius, lamp_lit ? kLampLit : kLampDark});
  }
  for (const auto& o : objects)
    scene.cylinders.push_back({{o.position, o.position + Vec3(0, 0, o.height_m), o.radius_m},
                               static_cast<std::uint8_t>(std::clamp(o.brightness, 0.0, 255.0))});
  return scene;
}

double SceneRenderer::gain(std::uint64_t frame_index) const {
  if (gain_flicker_ <= 0) return 1.0;
  // two uniforms from the frame index -> one normal (Box-Muller): reproducible per frame
  const std::uint64_t h = mix(frame_index ^ 0x6A09E667F3BCC909ull);
  const double u1 = (static_cast<double>(h >> 11) + 0.5) / 9007199254740992.0;
  const double u2 = (static_cast<double>(mix(h) >> 11) + 0.5) / 9007199254740992.0;
  return 1.0 + gain_flicker_ * std::sqrt(-2 * std::log(u1)) * std::cos(6.283185307179586 * u2);
}

void SceneRenderer::draw(const Scene& scene, cv::Mat& img, bool mask, cv::Rect* touched) const {
  const Vec3 centre = camera_.centre();
  std::vector<std::pair<double, const ShadedCylinder*>> order;
  for (const auto& s : scene.cylinders) order.push_back({-(0.5 * (s.cylinder.a + s.cylinder.b) - centre).norm(), &s});
  std::sort(order.begin(), order.end(), [](const auto& l, const auto& r) { return l.first < r.first; });  // far first

  for (const auto& [depth, s] : order) {
    (void)depth;
    fill_cylinder(camera_, s->cylinder, mask ? 255 : s->grey, img, touched);
  }
  for (const auto& sphere : scene.spheres) draw_sphere(sphere, scene.cylinders, img, mask, touched);
}

void SceneRenderer::draw_sphere(const ShadedSphere& sphere, const std::vector<ShadedCylinder>& occluders, cv::Mat& img,
                                bool mask, cv::Rect* touched) const {
  constexpr int kSub = 4;  // 4 x 4 samples per pixel: coverage to 1/16, centroids to ~0.02 px
  const auto centre_px = camera_.project(sphere.centre);
  if (!centre_px) return;
  const Vec3 eye = camera_.centre();
  const double dist = (sphere.centre - eye).norm();
  if (dist <= sphere.radius) return;
  const auto& k = camera_.intrinsics();
  // generous bounds: the pinhole radius, widened for distortion and the perspective ellipse
  const double r_px =
      1.5 * std::max(k.fx, k.fy) * sphere.radius / std::sqrt(dist * dist - sphere.radius * sphere.radius) + 2;
  const int x0 = std::max(0, static_cast<int>(std::floor(centre_px->x() - r_px)));
  const int y0 = std::max(0, static_cast<int>(std::floor(centre_px->y() - r_px)));
  const int x1 = std::min(k.width - 1, static_cast<int>(std::ceil(centre_px->x() + r_px)));
  const int y1 = std::min(k.height - 1, static_cast<int>(std::ceil(centre_px->y() + r_px)));
  if (x0 > x1 || y0 > y1) return;
  if (touched) {
    const cv::Rect box(cv::Point(x0, y0), cv::Point(x1 + 1, y1 + 1));
    *touched = touched->empty() ? box : (*touched | box);
  }
  // rays over so small a box are bilinear in the pixel (undistorting each sample is costly)
  const double bx0 = x0 - 0.5, by0 = y0 - 0.5, bx1 = x1 + 0.5, by1 = y1 + 0.5;
  const Vec3 r00 = camera_.ray({bx0, by0}), r10 = camera_.ray({bx1, by0});
  const Vec3 r01 = camera_.ray({bx0, by1}), r11 = camera_.ray({bx1, by1});
  for (int y = y0; y <= y1; ++y) {
    auto* row = img.ptr<std::uint8_t>(y);
    for (int x = x0; x <= x1; ++x) {
      int covered = 0;
      for (int sy = 0; sy < kSub; ++sy)
        for (int sx = 0; sx < kSub; ++sx) {
          const double u = (x - 0.5 + (sx + 0.5) / kSub - bx0) / (bx1 - bx0);
          const double v = (y - 0.5 + (sy + 0.5) / kSub - by0) / (by1 - by0);
          const Vec3 d = ((1 - u) * (1 - v) * r00 + u * (1 - v) * r10 + (1 - u) * v * r01 + u * v * r11).normalized();
          const double s = ray_hit_sphere(eye, d, sphere.centre, sphere.radius);
          if (s < 0) continue;
          bool hidden = false;
          for (const auto& o : occluders) {
            const double h = ray_hit_cylinder(eye, d, o.cylinder);
            if (h > 0 && h < s) {
              hidden = true;
              break;
            }
          }
          covered += !hidden;
        }
      if (covered == 0) continue;
      if (mask) {
        if (2 * covered >= kSub * kSub) row[x] = 255;
      } else {
        const double c = static_cast<double>(covered) / (kSub * kSub);
        row[x] = static_cast<std::uint8_t>(std::lround((1 - c) * row[x] + c * sphere.grey));
      }
    }
  }
}

void SceneRenderer::sense(const cv::Mat& src, std::uint64_t frame_index, cv::Mat& dst) const {
  const double g = gain(frame_index);
  const std::size_t n = static_cast<std::size_t>(src.total());
  if (noise_sigma_ <= 0 && g == 1.0) {
    if (dst.data != src.data) src.copyTo(dst);
    return;
  }
  // the frame index picks the noise table's offset
  const std::int8_t* noise = noise_sigma_ > 0 ? noise_.data() + (mix(frame_index) % (noise_.size() - n)) : nullptr;
  SensorResponse(g).apply(src.ptr<std::uint8_t>(), noise, dst.ptr<std::uint8_t>(), n);
}

cv::Rect SceneRenderer::render(const Scene& scene, std::uint64_t frame_index, cv::Mat& out) {
  cv::Rect touched;
  draw(scene, canvas_, false, &touched);
  out.create(background_.size(), CV_8UC1);
  sense(canvas_, frame_index, out);
  if (!touched.empty()) background_(touched).copyTo(canvas_(touched));  // the canvas is the background again
  return touched;
}

void SceneRenderer::render_full(const Scene& scene, std::uint64_t frame_index, cv::Mat& out) const {
  background_.copyTo(out);
  draw(scene, out, false);
  const double g = gain(frame_index);
  if (noise_sigma_ <= 0 && g == 1.0) return;
  std::uint8_t lut[256];
  for (int v = 0; v < 256; ++v) lut[v] = static_cast<std::uint8_t>(std::clamp(std::lround(g * v), 0L, 255L));
  const std::size_t n = static_cast<std::size_t>(out.total());
  std::uint8_t* px = out.ptr<std::uint8_t>();
  if (noise_sigma_ <= 0) {
    for (std::size_t i = 0; i < n; ++i) px[i] = lut[px[i]];
    return;
  }
  const std::int8_t* noise = noise_.data() + (mix(frame_index) % (noise_.size() - n));
  for (std::size_t i = 0; i < n; ++i) {
    const int v = lut[px[i]] + noise[i];
    px[i] = static_cast<std::uint8_t>(v < 0 ? 0 : (v > 255 ? 255 : v));
  }
}

void SceneRenderer::silhouettes(const Scene& scene, cv::Mat& out) const {
  out = cv::Mat::zeros(background_.size(), CV_8UC1);
  draw(scene, out, true);
}

}  // namespace manyeyes
