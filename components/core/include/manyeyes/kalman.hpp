#pragma once
// Kalman filters of an object's motion in 3D, measured by its position:
//   constant velocity:     state [x y z vx vy vz],          white-acceleration noise;
//   constant acceleration: state [x y z vx vy vz ax ay az], white-jerk noise (an object that
//                          speeds up or slows down, e.g. a belt starting or a part sliding).
// Both give position and velocity (and their covariance) for the tracked-object sample.
#include <memory>
#include <string>

#include <Eigen/Core>

#include "manyeyes/geometry.hpp"

namespace manyeyes {

using Vec6 = Eigen::Matrix<double, 6, 1>;
using Mat6 = Eigen::Matrix<double, 6, 6>;
using Vec9 = Eigen::Matrix<double, 9, 1>;
using Mat9 = Eigen::Matrix<double, 9, 9>;

class MotionFilter {
 public:
  virtual ~MotionFilter() = default;
  virtual bool initialised() const = 0;
  virtual void initialise(const Vec3& position, double position_sigma_m, double velocity_sigma_m_s) = 0;
  virtual void predict(double dt_s) = 0;
  virtual void update(const Vec3& measured_position) = 0;
  // Position and velocity dt_s ahead and their covariance, without changing the filter (for
  // the prediction to the present, eq. 3.1).
  virtual void predicted(double dt_s, Vec6& state, Mat6& covariance) const = 0;
  // Squared Mahalanobis distance of a position measurement from the current state.
  virtual double mahalanobis2(const Vec3& measured_position) const = 0;
};

class ConstantVelocityKalman final : public MotionFilter {
 public:
  ConstantVelocityKalman(double measurement_sigma_m, double accel_sigma_m_s2);

  bool initialised() const override { return initialised_; }
  void initialise(const Vec3& position, double position_sigma_m, double velocity_sigma_m_s) override;
  void predict(double dt_s) override;
  void update(const Vec3& measured_position) override;
  void predicted(double dt_s, Vec6& state, Mat6& covariance) const override;

  Vec3 position() const { return x_.head<3>(); }
  Vec3 velocity() const { return x_.tail<3>(); }
  const Vec6& state() const { return x_; }
  const Mat6& covariance() const { return p_; }
  double mahalanobis2(const Vec3& measured_position) const override;

 private:
  static Mat6 transition(double dt);
  Mat6 process_noise(double dt) const;
  double r_, q_;
  bool initialised_ = false;
  Vec6 x_ = Vec6::Zero();
  Mat6 p_ = Mat6::Identity();
};

class ConstantAccelerationKalman final : public MotionFilter {
 public:
  // accel_sigma_m_s2: the initial uncertainty of the acceleration; jerk_sigma_m_s3: the white
  // jerk's spectral density (its square root).
  ConstantAccelerationKalman(double measurement_sigma_m, double accel_sigma_m_s2, double jerk_sigma_m_s3);

  bool initialised() const override { return initialised_; }
  void initialise(const Vec3& position, double position_sigma_m, double velocity_sigma_m_s) override;
  void predict(double dt_s) override;
  void update(const Vec3& measured_position) override;
  void predicted(double dt_s, Vec6& state, Mat6& covariance) const override;
  double mahalanobis2(const Vec3& measured_position) const override;

  Vec3 acceleration() const { return x_.tail<3>(); }
  const Vec9& state() const { return x_; }
  const Mat9& covariance() const { return p_; }

 private:
  static Mat9 transition(double dt);
  Mat9 process_noise(double dt) const;
  double r_, a0_, q_;
  bool initialised_ = false;
  Vec9 x_ = Vec9::Zero();
  Mat9 p_ = Mat9::Identity();
};

// "constant_velocity" or "constant_acceleration" (the tracker config's `model`).
std::unique_ptr<MotionFilter> make_motion_filter(const std::string& model, double measurement_sigma_m,
                                                 double accel_sigma_m_s2, double jerk_sigma_m_s3);

}  // namespace manyeyes
