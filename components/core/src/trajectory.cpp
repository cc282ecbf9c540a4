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

JointSample JointTrajectory::at(double t) const { return seg_.at(t - t0_ - t_acc_); }

bool JointTrajectory::done(double t) const { return t - t0_ - t_acc_ >= seg_.t1; }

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
  next.t1 = segment_time(next.b, next.c, speed_, t_acc_);
  seg_ = next;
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

Mat3 ypr_rotation(double yaw, double pitch, double roll) { return rot_z(yaw) * rot_y(pitch) * rot_x(roll); }

void ypr_angles(const Mat3& r, double& yaw, double& pitch, double& roll) {
  pitch = std::asin(std::clamp(-r(2, 0), -1.0, 1.0));
  yaw = std::atan2(r(1, 0), r(0, 0));
  roll = std::atan2(r(2, 1), r(2, 2));
}

}  // namespace manyeyes
