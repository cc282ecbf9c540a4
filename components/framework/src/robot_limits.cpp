#include "manyeyes/dds/robot_limits.hpp"

#include <cstdlib>

#include <algorithm>
#include <sstream>

#include "manyeyes/systems/ports.hpp"

namespace manyeyes::dds {

double alter_step(const ContractSet& contracts, const CellConfig& cell) {
  const double dc_s = ns_to_s(contracts.role(ports::kAlterCommand.role).period());
  const double limit = cell.robot.max_tool_speed_m_s * dc_s;
  if (cell.robot.alter_max_step_m > limit * (1 + 1e-9)) {
    std::ostringstream s;
    s << "at most " << limit * 1e3
      << " mm: the controller model moves the tool at most robot.max_tool_speed_m_s = " << cell.robot.max_tool_speed_m_s
      << " m/s over one Alter period Δc = " << dc_s * 1e3 << " ms";
    throw InputError(cell.source_file, "robot.alter_max_step_mm", std::to_string(cell.robot.alter_max_step_m * 1e3),
                     s.str());
  }
  return cell.robot.alter_max_step_m;
}

TimeNs motion_lag(const ContractSet& contracts, const RobotConfig& robot) {
  return robot.motion_lag_ms >= 0 ? ms_to_ns(robot.motion_lag_ms)
                                  : ms_to_ns(contracts.number(ports::kAlterCommand.role, "manyeyes.motion_lag_ms"));
}

TimeNs motion_lag_max(const ContractSet& contracts, const RobotConfig& robot) {
  const TimeNs cycle = contracts.role(ports::kJointState.role).period();
  return motion_lag(contracts, robot) + robot.motion_lag_spread(cycle) / 2;
}

SupervisorTiming supervisor_timing(const ContractSet& contracts, const RobotConfig& robot, const std::string& cell_file,
                                   bool watch_track, bool watch_field) {
  SupervisorTiming t;
  const auto& alter = contracts.role(ports::kAlterCommand.role);
  const auto& joint = contracts.role(ports::kJointState.role);
  const auto& track = contracts.role(ports::kTrackedObject.role);
  t.dc = alter.period();
  // the liveliness leases, not the deadlines: a deadline is a period with room for the 1 ms
  // timer and jitter (a 12 ms pause of a loaded 2-core machine breaks the Alter stream's 8 ms),
  // and missing it is alarmed as such; the lease is the contract's "this writer is gone"
  t.alter_deadline = ms_to_ns(alter.reader.lease_ms);
  t.alter_max_age = ms_to_ns(alter.reader.lease_ms);
  t.joint_deadline = ms_to_ns(joint.reader.lease_ms);
  t.track_deadline = ms_to_ns(track.reader.lease_ms);
  t.track_lease = ms_to_ns(track.reader.lease_ms);
  t.motion_lag_max = motion_lag_max(contracts, robot);
  t.stop_t_acc = ms_to_ns(robot.stop_t_acc_ms);
  if (t.stop_t_acc < t.dc)
    throw InputError(cell_file, "robot.stop_t_acc_ms", std::to_string(robot.stop_t_acc_ms),
                     "at least one Alter period Δc (" + std::to_string(ns_to_ms(t.dc)) + " ms)");
  // resuming takes every watched input fresh for its longest lease: one whole lease of good data
  const auto& field = contracts.role(ports::kProtectiveField.role);
  t.field_deadline = ms_to_ns(field.reader.lease_ms);
  t.resume_after = std::max({t.alter_deadline, t.joint_deadline, watch_track ? t.track_lease : TimeNs(0),
                             watch_field ? t.field_deadline : TimeNs(0)});
  t.protective_clear = s_to_ns(robot.protective_clear_s);
  t.max_blind = s_to_ns(robot.max_blind_s);
  for (const auto* c : {&alter, &joint, &track, &field})
    if (!(c->reader.deadline_ms < kInfinite) || !(c->reader.lease_ms < kInfinite))
      throw InputError(contracts.file(), c->reader.profile,
                       "deadline " + std::to_string(c->reader.deadline_ms) + " ms, lease " +
                           std::to_string(c->reader.lease_ms) + " ms",
                       "the robot's supervisor watches this input: both must be finite");
  return t;
}

SeparationTiming separation_timing(const ContractSet& contracts, const RobotConfig& robot,
                                   const std::string& cell_file) {
  const SupervisorTiming sup = supervisor_timing(contracts, robot, cell_file, false);
  SeparationTiming t;
  t.frame_period = contracts.role(ports::kCameraFrame.role).period();
  const double budget = contracts.role(ports::kProtectiveField.role).reader.latency_budget_ms;
  if (!(budget < kInfinite))
    throw InputError(contracts.file(), contracts.role(ports::kProtectiveField.role).reader.profile,
                     "latency budget infinite",
                     "the separation distance counts capture to the field at the robot: it must be finite");
  t.field_budget = ms_to_ns(budget);
  t.dc = sup.dc;
  t.motion_lag_max = sup.motion_lag_max;
  t.stop_t_acc = sup.stop_t_acc;
  t.joint_period = contracts.role(ports::kJointState.role).period();
  return t;
}

FieldCoverage field_coverage(const ContractSet& contracts, const CellConfig& cell) {
  constexpr const char* kProperty = "manyeyes.field_coverage";
  const TopicContract& field = contracts.role(ports::kProtectiveField.role);
  const auto it = field.properties.find(kProperty);
  const std::size_t configured = cell.cameras.size();
  const std::string range = "`all`, or a number of cameras from protective_field.min_cameras (" +
                            std::to_string(cell.field.min_cameras) + ") to the cell's " + std::to_string(configured) +
                            " (" + cell.source_file + ")";
  const std::string where = field.writer.profile + " property " + kProperty;
  if (it == field.properties.end()) throw InputError(contracts.file(), where, "missing", range);
  FieldCoverage c;
  c.declared = it->second;
  if (c.declared == "all") {
    for (const auto& cam : cell.cameras) c.required.push_back(cam.id);
    c.min_cameras = configured;
    return c;
  }
  char* end = nullptr;
  const long n = std::strtol(c.declared.c_str(), &end, 10);
  if (c.declared.empty() || *end != '\0' || n < cell.field.min_cameras || n > static_cast<long>(configured))
    throw InputError(contracts.file(), where, c.declared, range);
  c.min_cameras = static_cast<std::size_t>(n);
  return c;
}

nlohmann::json separation_json(const ProtectiveSeparation& p) {
  return {{"total_m", p.total_m},
          {"s_h_m", p.s_h},
          {"s_r_m", p.s_r},
          {"s_s_m", p.s_s},
          {"c_m", p.c},
          {"z_d_m", p.z_d},
          {"z_r_m", p.z_r},
          {"human_speed_m_s", p.human_speed_m_s},
          {"robot_speed_m_s", p.robot_speed_m_s},
          {"reaction_ms", p.reaction_ms},
          {"stop_ms", p.stop_ms}};
}

}  // namespace manyeyes::dds
