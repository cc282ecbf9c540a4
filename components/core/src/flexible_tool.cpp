#include "manyeyes/flexible_tool.hpp"

#include <cmath>

namespace manyeyes {

FlexibleTool::FlexibleTool(double natural_hz, double damping_ratio)
    : omega_(2 * 3.14159265358979323846 * natural_hz), zeta_(damping_ratio) {}

void FlexibleTool::free(double dt, double& x, double& v) const {
  // underdamped: x = e^(-ζωt) [x0 cos ωd t + (v0 + ζω x0)/ωd sin ωd t]
  const double wd = omega_ * std::sqrt(1 - zeta_ * zeta_);
  const double e = std::exp(-zeta_ * omega_ * dt), c = std::cos(wd * dt), s = std::sin(wd * dt);
  const double x1 = e * (x * c + (v + zeta_ * omega_ * x) / wd * s);
  const double v1 = e * (v * c - (zeta_ * omega_ * v + omega_ * omega_ * x) / wd * s);
  x = x1;
  v = v1;
}

Vec3 FlexibleTool::tip(const Vec3& flange, double t) {
  if (!started_) {
    started_ = true;
    t_prev_ = t;
    flange_prev_ = flange;
    return flange;
  }
  const double dt = t - t_prev_;
  if (dt <= 0) return flange + deflection();
  // the segment just ended moved at this velocity from t_prev: its start was an impulse
  const Vec3 velocity = (flange - flange_prev_) / dt;
  for (int i = 0; i < 2; ++i) {
    v_[i] -= velocity[i] - velocity_prev_[i];
    free(dt, x_[i], v_[i]);
  }
  velocity_prev_ = velocity;
  flange_prev_ = flange;
  t_prev_ = t;
  return flange + deflection();
}

}  // namespace manyeyes
