#include "manyeyes/kalman.hpp"

#include <Eigen/Cholesky>

namespace manyeyes {

ConstantVelocityKalman::ConstantVelocityKalman(double measurement_sigma_m, double accel_sigma_m_s2)
    : r_(measurement_sigma_m * measurement_sigma_m), q_(accel_sigma_m_s2 * accel_sigma_m_s2) {}

void ConstantVelocityKalman::initialise(const Vec3& position, double position_sigma_m, double velocity_sigma_m_s) {
  x_.setZero();
  x_.head<3>() = position;
  p_.setZero();
  p_.topLeftCorner<3, 3>().diagonal().setConstant(position_sigma_m * position_sigma_m);
  p_.bottomRightCorner<3, 3>().diagonal().setConstant(velocity_sigma_m_s * velocity_sigma_m_s);
  initialised_ = true;
}

Mat6 ConstantVelocityKalman::transition(double dt) {
  Mat6 f = Mat6::Identity();
  f.topRightCorner<3, 3>().diagonal().setConstant(dt);
  return f;
}

Mat6 ConstantVelocityKalman::process_noise(double dt) const {
  // discrete white-noise acceleration: G q G^T with G = [dt^2/2, dt]
  Mat6 q = Mat6::Zero();
  const double a = dt * dt * dt * dt / 4, b = dt * dt * dt / 2, c = dt * dt;
  for (int i = 0; i < 3; ++i) {
    q(i, i) = a * q_;
    q(i, i + 3) = q(i + 3, i) = b * q_;
    q(i + 3, i + 3) = c * q_;
  }
  return q;
}

void ConstantVelocityKalman::predict(double dt) {
  const Mat6 f = transition(dt);
  x_ = f * x_;
  p_ = f * p_ * f.transpose() + process_noise(dt);
}

void ConstantVelocityKalman::predicted(double dt, Vec6& state, Mat6& covariance) const {
  const Mat6 f = transition(dt);
  state = f * x_;
  covariance = f * p_ * f.transpose() + process_noise(dt);
}

void ConstantVelocityKalman::update(const Vec3& z) {
  const Eigen::Matrix3d s = p_.topLeftCorner<3, 3>() + r_ * Eigen::Matrix3d::Identity();
  const Eigen::Matrix<double, 6, 3> k = p_.leftCols<3>() * s.inverse();
  x_ += k * (z - x_.head<3>());
  p_ = (Mat6::Identity() - k * Eigen::Matrix<double, 3, 6>::Identity()) * p_;
  p_ = 0.5 * (p_ + p_.transpose());
}

double ConstantVelocityKalman::mahalanobis2(const Vec3& z) const {
  const Eigen::Matrix3d s = p_.topLeftCorner<3, 3>() + r_ * Eigen::Matrix3d::Identity();
  const Vec3 e = z - x_.head<3>();
  return e.dot(s.ldlt().solve(e));
}

}  // namespace manyeyes
