#include "manyeyes/runtime/dds_executor.hpp"

#include <algorithm>
#include <functional>
#include <map>
#include <optional>
#include <stdexcept>

#include "manyeyes/alloc_count.hpp"

#include "AlarmPubSubTypes.h"
#include "AlterCommandPubSubTypes.h"
#include "CameraInfoPubSubTypes.h"
#include "JointStatePubSubTypes.h"
#include "LampCommandPubSubTypes.h"
#include "ObjectDetectionsPubSubTypes.h"
#include "OccupancyMapPubSubTypes.h"
#include "ProtectiveFieldPubSubTypes.h"
#include "SimTruthPubSubTypes.h"
#include "SupervisorStatusPubSubTypes.h"
#include "TrackedObjectPubSubTypes.h"

namespace manyeyes::runtime {

namespace {

using Deliver = std::function<void(void*, const dds::SampleMeta&)>;

// Writes a handler makes on a reliable writer wait here until the handler's lock is released:
// a reliable write can block on its readers' acknowledgements, and a reader's listener may be
// waiting for that very lock (two systems writing to each other would lock each other). Set
// by the outermost SystemNode::run on this thread; handlers nested in it (immediate internal
// deliveries) add to the same box.
thread_local std::vector<std::function<void()>>* t_outbox = nullptr;

// Per IDL type: how to make its reader and writer on a node.
struct TypeBinding {
  std::function<void(dds::Node&, const std::string& topic, const std::string& role, Deliver)> reader;
  // binds the output's sink (and, for a loanable type, its lending) to a new writer
  std::function<void(dds::Node&, systems::OutputPort&)> writer;
};

template <class PubSub>
TypeBinding binding() {
  using T = typename PubSub::type;
  TypeBinding b;
  b.reader = [](dds::Node& node, const std::string& topic, const std::string& role, Deliver d) {
    node.reader<PubSub>(topic, role, [d = std::move(d)](T& sample, const dds::SampleMeta& m) { d(&sample, m); });
  };
  b.writer = [](dds::Node& node, systems::OutputPort& out) {
    auto& w = node.writer<PubSub>(out.topic, out.role);
    const bool reliable = node.contract(out.role).writer.reliable;
    if constexpr (is_loanable<PubSub>::value) {
      // a loan is written from the thread that filled it: a reliable write's outbox would copy it
      if (reliable)
        throw std::logic_error("topic " + out.topic + ": a loanable type on a reliable contract (" + out.role + ")");
      out.lend = [&w] { return w.lend(); };
      out.unlend = [&w](void* msg) { w.unlend(msg); };
    }
    out.sink = [&w, reliable](void* msg, TimeNs source) {
      if (reliable && t_outbox) {
        auto copy = std::make_shared<T>(*static_cast<T*>(msg));
        t_outbox->push_back([&w, copy, source] { w.write(*copy, source); });
        return;
      }
      w.write(*static_cast<T*>(msg), source);  // best effort never blocks: at once, no copy
    };
  };
  return b;
}

const TypeBinding& binding_of(const std::string& type, const std::string& topic) {
  static const std::map<std::string, TypeBinding> table = {{"CameraFrame", binding<PlainCameraFramePubSubType>()},
                                                           {"CameraInfo", binding<CameraInfoPubSubType>()},
                                                           {"JointState", binding<JointStatePubSubType>()},
                                                           {"AlterCommand", binding<AlterCommandPubSubType>()},
                                                           {"ObjectDetections", binding<ObjectDetectionsPubSubType>()},
                                                           {"OccupancyMap", binding<OccupancyMapPubSubType>()},
                                                           {"ProtectiveField", binding<ProtectiveFieldPubSubType>()},
                                                           {"TrackedObject", binding<TrackedObjectPubSubType>()},
                                                           {"Alarm", binding<AlarmPubSubType>()},
                                                           {"SimTruth", binding<SimTruthPubSubType>()},
                                                           {"LampCommand", binding<LampCommandPubSubType>()},
                                                           {"SupervisorStatus", binding<SupervisorStatusPubSubType>()}};
  const auto it = table.find(type);
  if (it == table.end()) throw std::logic_error("topic " + topic + ": no DDS type " + type);
  return it->second;
}

}  // namespace

class SystemNode::Context final : public systems::SystemContext {
 public:
  explicit Context(dds::Node& node) : node_(node) {}
  TimeNs now() const override { return node_.clock().now(); }
  void raise(dds::AlarmKind kind, const std::string& topic, double measured, double contract,
             const std::string& detail) override {
    node_.raise(kind, topic, measured, contract, detail);
  }
  std::string describe_writer(std::uint64_t writer) const override { return node_.describe_writer(writer); }
  bool writer_matched(const std::string& topic, std::uint64_t writer) const override {
    return node_.writer_matched(topic, writer);
  }

