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

std::optional<int> InputFamily::instance_of(const std::string& topic) const {
  const auto at = pattern.find("{}");
  if (at == std::string::npos) return std::nullopt;
  const std::string head = pattern.substr(0, at), tail = pattern.substr(at + 2);
  if (topic.size() <= head.size() + tail.size() || topic.compare(0, head.size(), head) != 0 ||
      topic.compare(topic.size() - tail.size(), tail.size(), tail) != 0)
    return std::nullopt;
  const std::string digits = topic.substr(head.size(), topic.size() - head.size() - tail.size());
  if (digits.size() > 6 || digits.find_first_not_of("0123456789") != std::string::npos) return std::nullopt;
  if (digits.size() > 1 && digits[0] == '0') return std::nullopt;  // one spelling per instance
  return std::stoi(digits);
}

std::string InputFamily::topic(int instance) const {
  std::string t = pattern;
  t.replace(t.find("{}"), 2, std::to_string(instance));
  return t;
}

const InputPort& System::join_family(std::size_t family, int instance) {
  if (family >= families_.size()) throw std::logic_error(name_ + ": no input family " + std::to_string(family));
  if (!joined_index_.insert({family, instance}).second)
    throw std::logic_error(name_ + ": " + families_[family].topic(instance) + " joined twice");
  const InputFamily& f = families_[family];
  InputPort in;
  in.role = f.role;
  in.type = f.type;
  in.topic = f.topic(instance);
  in.delivery = f.delivery;
  in.deliver = [deliver = f.deliver, instance](const void* m, const Receipt& r) { deliver(instance, m, r); };
  in.copy = f.copy;
  joined_.push_back(std::move(in));
  return joined_.back();
}

bool System::joined(std::size_t family, int instance) const { return joined_index_.count({family, instance}) > 0; }

std::string System::describe_writer(std::uint64_t writer) const {
  if (!context_) throw std::logic_error(name_ + " asked about a writer with no executor attached");
  return context_->describe_writer(writer);
}

bool System::writer_matched(const std::string& topic, std::uint64_t writer) const {
  if (!context_) throw std::logic_error(name_ + " asked about a writer with no executor attached");
  return context_->writer_matched(topic, writer);
}

std::string System::run_guarded(const std::string& what, const std::function<void()>& fn) noexcept {
  std::string failure;
  try {
    fn();
    return {};
  } catch (const std::exception& e) {
    failure = e.what();
  } catch (...) {
    failure = "an exception that is not a std::exception";
  }
  std::string detail;
  TimeNs at = 0;
  try {
    detail = name_ + " (" + what + "): " + failure;
    if (context_) {
      at = context_->now();
      context_->raise(dds::alarm_kind::kHandlerFailed, what, 1, 0, detail);
    }
  } catch (...) {  // the alarm could not be raised: the safe state is entered all the same
  }
  enter_safe_state(detail.empty() ? failure : detail, at);
  return detail.empty() ? failure : detail;
}

TimeNs System::now() const {
  if (!context_) throw std::logic_error(name_ + " asked for the time with no executor attached");
  return context_->now();
}

}  // namespace manyeyes::systems
