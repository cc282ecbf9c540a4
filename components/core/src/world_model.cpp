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

bool LampSchedule::lit(TimeNs t) const {
  if (mode != Mode::kBlink) return mode == Mode::kOn;
  if (half_period <= 0 || t < origin) return false;
  return ((t - origin) / half_period) % 2 == 0;
}

bool LampSchedule::steady(TimeNs t, TimeNs guard) const {
  if (mode != Mode::kBlink) return true;
  if (half_period <= 0) return false;
  if (t < origin) return origin - t >= guard;
  const TimeNs phase = (t - origin) % half_period;
  return phase >= guard && half_period - phase >= guard;
}

}  // namespace manyeyes
