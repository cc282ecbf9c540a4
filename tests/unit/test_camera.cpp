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
