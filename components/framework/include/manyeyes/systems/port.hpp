#pragma once
// A port names what a system reads or writes: a topic role of the contract, the topic it is
// published on and the message type, carried together so none of them is spelled twice.
// A Port<T> binds only to handlers of T (a wrong type does not compile) and its role is
// checked against the contract set when a system is attached to an executor (a wrong role
// fails at load, naming it). Internal ports link systems of one component in-process; they
// have no contract and never reach the bus.
#include <memory>
#include <string>
#include <string_view>

namespace manyeyes::systems {

// A heap copy of a message (a queued delivery's, the discrete-event executor's). A type whose
// copy should be less than its size (a plain camera frame: its used bytes, not 1.3 MB) gives an
// overload of its own, found by argument-dependent lookup.
template <class T>
std::shared_ptr<const T> copy_message(const T& m) {
  return std::make_shared<const T>(m);
}

template <class T>
struct Port {
  const char* role;           // the contract role (qos/manyeyes_profiles.xml); the link's name when internal
  const char* type;           // the IDL type name (the message type's name when internal)
  const char* topic_pattern;  // "{}" stands for the instance (a camera id); nullptr: internal
  bool per_instance() const {
    return topic_pattern && std::string_view(topic_pattern).find("{}") != std::string_view::npos;
  }
  bool internal() const { return topic_pattern == nullptr; }
  std::string topic(int instance = 0) const {
    if (internal()) return std::string("internal/") + role;
    std::string t = topic_pattern;
    if (const auto at = t.find("{}"); at != std::string::npos) t.replace(at, 2, std::to_string(instance));
    return t;
  }
};

}  // namespace manyeyes::systems
