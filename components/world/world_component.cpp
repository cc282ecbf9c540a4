#include "world_component.hpp"

#include "manyeyes/dds/conversions.hpp"
#include "manyeyes/dds/topics.hpp"

namespace manyeyes {

WorldComponent::WorldComponent(dds::Node& node, const dds::RunContext& run)
    : node_(node),
      world_(run.cell.objects, run.run_start),
      truth_(node.writer<SimTruthPubSubType>(dds::topics::sim_truth(), "sim_truth")) {
  node.every("truth", node.contract("sim_truth").period(), [this](TimeNs now) {
    SimTruth msg;
    msg.stamp_ns(static_cast<unsigned long long>(now));
    for (const auto& o : world_.at(now)) {
      TruthObject t;
      t.id(static_cast<uint32_t>(o.id));
      t.position_m(dds::to_array(o.position));
      t.velocity_m_s(dds::to_array(o.velocity));
      t.radius_m(o.radius_m);
      t.height_m(o.height_m);
      msg.objects().push_back(t);
    }
    truth_.write(msg, now);
  });
}

}  // namespace manyeyes
