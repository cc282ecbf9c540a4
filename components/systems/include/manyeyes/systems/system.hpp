#pragma once
// A system is a component's logic as a plain class (Drake's LeafSystem is the example): its
// constructor declares its typed input and output ports, its periodic events with periods
// read from the contracts, and the alarms it may raise. It holds no DDS entity, no thread and
// no clock. An executor runs it: the DDS executor (runtime/) live on the bus, the
// discrete-event executor (discrete_event_executor.hpp) on a simulated clock. Both call a
// system's handlers one at a time, never concurrently, so a system needs no lock of its own.
#include <atomic>
#include <cstdint>
#include <deque>
#include <functional>
#include <memory>
#include <optional>
#include <set>
#include <stdexcept>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "manyeyes/dds/alarm_book.hpp"
#include "manyeyes/systems/port.hpp"
#include "manyeyes/time.hpp"

namespace manyeyes::systems {

// When a message was stamped by its writer and when this input received it.
struct Receipt {
  TimeNs source = 0;
  TimeNs reception = 0;
  std::uint64_t writer = 0;  // who wrote it, stable for that writer's life (0: unknown)
  double latency_ms() const { return ns_to_ms(reception - source); }
};

// What an executor lends a running system: the time and the alarm bus.
class SystemContext {
 public:
  virtual ~SystemContext() = default;
  virtual TimeNs now() const = 0;
  virtual void raise(dds::AlarmKind kind, const std::string& topic, double measured, double contract,
                     const std::string& detail) = 0;
  // A writer (Receipt::writer) in words, for an alarm: its participant, host and GUID live.
  virtual std::string describe_writer(std::uint64_t writer) const = 0;
  // Whether that writer is still matched with this system's reader of `topic` (live: until its
  // liveliness lease runs out after it stops).
  virtual bool writer_matched(const std::string& topic, std::uint64_t writer) const = 0;
};

// How an input's messages reach its handler. kImmediate: as they arrive (live: on the DDS
// listener's thread). kQueued: through a bounded queue the executor drains on a thread of its
// own for this system, so slow work (a carve, a voxel table) never blocks a listener; when the
// queue is full the oldest message is dropped, counted and alarmed with `drop_alarm`.
struct Delivery {
  enum Mode { kImmediate, kQueued, kLatest } mode = kImmediate;
  std::size_t depth = 0;
  const char* drop_alarm = nullptr;  // an alarm kind's name (dds::alarm_kind)
  // On the control path (the Alters and what the robot's supervisor runs on): delivered at
  // once, and the executor counts what its handler allocates once warm (it must be nothing).
  bool control_path = false;
  static Delivery immediate() { return {}; }
  static Delivery control() {
    Delivery d;
    d.control_path = true;
    return d;
  }
  static Delivery queued(std::size_t depth, dds::AlarmKind drop) { return {kQueued, depth, drop.name}; }
  // kLatest, for a state the system only needs the newest of (a joint state, the truth): the
  // message is kept in a slot of its own and handled as soon as the system's lock is free, by
  // the thread that frees it if it is held. A listener never waits for a long handler, so a
  // SCHED_FIFO writer whose intraprocess delivery runs this system's reader is not held up by
  // the system's own tick (the camera array rendering). A message replaced before it was
  // handled is counted (`inputs_superseded`), not alarmed: a newer state supersedes it.
  static Delivery latest() { return {kLatest, 1, nullptr}; }
};

struct InputPort {
  std::string role, type, topic;
  bool internal = false;
  Delivery delivery;
  std::function<void(const void*, const Receipt&)> deliver;  // type-erased handler
  // a heap copy of a message of the port's type (for a queued delivery)
  std::function<std::shared_ptr<const void>(const void*)> copy;
};

// Inputs of one port's pattern whose instances are not all known in advance (cameras that plug
// in): the executor binds the known instances at once and, live, every instance a writer of
// the pattern shows up for on the bus, once the system admits it. admit runs under the
// system's lock; a refused instance is not asked about again.
struct InputFamily {
  std::string role, type, pattern;  // pattern: the port's topic pattern ("{}": the instance)
  Delivery delivery;
  std::vector<int> known;
  std::function<bool(int instance)> admit;
  std::function<void(int instance, const void*, const Receipt&)> deliver;
  std::function<std::shared_ptr<const void>(const void*)> copy;
  // The instance a topic of this pattern names (digits only, at most 6), or nothing.
  std::optional<int> instance_of(const std::string& topic) const;
  std::string topic(int instance) const;
};

struct OutputPort {
  std::string role, type, topic;
  bool internal = false;
  std::atomic<long> published{0};  // a system may publish from its own worker pool
  // set by the executor: hands the message (of the port's type) on, stamped `source`
  std::function<void(void*, TimeNs source)> sink;
  // a heap copy of a message of the port's type (the discrete-event executor keeps these)
  std::function<std::shared_ptr<const void>(const void*)> copy;
  // set by an executor that can lend a message to fill in place (a DDS loan): one, or nullptr
  // when it will not; and the hand-back of one that was not published
  std::function<void*()> lend;
  std::function<void(void*)> unlend;
};

template <class T>
class Output;

// A message to fill in place and publish (Output::lend): the executor's when it lends one (a
// Fast DDS loan in the writer's shared segment), else the system's own `fallback`. Handed back
// to the executor if it goes out of scope unpublished (an exception while it was filled).
template <class T>
class Lent {
 public:
  Lent(const Lent&) = delete;
  Lent& operator=(const Lent&) = delete;
  Lent(Lent&& o) noexcept : port_(o.port_), msg_(o.msg_), loaned_(o.loaned_) { o.loaned_ = false; }
  ~Lent() {
    if (loaned_) port_->unlend(msg_);
  }
  T& operator*() const { return *msg_; }
  T* operator->() const { return msg_; }

