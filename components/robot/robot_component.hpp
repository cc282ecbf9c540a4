#pragma once
#include <mutex>

#include "AlterCommandPubSubTypes.h"
#include "JointStatePubSubTypes.h"
#include "manyeyes/alter_controller.hpp"
#include "manyeyes/dds/component.hpp"

namespace manyeyes {

// The simulated RX-130 and its controller.
//   in:  alter_command (relative, cumulative Alters; motion completes Δf after the last one)
//   out: joint_state every trajectory cycle (the joint_state contract's period is the cycle)
class RobotComponent final : public dds::Component {
 public:
  RobotComponent(dds::Node& node, const dds::RunContext& run);
  nlohmann::json report() const override;

 private:
  void on_alter(AlterCommand& cmd, const dds::SampleMeta& meta);
  dds::Node& node_;
  mutable std::mutex mutex_;
  AlterController controller_;
  dds::Writer<JointState>& state_;
  long applied_ = 0;
};

// Δf the simulated controller uses: the cell config's override, else the contract's promise.
TimeNs motion_lag(const dds::ContractSet& contracts, const RobotConfig& robot);

}  // namespace manyeyes
