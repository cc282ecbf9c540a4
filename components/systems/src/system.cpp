#include "manyeyes/systems/system.hpp"

namespace manyeyes::systems {

void System::declare_periodic(std::string name, TimeNs period, std::function<void(TimeNs)> handler,
                              EventPriority priority) {
  if (period <= 0)
    throw std::invalid_argument(name_ + ": periodic event " + name + " needs a period > 0, got " +
                                std::to_string(period) + " ns");
  events_.push_back({std::move(name), period, priority, std::move(handler)});
}

void System::raise(dds::AlarmKind kind, const std::string& topic, double measured, double contract,
                   const std::string& detail) {
  if (!alarms_.count(kind.name))
    throw std::logic_error(name_ + " raised alarm kind " + kind.name + " it never declared");
  if (!context_) throw std::logic_error(name_ + " raised " + kind.name + " with no executor attached");
  context_->raise(kind, topic, measured, contract, detail);
}

TimeNs System::now() const {
  if (!context_) throw std::logic_error(name_ + " asked for the time with no executor attached");
  return context_->now();
}

}  // namespace manyeyes::systems
