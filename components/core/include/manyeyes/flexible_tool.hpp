#pragma once
// A spring-mounted end effector (EffectorConfig kind "flexible"): its tip sways horizontally
// about the flange, a damped oscillator driven by the flange's acceleration (base excitation),
// per horizontal axis, with r the tip's deflection from the flange:
//     r'' + 2 ζ ω r' + ω² r = -a_flange
// The controller moves the flange linearly between its cycles (alter_controller.hpp), so a_flange
// is a train of impulses: at each cycle the deflection's rate jumps by minus the change of the
// flange's velocity, and between cycles the sway is free. Both are solved exactly, so the tip at
// a cycle is exact for that flange path.
#include "manyeyes/geometry.hpp"

namespace manyeyes {

class FlexibleTool {
 public:
  FlexibleTool(double natural_hz, double damping_ratio);
  // The flange's position at t (non-decreasing t, one call per controller cycle); returns the
  // tip's (the flange's plus the horizontal deflection).
  Vec3 tip(const Vec3& flange, double t_s);
  Vec3 deflection() const { return Vec3(x_[0], x_[1], 0); }

 private:
  // The free response over dt from (x, v): the damped oscillator's exact solution.
  void free(double dt, double& x, double& v) const;

  double omega_, zeta_;
  bool started_ = false;
  double t_prev_ = 0;
  Vec3 flange_prev_ = Vec3::Zero(), velocity_prev_ = Vec3::Zero();
  double x_[2] = {0, 0}, v_[2] = {0, 0};
};

}  // namespace manyeyes
