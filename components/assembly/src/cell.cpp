#include "manyeyes/assembly/cell.hpp"

#include <algorithm>
#include <stdexcept>

#include "camera_array_system.hpp"
#include "capture_component.hpp"
#include "commander_system.hpp"
#include "controller_system.hpp"
#include "occupancy_systems.hpp"
#include "tracker_system.hpp"
#include "world_system.hpp"

namespace manyeyes {

const std::vector<std::string>& component_names() {
  static const std::vector<std::string> names = {"world", "robot", "cameras", "occupancy", "tracker", "commander"};
  return names;
}

std::vector<std::unique_ptr<systems::System>> make_systems(const std::string& name, const dds::ContractSet& contracts,
                                                           const dds::RunContext& run, TimeNs start) {
  std::vector<std::unique_ptr<systems::System>> s;
  const CellConfig& cell = run.cell;
  if (name == "robot") {
    // the protective field is watched while the robot follows a track (the catch): the
    // procedures move an arm alone in a cell with no calibration or collage yet to see it by
    const bool watch_field = run.robot_follows_track && cell.field.enabled;
    s.push_back(std::make_unique<ControllerSystem>(
        cell, controller_timing(contracts, cell),
        dds::supervisor_timing(contracts, cell.robot, cell.source_file, run.robot_follows_track, watch_field),
        run.robot_follows_track, start, cell.render.seed, contracts.reactions(),
        contracts.role(ports::kSupervisorStatus.role).period(),
        watch_field ? std::optional<FieldWatch>(field_watch(contracts, cell, run.calibration_dir)) : std::nullopt));
  }
  if (name == "tracker")
    s.push_back(std::make_unique<TrackerSystem>(cell.tracker, cell.table_height_m, TrackerTiming::from(contracts)));
  if (name == "commander")
    s.push_back(std::make_unique<CommanderSystem>(cell.commander, lunge_timing(contracts, cell), cell.table_height_m,
                                                  track_acceptance(contracts, cell)));
  if (name == "world")
    s.push_back(std::make_unique<WorldSystem>(cell.objects, run.run_start,
                                              contracts.role(ports::kSimTruth.role).period(), cell.intruder));
  if (name == "cameras") {
    CameraArraySystem::Options o;
    o.camera_ids = run.camera_ids;
    o.calibration_dir = run.calibration_dir;
    s.push_back(std::make_unique<CameraArraySystem>(cell, contracts.role(ports::kCameraFrame.role).period(), o));
  }
  if (name == "occupancy") {
    s.push_back(std::make_unique<FrameSetAssembler>(cell, AssemblerTiming::from(contracts)));
    s.push_back(std::make_unique<TableBuilder>(cell, contracts.role(ports::kCameraFrame.role).period()));
    s.push_back(std::make_unique<Carver>(cell, CarverTiming::from(contracts), run.collage_dir));
  }
  return s;
}

std::unique_ptr<dds::Component> make_component(const std::string& name, dds::Node& node, const dds::RunContext& run) {
  if (name == "capture") return std::make_unique<CaptureComponent>(node, run);
  std::string known;
  for (const auto& n : component_names()) known += " " + n;
  known += " capture";
  throw std::invalid_argument("unknown component '" + name + "'; known:" + known);
}

void ComponentGroup::add(const std::string& name, const dds::ContractSet& contracts, int domain, Clock& clock,
                         const dds::RunContext& run) {
  Unit u;
  u.name = name;
  u.systems = make_systems(name, contracts, run, clock.now());
  if (u.systems.empty()) {
    u.node = std::make_unique<dds::Node>(name, contracts, domain, clock);
    u.component = make_component(name, *u.node, run);
  } else {
    std::vector<runtime::SystemNode*> nodes;
    for (auto& s : u.systems) {
      u.nodes.push_back(std::make_unique<runtime::SystemNode>(*s, contracts, domain, clock));
      nodes.push_back(u.nodes.back().get());
    }
    runtime::connect(nodes);
  }
  units_.push_back(std::move(u));
}

void ComponentGroup::start() {
  for (auto& u : units_) {
    if (u.node) u.node->start();
    for (auto& n : u.nodes) n->start();
  }
}

nlohmann::json ComponentGroup::report() const {
  nlohmann::json j = nlohmann::json::object();
  for (const auto& u : units_) {
    if (u.node) {
      j[u.name] = u.node->report();
      j[u.name]["component"] = u.component->report();
      continue;
    }
    std::vector<nlohmann::json> reports;
    for (const auto& n : u.nodes) reports.push_back(n->report());
    j[u.name] = runtime::merged_report(reports);
  }
  return j;
}

bool ComponentGroup::finished() const {
  return !units_.empty() && std::all_of(units_.begin(), units_.end(),
                                        [](const Unit& u) { return u.component && u.component->finished(); });
}

void ComponentGroup::halt() {
  for (auto& u : units_) {
    if (u.node) u.node->stop();
    for (auto& n : u.nodes) n->stop();
  }
}

void ComponentGroup::stop() {
  halt();
  for (auto& u : units_) {
    u.component.reset();
    u.node.reset();
    u.nodes.clear();  // before the systems they run
    u.systems.clear();
  }
  units_.clear();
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
