#pragma once
#include <memory>
#include <string>
#include <vector>

#include "manyeyes/dds/component.hpp"

namespace manyeyes {

// The workcell's components by name, in start order.
const std::vector<std::string>& component_names();
// Builds a component on its node; throws std::invalid_argument for an unknown name.
std::unique_ptr<dds::Component> make_component(const std::string& name, dds::Node& node, const dds::RunContext& run);

}  // namespace manyeyes
