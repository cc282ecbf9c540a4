#pragma once
#include <mutex>
#include <optional>

#include "AlterCommandPubSubTypes.h"
#include "JointStatePubSubTypes.h"
#include "TrackedObjectPubSubTypes.h"
#include "manyeyes/commander_logic.hpp"
#include "manyeyes/dds/component.hpp"

namespace manyeyes {

// The robot-command writer: follows, then lunges (eqs. 3.1-3.7), one Alter every Δc (the
// alter_command contract's period), Δf from the same contract.
//   in:  tracked_object, joint_state (the controller's goal to start from)
//   out: alter_command
class CommanderComponent final : public dds::Component {
 public:
  CommanderComponent(dds::Node& node, const dds::RunContext& run);
  nlohmann::json report() const override;

 private:
  void tick(TimeNs now);
  dds::Node& node_;
  mutable std::mutex mutex_;
  CommanderLogic logic_;
  std::optional<TrackEstimate> pending_track_;
  std::optional<Vec3> start_goal_;
  dds::Writer<AlterCommand>& out_;
  std::uint64_t sequence_ = 0;
  long constraint_violations_ = 0, replans_ = 0;
  TimeNs hold_start_ = 0;
};

LungeTiming lunge_timing(const dds::ContractSet& contracts, const RobotConfig& robot);

}  // namespace manyeyes