 private:
  friend class Output<T>;
  Lent(OutputPort& port, T& fallback) : port_(&port), msg_(&fallback) {
    if (void* p = port.lend ? port.lend() : nullptr) {
      msg_ = static_cast<T*>(p);
      loaned_ = true;
    }
  }
  OutputPort* port_;
  T* msg_;
  bool loaned_ = false;
};

enum class EventPriority { kNormal, kRealtime };

struct PeriodicEvent {
  std::string name;
  TimeNs period = 0;  // ticks fall on multiples of it since the epoch
  EventPriority priority = EventPriority::kNormal;
  std::function<void(TimeNs)> handler;
};

// A typed output: publish() hands the message to whatever the executor bound.
template <class T>
class Output {
 public:
  explicit Output(OutputPort& port) : port_(&port) {}
  // source 0: now. Throws std::logic_error when no executor is attached.
  void publish(T& msg, TimeNs source = 0) {
    if (!port_->sink) throw std::logic_error("output " + port_->topic + " published before an executor attached it");
    ++port_->published;
    port_->sink(&msg, source);
  }
  // A message to fill in place, then publish(lent): see Lent.
  Lent<T> lend(T& fallback) { return Lent<T>(*port_, fallback); }
  void publish(Lent<T>& msg, TimeNs source = 0) {
    msg.loaned_ = false;  // the sink hands a loan on (or back, if the write fails)
    publish(*msg, source);
  }
  const std::string& topic() const { return port_->topic; }

 private:
  OutputPort* port_;
};

class System {
 public:
  explicit System(std::string name) : name_(std::move(name)) {}
  virtual ~System() = default;
  System(const System&) = delete;
  System& operator=(const System&) = delete;

  const std::string& name() const { return name_; }
  const std::vector<InputPort>& inputs() const { return inputs_; }
  const std::vector<InputFamily>& input_families() const { return families_; }
  // An executor binds instance `instance` of family `family`: the input port it reads it
  // through (stable for the system's life). Throws std::logic_error when already joined.
  const InputPort& join_family(std::size_t family, int instance);
  bool joined(std::size_t family, int instance) const;
  std::vector<std::unique_ptr<OutputPort>>& outputs() { return outputs_; }
  const std::vector<std::unique_ptr<OutputPort>>& outputs() const { return outputs_; }
  const std::vector<PeriodicEvent>& periodic_events() const { return events_; }
  const std::set<std::string>& alarms() const { return alarms_; }

  // The executor attaches before the first handler runs and detaches after the last one.
  void attach(SystemContext& context) { context_ = &context; }
  void detach() { context_ = nullptr; }
  bool attached() const { return context_ != nullptr; }