 private:
  dds::Node& node_;
};

SystemNode::SystemNode(systems::System& system, const dds::ContractSet& contracts, int domain, Clock& clock)
    : system_(system),
      node_(std::make_unique<dds::Node>(system.name(), contracts, domain, clock)),
      context_(std::make_unique<Context>(*node_)) {
  system_.attach(*context_);
  for (const auto& in : system_.inputs()) {
    if (in.delivery.mode == systems::Delivery::kQueued) has_queue_ = true;
    if (in.delivery.mode == systems::Delivery::kLatest) {
      latest_.push_back(std::make_unique<LatestSlot>());
      latest_.back()->input = &in;
    }
    if (in.internal) continue;  // connect() links it
    contracts.role(in.role);    // throws, naming the role, when the contract has none
    bind_reader(in);
  }
  const auto& families = system_.input_families();
  for (std::size_t f = 0; f < families.size(); ++f) {
    contracts.role(families[f].role);
    if (families[f].delivery.mode == systems::Delivery::kQueued) has_queue_ = true;
    if (families[f].delivery.mode == systems::Delivery::kLatest)
      throw std::logic_error("system " + system_.name() + ": input family " + families[f].pattern +
                             ": latest delivery is for inputs known at construction");
    for (const int id : families[f].known) join(f, id);
  }
  for (auto& out : system_.outputs()) {
    if (out->internal) continue;
    contracts.role(out->role);
    binding_of(out->type, out->topic).writer(*node_, *out);
  }
  node_->on_clock_step([this](TimeNs step, TimeNs now) { run("clock_step", [&] { system_.on_clock_step(step, now); }); });
  counting_allocations_ = alloc::counting();
  for (const auto& e : system_.periodic_events()) {
    const systems::PeriodicEvent* ev = &e;
    ControlPath* control = e.priority == systems::EventPriority::kRealtime ? control_path(e.name) : nullptr;
    node_->every(
        e.name, e.period, [this, ev, control](TimeNs t) { run(ev->name, [&] { ev->handler(t); }, control); },
        e.priority == systems::EventPriority::kRealtime ? dds::TaskPriority::kRealtime : dds::TaskPriority::kNormal);
  }
}

void SystemNode::bind_reader(const systems::InputPort& in) {
  const systems::InputPort* port = &in;
  LatestSlot* slot = in.delivery.mode == systems::Delivery::kLatest ? &latest_slot(in) : nullptr;
  ControlPath* control = in.delivery.control_path ? control_path(in.topic) : nullptr;
  binding_of(in.type, in.topic)
      .reader(*node_, in.topic, in.role, [this, port, slot, control](void* msg, const dds::SampleMeta& m) {
        const systems::Receipt r{m.source, m.reception, m.writer};
        if (port->delivery.mode == systems::Delivery::kQueued)
          enqueue(*port, port->copy(msg), r);
        else if (slot)
          offer_latest(*slot, port->copy(msg), r);
        else
          run(port->topic, [&] { port->deliver(msg, r); }, control);
      });
}

void SystemNode::join(std::size_t family, int instance) {
  if (!asked_.insert({family, instance}).second) return;  // each instance is asked about once
  bool admitted = false;
  run(system_.input_families()[family].topic(instance),
      [&] { admitted = system_.input_families()[family].admit(instance); });
  if (!admitted) return;  // the system said why
  const systems::InputPort& in = system_.join_family(family, instance);
  bind_reader(in);  // with no lock held: the new reader's first samples wait for the system's lock
}

void SystemNode::watch_families() {
  if (system_.input_families().empty()) return;
  node_->watch_writers([this](const std::string& topic) {
    {
      std::lock_guard<std::mutex> lock(join_mutex_);
      joins_.push_back(topic);
    }
    join_cv_.notify_one();
  });
  joiner_ = std::thread([this] {
    dds::name_thread(system_.name() + "/join");
    for (;;) {
      std::string topic;
      {
        std::unique_lock<std::mutex> lock(join_mutex_);
        join_cv_.wait(lock, [this] { return joins_stopping_ || !joins_.empty(); });
        if (joins_stopping_) return;
        topic = std::move(joins_.front());
        joins_.pop_front();
      }
      const auto& families = system_.input_families();
      for (std::size_t f = 0; f < families.size(); ++f)
        if (const auto id = families[f].instance_of(topic)) {
          // nothing thrown here leaves the thread: alarmed, and the next topic is joined
          try {
            join(f, *id);
          } catch (const std::exception& e) {
            node_->raise(dds::alarm_kind::kHandlerFailed, topic, 1, 0,
                         system_.name() + " (joining " + topic + "): " + e.what());
          }
        }
    }
  });
}

SystemNode::~SystemNode() {
  stop();
  system_.detach();
}

void SystemNode::handle(const std::string& what, const std::function<void()>& fn) {
  // the systems' one failure path (System::run_guarded): alarmed, and the system goes to its
  // safe state; nothing thrown by a handler leaves the executor
  if (!system_.run_guarded(what, fn).empty()) ++handler_failures_;
}

void SystemNode::inject_fault(const std::string& what) {
  run(what, [&] { throw std::runtime_error("a fault injected into " + what); });
}

namespace {
// The writes a handler makes, sent in its order once the outermost handler's lock is released.
class Outbox {
 public:
  Outbox() : outermost_(t_outbox == nullptr) {
    if (outermost_) t_outbox = &box_;
  }
  ~Outbox() {
    if (outermost_) t_outbox = nullptr;
  }
  Outbox(const Outbox&) = delete;
  Outbox& operator=(const Outbox&) = delete;
  template <class Failed>
  void flush(Failed&& failed) {
    if (!outermost_) return;
    t_outbox = nullptr;
    for (auto& write : box_) {  // with no lock held
      try {
        write();
      } catch (const std::exception& e) {
        failed(e.what());
      }
    }
    box_.clear();
  }

