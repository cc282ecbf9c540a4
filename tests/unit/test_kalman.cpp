#include <gtest/gtest.h>

#include <random>

#include "manyeyes/kalman.hpp"

using namespace manyeyes;

TEST(ConstantVelocityKalman, LearnsTheVelocityOfNoiselessMeasurements) {
  ConstantVelocityKalman kf(0.004, 0.5);
  const Vec3 p0(0.85, -0.3, 0.03), v(0.0, 0.09, 0.0);
  kf.initialise(p0, 0.004, 0.5);
  const double dt = 1.0 / 30;
  for (int k = 1; k <= 60; ++k) {
    kf.predict(dt);
    kf.update(p0 + v * (k * dt));
  }
  EXPECT_LT((kf.velocity() - v).norm(), 1e-3);
  EXPECT_LT((kf.position() - (p0 + v * 2.0)).norm(), 1e-4);
}

TEST(ConstantVelocityKalman, NoisyMeasurementsShrinkTheCovariance) {
  ConstantVelocityKalman kf(0.004, 0.5);
  std::mt19937 rng(11);
  std::normal_distribution<double> noise(0, 0.004);
  const Vec3 v(0.13, 0.0, 0.0);
  kf.initialise(Vec3::Zero(), 0.004, 0.5);
  const double p_before = kf.covariance()(3, 3);
  const double dt = 1.0 / 30;
  for (int k = 1; k <= 90; ++k) {
    kf.predict(dt);
    kf.update(v * (k * dt) + Vec3(noise(rng), noise(rng), noise(rng)));
  }
  EXPECT_LT(kf.covariance()(3, 3), p_before / 100);
  EXPECT_LT((kf.velocity() - v).norm(), 0.03);
  EXPECT_LT((kf.position() - v * 3.0).norm(), 0.005);
}

TEST(ConstantVelocityKalman, PredictedMatchesPredictWithoutChangingTheFilter) {
  ConstantVelocityKalman kf(0.004, 0.5);
  kf.initialise(Vec3(1, 2, 3), 0.01, 0.1);
  kf.predict(0.04);
  kf.update(Vec3(1.01, 2.0, 3.0));
  Vec6 x;
  Mat6 p;
  kf.predicted(0.151, x, p);
  ConstantVelocityKalman copy = kf;
  copy.predict(0.151);
  EXPECT_LT((copy.state() - x).norm(), 1e-15);
  EXPECT_LT((copy.covariance() - p).norm(), 1e-15);
  EXPECT_GT(p(0, 0), kf.covariance()(0, 0));  // uncertainty grows with the prediction horizon
}