  // The system's own figures for the run report (a typed report's to_json).
  virtual nlohmann::json report() const { return nlohmann::json::object(); }
  // An executor caught an exception from one of this system's handlers (and alarmed it): the
  // system goes to its safe state (the robot stops and stays stopped). Must not throw.
  virtual void enter_safe_state(const std::string& /*why*/, TimeNs /*now*/) noexcept {}
  // The synchronised clock stepped by `step` (negative: back), and reads `now` after it (the
  // executor has alarmed it as clock_step). A system that keeps stamps to compare with later
  // ones moves them by `step`, so an age or an order check reads the same after the step as
  // before; samples stamped before it and still to come are what validation refuses.
  virtual void on_clock_step(TimeNs /*step*/, TimeNs /*now*/) {}

  // The one failure path of every executor: runs one of this system's handlers or ticks
  // (`what` names it); whatever it throws, a std::exception or not, is alarmed as
  // handler_failed through the executor and takes the system to its safe state. Nothing leaves
  // it. Returns the failure's text (empty: the handler returned).
  std::string run_guarded(const std::string& what, const std::function<void()>& fn) noexcept;

 protected:
  template <class T, class Handler>
  void declare_input(const Port<T>& port, int instance, Handler handler, Delivery delivery = Delivery::immediate()) {
    InputPort in;
    in.role = port.role;
    in.type = port.type;
    in.topic = port.topic(instance);
    in.internal = port.internal();
    in.delivery = delivery;
    in.deliver = [h = std::move(handler)](const void* m, const Receipt& r) { h(*static_cast<const T*>(m), r); };
    in.copy = [](const void* m) -> std::shared_ptr<const void> { return copy_message(*static_cast<const T*>(m)); };
    inputs_.push_back(std::move(in));
  }
  // A family of inputs on a per-instance port (handler(instance, msg, receipt)): the known
  // instances, and any other one the executor finds that admit(instance) accepts.
  template <class T, class Handler>
  void declare_input_family(const Port<T>& port, std::vector<int> known, std::function<bool(int)> admit,
                            Handler handler, Delivery delivery = Delivery::immediate()) {
    if (!port.per_instance())
      throw std::logic_error(name_ + ": input family on " + port.role + " needs a per-instance port");
    InputFamily f;
    f.role = port.role;
    f.type = port.type;
    f.pattern = port.topic_pattern;
    f.delivery = delivery;
    f.known = std::move(known);
    f.admit = std::move(admit);
    f.deliver = [h = std::move(handler)](int instance, const void* m, const Receipt& r) {
      h(instance, *static_cast<const T*>(m), r);
    };
    f.copy = [](const void* m) -> std::shared_ptr<const void> { return copy_message(*static_cast<const T*>(m)); };
    families_.push_back(std::move(f));
  }
  template <class T>
  Output<T> declare_output(const Port<T>& port, int instance = 0) {
    auto out = std::make_unique<OutputPort>();
    out->role = port.role;
    out->type = port.type;
    out->topic = port.topic(instance);
    out->internal = port.internal();
    out->copy = [](const void* m) -> std::shared_ptr<const void> { return copy_message(*static_cast<const T*>(m)); };
    outputs_.push_back(std::move(out));
    return Output<T>(*outputs_.back());
  }
  void declare_periodic(std::string name, TimeNs period, std::function<void(TimeNs)> handler,
                        EventPriority priority = EventPriority::kNormal);
  void declare_alarm(dds::AlarmKind kind) { alarms_.insert(kind.name); }

  // Raises an alarm this system declared (an undeclared kind is a programming error: logic_error).
  void raise(dds::AlarmKind kind, const std::string& topic, double measured, double contract,
             const std::string& detail = "");
  TimeNs now() const;
  std::string describe_writer(std::uint64_t writer) const;
  bool writer_matched(const std::string& topic, std::uint64_t writer) const;

 private:
  std::string name_;
  std::vector<InputPort> inputs_;
  std::vector<InputFamily> families_;
  std::deque<InputPort> joined_;                        // the families' bound instances (stable addresses)
  std::set<std::pair<std::size_t, int>> joined_index_;  // (family, instance)
  std::vector<std::unique_ptr<OutputPort>> outputs_;
  std::vector<PeriodicEvent> events_;
  std::set<std::string> alarms_;
  SystemContext* context_ = nullptr;
};

}  // namespace manyeyes::systems
