#include "manyeyes/trajectory.hpp"

#include <algorithm>
#include <cmath>
#include <stdexcept>

namespace manyeyes {

JointSample PaulSegment::at(double t) const {
  JointSample s;
  for (int i = 0; i < 6; ++i) {
    const double dC = c[i] - b[i], dB = a[i] - b[i];
    if (t < t_acc) {
      // the blend, -t_acc <= t < t_acc
      const double h = (std::max(t, -t_acc) + t_acc) / (2 * t_acc);
      const double k = dC * t_acc / t1 + dB;
      s.q[i] = (k * (2 - h) * h * h - 2 * dB) * h + b[i] + dB;
      s.qd[i] = (k * (1.5 - h) * 2 * h * h - dB) / t_acc;
      s.qdd[i] = k * (1 - h) * 3 * h / (t_acc * t_acc);
    } else if (t < t1) {
      const double h = t / t1;
      s.q[i] = dC * h + b[i];
      s.qd[i] = dC / t1;
      s.qdd[i] = 0;
    } else {
      s.q[i] = c[i];  // arrived: hold
    }
  }
  return s;
}

double segment_time(const Joints& b, const Joints& c, double speed_rad_s, double t_acc) {
  if (!(speed_rad_s > 0)) throw std::invalid_argument("segment_time: speed must be > 0");
  double longest = 0;
  for (int i = 0; i < 6; ++i) longest = std::max(longest, std::abs(c[i] - b[i]));
  return std::max(longest / speed_rad_s, 2 * t_acc);
}

JointTrajectory::JointTrajectory(Rx130Kinematics kinematics, const Joints& start, double t_acc_s, double speed_rad_s)
    : kin_(std::move(kinematics)), t_acc_(t_acc_s), speed_(speed_rad_s) {
  if (!(t_acc_s > 0) || !(speed_rad_s > 0)) throw std::invalid_argument("JointTrajectory: t_acc and speed must be > 0");
  seg_ = {start, start, start, t_acc_, 2 * t_acc_};
}

namespace {

// Case 3 into a segment's goal C: A = where its straight part is t_acc before C, B = C. Its
// t = -t_acc is the segment's t1 - t_acc, where A's velocity (C - A) / t_acc is the straight
// part's, so the switch is smooth; it ends at C at rest at the segment's t1 + t_acc.
PaulSegment arrival_at(const PaulSegment& seg) {
  PaulSegment a;
  a.t_acc = seg.t_acc;
  a.a = seg.at(seg.t1 - seg.t_acc).q;
  a.b = a.c = seg.c;
  a.t1 = 2 * seg.t_acc;
  return a;
}

}  // namespace

JointSample JointTrajectory::at(double t) const {
  const double local = t - t0_ - t_acc_;  // seg_'s time
  if (arrival_ && local >= seg_.t1 - t_acc_) return arrival_->at(local - seg_.t1);
  return seg_.at(local);
}

bool JointTrajectory::done(double t) const { return t - t0_ - t_acc_ >= seg_.t1 + (arrival_ ? t_acc_ : 0.0); }

std::optional<std::string> JointTrajectory::go_to(const Pose& goal, double now) {
  const JointSample here = at(now);
  const IkResult ik = kin_.inverse(goal, here.q);
  if (ik.status != IkStatus::kOk) return std::string(to_string(ik.status)) + ": " + ik.detail;
  PaulSegment next;
  next.t_acc = t_acc_;
  next.a = here.q;
  next.c = ik.q;
  bool moving = false;
  for (int i = 0; i < 6; ++i) moving = moving || std::abs(here.qd[i]) > 1e-12;
  if (!moving) {
    next.b = here.q;  // case 1: smooth start
  } else {
    // case 2: B is where the old path is predicted t_acc from now (the blend's middle): the
    // blend then leaves the old path with its velocity, (B - A) / t_acc
    for (int i = 0; i < 6; ++i) next.b[i] = here.q[i] + t_acc_ * here.qd[i];
  }
  // t1 >= 2 t_acc (segment_time): the start blend (to t_acc) ends before the arrival's begins
  // (at t1 - t_acc)
  next.t1 = segment_time(next.b, next.c, speed_, t_acc_);
  seg_ = next;
  arrival_ = arrival_at(seg_);
  t0_ = now;
  return std::nullopt;
}

void JointTrajectory::stop(double now) {
  const JointSample here = at(now);
  PaulSegment next;
  next.t_acc = t_acc_;
  next.a = here.q;
  // case 3: B = C = the goal; stopping where the current motion would take the arm in t_acc
  for (int i = 0; i < 6; ++i) next.b[i] = here.q[i] + t_acc_ * here.qd[i];
  next.c = next.b;
  next.t1 = 2 * t_acc_;
  seg_ = next;
  arrival_.reset();
  t0_ = now;
}

AlterDelta alter_between(const Pose& previous, const Pose& next) {
  AlterDelta d;
  d.translation = next.position - previous.position;
  alter_angles(next.rotation * previous.rotation.transpose(), d.rx, d.ry, d.rz);
  return d;
}

std::vector<AlterDelta> alters_for(const JointTrajectory& tr, double t_begin, double t_end, double dc_s) {
  if (!(dc_s > 0)) throw std::invalid_argument("alters_for: Δc must be > 0");
  std::vector<AlterDelta> out;
  Pose prev = tr.kinematics().forward(tr.at(t_begin).q);
  for (double t = t_begin + dc_s; t <= t_end + 1e-12; t += dc_s) {
    const Pose p = tr.kinematics().forward(tr.at(t).q);
    out.push_back(alter_between(prev, p));
    prev = p;
  }
  return out;
}

std::vector<Vec3> stopping_alters(const Vec3& step, double dc_s, double t_acc_s) {
  if (!(dc_s > 0) || !(t_acc_s > 0)) throw std::invalid_argument("stopping_alters: Δc and t_acc must be > 0");
  std::vector<Vec3> out;
  if (step.isZero(0)) return out;
  PaulSegment stop;  // per axis of the goal, relative to where it stands: A = 0, B = C = t_acc v
  stop.t_acc = t_acc_s;
  stop.t1 = 2 * t_acc_s;
  for (int i = 0; i < 3; ++i) stop.b[i] = stop.c[i] = t_acc_s * step[i] / dc_s;
  const int n = static_cast<int>(std::ceil(2 * t_acc_s / dc_s - 1e-9));
  Vec3 prev = Vec3::Zero();
  for (int k = 1; k <= n; ++k) {
    const JointSample s = stop.at(std::min(-t_acc_s + k * dc_s, t_acc_s));
    const Vec3 q(s.q[0], s.q[1], s.q[2]);
    out.push_back(q - prev);
    prev = q;
  }
  return out;
}

std::vector<Vec3> blended_steps(const Vec3& v0, const Vec3& displacement, int steps, double dc_s, double t_acc_s,
                                const std::array<bool, 3>& rest_at_goal) {
  if (!(dc_s > 0) || !(t_acc_s >= 0)) throw std::invalid_argument("blended_steps: Δc must be > 0 and t_acc >= 0");
  std::vector<Vec3> out;
  if (steps <= 0) return out;
  const double total = steps * dc_s;
  const double t = std::min(t_acc_s, total / 4);
  if (t <= 0) {
    out.assign(steps, displacement / steps);  // the seed's constant Δd (3.7)
    return out;
  }
  // Per axis, relative to the goal now, in tau from now: case 2 (A = 0, B = t v0, C = the
  // displacement) from -t of its own time, then case 3 into C or past it.
  enum class Mode { kIntoGoal, kMovingOn, kStopNow };
  Mode mode[3];
  PaulSegment go[3], stop[3];
  double stop_from[3] = {0, 0, 0};  // tau at which stop[i]'s time is -t_acc
  for (int i = 0; i < 3; ++i) {
    const double gap = displacement[i], speed = std::abs(v0[i]);
    go[i].t_acc = t;
    go[i].b[0] = t * v0[i];
    go[i].c[0] = gap;
    const bool coming_in = rest_at_goal[i] && v0[i] * gap >= 0 && t * speed >= std::abs(gap);
    if (coming_in) {
      // already coming in (an earlier plan's stop, interrupted): case 3 itself, B = C, with the
      // blend t_i = gap / v0 that keeps the velocity; it arrives before `total` and holds there.
      // (At the goal and still moving, gap = 0, no path can keep the velocity: it stops there.)
      mode[i] = Mode::kStopNow;
      const double ti = speed > 0 ? std::abs(gap) / speed : 0;
      stop[i].t_acc = std::max(ti, 1e-12);
      stop[i].t1 = 2 * stop[i].t_acc;
      stop[i].b[0] = stop[i].c[0] = gap;
      stop_from[i] = 0;
    } else if (rest_at_goal[i]) {
      mode[i] = Mode::kIntoGoal;
      go[i].t1 = total - 2 * t;
      stop[i] = arrival_at(go[i]);  // from go's t1 - t: it ends at C at tau = total
      stop_from[i] = total - 2 * t;
    } else {
      mode[i] = Mode::kMovingOn;
      go[i].t1 = total - t;
      stop[i].t_acc = t;  // from C at tau = total
      stop[i].t1 = 2 * t;
      stop[i].a[0] = gap;
      stop[i].b[0] = stop[i].c[0] = gap + t * (gap - go[i].b[0]) / go[i].t1;  // t v, v the straight part's
      stop_from[i] = total;
    }
  }
  auto at = [&](double tau) {  // the goal at tau after now
    Vec3 q;
    for (int i = 0; i < 3; ++i) {
      const bool stopping = mode[i] == Mode::kStopNow || tau >= stop_from[i];
      q[i] = (stopping ? stop[i].at(tau - stop_from[i] - stop[i].t_acc) : go[i].at(tau - t)).q[0];
    }
    return q;
  };
  bool moving_on = false;
  for (int i = 0; i < 3; ++i) moving_on = moving_on || (mode[i] == Mode::kMovingOn && stop[i].b[0] != stop[i].a[0]);
  // the moving axes' stop after C
  const int after = moving_on ? static_cast<int>(std::ceil(2 * t / dc_s - 1e-9)) : 0;
  const int n = steps + after;
  out.reserve(n);
  Vec3 prev = Vec3::Zero();
  for (int k = 1; k <= n; ++k) {
    Vec3 q = at(k * dc_s);
    if (k == steps) q = displacement;  // C exactly, on every axis
    out.push_back(q - prev);
    prev = q;
  }
  return out;
}

Mat3 ypr_rotation(double yaw, double pitch, double roll) { return rot_z(yaw) * rot_y(pitch) * rot_x(roll); }

void ypr_angles(const Mat3& r, double& yaw, double& pitch, double& roll) {
  pitch = std::asin(std::clamp(-r(2, 0), -1.0, 1.0));
  yaw = std::atan2(r(1, 0), r(0, 0));
  roll = std::atan2(r(2, 1), r(2, 2));
}

}  // namespace manyeyes
