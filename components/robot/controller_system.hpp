#pragma once
#include "manyeyes/alter_controller.hpp"
#include "manyeyes/cell_config.hpp"
#include "manyeyes/dds/contracts.hpp"
#include "manyeyes/systems/ports.hpp"
#include "manyeyes/systems/system.hpp"

namespace manyeyes {

struct ControllerReport {
  long alters_applied = 0;
  std::uint64_t alters_rejected = 0, alters_lost = 0, alters_bunched = 0;
  double pipeline_delay_ms = 0, delay_jitter_ms = 0;
  nlohmann::json to_json() const;
};

// Δf the simulated controller uses: the cell config's override, else the contract's promise.
TimeNs motion_lag(const dds::ContractSet& contracts, const RobotConfig& robot);

// The timing of the simulated controller: its trajectory cycle is the joint_state period, Δf
// comes from motion_lag(), the spread from the config (one cycle when unset). Throws
// InputError naming the file and field when Δf or the spread leave the model no room.
struct ControllerTiming {
  TimeNs cycle = 0, motion_lag = 0, spread = 0;
};
ControllerTiming controller_timing(const dds::ContractSet& contracts, const CellConfig& cell);

// The simulated RX-130 and its controller.
//   in:  alter_command (relative, cumulative Alters; motion completes Δf after the last one)
//   out: joint_state every trajectory cycle
class ControllerSystem final : public systems::System {
 public:
  // `start`: the controller's first cycle (a multiple of the cycle, on the epoch grid); `seed`
  // draws the per-cycle spread of Δf (alter_controller.hpp).
  ControllerSystem(const CellConfig& cell, const ControllerTiming& timing, TimeNs start, unsigned seed);
  ControllerReport typed_report() const;
  nlohmann::json report() const override { return typed_report().to_json(); }
  const AlterController& controller() const { return controller_; }

 private:
  void cycle(TimeNs now);
  AlterController controller_;
  systems::Output<JointState> state_;
  long applied_ = 0;
};

}  // namespace manyeyes
