#include "manyeyes/lunge.hpp"

#include <algorithm>
#include <cmath>

namespace manyeyes {

Vec3 impact_point(const Vec3& x_t, const Vec3& v_t, int steps, const LungeTiming& t) {
  return x_t + v_t * (t.dc_s * (steps - 1) + t.df_s);
}

namespace {

// (3.6) on every axis, then n[i] from `steps_on_axis`, then (3.7) and (3.2).
template <typename StepsOnAxis>
LungePlan plan_with(const Vec3& x_t, const Vec3& v_t, const Vec3& commanded, const LungeTiming& t,
                    StepsOnAxis steps_on_axis) {
  LungePlan plan;
  for (int i = 0; i < 3; ++i) {
    const double speed = std::abs(v_t[i]);
    if (speed * t.dc_s >= t.d_max_m) {  // (3.6) broken: the robot cannot keep up on this axis
      plan.feasible = false;
      plan.violating_axis = i;
      plan.violating_speed = speed;
      return plan;
    }
    // a tiny tolerance keeps an exact multiple from rounding up by float noise
    plan.n_axis[i] = std::max(static_cast<int>(std::ceil(steps_on_axis(i) - 1e-9)), 0);
  }
  plan.steps = std::max({plan.n_axis[0], plan.n_axis[1], plan.n_axis[2], 1});  // (3.7)
  plan.impact_in_s = t.dc_s * (plan.steps - 1) + t.df_s;
  plan.impact = impact_point(x_t, v_t, plan.steps, t);  // (3.2) with the common N
  plan.step = (plan.impact - commanded) / plan.steps;   // (3.7)
  return plan;
}

}  // namespace

LungePlan plan_intercept(const Vec3& x_t, const Vec3& v_t, const Vec3& commanded, const LungeTiming& t) {
  return plan_with(x_t, v_t, commanded, t, [&](int i) {  // (3.5)
    const double speed = std::abs(v_t[i]);
    return ((t.df_s - t.dc_s) * speed + std::abs(x_t[i] - commanded[i])) / (t.d_max_m - t.dc_s * speed);
  });
}

LungePlan plan_intercept_smallest(const Vec3& x_t, const Vec3& v_t, const Vec3& commanded, const LungeTiming& t) {
  return plan_with(x_t, v_t, commanded, t, [&](int i) {
    const double speed = std::abs(v_t[i]);
    const double gap = x_t[i] + v_t[i] * (t.df_s - t.dc_s) - commanded[i];
    const bool away = gap * v_t[i] > 0;
    return std::abs(gap) / (away ? t.d_max_m - t.dc_s * speed : t.d_max_m + t.dc_s * speed);
  });
}

LungePlan plan_to_measured(const Vec3& x_t, const Vec3& commanded, const LungeTiming& t) {
  LungePlan plan;
  for (int i = 0; i < 3; ++i)
    plan.n_axis[i] = static_cast<int>(std::ceil(std::abs(x_t[i] - commanded[i]) / t.d_max_m - 1e-9));
  plan.steps = std::max({plan.n_axis[0], plan.n_axis[1], plan.n_axis[2], 1});
  plan.impact_in_s = t.dc_s * (plan.steps - 1) + t.df_s;
  plan.impact = x_t;
  plan.step = (x_t - commanded) / plan.steps;
  return plan;
}

}  // namespace manyeyes
