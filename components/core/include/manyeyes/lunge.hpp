#pragma once
// The lunge intercept of section 3.3, per axis i:
//   (3.1) x_t = x_(t-Δl-Δk) + v (Δl + Δk)                  present position from a stale one
//   (3.2) x_(t+Δi)[i] = x_t[i] + v_t[i] (Δc (N-1) + Δf)     impact point, fixed N
//   (3.5) n[i] = ceil( ((Δf-Δc)|v[i]| + |x_t[i] - x_(t-Δq)[i]|) / (d - Δc|v[i]|) )
//   (3.6) |v[i]| < d / Δc                                   the intercept constraint
//   (3.7) N = max_i n[i],  Δd[i] = (x_(t+Δi)[i] - x_(t-Δq)[i]) / N
// x_(t-Δq) is the last commanded position, d the largest move of one Alter.
#include <optional>

#include "manyeyes/geometry.hpp"

namespace manyeyes {

struct LungeTiming {
  double dc_s = 0.004;     // Δc, control (Alter) period
  double df_s = 0.130;     // Δf, motion lag
  double d_max_m = 0.002;  // d, largest translation of one Alter (per axis)
  double stop_t_acc_s = 0.1;  // half of the smooth stop's blend when a track is lost (robot.stop_t_acc_ms)
};

struct LungePlan {
  bool feasible = true;
  int violating_axis = -1;     // first axis breaking (3.6)
  double violating_speed = 0;  // its |v|, m/s
  int n_axis[3] = {0, 0, 0};   // n[i]
  int steps = 0;               // N
  double impact_in_s = 0;      // Δi = Δc (N-1) + Δf
  Vec3 impact = Vec3::Zero();  // x_(t+Δi)
  Vec3 step = Vec3::Zero();    // Δd, each of the N Alters
};

// (3.1)
inline Vec3 present_position(const Vec3& stale, const Vec3& velocity, double lag_s) { return stale + velocity * lag_s; }

// (3.2) with a fixed N.
Vec3 impact_point(const Vec3& x_t, const Vec3& v_t, int steps, const LungeTiming& timing);

// (3.5)-(3.7): the intercept of an object at x_t moving at v_t from the last commanded
// position `commanded`. Infeasible (3.6 broken) plans carry the offending axis and no steps.
LungePlan plan_intercept(const Vec3& x_t, const Vec3& v_t, const Vec3& commanded, const LungeTiming& timing);

// Beyond the seed: the smallest n[i] that keeps every Alter within d, from the signed gap
// g = x_t[i] + v[i] (Δf - Δc) - x_(t-Δq)[i] (the condition |g + v[i] Δc n| <= n d):
//     n[i] = ceil( |g| / (d - Δc |v[i]|) )  when the object moves away from the commanded
//     position (sign g = sign v), ceil( |g| / (d + Δc |v[i]|) ) when it comes toward it.
// It equals (3.5) when the commanded position trails the object; when a replanned goal is
// already ahead of it, (3.5)'s |x_t - x_(t-Δq)| overstates n, and replanning every Δq then
// shortens the lunge only geometrically. Same (3.6) refusal, (3.7) and impact point.
LungePlan plan_intercept_smallest(const Vec3& x_t, const Vec3& v_t, const Vec3& commanded, const LungeTiming& timing);

// The "measured position" strategy: go to x_t itself (no prediction over Δi), N = max_i
// ceil(|x_t[i] - commanded[i]| / d).
LungePlan plan_to_measured(const Vec3& x_t, const Vec3& commanded, const LungeTiming& timing);

}  // namespace manyeyes
