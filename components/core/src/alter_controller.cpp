#include "manyeyes/alter_controller.hpp"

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

AlterOutcome AlterController::apply(const AlterStep& step, TimeNs arrival) {
  AlterOutcome out;
  if (last_seq_ != 0 && step.sequence > last_seq_ + 1) {
    out.lost_before = step.sequence - last_seq_ - 1;
    lost_ += out.lost_before;
  }
  if (step.sequence > last_seq_) last_seq_ = step.sequence;
  // d limits each axis, as in the lunge equations (3.4)-(3.6)
  const double len = step.translation.cwiseAbs().maxCoeff();
  if (len > max_step_m_ * (1 + 1e-9) || std::abs(step.rx) > kMaxRotationStepRad ||
      std::abs(step.ry) > kMaxRotationStepRad || std::abs(step.rz) > kMaxRotationStepRad) {
    std::ostringstream s;
    s << "Alter " << step.sequence << " moves " << len * 1e3 << " mm on one axis; the limit is " << max_step_m_ * 1e3
      << " mm (rotation " << kMaxRotationStepRad << " rad)";
    ++rejected_;
    out.status = AlterStatus::kStepTooLarge;
    out.detail = s.str();
    return out;
  }
  if (len == 0 && step.rx == 0 && step.ry == 0 && step.rz == 0) return out;  // hold
  Pose next{goal_.position + step.translation, alter_rotation(step.rx, step.ry, step.rz) * goal_.rotation};
  const IkResult ik = kin_.inverse(next, goal_q_);
  if (ik.status != IkStatus::kOk) {
    ++rejected_;
    out.status = AlterStatus::kUnreachable;
    out.detail = "Alter " + std::to_string(step.sequence) + ": " + to_string(ik.status) + ": " + ik.detail;
    return out;
  }
  // at most one Alter per 2 ms takes effect: a bunched one waits for its slot
  TimeNs effective = arrival;
  if (last_effective_ != 0 && effective < last_effective_ + kMinAlterInterval) {
    effective = last_effective_ + kMinAlterInterval;
    ++bunched_;
  }
  last_effective_ = effective;
  goal_ = next;
  goal_q_ = ik.q;
  last_alter_ns_ = arrival;
  last_goal_seq_ = step.sequence;
  history_.emplace_back(effective, ik.q);
  return out;
}

Joints AlterController::goal_at(TimeNs t) const {
  Joints q = initial_;
  for (const auto& [when, joints] : history_) {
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

}  // namespace manyeyes
