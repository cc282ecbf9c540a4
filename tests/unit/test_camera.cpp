#include <gtest/gtest.h>

#include <random>

#include "manyeyes/camera_model.hpp"

using namespace manyeyes;

namespace {
CameraIntrinsics intrinsics(double k1 = 0) {
  CameraIntrinsics k;
  k.fx = k.fy = 520;
  k.cx = 319.5;
  k.cy = 239.5;
  k.distortion = {k1, 0, 0, 0, 0};
  return k;
}
}  // namespace

TEST(CameraModel, TargetProjectsToThePrincipalPoint) {
  const auto cam = CameraModel::look_at(intrinsics(), Vec3(2, 0.5, 2.5), Vec3(0.8, 0, 0.1));
  const auto px = cam.project(Vec3(0.8, 0, 0.1));
  ASSERT_TRUE(px);
  EXPECT_NEAR(px->x(), 319.5, 1e-9);
  EXPECT_NEAR(px->y(), 239.5, 1e-9);
  EXPECT_LT((cam.centre() - Vec3(2, 0.5, 2.5)).norm(), 1e-12);
}

TEST(CameraModel, PinholeProjectionByHand) {
  // camera at the origin looking along +x (world): image right = -y, image down = -z
  const auto cam = CameraModel::look_at(intrinsics(), Vec3(0, 0, 0), Vec3(1, 0, 0));
  const auto px = cam.project(Vec3(2.0, -0.2, 0.1));  // x_c = 0.2, y_c = -0.1, z_c = 2
  ASSERT_TRUE(px);
  EXPECT_NEAR(px->x(), 319.5 + 520 * 0.1, 1e-9);
  EXPECT_NEAR(px->y(), 239.5 - 520 * 0.05, 1e-9);
  EXPECT_FALSE(cam.project(Vec3(-1, 0, 0)));  // behind
}

TEST(CameraModel, RayThroughAPixelProjectsBackToIt) {
  const auto cam = CameraModel::look_at(intrinsics(-0.2), Vec3(2, -1.5, 1.25), Vec3(0.85, 0, 0.1));
  std::mt19937 rng(3);
  for (int i = 0; i < 100; ++i) {
    const Eigen::Vector2d px(std::uniform_real_distribution<double>(0, 639)(rng),
                             std::uniform_real_distribution<double>(0, 479)(rng));
    const Vec3 p = cam.centre() + 2.0 * cam.ray(px);
    const auto back = cam.project(p);
    ASSERT_TRUE(back);
    EXPECT_LT((*back - px).norm(), 1e-6);
  }
}

// A radial polynomial with k1 < 0 folds back beyond the image: without a field limit, a point
// far outside the view would project into the image, and one near the image plane millions of
// pixels away (a cylinder there took the renderer half a second to fill). Every point that
// projects into the image is where the camera sees it, and nothing projects absurdly far.
TEST(CameraModel, NoPointOutsideTheFieldProjectsIntoTheImage) {
  CameraIntrinsics k;
  k.distortion = {-0.25, 0.02, 0, 0, 0};  // strong barrel distortion
  const CameraModel cam = CameraModel::look_at(k, Vec3(0, 0, 2), Vec3(0, 0, 0));
  long inside = 0, refused = 0;
  double farthest = 0;
  for (double az = 0; az < 6.28; az += 0.05)
    for (double el = 0.01; el < 1.56; el += 0.01) {  // directions from the axis to the image plane
      const Vec3 dir_cam(std::sin(el) * std::cos(az), std::sin(el) * std::sin(az), std::cos(el));
      const Vec3 world = cam.centre() + 1.5 * (cam.rotation().transpose() * dir_cam);
      const auto px = cam.project(world);
      if (!px) {
        ++refused;
        continue;
      }
      farthest = std::max(farthest, std::hypot(px->x() - k.cx, px->y() - k.cy));
      if (!cam.sees(world)) continue;
      ++inside;
      const Vec3 seen = cam.ray(*px);
      EXPECT_LT(std::acos(std::min(1.0, seen.dot((world - cam.centre()).normalized()))), 1e-3)
          << "elevation " << el << " folded back into the image at " << px->transpose();
    }
  EXPECT_GT(inside, 1000);
  EXPECT_GT(refused, 1000);
  EXPECT_LT(farthest, 4 * std::hypot(k.width, k.height));
}
