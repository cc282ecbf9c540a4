#pragma once
// How messages wait for a system's handler, the one policy of both executors (system.hpp's
// Delivery): a kQueued input keeps at most `depth` messages waiting, and when one more comes
// the oldest of that input is dropped (counted per topic; the executor alarms it with the
// input's drop_alarm); a kLatest input keeps one, and one replaced before it was handled is
// counted superseded (not alarmed: a newer state supersedes it). Not thread-safe: the executor
// holds its own lock around it. Queued messages are taken in arrival order, then each latest
// input's one.
#include <deque>
#include <map>
#include <memory>
#include <optional>
#include <string>

#include "manyeyes/systems/system.hpp"

namespace manyeyes::systems {

struct Waiting {
  const InputPort* input = nullptr;
  std::shared_ptr<const void> msg;
  Receipt receipt;
};

class Mailbox {
 public:
  struct Offered {
    bool dropped = false;     // a queued input was full: its oldest message went
    bool superseded = false;  // a latest input's waiting message was replaced
  };
  // `input` is queued or latest (an immediate input never waits: std::logic_error).
  Offered offer(const InputPort& input, std::shared_ptr<const void> msg, const Receipt& r);
  std::optional<Waiting> take();
  bool empty() const { return queue_.empty() && waiting_latest_ == 0; }
  void clear();
  const std::map<std::string, long>& dropped() const { return dropped_; }
  const std::map<std::string, long>& superseded() const { return superseded_; }
  // The drop alarm's kind and detail, as both executors raise it.
  static const char* drop_kind(const InputPort& input);
  static std::string drop_detail(const std::string& system, const InputPort& input);

 private:
  std::deque<Waiting> queue_;
  std::map<const InputPort*, Waiting> latest_;  // the waiting message (msg null: none)
  std::size_t waiting_latest_ = 0;
  std::map<std::string, long> dropped_, superseded_;
};

}  // namespace manyeyes::systems
