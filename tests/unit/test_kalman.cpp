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

// An object speeding up at 0.2 m/s^2: the constant-acceleration filter learns the
// acceleration and keeps up; the constant-velocity one lags behind the growing speed (eight
// seeded noise sequences).
TEST(ConstantAccelerationKalman, TracksAnAcceleratingObjectWhereConstantVelocityLags) {
  for (unsigned seed = 1; seed <= 8; ++seed) {
    std::mt19937 rng(seed);
    std::normal_distribution<double> noise(0, 0.002);
    const Vec3 p0(0.85, -0.5, 0.03), v0(0, 0.05, 0), a(0, 0.2, 0);
    ConstantAccelerationKalman ca(0.002, 1.0, 0.1);  // a steady push: little jerk
    ConstantVelocityKalman cv(0.002, 0.15);
    ca.initialise(p0, 0.002, 0.5);
    cv.initialise(p0, 0.002, 0.5);
    const double dt = 1.0 / 30;
    for (int k = 1; k <= 90; ++k) {
      const double t = k * dt;
      const Vec3 z = p0 + v0 * t + 0.5 * a * t * t + Vec3(noise(rng), noise(rng), noise(rng));
      ca.predict(dt);
      ca.update(z);
      cv.predict(dt);
      cv.update(z);
    }
    const Vec3 v_true = v0 + a * 3.0;
    Vec6 xa, xv;
    Mat6 pa, pv;
    ca.predicted(0, xa, pa);
    cv.predicted(0, xv, pv);
    EXPECT_NEAR(ca.acceleration().y(), 0.2, 0.05) << "seed " << seed;
    EXPECT_LT((xa.tail<3>() - v_true).norm(), 0.02) << "seed " << seed;
    EXPECT_GT((xv.tail<3>() - v_true).norm(), 2 * (xa.tail<3>() - v_true).norm());
    // 151 ms ahead (the seed's Δl): the accelerating prediction is the better one
    ca.predicted(0.151, xa, pa);
    cv.predicted(0.151, xv, pv);
    const Vec3 p_true = p0 + v0 * 3.151 + 0.5 * a * 3.151 * 3.151;
    EXPECT_LT((xa.head<3>() - p_true).norm(), (xv.head<3>() - p_true).norm());
  }
}

TEST(ConstantAccelerationKalman, PredictedMatchesPredictWithoutChangingTheFilter) {
  ConstantAccelerationKalman kf(0.004, 1.0, 0.5);
  kf.initialise(Vec3(1, 2, 3), 0.01, 0.1);
  kf.predict(0.04);
  kf.update(Vec3(1.01, 2.0, 3.0));
  Vec6 x;
  Mat6 p;
  kf.predicted(0.151, x, p);
  ConstantAccelerationKalman copy = kf;
  copy.predict(0.151);
  EXPECT_LT((copy.state().head<6>() - x).norm(), 1e-15);
  EXPECT_LT((copy.covariance().topLeftCorner<6, 6>() - p).norm(), 1e-15);
  EXPECT_GT(p(0, 0), kf.covariance()(0, 0));
  EXPECT_THROW(make_motion_filter("constant_jerk", 0.004, 1, 1), std::invalid_argument);
  EXPECT_NE(dynamic_cast<ConstantAccelerationKalman*>(make_motion_filter("constant_acceleration", 0.004, 1, 1).get()),
            nullptr);
}
