#include "world_system.hpp"

#include "manyeyes/dds/conversions.hpp"

namespace manyeyes {

WorldSystem::WorldSystem(const std::vector<ObjectSpec>& objects, TimeNs start, TimeNs period,
                         const IntruderSpec& intruder)
    : System("world"), world_(objects, start, intruder), truth_(declare_output(ports::kSimTruth)) {
  declare_periodic("truth", period, [this](TimeNs now) {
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
    truth_.publish(msg, now);
  });
}

}  // namespace manyeyes
