#include "robot_component.hpp"

#include "manyeyes/dds/conversions.hpp"
#include "manyeyes/dds/topics.hpp"

namespace manyeyes {

TimeNs motion_lag(const dds::ContractSet& contracts, const RobotConfig& robot) {
  return robot.motion_lag_ms >= 0 ? ms_to_ns(robot.motion_lag_ms)
                                  : ms_to_ns(contracts.number("alter_command", "manyeyes.motion_lag_ms"));
}

namespace {

// The trajectory cycle is the joint_state period; Δf must leave room for the model's
// pipeline delay D = Δf - 1.5 T >= 0.
AlterController make_controller(const dds::Node& node, const dds::RunContext& run) {
  const TimeNs cycle = node.contract("joint_state").period();
  const TimeNs lag = motion_lag(node.contracts(), run.cell.robot);
  if (2 * lag < 3 * cycle) {
    const bool from_config = run.cell.robot.motion_lag_ms >= 0;
    throw InputError(
        from_config ? run.cell.source_file : node.contracts().file(),
        from_config ? "robot.motion_lag_ms" : "alter_command.writer property manyeyes.motion_lag_ms",
        std::to_string(ns_to_ms(lag)) + " ms",
        "must be at least 1.5 controller cycles (the joint_state period, " + std::to_string(ns_to_ms(cycle)) + " ms)");
  }
  const TimeNs spread = run.cell.robot.motion_lag_spread_ms < 0 ? cycle : ms_to_ns(run.cell.robot.motion_lag_spread_ms);
  if (spread < cycle || spread > 2 * cycle)
    throw InputError(run.cell.source_file, "robot.motion_lag_spread_ms", std::to_string(ns_to_ms(spread)) + " ms",
                     "must be within one and two controller cycles (the joint_state period: " +
                         std::to_string(ns_to_ms(cycle)) + " to " + std::to_string(ns_to_ms(2 * cycle)) + " ms)");
  if (2 * lag < 3 * cycle + (spread - cycle))
    throw InputError(run.cell.source_file, "robot.motion_lag_spread_ms", std::to_string(ns_to_ms(spread)) + " ms",
                     "too wide for a motion lag of " + std::to_string(ns_to_ms(lag)) + " ms");
  const TimeNs start = (node.clock().now() / cycle) * cycle;  // cycles on the epoch grid
  return AlterController(Rx130Kinematics(run.cell.robot.geometry), run.cell.robot.home, run.cell.robot.alter_max_step_m,
                         cycle, lag, start, spread, run.cell.render.seed);
}

}  // namespace

RobotComponent::RobotComponent(dds::Node& node, const dds::RunContext& run)
    : node_(node),
      controller_(make_controller(node, run)),
      state_(node.writer<JointStatePubSubType>(dds::topics::joint_state(), "joint_state")) {
  node.reader<AlterCommandPubSubType>(dds::topics::alter_command(), "alter_command",
                                      [this](AlterCommand& c, const dds::SampleMeta& m) { on_alter(c, m); });
  node.every(
      "joint_state", node.contract("joint_state").period(),
      [this](TimeNs now) {
        JointState js;
        {
          std::lock_guard<std::mutex> lock(mutex_);
          const Joints q = controller_.joints_at(now);
          const Pose tool = controller_.kinematics().forward(q);
          js.position_rad(q);
          js.tool_position_m(dds::to_array(tool.position));
          js.goal_position_m(dds::to_array(controller_.goal().position));
          js.last_alter_sequence(controller_.last_goal_sequence());
          js.last_alter_ns(static_cast<unsigned long long>(controller_.last_alter_time()));
          js.alters_rejected(controller_.rejected());
        }
        js.stamp_ns(static_cast<unsigned long long>(now));
        state_.write(js, now);
      },
      dds::TaskPriority::kRealtime);
}

void RobotComponent::on_alter(AlterCommand& cmd, const dds::SampleMeta& meta) {
  AlterStep step;
  step.sequence = cmd.sequence_number();
  step.translation = Vec3(cmd.dx_m(), cmd.dy_m(), cmd.dz_m());
  step.rx = cmd.rx_rad();
  step.ry = cmd.ry_rad();
  step.rz = cmd.rz_rad();
  AlterOutcome out;
  {
    std::lock_guard<std::mutex> lock(mutex_);
    out = controller_.apply(step, meta.reception);
    if (out.status == AlterStatus::kApplied) ++applied_;
  }
  if (out.lost_before)
    node_.raise(dds::alarm_kind::kAlterLost, dds::topics::alter_command(), static_cast<double>(out.lost_before), 0,
                "sequence gap before Alter " + std::to_string(step.sequence) + ": every later goal is shifted");
  if (out.status != AlterStatus::kApplied)
    node_.raise(dds::alarm_kind::kAlterRejected, dds::topics::alter_command(), 1, 0, out.detail);
}

nlohmann::json RobotComponent::report() const {
  std::lock_guard<std::mutex> lock(mutex_);
  return {{"alters_applied", applied_},
          {"alters_rejected", controller_.rejected()},
          {"alters_lost", controller_.lost()},
          {"pipeline_delay_ms", ns_to_ms(controller_.pipeline_delay())},
          {"delay_jitter_ms", ns_to_ms(controller_.delay_jitter())},
          {"alters_bunched", controller_.bunched()}};
}

}  // namespace manyeyes
