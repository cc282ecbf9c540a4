#pragma once
// The cell, described once: which systems make up each component, which ports they bind on
// which topics, and which participants they get. The DDS executor runs it live
// (ComponentGroup, InProcessCell); the discrete-event executor runs the same systems stepped
// (pipeline.hpp).
#include <memory>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "manyeyes/dds/component.hpp"
#include "manyeyes/dds/node.hpp"
#include "manyeyes/runtime/dds_executor.hpp"
#include "manyeyes/systems/system.hpp"

namespace manyeyes {

// The workcell's components by name, in start order.
const std::vector<std::string>& component_names();
// The systems of a component, or an empty list for a component that is still a DDS component
// of its own (make_component). `start`: the run's first instant (the controller's first cycle).
std::vector<std::unique_ptr<systems::System>> make_systems(const std::string& name, const dds::ContractSet& contracts,
                                                           const dds::RunContext& run, TimeNs start);
// Builds a DDS component on its node; throws std::invalid_argument for an unknown name.
std::unique_ptr<dds::Component> make_component(const std::string& name, dds::Node& node, const dds::RunContext& run);

// Components of one process, each system on its own node (participant), started and stopped
// together by the DDS executor.
class ComponentGroup {
 public:
  void add(const std::string& name, const dds::ContractSet& contracts, int domain, Clock& clock,
           const dds::RunContext& run);
  void start();
  // Per component: its nodes' endpoints, tasks and alarms, and the component's own figures.
  nlohmann::json report() const;
  bool finished() const;  // every component has finished (Component::finished)
  // Stops every node (tasks joined, readers deleted, alarms flushed) and keeps them: report()
  // then counts exactly what was published.
  void halt();
  void stop();  // no callbacks after this; the components and nodes are destroyed
  ~ComponentGroup() { stop(); }

 private:
  struct Unit {
    std::string name;
    std::vector<std::unique_ptr<systems::System>> systems;
    std::vector<std::unique_ptr<runtime::SystemNode>> nodes;
    std::unique_ptr<dds::Node> node;  // a DDS component's
    std::unique_ptr<dds::Component> component;
  };
  std::vector<Unit> units_;
};

// A whole simulated cell in one process: every component of component_names(). The world is
// built last, in its own group, and its belt starts (run.run_start, set by build) only once the
// others are built: building the renderers and participants takes 0.7-3 s on a small machine,
// and the object must not move meanwhile. It starts first, so the cameras see it from their
// first frame.
class InProcessCell {
 public:
  // `pipeline` (optional): the context of the occupancy builder, tracker and commander, when
  // they get a config of their own.
  void build(const dds::ContractSet& contracts, int domain, Clock& clock, dds::RunContext& run,
             const dds::RunContext* pipeline = nullptr);
  void start();
  nlohmann::json report() const;
  void halt();  // as ComponentGroup::halt
  void stop();

 private:
  ComponentGroup world_, others_;
};

// The components that turn measurements into commands (everything but the simulated cell).
bool is_pipeline_component(const std::string& name);

}  // namespace manyeyes
