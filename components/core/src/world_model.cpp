#include "manyeyes/world_model.hpp"

namespace manyeyes {

std::vector<ObjectState> WorldModel::at(TimeNs t) const {
  std::vector<ObjectState> out;
  const double dt = ns_to_s(t - start_);
  for (std::size_t i = 0; i < objects_.size(); ++i) {
    const auto& o = objects_[i];
    out.push_back({static_cast<int>(i), o.start + o.velocity * dt, o.velocity, o.radius_m, o.height_m, o.brightness});
  }
  return out;
}

}  // namespace manyeyes
