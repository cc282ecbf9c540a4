#pragma once
// The simulated world: objects moving in straight lines at constant speed on the table (the
// seed's belt-dragged cylinder). Pure: state is a function of time since the run started.
#include <vector>

#include "manyeyes/cell_config.hpp"
#include "manyeyes/time.hpp"

namespace manyeyes {

struct ObjectState {
  int id = 0;
  Vec3 position = Vec3::Zero();  // base centre
  Vec3 velocity = Vec3::Zero();
  double radius_m = 0;
  double height_m = 0;
  double brightness = 0;
};

class WorldModel {
 public:
  WorldModel(std::vector<ObjectSpec> objects, TimeNs start) : objects_(std::move(objects)), start_(start) {}
  std::vector<ObjectState> at(TimeNs t) const;
  TimeNs start() const { return start_; }

 private:
  std::vector<ObjectSpec> objects_;
  TimeNs start_;
};

}  // namespace manyeyes
