#include "manyeyes/alter_controller.hpp"

#include <algorithm>
#include <cmath>
#include <sstream>
#include <stdexcept>

namespace manyeyes {

AlterController::AlterController(Rx130Kinematics kinematics, const Joints& start, double max_step_m,
                                 TimeNs trajectory_cycle, TimeNs motion_lag, TimeNs start_time,
                                 TimeNs motion_lag_spread, unsigned seed)
    : kin_(std::move(kinematics)),
      max_step_m_(max_step_m),
      cycle_(trajectory_cycle),
      delay_(0),
      start_(start_time),
      seed_(seed),
      goal_(kin_.forward(start)),
      goal_q_(start),
      initial_(start) {
  if (cycle_ <= 0) throw std::invalid_argument("AlterController: trajectory cycle must be > 0");
  const TimeNs spread = motion_lag_spread > 0 ? motion_lag_spread : cycle_;
  if (spread < cycle_ || spread > 2 * cycle_)
    throw std::invalid_argument(
        "AlterController: the motion lag's spread must be within one and two trajectory cycles");
  jitter_ = spread - cycle_;
  delay_ = motion_lag - 3 * cycle_ / 2 - jitter_ / 2;
  if (delay_ < 0) throw std::invalid_argument("AlterController: motion lag must be at least 1.5 trajectory cycles");
}

TimeNs AlterController::goal_time(TimeNs k) const {
  TimeNs j = 0;
  if (jitter_ > 0) {  // u_k from a hash of the cycle index: the same run gives the same lags
    std::uint64_t h = static_cast<std::uint64_t>(k) * 0x9E3779B97F4A7C15ull + seed_;
    h ^= h >> 31;
    h *= 0xBF58476D1CE4E5B9ull;
    h ^= h >> 29;
    j = static_cast<TimeNs>(static_cast<double>(h >> 11) / 9007199254740992.0 * static_cast<double>(jitter_));
  }
  return start_ + k * cycle_ - delay_ - j;
}

const char* to_string(AlterStatus s) {
  switch (s) {
    case AlterStatus::kApplied:
      return "applied";
    case AlterStatus::kStepTooLarge:
      return "step_too_large";
    case AlterStatus::kUnreachable:
      return "unreachable";
    case AlterStatus::kOutsideEnvelope:
      return "outside_envelope";
    case AlterStatus::kJointSpeed:
      return "joint_speed";
    case AlterStatus::kTooFast:
      return "too_fast";
  }
  return "?";
}

std::uint64_t AlterController::account(std::uint64_t sequence, std::uint64_t writer) {
  if (writer != last_writer_) {
    last_writer_ = writer;
    last_seq_ = 0;
  }
  std::uint64_t lost = 0;
  if (last_seq_ != 0 && sequence > last_seq_ + 1) {
    lost = sequence - last_seq_ - 1;
    lost_ += lost;
  }
  if (sequence > last_seq_) last_seq_ = sequence;
  return lost;
}

AlterOutcome AlterController::apply(const AlterStep& step, TimeNs arrival) {
  const std::uint64_t lost = account(step.sequence, step.writer);
  AlterOutcome out = move_goal(step, arrival, true);
  out.lost_before = lost;
  return out;
}

AlterOutcome AlterController::apply_stop(const Vec3& translation, TimeNs arrival) {
  AlterStep step;
  step.translation = translation;
  return move_goal(step, arrival, false);
}

AlterOutcome AlterController::move_goal(const AlterStep& step, TimeNs arrival, bool commanded) {
  AlterOutcome out;
  const std::string name = commanded ? "Alter " + std::to_string(step.sequence) : std::string("stop step");
  auto refuse = [&](AlterStatus status, const std::string& detail) {
    ++rejected_;
    out.status = status;
    out.detail = detail;
    return out;
  };
  // d limits each axis, as in the lunge equations (3.4)-(3.6)
  const double len = step.translation.cwiseAbs().maxCoeff();
  if (!(len <= max_step_m_ * (1 + 1e-9)) || !(std::abs(step.rx) <= kMaxRotationStepRad) ||
      !(std::abs(step.ry) <= kMaxRotationStepRad) || !(std::abs(step.rz) <= kMaxRotationStepRad)) {
    std::ostringstream s;
    s << name << " moves " << len * 1e3 << " mm on one axis; the limit is " << max_step_m_ * 1e3 << " mm (rotation "
      << kMaxRotationStepRad << " rad)";
    return refuse(AlterStatus::kStepTooLarge, s.str());
  }
  if (len == 0 && step.rx == 0 && step.ry == 0 && step.rz == 0) return out;  // hold
  Pose next{goal_.position + step.translation, alter_rotation(step.rx, step.ry, step.rz) * goal_.rotation};
  if (envelope_.set) {
    const Vec3& p = next.position;
    for (int i = 0; i < 3; ++i)
      if (p[i] < envelope_.fence_min[i] || p[i] > envelope_.fence_max[i]) {
        std::ostringstream s;
        s << name << " would take the tool to " << "xyz"[i] << " = " << p[i] << " m, outside the fence ["
          << envelope_.fence_min[i] << ", " << envelope_.fence_max[i] << "] m";
        return refuse(AlterStatus::kOutsideEnvelope, s.str());
      }
    if (p.z() < envelope_.floor_z_m) {
      std::ostringstream s;
      s << name << " would take the tool to z = " << p.z() << " m, below the table plane at " << envelope_.floor_z_m
        << " m";
      return refuse(AlterStatus::kOutsideEnvelope, s.str());
    }
  }
  const IkResult ik = kin_.inverse(next, goal_q_);
  if (ik.status != IkStatus::kOk)
    return refuse(AlterStatus::kUnreachable, name + ": " + to_string(ik.status) + ": " + ik.detail);
  if (envelope_.set)
    for (int i = 0; i < 6; ++i) {
      const double speed = std::abs(ik.q[i] - goal_q_[i]) / ns_to_s(envelope_.alter_period);
      if (speed > envelope_.joint_speed_rad_s[i] * (1 + 1e-9)) {
        std::ostringstream s;
        s << name << " would turn joint " << i + 1 << " at " << speed * 180 / 3.14159265358979323846
          << " deg/s over one Alter period; its limit is " << envelope_.joint_speed_rad_s[i] * 180 / 3.14159265358979323846
          << " deg/s";
        return refuse(AlterStatus::kJointSpeed, s.str());
      }
    }
  // at most one Alter per 2 ms takes effect: a bunched one waits for its slot
  TimeNs effective = arrival;
  if (last_effective_ != 0 && effective < last_effective_ + kMinAlterInterval) {
    effective = last_effective_ + kMinAlterInterval;
    if (effective - arrival > kMaxAlterLead)
      return refuse(AlterStatus::kTooFast, name + " arrives faster than the controller's 500 Hz: it could take effect only " +
                                               std::to_string(ns_to_ms(effective - arrival)) + " ms after it came (at most " +
                                               std::to_string(ns_to_ms(kMaxAlterLead)) + " ms)");
    ++bunched_;
  }
  last_effective_ = effective;
  goal_ = next;
  goal_q_ = ik.q;
  last_alter_ns_ = arrival;
  if (commanded) last_goal_seq_ = step.sequence;
  history_.push_back({effective, ik.q});
  return out;
}

void AlterController::shift_time(TimeNs step) {
  start_ += step;
  if (last_effective_) last_effective_ += step;
  if (last_alter_ns_) last_alter_ns_ += step;
  for (std::size_t i = 0; i < history_.size(); ++i) history_[i].first += step;
}

Joints AlterController::goal_at(TimeNs t) const {
  Joints q = initial_;
  for (std::size_t i = 0; i < history_.size(); ++i) {
    const auto& [when, joints] = history_[i];
    if (when > t) break;
    q = joints;
  }
  return q;
}

Joints AlterController::joints_at(TimeNs t) {
  if (t < start_) return initial_;
  const TimeNs k = (t - start_) / cycle_;
  const TimeNs tk = start_ + k * cycle_;
  const TimeNs from_time = goal_time(k - 1), to_time = goal_time(k);
  const Joints from = goal_at(from_time);
  const Joints to = goal_at(to_time);
  // fold goals no later query can need into the starting point (t never decreases)
  while (!history_.empty() && history_.front().first <= from_time) {
    initial_ = history_.front().second;
    history_.pop_front();
  }
  const double s = static_cast<double>(t - tk) / static_cast<double>(cycle_);
  Joints q;
  for (int i = 0; i < 6; ++i) q[i] = from[i] + s * (to[i] - from[i]);
  return q;
}

double AlterController::tool_speed_max(TimeNs from, TimeNs to) const {
  const TimeNs first = std::max<TimeNs>(0, (from - start_) / cycle_), last = std::max<TimeNs>(0, (to - start_) / cycle_);
  double fastest = 0;
  for (TimeNs k = first; k <= last; ++k) {
    const Joints a = goal_at(goal_time(k - 1)), b = goal_at(goal_time(k));
    Vec3 prev = kin_.forward(a).position;
    for (int i = 1; i <= kSpeedChords; ++i) {
      const double s = static_cast<double>(i) / kSpeedChords;
      Joints q;
      for (int j = 0; j < 6; ++j) q[j] = a[j] + s * (b[j] - a[j]);
      const Vec3 p = kin_.forward(q).position;
      fastest = std::max(fastest, (p - prev).norm() * kSpeedChords / ns_to_s(cycle_));
      prev = p;
    }
  }
  return fastest;
}

}  // namespace manyeyes
