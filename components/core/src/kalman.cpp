#include "manyeyes/kalman.hpp"

#include <stdexcept>

#include <Eigen/Cholesky>

namespace manyeyes {

namespace {

// Both filters measure the position, the state's first three entries, with variance r per axis.
template <int N>
void update_position(Eigen::Matrix<double, N, 1>& x, Eigen::Matrix<double, N, N>& p, const Vec3& z, double r) {
  const Eigen::Matrix3d s = p.template topLeftCorner<3, 3>() + r * Eigen::Matrix3d::Identity();
  const Eigen::Matrix<double, N, 3> k = p.template leftCols<3>() * s.inverse();
  x += k * (z - x.template head<3>());
  p = (Eigen::Matrix<double, N, N>::Identity() - k * Eigen::Matrix<double, 3, N>::Identity()) * p;
  p = 0.5 * (p + p.transpose());
}

template <int N>
double position_mahalanobis2(const Eigen::Matrix<double, N, 1>& x, const Eigen::Matrix<double, N, N>& p, const Vec3& z,
                             double r) {
  const Eigen::Matrix3d s = p.template topLeftCorner<3, 3>() + r * Eigen::Matrix3d::Identity();
  const Vec3 e = z - x.template head<3>();
  return e.dot(s.ldlt().solve(e));
}

// x <- F x, P <- F P F^T + Q: the prediction step of both filters.
template <int N>
void propagate(const Eigen::Matrix<double, N, N>& f, const Eigen::Matrix<double, N, N>& q,
               Eigen::Matrix<double, N, 1>& x, Eigen::Matrix<double, N, N>& p) {
  x = f * x;
  p = f * p * f.transpose() + q;
}

}  // namespace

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

void ConstantVelocityKalman::predict(double dt) { propagate<6>(transition(dt), process_noise(dt), x_, p_); }

void ConstantVelocityKalman::predicted(double dt, Vec6& state, Mat6& covariance) const {
  state = x_;
  covariance = p_;
  propagate<6>(transition(dt), process_noise(dt), state, covariance);
}

void ConstantVelocityKalman::update(const Vec3& z) { update_position(x_, p_, z, r_); }

double ConstantVelocityKalman::mahalanobis2(const Vec3& z) const { return position_mahalanobis2(x_, p_, z, r_); }

ConstantAccelerationKalman::ConstantAccelerationKalman(double measurement_sigma_m, double accel_sigma_m_s2,
                                                       double jerk_sigma_m_s3)
    : r_(measurement_sigma_m * measurement_sigma_m),
      a0_(accel_sigma_m_s2 * accel_sigma_m_s2),
      q_(jerk_sigma_m_s3 * jerk_sigma_m_s3) {}

void ConstantAccelerationKalman::initialise(const Vec3& position, double position_sigma_m, double velocity_sigma_m_s) {
  x_.setZero();
  x_.head<3>() = position;
  p_.setZero();
  p_.block<3, 3>(0, 0).diagonal().setConstant(position_sigma_m * position_sigma_m);
  p_.block<3, 3>(3, 3).diagonal().setConstant(velocity_sigma_m_s * velocity_sigma_m_s);
  p_.block<3, 3>(6, 6).diagonal().setConstant(a0_);
  initialised_ = true;
}

Mat9 ConstantAccelerationKalman::transition(double dt) {
  Mat9 f = Mat9::Identity();
  f.block<3, 3>(0, 3).diagonal().setConstant(dt);
  f.block<3, 3>(3, 6).diagonal().setConstant(dt);
  f.block<3, 3>(0, 6).diagonal().setConstant(dt * dt / 2);
  return f;
}

Mat9 ConstantAccelerationKalman::process_noise(double dt) const {
  // continuous white jerk of spectral density q, integrated over dt (per axis)
  const double d2 = dt * dt, d3 = d2 * dt, d4 = d3 * dt, d5 = d4 * dt;
  const double m[3][3] = {{d5 / 20, d4 / 8, d3 / 6}, {d4 / 8, d3 / 3, d2 / 2}, {d3 / 6, d2 / 2, dt}};
  Mat9 q = Mat9::Zero();
  for (int axis = 0; axis < 3; ++axis)
    for (int r = 0; r < 3; ++r)
      for (int c = 0; c < 3; ++c) q(3 * r + axis, 3 * c + axis) = m[r][c] * q_;
  return q;
}

void ConstantAccelerationKalman::predict(double dt) { propagate<9>(transition(dt), process_noise(dt), x_, p_); }

void ConstantAccelerationKalman::predicted(double dt, Vec6& state, Mat6& covariance) const {
  Vec9 x = x_;
  Mat9 p = p_;
  propagate<9>(transition(dt), process_noise(dt), x, p);
  state = x.head<6>();
  covariance = p.topLeftCorner<6, 6>();
}

void ConstantAccelerationKalman::update(const Vec3& z) { update_position(x_, p_, z, r_); }

double ConstantAccelerationKalman::mahalanobis2(const Vec3& z) const { return position_mahalanobis2(x_, p_, z, r_); }

std::unique_ptr<MotionFilter> make_motion_filter(const std::string& model, double measurement_sigma_m,
                                                 double accel_sigma_m_s2, double jerk_sigma_m_s3) {
  if (model == "constant_velocity")
    return std::make_unique<ConstantVelocityKalman>(measurement_sigma_m, accel_sigma_m_s2);
  if (model == "constant_acceleration")
    return std::make_unique<ConstantAccelerationKalman>(measurement_sigma_m, accel_sigma_m_s2, jerk_sigma_m_s3);
  throw std::invalid_argument("unknown motion model '" + model + "'");  // the config reader refuses it first
}

}  // namespace manyeyes
