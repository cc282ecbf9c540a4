#pragma once
// Runs an assembly of systems on a simulated clock, one event at a time, with no threads:
// each periodic event on its grid (multiples of its period since the epoch, as live), each
// message delivered to every input on its topic after the delay the transport model gives it.
// Events at one instant run in this order: message deliveries first (in publication order),
// so a tick sees everything that has arrived by its time; then what waits in the systems'
// mailboxes (queued and latest inputs, the policy the DDS executor shares: mailbox.hpp), each
// system's in arrival order; then periodic events, in the order the systems were added and
// their events declared. Handlers take no simulated time, so a queued input drops and a latest
// one supersedes only what arrives at one instant beyond its depth. Every handler and tick runs
// through System::run_guarded, as live: what one throws is alarmed (handler_failed) and takes
// its system to its safe state. The same assembly, inputs and model give the same run, event
// for event.
#include <cstdint>
#include <functional>
#include <map>
#include <memory>
#include <optional>
#include <queue>
#include <set>
#include <string>
#include <vector>

#include "manyeyes/systems/mailbox.hpp"
#include "manyeyes/systems/system.hpp"

namespace manyeyes::systems {

class DiscreteEventExecutor {
 public:
  // When a message published on `topic` at `published` reaches its readers; nullopt: it never
  // does (counted per topic in lost()). The default delivers at once.
  using Transport = std::function<std::optional<TimeNs>(const std::string& topic, const void* msg, TimeNs published)>;
  // Sees every message published on a topic (for a run's record), at its publication.
  using Tap = std::function<void(const void* msg, TimeNs published)>;

  explicit DiscreteEventExecutor(TimeNs start);
  ~DiscreteEventExecutor();
  DiscreteEventExecutor(const DiscreteEventExecutor&) = delete;
  DiscreteEventExecutor& operator=(const DiscreteEventExecutor&) = delete;

  // Systems are added before the first event runs; the executor does not own them. Throws
  // std::invalid_argument when an input and an output on one topic disagree on its type.
  void add(System& system);
  void set_transport(Transport transport) { transport_ = std::move(transport); }
  void tap(const std::string& topic, Tap tap) { taps_[topic].push_back(std::move(tap)); }

  // A message from outside the assembly (a recording, a test) on `port`, delivered at `at`.
  // `writer` names who wrote it (Receipt::writer; 0: the executor's "outside").
  template <class T>
  void inject(const Port<T>& port, int instance, const T& msg, TimeNs source, TimeNs at, std::uint64_t writer = 0) {
    inject_copy(port.topic(instance), port.type, copy_message(msg), source, at, writer);
  }
  // From now on that writer is no longer matched (a process that ended, its lease run out).
  void writer_gone(std::uint64_t writer) { gone_.insert(writer); }
  // A fault for the failure-path tests and scenarios: at `at`, a handler of `system` named
  // `what` that throws, run as every handler is (System::run_guarded).
  void inject_fault(System& system, TimeNs at, const std::string& what);
  // What waited for `system`'s queued and latest inputs and was dropped or superseded, by topic.
  const Mailbox& mailbox(const System& system) const;

  // Runs every event due at or before t, then sets the clock to t.
  void run_until(TimeNs t);
  TimeNs now() const { return now_; }
  std::uint64_t events_run() const { return events_run_; }

  // Per topic: messages the transport model never delivered.
  const std::map<std::string, long>& lost() const { return lost_; }
  // Per system: its alarms, kind -> events.
  std::map<std::string, long> alarm_counts(const System& system) const;
  // Every alarm raised, in order (a stepped run's alarm log).
  struct RaisedAlarm {
    std::string system, kind, topic, detail;
    double measured = 0, contract = 0;
    TimeNs stamp = 0;
  };
  const std::vector<RaisedAlarm>& alarm_log() const { return alarm_log_; }

 private:
  struct Event {
    TimeNs t;
    int klass;          // 0 message delivery, 1 a mailbox's drain, 2 periodic event
    std::size_t order;  // periodic: the event's index in declaration order across systems
    std::uint64_t seq;  // ties: first scheduled, first run
    std::function<void()> fire;
  };
  struct Later {
    bool operator()(const Event& a, const Event& b) const;
  };
  class Context;
  void inject_copy(const std::string& topic, const std::string& type, std::shared_ptr<const void> msg, TimeNs source,
                   TimeNs at, std::uint64_t writer);
  // the readers of a topic, joining the families of the pattern that admit its instance
  const std::vector<const InputPort*>* readers_of(const std::string& topic);
  void publish(const OutputPort& port, void* msg, TimeNs source);
  void deliver(const std::string& topic, std::shared_ptr<const void> msg, TimeNs source, TimeNs at,
               std::uint64_t writer);
  void schedule_periodic(System& s, const PeriodicEvent& e, std::size_t order, TimeNs t);
  void check_type(const std::string& topic, const std::string& type, const std::string& who);

  TimeNs now_;
  bool started_ = false;
  std::uint64_t seq_ = 0, events_run_ = 0;
  std::size_t periodic_order_ = 0;
  std::priority_queue<Event, std::vector<Event>, Later> queue_;
  std::vector<System*> systems_;
  std::vector<std::unique_ptr<Context>> contexts_;
  std::map<std::string, std::vector<const InputPort*>> readers_;  // topic -> inputs
  std::map<std::string, std::string> types_;                      // topic -> type
  std::map<std::string, std::vector<Tap>> taps_;
  std::map<std::string, long> lost_;
  std::set<std::pair<System*, std::string>> asked_;  // (system, topic) families were asked about
  std::set<std::uint64_t> gone_;
  std::vector<RaisedAlarm> alarm_log_;
  Transport transport_;
  std::map<const InputPort*, System*> owner_;
  std::map<const System*, Mailbox> mailboxes_;
  std::set<std::pair<const System*, TimeNs>> drains_;  // scheduled: one per system and instant
  void add_reader(System& s, const InputPort& in);
  void drain(System& s);
};

}  // namespace manyeyes::systems
