#pragma once
#include "manyeyes/dds/contracts.hpp"
#include "manyeyes/systems/ports.hpp"
#include "manyeyes/systems/system.hpp"
#include "manyeyes/world_model.hpp"

namespace manyeyes {

// The simulated world: publishes the objects' ground truth every sim_truth period.
//   out: sim_truth
class WorldSystem final : public systems::System {
 public:
  // `start`: the world's t = 0 (the belt starts then); `period`: the sim_truth contract's;
  // `intruder`: one comes in (its id is kIntruderId) when set.
  WorldSystem(const std::vector<ObjectSpec>& objects, TimeNs start, TimeNs period, const IntruderSpec& intruder = {});
  const WorldModel& world() const { return world_; }

 private:
  WorldModel world_;
  systems::Output<SimTruth> truth_;
};

}  // namespace manyeyes
