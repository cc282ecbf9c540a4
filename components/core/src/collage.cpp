#include "manyeyes/collage.hpp"

#include <algorithm>
#include <cmath>
#include <filesystem>

#include <opencv2/imgcodecs.hpp>

#include "manyeyes/errors.hpp"

namespace manyeyes {

PixelRays::PixelRays(const CameraModel& camera) : camera_(camera) {
  const auto& k = camera.intrinsics();
  rays_.resize(static_cast<std::size_t>(k.width) * k.height);
  for (int y = 0; y < k.height; ++y)
    for (int x = 0; x < k.width; ++x) rays_[static_cast<std::size_t>(y) * k.width + x] = camera.ray({x, y});
}

namespace {

// Pixel box that can contain the part's image (its rim circles projected), or the whole
// image when part of it is behind the camera. Only a bound: the ray test decides.
cv::Rect candidate_box(const CameraModel& camera, const Cylinder& c) {
  const auto& k = camera.intrinsics();
  const cv::Rect all(0, 0, k.width, k.height);
  const Vec3 n = (c.b - c.a).normalized();
  const Vec3 u = (std::abs(n.z()) < 0.9 ? n.cross(Vec3::UnitZ()) : n.cross(Vec3::UnitX())).normalized();
  const Vec3 v = n.cross(u);
  double x0 = 1e9, y0 = 1e9, x1 = -1e9, y1 = -1e9;
  constexpr int kRim = 16, kAlong = 8;
  for (int s = 0; s <= kAlong; ++s) {
    const Vec3 centre = c.a + (c.b - c.a) * (static_cast<double>(s) / kAlong);
    for (int i = 0; i < kRim; ++i) {
      const double a = 6.283185307179586 * i / kRim;
      // a polygon circumscribing the circle, so the box bounds the true rim
      const auto p =
          camera.project(centre + (c.radius / std::cos(3.14159265358979 / kRim)) * (std::cos(a) * u + std::sin(a) * v));
      if (!p) return all;
      x0 = std::min(x0, p->x());
      y0 = std::min(y0, p->y());
      x1 = std::max(x1, p->x());
      y1 = std::max(y1, p->y());
    }
  }
  const cv::Rect box(static_cast<int>(std::floor(x0)) - 3, static_cast<int>(std::floor(y0)) - 3,
                     static_cast<int>(std::ceil(x1 - x0)) + 7, static_cast<int>(std::ceil(y1 - y0)) + 7);
  return box & all;
}

}  // namespace

void hidden_by_robot(const PixelRays& rays, const LinkCylinders& robot, double margin_m, cv::Mat& hidden) {
  const CameraModel& camera = rays.camera();
  const auto& k = camera.intrinsics();
  hidden = cv::Mat::zeros(k.height, k.width, CV_8UC1);
  const Vec3 eye = camera.centre();
  for (const auto& part : robot.parts()) {
    const Vec3 dir = (part.b - part.a).normalized();
    const Cylinder grown{part.a - margin_m * dir, part.b + margin_m * dir, part.radius + margin_m};
    const cv::Rect box = candidate_box(camera, grown);
    for (int y = box.y; y < box.y + box.height; ++y) {
      auto* row = hidden.ptr<std::uint8_t>(y);
      for (int x = box.x; x < box.x + box.width; ++x)
        if (!row[x] && ray_hit_cylinder(eye, rays.at(x, y), grown) > 0) row[x] = 255;
    }
  }
}

BackgroundCollage::BackgroundCollage(int width, int height)
    : sum_(cv::Mat::zeros(height, width, CV_32F)), count_(cv::Mat::zeros(height, width, CV_32S)) {}

void BackgroundCollage::add(const cv::Mat& frame, const cv::Mat& hidden) {
  CV_Assert(frame.size() == sum_.size() && hidden.size() == sum_.size() && frame.type() == CV_8UC1);
  for (int y = 0; y < frame.rows; ++y) {
    const auto* f = frame.ptr<std::uint8_t>(y);
    const auto* h = hidden.ptr<std::uint8_t>(y);
    auto* s = sum_.ptr<float>(y);
    auto* c = count_.ptr<int>(y);
    for (int x = 0; x < frame.cols; ++x)
      if (!h[x]) {
        s[x] += f[x];
        ++c[x];
      }
  }
  ++frames_;
}

cv::Mat BackgroundCollage::background() const {
  cv::Mat out(sum_.size(), CV_8UC1);
  for (int y = 0; y < out.rows; ++y) {
    const auto* s = sum_.ptr<float>(y);
    const auto* c = count_.ptr<int>(y);
    auto* o = out.ptr<std::uint8_t>(y);
    for (int x = 0; x < out.cols; ++x)
      o[x] = c[x] ? static_cast<std::uint8_t>(std::clamp(std::lround(s[x] / c[x]), 0L, 255L)) : 0;
  }
  return out;
}

cv::Mat BackgroundCollage::revealed() const { return count_ > 0; }

double BackgroundCollage::revealed_share() const {
  return static_cast<double>(cv::countNonZero(count_ > 0)) / static_cast<double>(count_.total());
}

std::string collage_background_path(const std::string& dir, int camera_id) {
  return dir + "/background_" + std::to_string(camera_id) + ".png";
}
std::string collage_revealed_path(const std::string& dir, int camera_id) {
  return dir + "/revealed_" + std::to_string(camera_id) + ".png";
}

void write_collage(const std::string& dir, int camera_id, const cv::Mat& background, const cv::Mat& revealed) {
  std::filesystem::create_directories(dir);
  for (const auto& [path, image] : {std::pair{collage_background_path(dir, camera_id), &background},
                                    std::pair{collage_revealed_path(dir, camera_id), &revealed}}) {
    const std::string tmp = path + ".tmp.png";
    if (!cv::imwrite(tmp, *image))
      throw InputError(path, "(file)", "(cannot write)", "the collage directory must be writable");
    std::filesystem::rename(tmp, path);
  }
}

std::optional<CollageImages> read_collage(const std::string& dir, int camera_id) {
  CollageImages c;
  c.background_file = collage_background_path(dir, camera_id);
  if (!std::filesystem::exists(c.background_file)) return std::nullopt;
  c.background = cv::imread(c.background_file, cv::IMREAD_UNCHANGED);
  if (c.background.empty() || c.background.type() != CV_8UC1)
    throw InputError(c.background_file, "(image)", c.background.empty() ? "(unreadable)" : "(not 8-bit grey)",
                     "an 8-bit grey PNG written by manyeyes collage");
  const std::string rp = collage_revealed_path(dir, camera_id);
  if (!std::filesystem::exists(rp))
    throw InputError(rp, "(file)", "(missing)", "the collage writes it beside " + c.background_file);
  c.revealed = cv::imread(rp, cv::IMREAD_UNCHANGED);
  if (c.revealed.empty() || c.revealed.type() != CV_8UC1)
    throw InputError(rp, "(image)", c.revealed.empty() ? "(unreadable)" : "(not 8-bit grey)",
                     "an 8-bit grey PNG written by manyeyes collage");
  if (c.revealed.size() != c.background.size())
    throw InputError(
        rp, "(size)", std::to_string(c.revealed.cols) + "x" + std::to_string(c.revealed.rows),
        "must be the background's " + std::to_string(c.background.cols) + "x" + std::to_string(c.background.rows));
  return c;
}

}  // namespace manyeyes
