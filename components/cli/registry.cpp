#include "registry.hpp"
#include <algorithm>

#include <stdexcept>

#include "../camera_array/camera_array_component.hpp"
#include "../capture/capture_component.hpp"
#include "../commander/commander_component.hpp"
#include "../occupancy/occupancy_component.hpp"
#include "../robot/robot_component.hpp"
#include "../tracker/tracker_component.hpp"
#include "../world/world_component.hpp"

namespace manyeyes {

const std::vector<std::string>& component_names() {
  static const std::vector<std::string> names = {"world", "robot", "cameras", "occupancy", "tracker", "commander"};
  return names;
}

std::unique_ptr<dds::Component> make_component(const std::string& name, dds::Node& node, const dds::RunContext& run) {
  if (name == "world") return std::make_unique<WorldComponent>(node, run);
  if (name == "robot") return std::make_unique<RobotComponent>(node, run);
  if (name == "cameras") return std::make_unique<CameraArrayComponent>(node, run);
  if (name == "occupancy") return std::make_unique<OccupancyComponent>(node, run);
  if (name == "tracker") return std::make_unique<TrackerComponent>(node, run);
  if (name == "commander") return std::make_unique<CommanderComponent>(node, run);
  if (name == "capture") return std::make_unique<CaptureComponent>(node, run);
  std::string known;
  for (const auto& n : component_names()) known += " " + n;
  known += " capture";
  throw std::invalid_argument("unknown component '" + name + "'; known:" + known);
}

void ComponentGroup::add(const std::string& name, const dds::ContractSet& contracts, int domain, Clock& clock,
                         const dds::RunContext& run) {
  nodes_.push_back(std::make_unique<dds::Node>(name, contracts, domain, clock));
  components_.push_back(make_component(name, *nodes_.back(), run));
  names_.push_back(name);
}

void ComponentGroup::start() {
  for (auto& n : nodes_) n->start();
}

nlohmann::json ComponentGroup::report() const {
  nlohmann::json j = nlohmann::json::object();
  for (std::size_t i = 0; i < nodes_.size(); ++i) {
    j[names_[i]] = nodes_[i]->report();
    j[names_[i]]["component"] = components_[i]->report();
  }
  return j;
}

bool ComponentGroup::finished() const {
  return !components_.empty() &&
         std::all_of(components_.begin(), components_.end(), [](const auto& c) { return c && c->finished(); });
}

void ComponentGroup::halt() {
  for (auto& n : nodes_) n->stop();
}

void ComponentGroup::stop() {
  for (auto& n : nodes_) n->stop();
  components_.clear();
  nodes_.clear();
  names_.clear();
}

bool is_pipeline_component(const std::string& name) {
  return name == "occupancy" || name == "tracker" || name == "commander";
}

void InProcessCell::build(const dds::ContractSet& contracts, int domain, Clock& clock, dds::RunContext& run,
                          const dds::RunContext* pipeline) {
  for (const auto& name : component_names())
    if (name != "world")
      others_.add(name, contracts, domain, clock, pipeline && is_pipeline_component(name) ? *pipeline : run);
  run.run_start = clock.now();
  world_.add("world", contracts, domain, clock, run);
}

void InProcessCell::start() {
  world_.start();
  others_.start();
}

nlohmann::json InProcessCell::report() const {
  nlohmann::json j = world_.report();
  j.update(others_.report());
  return j;
}

void InProcessCell::halt() {
  others_.halt();
  world_.halt();
}

void InProcessCell::stop() {
  others_.stop();
  world_.stop();
}

}  // namespace manyeyes
