#pragma once
// Constant-velocity Kalman filter in 3D, state [x y z vx vy vz], white-acceleration noise.
#include <Eigen/Core>

#include "manyeyes/geometry.hpp"

namespace manyeyes {

using Vec6 = Eigen::Matrix<double, 6, 1>;
using Mat6 = Eigen::Matrix<double, 6, 6>;

class ConstantVelocityKalman {
 public:
  ConstantVelocityKalman(double measurement_sigma_m, double accel_sigma_m_s2);

  bool initialised() const { return initialised_; }
  void initialise(const Vec3& position, double position_sigma_m, double velocity_sigma_m_s);
  void predict(double dt_s);
  void update(const Vec3& measured_position);
  // The state dt_s ahead without changing the filter (for prediction to the present).
  void predicted(double dt_s, Vec6& state, Mat6& covariance) const;

  Vec3 position() const { return x_.head<3>(); }
  Vec3 velocity() const { return x_.tail<3>(); }
  const Vec6& state() const { return x_; }
  const Mat6& covariance() const { return p_; }
  // Squared Mahalanobis distance of a position measurement from the prediction.
  double mahalanobis2(const Vec3& measured_position) const;

 private:
  static Mat6 transition(double dt);
  Mat6 process_noise(double dt) const;
  double r_, q_;
  bool initialised_ = false;
  Vec6 x_ = Vec6::Zero();
  Mat6 p_ = Mat6::Identity();
};

}  // namespace manyeyes
