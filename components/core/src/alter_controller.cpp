#include "manyeyes/alter_controller.hpp"

#include <cmath>
#include <sstream>
#include <stdexcept>

namespace manyeyes {

AlterController::AlterController(Rx130Kinematics kinematics, const Joints& start, double max_step_m,
                                 TimeNs trajectory_cycle, TimeNs motion_lag, TimeNs start_time)
    : kin_(std::move(kinematics)),
      max_step_m_(max_step_m),
      cycle_(trajectory_cycle),
      delay_(motion_lag - 3 * trajectory_cycle / 2),
      start_(start_time),
      goal_(kin_.forward(start)),
      goal_q_(start),
      initial_(start) {
  if (cycle_ <= 0) throw std::invalid_argument("AlterController: trajectory cycle must be > 0");
  if (delay_ < 0) throw std::invalid_argument("AlterController: motion lag must be at least 1.5 trajectory cycles");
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
  goal_ = next;
  goal_q_ = ik.q;
  last_alter_ns_ = arrival;
  last_goal_seq_ = step.sequence;
  history_.emplace_back(arrival, ik.q);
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
  const Joints from = goal_at(tk - cycle_ - delay_);
  const Joints to = goal_at(tk - delay_);
  // fold goals no later query can need into the starting point (t never decreases)
  while (!history_.empty() && history_.front().first <= tk - cycle_ - delay_) {
    initial_ = history_.front().second;
    history_.pop_front();
  }
  const double s = static_cast<double>(t - tk) / static_cast<double>(cycle_);
  Joints q;
  for (int i = 0; i < 6; ++i) q[i] = from[i] + s * (to[i] - from[i]);
  return q;
}

}  // namespace manyeyes
