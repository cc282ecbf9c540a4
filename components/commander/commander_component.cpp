#include "commander_component.hpp"

#include <sstream>

#include "manyeyes/dds/conversions.hpp"
#include "manyeyes/dds/topics.hpp"

namespace manyeyes {

LungeTiming lunge_timing(const dds::ContractSet& contracts, const RobotConfig& robot) {
  LungeTiming t;
  t.dc_s = ns_to_s(contracts.role("alter_command").period());                  // Δc
  t.df_s = contracts.number("alter_command", "manyeyes.motion_lag_ms") / 1e3;  // Δf the robot promises
  t.d_max_m = robot.alter_max_step_m;                                          // d
  return t;
}

CommanderComponent::CommanderComponent(dds::Node& node, const dds::RunContext& run)
    : node_(node),
      logic_(run.cell.commander, lunge_timing(node.contracts(), run.cell.robot), run.cell.table_height_m),
      out_(node.writer<AlterCommandPubSubType>(dds::topics::alter_command(), "alter_command")) {
  node.reader<TrackedObjectPubSubType>(dds::topics::tracked_object(), "tracked_object",
                                       [this](TrackedObject& t, const dds::SampleMeta&) {
                                         if (!t.valid()) return;
                                         const TrackEstimate e = dds::to_track_estimate(t);
                                         std::lock_guard<std::mutex> lock(mutex_);
                                         pending_track_ = e;
                                       });
  node.reader<JointStatePubSubType>(dds::topics::joint_state(), "joint_state",
                                    [this](JointState& js, const dds::SampleMeta&) {
                                      std::lock_guard<std::mutex> lock(mutex_);
                                      if (!start_goal_) start_goal_ = dds::to_vec3(js.goal_position_m());
                                    });
  node.every(
      "alter", node.contract("alter_command").period(), [this](TimeNs now) { tick(now); },
      dds::TaskPriority::kRealtime);  // Δc
}

void CommanderComponent::tick(TimeNs now) {
  Vec3 step;
  CommanderEvent ev;
  {
    std::lock_guard<std::mutex> lock(mutex_);
    if (!logic_.started()) {
      if (!start_goal_) return;  // Alters are relative: nothing to send before the robot's goal is known
      logic_.set_start(*start_goal_);
    }
    if (pending_track_) {
      ev = logic_.on_track(*pending_track_, now);
      pending_track_.reset();
      ++replans_;
      if (ev.constraint_violated) ++constraint_violations_;
    }
    const auto before = logic_.phase();
    step = logic_.next_step();
    if (before != CommandPhase::kHolding && logic_.phase() == CommandPhase::kHolding) hold_start_ = now;
  }
  if (ev.constraint_violated) {
    static const char* axis = "xyz";
    std::ostringstream s;
    s << "object speed " << ev.speed_m_s * 1e3 << " mm/s on " << axis[ev.axis]
      << " breaks |v| < d/Δc = " << ev.limit_m_s * 1e3 << " mm/s (eq. 3.6): holding instead of chasing";
    node_.raise(dds::alarm_kind::kInterceptConstraint, dds::topics::tracked_object(), ev.speed_m_s * 1e3, ev.limit_m_s * 1e3, s.str());
  }
  AlterCommand cmd;
  cmd.sequence_number(++sequence_);
  cmd.stamp_ns(static_cast<unsigned long long>(now));
  cmd.dx_m(step.x());
  cmd.dy_m(step.y());
  cmd.dz_m(step.z());
  out_.write(cmd, now);
}

nlohmann::json CommanderComponent::report() const {
  std::lock_guard<std::mutex> lock(mutex_);
  return {{"alters_sent", sequence_},
          {"replans", replans_},
          {"phase", to_string(logic_.phase())},
          {"constraint_violations", constraint_violations_},
          {"lunge_start_ns", logic_.lunge_started()},
          {"hold_start_ns", hold_start_},
          {"lunges_deferred", logic_.lunges_deferred()},
          {"impact_sigma_mm", 1e3 * logic_.impact_sigma_m()}};
}

}  // namespace manyeyes
