#pragma once
// The robot's limits that join the cell config to the contracts: d against the controller
// model's tool speed at Δc, and the supervisor's timing (supervisor.hpp), every figure from
// the contract of the input it watches.
#include <nlohmann/json.hpp>

#include "manyeyes/cell_config.hpp"
#include "manyeyes/dds/contracts.hpp"
#include "manyeyes/separation.hpp"
#include "manyeyes/supervisor.hpp"

namespace manyeyes::dds {

// d, the largest Alter step: throws InputError naming the cell file and field when it exceeds
// what the controller model allows, robot.max_tool_speed_m_s per Alter period Δc.
double alter_step(const ContractSet& contracts, const CellConfig& cell);

// Δf the simulated controller uses: the cell config's override, else the contract's promise.
TimeNs motion_lag(const ContractSet& contracts, const RobotConfig& robot);
// The upper end of Δf's range (alter_controller.hpp: Δf ± S/2).
TimeNs motion_lag_max(const ContractSet& contracts, const RobotConfig& robot);

// watch_track: whether the supervisor needs the track (the catch) or not (a procedure).
// `cell_file` is named in errors.
SupervisorTiming supervisor_timing(const ContractSet& contracts, const RobotConfig& robot, const std::string& cell_file,
                                   bool watch_track, bool watch_field = false);

// The separation distance's timing (separation.hpp): Δs, the protective field's budget, Δc,
// Δf_max, t_acc and the joint_state period, from the contracts and the robot's config.
SeparationTiming separation_timing(const ContractSet& contracts, const RobotConfig& robot,
                                   const std::string& cell_file);
// What a protective field must have been carved from before it renews the robot's lease on it:
// the protective_field writer's manyeyes.field_coverage, `all` (every camera of the cell
// config, by id; the robot narrows it to the calibrated ones, field_watch) or a number of
// cameras from protective_field.min_cameras to the config's count. Throws InputError naming the contract file, the property, its value and that range.
// Whatever the requirement, space that only a camera which did not carve could have cleared
// counts as occupied (ProtectiveField.cameras_unseen).
struct FieldCoverage {
  std::string declared;         // the property's value
  std::vector<int> required;    // `all`: these ids must all have carved
  std::size_t min_cameras = 0;  // at least this many must have carved
};
FieldCoverage field_coverage(const ContractSet& contracts, const CellConfig& cell);

// S_p and its terms as the reports write them (docs/run-report.md, safety.intrusion): total_m,
// s_h_m .. z_r_m, human_speed_m_s, robot_speed_m_s, reaction_ms, stop_ms.
nlohmann::json separation_json(const ProtectiveSeparation& p);

}  // namespace manyeyes::dds
