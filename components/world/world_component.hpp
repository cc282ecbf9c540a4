#pragma once
#include "SimTruthPubSubTypes.h"
#include "manyeyes/dds/component.hpp"
#include "manyeyes/world_model.hpp"

namespace manyeyes {

// The simulated world: publishes the objects' ground truth every sim_truth period.
//   out: sim_truth
class WorldComponent final : public dds::Component {
 public:
  WorldComponent(dds::Node& node, const dds::RunContext& run);

 private:
  dds::Node& node_;
  WorldModel world_;
  dds::Writer<SimTruth>& truth_;
};

}  // namespace manyeyes
