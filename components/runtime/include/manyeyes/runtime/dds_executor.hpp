#pragma once
// The DDS executor: runs systems live on the bus. Each system gets its own participant (a
// dds::Node): a reader per input port and a writer per output port, created from the
// contract profiles of their roles, a task per periodic event, and the node's listeners turn
// QoS events into alarms. The executor owns every thread: listeners deliver immediate inputs,
// the node's tasks run periodic events, and one worker per system drains its queued inputs.
// A system's handlers never run concurrently (one lock per system). A handler that throws is
// caught, alarmed (handler_failed) and the system goes on.
//
// Input families (cameras that plug in): the known instances get their readers at once; the
// node then watches discovery, and a writer of a topic of the family's pattern gets a reader
// for its instance, once the system admits it, on a joiner thread (never in a Fast DDS
// listener, where creating an entity could wait on the discovery that called it).
//
// Internal ports link the systems of one unit (one component of the cell) in-process: an
// immediate internal input runs in the publisher's thread under the reader's lock, a queued
// one goes through the reader's queue. Two systems linked both ways with immediate inputs
// would lock each other; connect() refuses that.
#include <atomic>
#include <condition_variable>
#include <deque>
#include <memory>
#include <mutex>
#include <set>
#include <string>
#include <thread>
#include <vector>

#include <nlohmann/json.hpp>

#include "manyeyes/dds/node.hpp"
#include "manyeyes/pi_mutex.hpp"
#include "manyeyes/systems/mailbox.hpp"
#include "manyeyes/systems/system.hpp"

namespace manyeyes::runtime {

class SystemNode {
 public:
  // Creates the participant and every endpoint and task the system declared. Throws
  // dds::ContractError (naming the role) when a port's role has no contract.
  SystemNode(systems::System& system, const dds::ContractSet& contracts, int domain, Clock& clock);
  ~SystemNode();
  SystemNode(const SystemNode&) = delete;
  SystemNode& operator=(const SystemNode&) = delete;

  systems::System& system() { return system_; }
  dds::Node& node() { return *node_; }
  void start();
  void stop();  // tasks joined, readers deleted, the queue worker joined: no handler runs after it
  nlohmann::json report() const;

  // Hands an internal message to `input` of this system (immediate or queued).
  void deliver_internal(const systems::InputPort& input, void* msg, TimeNs source);
  // A fault for the failure-path tests and scenarios: a handler named `what` that throws, run as
  // every handler is (under the system's lock, through System::run_guarded).
  void inject_fault(const std::string& what);

 private:
  class Context;
  // under the lock, exceptions alarmed; `control`: a control-path handler's allocation count
  struct ControlPath;
  void run(const std::string& what, const std::function<void()>& fn, ControlPath* control = nullptr);
  // The control path's handlers (realtime ticks, Delivery::control inputs): what each allocated,
  // the whole handler with its writes, after it has run for kAllocationWarmUp.
  struct ControlPath {
    std::string handler;
    TimeNs first = 0;  // its first run, on the monotonic clock
    std::atomic<long> runs{0}, counted_runs{0};
    std::atomic<std::uint64_t> allocations{0};
  };
  static constexpr TimeNs kAllocationWarmUp = 2'000'000'000;
  std::vector<std::unique_ptr<ControlPath>> control_;
  ControlPath* control_path(const std::string& handler);
  void bind_reader(const systems::InputPort& input);
  // an input family's instance: admitted by the system, then its reader made (once)
  void join(std::size_t family, int instance);
  // the families' instances that writers on the bus show up for, joined on a thread of their own
  void watch_families();
  void enqueue(const systems::InputPort& input, std::shared_ptr<const void> msg, const systems::Receipt& r);
  void drain();
  // Delivery::latest: the newest message per input, handled under the lock when it is free
  struct LatestSlot {
    const systems::InputPort* input = nullptr;
    std::mutex mutex;
    std::shared_ptr<const void> msg;
    systems::Receipt receipt;
    long superseded = 0;
  };
  LatestSlot& latest_slot(const systems::InputPort& input);
  void offer_latest(LatestSlot& slot, std::shared_ptr<const void> msg, const systems::Receipt& r);
  void handle_latest();  // under mutex_: every slot's message, once
  void drain_latest();   // takes mutex_ if it is free and handles them; the holder does otherwise
  void handle(const std::string& what, const std::function<void()>& fn);  // under mutex_, exceptions alarmed
  void write_failed(const std::string& what, const char* error);          // a write from a handler threw: alarmed

  systems::System& system_;
  std::unique_ptr<dds::Node> node_;
  std::unique_ptr<Context> context_;
  // One handler at a time. Priority inheritance: a SCHED_FIFO tick waiting for a reader's
  // handler (a normal-priority listener thread) lifts that thread until it lets go, so the
  // rest of the machine cannot keep the tick waiting behind it.
  mutable PiMutex mutex_;
  mutable std::mutex queue_mutex_;
  std::condition_variable queue_cv_;
  systems::Mailbox queue_;  // the queued inputs' (the latest ones have their slots)
  bool stopping_ = false, has_queue_ = false;
  std::thread worker_;
  std::mutex join_mutex_;
  std::condition_variable join_cv_;
  std::deque<std::string> joins_;  // topics of writers discovered, to join
  bool joins_stopping_ = false;
  std::thread joiner_;
  std::set<std::pair<std::size_t, int>> asked_;      // (family, instance) the system was asked to admit
  long handler_failures_ = 0;                        // under mutex_
  bool counting_allocations_ = false;                 // this executable's operator new counts
  std::vector<std::unique_ptr<LatestSlot>> latest_;  // made before start, by input
  std::atomic<bool> latest_pending_{false};
};

// Links the internal outputs of `unit` to the internal inputs on the same link. Throws
// std::logic_error for an internal input nothing in the unit writes, or a two-way immediate link.
void connect(const std::vector<SystemNode*>& unit);

// One node report for several systems: endpoints and tasks listed together, alarms summed,
// the systems' own figures merged into "component".
nlohmann::json merged_report(const std::vector<nlohmann::json>& reports);

}  // namespace manyeyes::runtime