 private:
  bool outermost_;
  std::vector<std::function<void()>> box_;
};
}  // namespace

void SystemNode::run(const std::string& what, const std::function<void()>& fn, ControlPath* control) {
  std::optional<alloc::Scope> counted;  // a control-path handler: everything it allocates, writes too
  if (control) counted.emplace();
  {
    Outbox box;
    {
      std::lock_guard<PiMutex> lock(mutex_);
      handle(what, fn);
      handle_latest();  // what came for the latest inputs while this held the lock
    }
    box.flush([&](const char* e) { write_failed(what, e); });
  }
  if (control) {
    const TimeNs now = node_->clock().monotonic();
    if (control->runs.fetch_add(1) == 0) control->first = now;
    if (now - control->first >= kAllocationWarmUp) {
      control->counted_runs.fetch_add(1);
      control->allocations.fetch_add(counted->allocations());
    }
    counted.reset();
  }
  drain_latest();  // offered between the handling above and the release
}

SystemNode::ControlPath* SystemNode::control_path(const std::string& handler) {
  control_.push_back(std::make_unique<ControlPath>());
  control_.back()->handler = handler;
  return control_.back().get();
}

void SystemNode::write_failed(const std::string& what, const char* error) {
  ++handler_failures_;
  node_->raise(dds::alarm_kind::kHandlerFailed, what, 1, 0, system_.name() + " (" + what + "): write: " + error);
}

SystemNode::LatestSlot& SystemNode::latest_slot(const systems::InputPort& input) {
  for (auto& s : latest_)
    if (s->input == &input) return *s;
  throw std::logic_error("system " + system_.name() + ": input " + input.topic + " has no latest slot");
}

void SystemNode::offer_latest(LatestSlot& slot, std::shared_ptr<const void> msg, const systems::Receipt& r) {
  {
    std::lock_guard<std::mutex> lock(slot.mutex);
    if (slot.msg) ++slot.superseded;
    slot.msg = std::move(msg);
    slot.receipt = r;
  }
  latest_pending_.store(true);
  drain_latest();
}

void SystemNode::handle_latest() {
  if (!latest_pending_.exchange(false)) return;
  for (auto& s : latest_) {
    std::shared_ptr<const void> msg;
    systems::Receipt r;
    {
      std::lock_guard<std::mutex> lock(s->mutex);
      msg = std::move(s->msg);
      s->msg.reset();
      r = s->receipt;
    }
    if (msg) handle(s->input->topic, [&] { s->input->deliver(msg.get(), r); });
  }
}

void SystemNode::drain_latest() {
  // whoever holds the lock handles them before it lets go, or after (run's last step): a
  // message is never left behind, and no listener waits for the lock
  while (latest_pending_.load()) {
    Outbox box;
    {
      std::unique_lock<PiMutex> lock(mutex_, std::try_to_lock);
      if (!lock.owns_lock()) return;
      handle_latest();
    }
    box.flush([&](const char* e) { write_failed("latest", e); });
  }
}

void SystemNode::enqueue(const systems::InputPort& input, std::shared_ptr<const void> msg, const systems::Receipt& r) {
  systems::Mailbox::Offered o;
  {
    std::lock_guard<std::mutex> lock(queue_mutex_);
    if (stopping_) return;
    o = queue_.offer(input, std::move(msg), r);  // the policy both executors share
  }
  queue_cv_.notify_one();
  if (o.dropped)
    node_->alarms().raise(std::string(systems::Mailbox::drop_kind(input)), input.topic,
                          static_cast<double>(input.delivery.depth), static_cast<double>(input.delivery.depth),
                          node_->clock().now(), systems::Mailbox::drop_detail(system_.name(), input));
}

void SystemNode::drain() {
  dds::name_thread(system_.name() + "/queue");
  for (;;) {
    systems::Waiting q;
    {
      std::unique_lock<std::mutex> lock(queue_mutex_);
      queue_cv_.wait(lock, [this] { return stopping_ || !queue_.empty(); });
      if (stopping_) return;
      q = std::move(*queue_.take());
    }
    run(q.input->topic, [&] { q.input->deliver(q.msg.get(), q.receipt); });
  }
}

void SystemNode::deliver_internal(const systems::InputPort& input, void* msg, TimeNs source) {
  const TimeNs now = node_->clock().now();
  const systems::Receipt r{source ? source : now, now};
  if (input.delivery.mode == systems::Delivery::kQueued)
    enqueue(input, input.copy(msg), r);
  else if (input.delivery.mode == systems::Delivery::kLatest)
    offer_latest(latest_slot(input), input.copy(msg), r);
  else
    run(input.topic, [&] { input.deliver(msg, r); });
}

void SystemNode::start() {
  if (has_queue_ && !worker_.joinable()) worker_ = std::thread([this] { drain(); });
  if (!joiner_.joinable()) watch_families();
  node_->start();
}

void SystemNode::stop() {
  {
    std::lock_guard<std::mutex> lock(join_mutex_);
    joins_stopping_ = true;
  }
  join_cv_.notify_all();
  if (joiner_.joinable()) joiner_.join();  // no reader is added after this
  node_->stop();
  {
    std::lock_guard<std::mutex> lock(queue_mutex_);
    stopping_ = true;
    queue_.clear();
  }
  queue_cv_.notify_all();
  if (worker_.joinable()) worker_.join();
}

nlohmann::json SystemNode::report() const {
  nlohmann::json j = node_->report();
  j["systems"] = {system_.name()};
  {
    std::lock_guard<PiMutex> lock(mutex_);
    j["component"] = system_.report();
    j["handler_failures"] = handler_failures_;
  }
  nlohmann::json superseded = nlohmann::json::object();
  for (const auto& sl : latest_) {
    std::lock_guard<std::mutex> lock(sl->mutex);
    superseded[sl->input->topic] = sl->superseded;
  }
  j["inputs_superseded"] = superseded;
  // the control path once warm: what each handler allocated (null: this executable does not count)
  nlohmann::json control = nlohmann::json::object();
  std::uint64_t total = 0;
  for (const auto& c : control_) {
    control[c->handler] = {{"runs_counted", c->counted_runs.load()}, {"allocations", c->allocations.load()}};
    total += c->allocations.load();
  }
  j["control_path"] = {{"warm_up_s", ns_to_s(kAllocationWarmUp)},
                       {"handlers", control},
                       {"allocations", counting_allocations_ ? nlohmann::json(total) : nlohmann::json(nullptr)}};
  std::lock_guard<std::mutex> lock(queue_mutex_);
  j["inputs_dropped"] = queue_.dropped();
  return j;
}

void connect(const std::vector<SystemNode*>& unit) {
  std::map<std::string, std::vector<std::pair<SystemNode*, const systems::InputPort*>>> readers;
  for (auto* n : unit)
    for (const auto& in : n->system().inputs())
      if (in.internal) readers[in.topic].emplace_back(n, &in);
  std::map<std::string, std::vector<SystemNode*>> writers;
  for (auto* n : unit)
    for (auto& out : n->system().outputs()) {
      if (!out->internal) continue;
      writers[out->topic].push_back(n);
      auto targets = readers[out->topic];
      for (const auto& [reader, in] : targets)
        if (in->type != out->type)
          throw std::logic_error("internal link " + out->topic + ": " + n->system().name() + " writes " + out->type +
                                 ", " + reader->system().name() + " reads " + in->type);
      out->sink = [targets](void* msg, TimeNs source) {
        for (const auto& [reader, in] : targets) reader->deliver_internal(*in, msg, source);
      };
    }
  for (const auto& [topic, rs] : readers) {
    if (!writers.count(topic))
      throw std::logic_error("internal link " + topic + ": " + rs.front().first->system().name() +
                             " reads it and nothing in its unit writes it");
    // a two-way immediate link: A's handler (under A's lock) calls B's under B's lock and back
    for (const auto& [reader, in] : rs) {
      if (in->delivery.mode != systems::Delivery::kImmediate) continue;  // queued and latest never wait
      for (auto* writer : writers.at(topic)) {
        for (const auto& back : writer->system().inputs())
          if (back.internal && back.delivery.mode == systems::Delivery::kImmediate && writers.count(back.topic))
            for (auto* w2 : writers.at(back.topic))
              if (w2 == reader && writer != reader)
                throw std::logic_error("internal links " + topic + " and " + back.topic + " join " +
                                       writer->system().name() + " and " + reader->system().name() +
                                       " both ways with immediate inputs: one of them must be queued");
      }
    }
  }
}

namespace {

// b's figures into a's; lists of per-camera entries (objects with an "id") merge entry by entry
void merge_component(nlohmann::json& a, const nlohmann::json& b) {
  for (const auto& [k, v] : b.items()) {
    if (a.contains(k) && a[k].is_array() && v.is_array()) {
      bool by_id = true;
      for (const auto& e : a[k]) by_id = by_id && e.is_object() && e.contains("id");
      for (const auto& e : v) by_id = by_id && e.is_object() && e.contains("id");
      if (by_id) {
        for (const auto& e : v) {
          auto it = std::find_if(a[k].begin(), a[k].end(), [&](const nlohmann::json& x) { return x["id"] == e["id"]; });
          if (it == a[k].end())
            a[k].push_back(e);
          else
            it->update(e);
        }
        continue;
      }
    }
    a[k] = v;
  }
}

}  // namespace

nlohmann::json merged_report(const std::vector<nlohmann::json>& reports) {
  if (reports.size() == 1) return reports.front();
  nlohmann::json j = nlohmann::json::object();
  j["component"] = nlohmann::json::object();
  j["endpoints"] = nlohmann::json::array();
  j["tasks"] = nlohmann::json::array();
  j["alarms"] = nlohmann::json::object();
  j["handler_failures"] = 0;
  j["inputs_dropped"] = nlohmann::json::object();
  j["memory_locked"] = true;
  j["systems"] = nlohmann::json::array();
  for (const auto& r : reports) {
    auto each = [&r](const char* key, const std::function<void(const std::string&, const nlohmann::json&)>& fn) {
      if (const auto it = r.find(key); it != r.end())
        for (const auto& [k, v] : it->items()) fn(k, v);
    };
    each("systems", [&](const std::string&, const nlohmann::json& v) { j["systems"].push_back(v); });
    each("endpoints", [&](const std::string&, const nlohmann::json& v) { j["endpoints"].push_back(v); });
    each("tasks", [&](const std::string&, const nlohmann::json& v) { j["tasks"].push_back(v); });
    each("alarms", [&](const std::string& k, const nlohmann::json& v) {
      j["alarms"][k] = (j["alarms"].contains(k) ? j["alarms"][k].get<long>() : 0L) + v.get<long>();
    });
    each("inputs_dropped", [&](const std::string& k, const nlohmann::json& v) {
      j["inputs_dropped"][k] =
          (j["inputs_dropped"].contains(k) ? j["inputs_dropped"][k].get<long>() : 0L) + v.get<long>();
    });
    if (r.contains("component") && r["component"].is_object()) merge_component(j["component"], r["component"]);
    if (r.contains("handler_failures"))
      j["handler_failures"] = j["handler_failures"].get<long>() + r["handler_failures"].get<long>();
    j["memory_locked"] =
        j["memory_locked"].get<bool>() && r.contains("memory_locked") && r["memory_locked"].get<bool>();
  }
  return j;
}

}  // namespace manyeyes::runtime
