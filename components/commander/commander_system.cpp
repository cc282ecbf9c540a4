#include "commander_system.hpp"

#include <sstream>

#include "manyeyes/dds/conversions.hpp"

namespace manyeyes {

LungeTiming lunge_timing(const dds::ContractSet& contracts, const RobotConfig& robot) {
  LungeTiming t;
  t.dc_s = ns_to_s(contracts.role(ports::kAlterCommand.role).period());                  // Δc
  t.df_s = contracts.number(ports::kAlterCommand.role, "manyeyes.motion_lag_ms") / 1e3;  // Δf the robot promises
  t.d_max_m = robot.alter_max_step_m;                                                    // d
  return t;
}

nlohmann::json CommanderReport::to_json() const {
  nlohmann::json changes = nlohmann::json::array();
  for (const auto& [t, p] : phase_changes) changes.push_back({{"stamp_ns", t}, {"phase", to_string(p)}});
  return {{"alters_sent", alters_sent},
          {"replans", replans},
          {"phase", to_string(phase)},
          {"phase_changes", changes},
          {"constraint_violations", constraint_violations},
          {"lunge_start_ns", lunge_start},
          {"hold_start_ns", hold_start},
          {"lunges_deferred", lunges_deferred},
          {"impact_sigma_mm", impact_sigma_mm},
          {"commanded_m", {commanded.x(), commanded.y(), commanded.z()}}};
}

CommanderSystem::CommanderSystem(const CommanderConfig& config, const LungeTiming& timing, double table_height_m)
    : System("commander"), logic_(config, timing, table_height_m), out_(declare_output(ports::kAlterCommand)) {
  declare_input(ports::kTrackedObject, 0, [this](const TrackedObject& t, const systems::Receipt& r) {
    if (t.valid()) arrived_.push_back({r.reception, dds::to_track_estimate(t)});
  });
  declare_input(ports::kJointState, 0, [this](const JointState& js, const systems::Receipt&) {
    if (!start_goal_) start_goal_ = dds::to_vec3(js.goal_position_m());
  });
  declare_periodic(
      "alter", s_to_ns(timing.dc_s), [this](TimeNs t) { tick(t); },
      systems::EventPriority::kRealtime);  // Δc
  declare_alarm(dds::alarm_kind::kInterceptConstraint);
}

void CommanderSystem::tick(TimeNs now) {
  if (!logic_.started()) {
    if (!start_goal_) return;  // Alters are relative: nothing to send before the robot's goal is known
    logic_.set_start(*start_goal_);
  }
  // the tick at `now` acts on the estimates received by `now`: one that came while a late tick
  // was waking waits for the next tick, so what the commander does depends on the stamps, not
  // on how late its thread ran (and a stepped replay does the same)
  while (!arrived_.empty() && arrived_.front().first <= now) {
    pending_track_ = arrived_.front().second;
    arrived_.pop_front();
  }
  CommanderEvent ev;
  if (pending_track_) {
    ev = logic_.on_track(*pending_track_, now);
    pending_track_.reset();
    ++replans_;
    if (ev.constraint_violated) ++constraint_violations_;
  }
  const CommandPhase before = logic_.phase();
  const Vec3 step = logic_.next_step();
  if (before != CommandPhase::kHolding && logic_.phase() == CommandPhase::kHolding) hold_start_ = now;
  if (phase_changes_.empty() ? logic_.phase() != CommandPhase::kWaiting
                             : phase_changes_.back().second != logic_.phase())
    phase_changes_.emplace_back(now, logic_.phase());
  if (ev.constraint_violated) {
    static const char* axis = "xyz";
    std::ostringstream s;
    s << "object speed " << ev.speed_m_s * 1e3 << " mm/s on " << axis[ev.axis]
      << " breaks |v| < d/Δc = " << ev.limit_m_s * 1e3 << " mm/s (eq. 3.6): holding instead of chasing";
    raise(dds::alarm_kind::kInterceptConstraint, ports::kTrackedObject.topic(), ev.speed_m_s * 1e3, ev.limit_m_s * 1e3,
          s.str());
  }
  AlterCommand cmd;
  cmd.sequence_number(++sequence_);
  cmd.stamp_ns(static_cast<unsigned long long>(now));
  cmd.dx_m(step.x());
  cmd.dy_m(step.y());
  cmd.dz_m(step.z());
  out_.publish(cmd, now);
}

CommanderReport CommanderSystem::typed_report() const {
  CommanderReport r;
  r.alters_sent = sequence_;
  r.replans = replans_;
  r.constraint_violations = constraint_violations_;
  r.lunges_deferred = logic_.lunges_deferred();
  r.phase = logic_.phase();
  r.phase_changes = phase_changes_;
  r.lunge_start = logic_.lunge_started();
  r.hold_start = hold_start_;
  r.impact_sigma_mm = 1e3 * logic_.impact_sigma_m();
  r.commanded = logic_.commanded();
  return r;
}

}  // namespace manyeyes
