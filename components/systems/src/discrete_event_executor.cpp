#include "manyeyes/systems/discrete_event_executor.hpp"

#include <algorithm>
#include <cstdint>
#include <stdexcept>

namespace manyeyes::systems {

class DiscreteEventExecutor::Context final : public SystemContext {
 public:
  Context(DiscreteEventExecutor& ex, System& s) : ex_(ex), system_(s) {}
  TimeNs now() const override { return ex_.now_; }
  void raise(dds::AlarmKind kind, const std::string& topic, double measured, double contract,
             const std::string& detail) override {
    ++counts_[kind.name];
    ex_.alarm_log_.push_back({system_.name(), kind.name, topic, detail, measured, contract, ex_.now_});
  }
  std::string describe_writer(std::uint64_t writer) const override {
    return writer ? "writer " + std::to_string(writer) + " of this assembly" : "a message from outside the assembly";
  }
  bool writer_matched(const std::string&, std::uint64_t writer) const override { return !ex_.gone_.count(writer); }
  const System& system() const { return system_; }
  std::map<std::string, long> counts_;

 private:
  DiscreteEventExecutor& ex_;
  System& system_;
};

bool DiscreteEventExecutor::Later::operator()(const Event& a, const Event& b) const {
  if (a.t != b.t) return a.t > b.t;
  if (a.klass != b.klass) return a.klass > b.klass;
  if (a.order != b.order) return a.order > b.order;
  return a.seq > b.seq;
}

DiscreteEventExecutor::DiscreteEventExecutor(TimeNs start) : now_(start) {}

DiscreteEventExecutor::~DiscreteEventExecutor() {
  for (auto* s : systems_) s->detach();
}

void DiscreteEventExecutor::check_type(const std::string& topic, const std::string& type, const std::string& who) {
  const auto [it, added] = types_.emplace(topic, type);
  if (!added && it->second != type)
    throw std::invalid_argument(who + ": topic " + topic + " carries " + it->second + " in this assembly, not " + type);
}

void DiscreteEventExecutor::add(System& system) {
  if (started_) throw std::logic_error("system " + system.name() + " added after the executor started");
  systems_.push_back(&system);
  contexts_.push_back(std::make_unique<Context>(*this, system));
  system.attach(*contexts_.back());
  mailboxes_[&system];
  for (const auto& in : system.inputs()) add_reader(system, in);
  for (std::size_t f = 0; f < system.input_families().size(); ++f)
    for (const int id : system.input_families()[f].known)
      if (!system.joined(f, id) && system.input_families()[f].admit(id)) add_reader(system, system.join_family(f, id));
  for (auto& out : system.outputs()) {
    check_type(out->topic, out->type, system.name());
    const OutputPort* port = out.get();
    out->sink = [this, port](void* msg, TimeNs source) { publish(*port, msg, source); };
  }
  for (const auto& e : system.periodic_events()) {
    const TimeNs first = (now_ / e.period + 1) * e.period;  // the epoch grid, as Node::every
    schedule_periodic(system, e, periodic_order_++, first);
  }
}

void DiscreteEventExecutor::add_reader(System& s, const InputPort& in) {
  check_type(in.topic, in.type, s.name());
  readers_[in.topic].push_back(&in);
  owner_[&in] = &s;
}

void DiscreteEventExecutor::schedule_periodic(System& s, const PeriodicEvent& e, std::size_t order, TimeNs t) {
  queue_.push({t, 2, order, seq_++, [this, &s, &e, order, t] {
                 s.run_guarded(e.name, [&] { e.handler(t); });
                 schedule_periodic(s, e, order, t + e.period);
               }});
}

void DiscreteEventExecutor::inject_fault(System& system, TimeNs at, const std::string& what) {
  if (at < now_) throw std::invalid_argument("a fault injected for " + std::to_string(at) + " ns, in the past");
  if (!mailboxes_.count(&system)) throw std::invalid_argument("system " + system.name() + " is not in this executor");
  queue_.push({at, 0, 0, seq_++, [&system, what] {
                 system.run_guarded(what, [&] { throw std::runtime_error("a fault injected into " + what); });
               }});
}

const Mailbox& DiscreteEventExecutor::mailbox(const System& system) const {
  const auto it = mailboxes_.find(&system);
  if (it == mailboxes_.end()) throw std::invalid_argument("system " + system.name() + " is not in this executor");
  return it->second;
}

void DiscreteEventExecutor::drain(System& s) {
  drains_.erase({&s, now_});
  Mailbox& box = mailboxes_.at(&s);
  while (auto w = box.take()) s.run_guarded(w->input->topic, [&] { w->input->deliver(w->msg.get(), w->receipt); });
}

void DiscreteEventExecutor::publish(const OutputPort& port, void* msg, TimeNs source) {
  const TimeNs stamp = source ? source : now_;
  if (const auto it = taps_.find(port.topic); it != taps_.end())
    for (const auto& tap : it->second) tap(msg, now_);
  if (!readers_of(port.topic)) return;  // nobody in this assembly reads it
  std::optional<TimeNs> at = now_;
  if (transport_) at = transport_(port.topic, msg, now_);
  if (!at) {
    ++lost_[port.topic];
    return;
  }
  if (*at < now_)
    throw std::logic_error("transport model delivers " + port.topic + " at " + std::to_string(*at) +
                           " ns, before its publication at " + std::to_string(now_) + " ns");
  deliver(port.topic, port.copy(msg), stamp, *at, static_cast<std::uint64_t>(reinterpret_cast<std::uintptr_t>(&port)));
}

const std::vector<const InputPort*>* DiscreteEventExecutor::readers_of(const std::string& topic) {
  for (auto* s : systems_) {
    if (!asked_.insert({s, topic}).second) continue;
    const auto& families = s->input_families();
    for (std::size_t f = 0; f < families.size(); ++f) {
      const auto id = families[f].instance_of(topic);
      if (!id || s->joined(f, *id) || !families[f].admit(*id)) continue;
      add_reader(*s, s->join_family(f, *id));
    }
  }
  const auto it = readers_.find(topic);
  return it == readers_.end() ? nullptr : &it->second;
}

void DiscreteEventExecutor::inject_copy(const std::string& topic, const std::string& type,
                                        std::shared_ptr<const void> msg, TimeNs source, TimeNs at,
                                        std::uint64_t writer) {
  check_type(topic, type, "an injected message");
  if (at < now_)
    throw std::invalid_argument("message on " + topic + " injected for " + std::to_string(at) +
                                " ns, before the executor's time " + std::to_string(now_) + " ns");
  deliver(topic, std::move(msg), source, at, writer);
}

void DiscreteEventExecutor::deliver(const std::string& topic, std::shared_ptr<const void> msg, TimeNs source, TimeNs at,
                                    std::uint64_t writer) {
  const auto* readers = readers_of(topic);
  if (!readers) return;
  for (const InputPort* in : *readers) {
    System* owner = owner_.at(in);
    queue_.push({at, 0, 0, seq_++, [this, owner, in, msg, source, at, writer] {
                   const Receipt r{source, at, writer};
                   if (in->delivery.mode == Delivery::kImmediate) {
                     owner->run_guarded(in->topic, [&] { in->deliver(msg.get(), r); });
                     return;
                   }
                   if (mailboxes_.at(owner).offer(*in, msg, r).dropped) {
                     auto& ctx = *contexts_[static_cast<std::size_t>(
                         std::find(systems_.begin(), systems_.end(), owner) - systems_.begin())];
                     ctx.raise(dds::AlarmKind{Mailbox::drop_kind(*in)}, in->topic,
                               static_cast<double>(in->delivery.depth), static_cast<double>(in->delivery.depth),
                               Mailbox::drop_detail(owner->name(), *in));
                   }
                   if (drains_.insert({owner, now_}).second)
                     queue_.push({now_, 1, 0, seq_++, [this, owner] { drain(*owner); }});
                 }});
  }
}

void DiscreteEventExecutor::run_until(TimeNs t) {
  started_ = true;
  while (!queue_.empty() && queue_.top().t <= t) {
    Event e = queue_.top();
    queue_.pop();
    now_ = e.t;
    ++events_run_;
    e.fire();
  }
  if (t > now_) now_ = t;
}

std::map<std::string, long> DiscreteEventExecutor::alarm_counts(const System& system) const {
  for (const auto& c : contexts_)
    if (&c->system() == &system) return c->counts_;
  throw std::invalid_argument("system " + system.name() + " is not in this executor");
}

}  // namespace manyeyes::systems
