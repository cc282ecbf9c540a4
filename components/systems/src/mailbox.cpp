#include "manyeyes/systems/mailbox.hpp"

#include <stdexcept>

namespace manyeyes::systems {

Mailbox::Offered Mailbox::offer(const InputPort& input, std::shared_ptr<const void> msg, const Receipt& r) {
  Offered o;
  switch (input.delivery.mode) {
    case Delivery::kQueued: {
      std::size_t same = 0;
      for (const auto& w : queue_) same += w.input == &input;
      if (same >= input.delivery.depth) {
        for (auto it = queue_.begin(); it != queue_.end(); ++it)
          if (it->input == &input) {
            queue_.erase(it);
            break;
          }
        ++dropped_[input.topic];
        o.dropped = true;
      }
      queue_.push_back({&input, std::move(msg), r});
      return o;
    }
    case Delivery::kLatest: {
      Waiting& w = latest_[&input];
      if (w.msg) {
        ++superseded_[input.topic];
        o.superseded = true;
      } else {
        ++waiting_latest_;
      }
      w = {&input, std::move(msg), r};
      return o;
    }
    case Delivery::kImmediate:
      break;
  }
  throw std::logic_error("input " + input.topic + " is delivered at once: it never waits in a mailbox");
}

std::optional<Waiting> Mailbox::take() {
  if (!queue_.empty()) {
    Waiting w = std::move(queue_.front());
    queue_.pop_front();
    return w;
  }
  for (auto& [input, w] : latest_)
    if (w.msg) {
      Waiting out = std::move(w);
      w.msg.reset();
      --waiting_latest_;
      return out;
    }
  return std::nullopt;
}

void Mailbox::clear() {
  queue_.clear();
  for (auto& [input, w] : latest_) w.msg.reset();
  waiting_latest_ = 0;
}

const char* Mailbox::drop_kind(const InputPort& input) {
  return input.delivery.drop_alarm ? input.delivery.drop_alarm : dds::alarm_kind::kInputDropped.name;
}

std::string Mailbox::drop_detail(const std::string& system, const InputPort& input) {
  return system + " is behind: the oldest message on " + input.topic + " was dropped";
}

}  // namespace manyeyes::systems
