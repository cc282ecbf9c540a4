#pragma once
#include <deque>
#include <optional>
#include <utility>
#include <vector>

#include "manyeyes/cell_config.hpp"
#include "manyeyes/commander_logic.hpp"
#include "manyeyes/dds/contracts.hpp"
#include "manyeyes/systems/ports.hpp"
#include "manyeyes/systems/system.hpp"

namespace manyeyes {

struct CommanderReport {
  std::uint64_t alters_sent = 0;
  long replans = 0, constraint_violations = 0, lunges_deferred = 0;
  CommandPhase phase = CommandPhase::kWaiting;
  std::vector<std::pair<TimeNs, CommandPhase>> phase_changes;  // at the Δc tick that changed it
  TimeNs lunge_start = 0, hold_start = 0;
  double impact_sigma_mm = 0;
  Vec3 commanded = Vec3::Zero();  // where the Alters sent so far put the bowl
  nlohmann::json to_json() const;
};

// Δc, Δf and d of the lunge: Δc the alter_command period, Δf the robot's promise in the same
// contract, d the largest Alter step of the config.
LungeTiming lunge_timing(const dds::ContractSet& contracts, const RobotConfig& robot);

// The robot-command writer: follows, then lunges (eqs. 3.1-3.7), one Alter every Δc.
//   in:  tracked_object, joint_state (the controller's goal to start from)
//   out: alter_command every Δc
class CommanderSystem final : public systems::System {
 public:
  // `timing`: the lunge's Δc, Δf and d (lunge_timing(), or an experiment's own); Alters go
  // out every timing.dc_s.
  CommanderSystem(const CommanderConfig& config, const LungeTiming& timing, double table_height_m);
  CommanderReport typed_report() const;
  nlohmann::json report() const override { return typed_report().to_json(); }
  const CommanderLogic& logic() const { return logic_; }

 private:
  void tick(TimeNs now);  // Δc
  CommanderLogic logic_;
  std::deque<std::pair<TimeNs, TrackEstimate>> arrived_;  // received (reception, estimate), not yet due
  std::optional<TrackEstimate> pending_track_;
  std::optional<Vec3> start_goal_;
  systems::Output<AlterCommand> out_;
  std::uint64_t sequence_ = 0;
  long constraint_violations_ = 0, replans_ = 0;
  TimeNs hold_start_ = 0;
  std::vector<std::pair<TimeNs, CommandPhase>> phase_changes_;
};

}  // namespace manyeyes
