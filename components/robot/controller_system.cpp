#include "controller_system.hpp"

#include "manyeyes/dds/conversions.hpp"
#include "manyeyes/errors.hpp"

namespace manyeyes {

nlohmann::json ControllerReport::to_json() const {
  return {{"alters_applied", alters_applied},   {"alters_rejected", alters_rejected},
          {"alters_lost", alters_lost},         {"pipeline_delay_ms", pipeline_delay_ms},
          {"delay_jitter_ms", delay_jitter_ms}, {"alters_bunched", alters_bunched}};
}

TimeNs motion_lag(const dds::ContractSet& contracts, const RobotConfig& robot) {
  return robot.motion_lag_ms >= 0 ? ms_to_ns(robot.motion_lag_ms)
                                  : ms_to_ns(contracts.number(ports::kAlterCommand.role, "manyeyes.motion_lag_ms"));
}

// The model's pipeline delay D = Δf - 1.5 T - J/2 must stay >= 0 (alter_controller.hpp).
ControllerTiming controller_timing(const dds::ContractSet& contracts, const CellConfig& cell) {
  ControllerTiming t;
  t.cycle = contracts.role(ports::kJointState.role).period();
  t.motion_lag = motion_lag(contracts, cell.robot);
  if (2 * t.motion_lag < 3 * t.cycle) {
    const bool from_config = cell.robot.motion_lag_ms >= 0;
    throw InputError(from_config ? cell.source_file : contracts.file(),
                     from_config ? "robot.motion_lag_ms" : "alter_command.writer property manyeyes.motion_lag_ms",
                     std::to_string(ns_to_ms(t.motion_lag)) + " ms",
                     "must be at least 1.5 controller cycles (the joint_state period, " +
                         std::to_string(ns_to_ms(t.cycle)) + " ms)");
  }
  t.spread = cell.robot.motion_lag_spread_ms < 0 ? t.cycle : ms_to_ns(cell.robot.motion_lag_spread_ms);
  if (t.spread < t.cycle || t.spread > 2 * t.cycle)
    throw InputError(cell.source_file, "robot.motion_lag_spread_ms", std::to_string(ns_to_ms(t.spread)) + " ms",
                     "must be within one and two controller cycles (the joint_state period: " +
                         std::to_string(ns_to_ms(t.cycle)) + " to " + std::to_string(ns_to_ms(2 * t.cycle)) + " ms)");
  if (2 * t.motion_lag < 3 * t.cycle + (t.spread - t.cycle))
    throw InputError(cell.source_file, "robot.motion_lag_spread_ms", std::to_string(ns_to_ms(t.spread)) + " ms",
                     "too wide for a motion lag of " + std::to_string(ns_to_ms(t.motion_lag)) + " ms");
  return t;
}

ControllerSystem::ControllerSystem(const CellConfig& cell, const ControllerTiming& timing, TimeNs start, unsigned seed)
    : System("robot"),
      controller_(Rx130Kinematics(cell.robot.geometry), cell.robot.home, cell.robot.alter_max_step_m, timing.cycle,
                  timing.motion_lag, (start / timing.cycle) * timing.cycle, timing.spread, seed),
      state_(declare_output(ports::kJointState)) {
  declare_input(ports::kAlterCommand, 0, [this](const AlterCommand& cmd, const systems::Receipt& r) {
    AlterStep step;
    step.sequence = cmd.sequence_number();
    step.translation = Vec3(cmd.dx_m(), cmd.dy_m(), cmd.dz_m());
    step.rx = cmd.rx_rad();
    step.ry = cmd.ry_rad();
    step.rz = cmd.rz_rad();
    const AlterOutcome out = controller_.apply(step, r.reception);
    if (out.status == AlterStatus::kApplied) ++applied_;
    if (out.lost_before)
      raise(dds::alarm_kind::kAlterLost, ports::kAlterCommand.topic(), static_cast<double>(out.lost_before), 0,
            "sequence gap before Alter " + std::to_string(step.sequence) + ": every later goal is shifted");
    if (out.status != AlterStatus::kApplied)
      raise(dds::alarm_kind::kAlterRejected, ports::kAlterCommand.topic(), 1, 0, out.detail);
  });
  declare_periodic(
      "joint_state", timing.cycle, [this](TimeNs t) { cycle(t); }, systems::EventPriority::kRealtime);
  declare_alarm(dds::alarm_kind::kAlterLost);
  declare_alarm(dds::alarm_kind::kAlterRejected);
}

void ControllerSystem::cycle(TimeNs now) {
  JointState js;
  const Joints q = controller_.joints_at(now);
  js.position_rad(q);
  js.tool_position_m(dds::to_array(controller_.kinematics().forward(q).position));
  js.goal_position_m(dds::to_array(controller_.goal().position));
  js.last_alter_sequence(controller_.last_goal_sequence());
  js.last_alter_ns(static_cast<unsigned long long>(controller_.last_alter_time()));
  js.alters_rejected(controller_.rejected());
  js.stamp_ns(static_cast<unsigned long long>(now));
  state_.publish(js, now);
}

ControllerReport ControllerSystem::typed_report() const {
  ControllerReport r;
  r.alters_applied = applied_;
  r.alters_rejected = controller_.rejected();
  r.alters_lost = controller_.lost();
  r.alters_bunched = controller_.bunched();
  r.pipeline_delay_ms = ns_to_ms(controller_.pipeline_delay());
  r.delay_jitter_ms = ns_to_ms(controller_.delay_jitter());
  return r;
}

}  // namespace manyeyes
