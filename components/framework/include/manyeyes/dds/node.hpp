#pragma once
// A component's presence on the DDS bus: one participant, endpoints created from the
// contract profiles, a listener on every endpoint turning QoS events into alarms, a
// latency-budget check on every received sample, periodic tasks driven by the node's Clock.
// Components own their logic; the node owns threads and DDS entities.
#include <array>
#include <atomic>
#include <cstdint>
#include <functional>
#include <map>
#include <memory>
#include <mutex>
#include <optional>
#include <set>
#include <string>
#include <thread>
#include <vector>

#include <fastdds/dds/core/LoanableSequence.hpp>
#include <fastdds/dds/domain/DomainParticipant.hpp>
#include <fastdds/dds/domain/DomainParticipantListener.hpp>
#include <fastdds/dds/publisher/DataWriter.hpp>
#include <fastdds/dds/publisher/DataWriterListener.hpp>
#include <fastdds/dds/publisher/Publisher.hpp>
#include <fastdds/dds/subscriber/DataReader.hpp>
#include <fastdds/dds/subscriber/DataReaderListener.hpp>
#include <fastdds/dds/subscriber/SampleInfo.hpp>
#include <fastdds/dds/subscriber/Subscriber.hpp>
#include <fastdds/dds/topic/Topic.hpp>
#include <fastdds/dds/topic/TypeSupport.hpp>
#include <nlohmann/json.hpp>

#include "manyeyes/dds/alarm_book.hpp"
#include "manyeyes/dds/contracts.hpp"
#include "manyeyes/dds/plain_camera_frame.hpp"
#include "manyeyes/dds/raw_type.hpp"
#include "manyeyes/dds/safe_type.hpp"
#include "manyeyes/dds/sample_path.hpp"
#include "manyeyes/tick_timing.hpp"
#include "manyeyes/time.hpp"

namespace manyeyes::dds {

struct SampleMeta {
  TimeNs source = 0;         // the writer's source timestamp (capture time on capture-stamped roles)
  TimeNs reception = 0;      // when this reader received it
  std::uint64_t writer = 0;  // the writer (writer_id of its GUID)
  double latency_ms() const { return ns_to_ms(reception - source); }
};

// Per-endpoint counters for the run report.
struct EndpointStats {
  std::string topic, role, direction;
  std::atomic<long> samples{0};
  std::atomic<long> matched{0};
  std::atomic<TimeNs> first{0}, last{0};
  std::mutex latency_mutex;
  std::vector<float> latencies_ms;  // reader side, bounded sample of the run
  // The deadline, checked against the time since the last sample. Fast DDS 2.9 arms its
  // deadline timer in whole milliseconds, truncated, so it fires up to 1 ms before the
  // deadline (../shared/docs/fastdds-2.9-notes.md): its timer says when to look, the gap
  // decides. A sample that ends a gap longer than the deadline no timer reported is a miss too.
  std::atomic<bool> miss_reported{false};     // a miss was reported since the last sample
  std::atomic<long> early_deadline_fires{0};  // timer fires within the deadline: not misses
  // A loanable type's endpoint (a camera frame's) also reports how its samples travel and
  // the payload copies they cost (sample_path.hpp): a writer, the samples written on a loan (no
  // serialization) and the loans Fast DDS refused; a reader, the samples by path, and those
  // the writer had overwritten in its shared segment before or while they were read.
  bool loanable = false;
  std::atomic<long> loaned{0}, loans_refused{0}, overwritten{0};
  std::array<std::atomic<long>, 3> by_path{};
  void path(SamplePath p) { ++by_path[static_cast<std::size_t>(p)]; }
  // At a deadline timer fire at `now`: the gap (ms) if the deadline was missed.
  std::optional<double> deadline_missed_at_timer(TimeNs now, double deadline_ms);
  // At a sample at `now` after one at `previous` (0: the first): the gap (ms) if it missed
  // the deadline and no timer said so.
  std::optional<double> deadline_missed_at_sample(TimeNs previous, TimeNs now, double deadline_ms);
  TimeNs count(TimeNs t);  // returns the previous sample's time (0 for the first)
  void latency(double ms);
  nlohmann::json report() const;
};

class Node;

// A writer's GUID (an instance handle of a publication) folded into 64 bits: who wrote a sample.
std::uint64_t writer_id(const eprosima::fastrtps::rtps::InstanceHandle_t& handle);

// Names the calling thread (its last 15 characters), for profilers and debuggers.
void name_thread(const std::string& name);

// Locks this process's pages as they are touched (mlockall with MCL_ONFAULT), once per
// process, when allowed without a memlock limit; MANYEYES_REALTIME=0 skips it. Every Node
// calls it. Returns whether the memory is locked.
bool lock_process_memory();

class WriterBase : public eprosima::fastdds::dds::DataWriterListener {
 public:
  WriterBase(Node& node, std::string topic, std::string role)
      : node_(node), topic_(std::move(topic)), role_(std::move(role)) {}
  ~WriterBase() override = default;
  const std::string& topic() const { return topic_; }
  EndpointStats& stats() { return stats_; }
  int matched() const { return static_cast<int>(stats_.matched.load()); }
  eprosima::fastdds::dds::DataWriter* raw() { return writer_; }

  void on_publication_matched(eprosima::fastdds::dds::DataWriter*,
                              const eprosima::fastdds::dds::PublicationMatchedStatus& s) override;
  void on_offered_deadline_missed(eprosima::fastdds::dds::DataWriter*,
                                  const eprosima::fastdds::dds::OfferedDeadlineMissedStatus& s) override;
  void on_offered_incompatible_qos(eprosima::fastdds::dds::DataWriter*,
                                   const eprosima::fastdds::dds::OfferedIncompatibleQosStatus& s) override;
  void on_liveliness_lost(eprosima::fastdds::dds::DataWriter*,
                          const eprosima::fastdds::dds::LivelinessLostStatus& s) override;

  // A loanable type's writer: a sample to fill in place, in the writer's payload pool, when
  // every matched reader takes it by data-sharing (a loan's payload is always the type's full
  // size, 1.3 MB for a frame, which intraprocess delivery would copy and a network would carry);
  // otherwise nullptr, and the caller fills its own and write() serializes it. A loan is handed
  // back by write() or unlend().
  void* lend();
  void unlend(void* sample);

 protected:
  bool write_raw(void* sample, TimeNs source_stamp);
  friend class Node;
  Node& node_;
  std::string topic_, role_;
  eprosima::fastdds::dds::DataWriter* writer_ = nullptr;
  bool shares_ = false;  // this writer's data-sharing is not OFF
  std::mutex loan_mutex_;
  std::set<void*> loans_;                                       // lent, not yet written
  std::set<eprosima::fastrtps::rtps::GUID_t> matched_readers_;  // guarded by loan_mutex_
  // every matched reader takes samples by data-sharing: worked out at each match, not per sample
  std::atomic<bool> readers_share_{true};
  double deadline_ms_ = 0;  // the contract's offered deadline, read once at attach (checked every write)
  EndpointStats stats_;
};

template <class T>
class Writer final : public WriterBase {
 public:
  using WriterBase::WriterBase;
  // source_stamp 0: the node clock's now. Returns false (and raises write_failed) on error.
  bool write(T& sample, TimeNs source_stamp = 0) { return write_raw(&sample, source_stamp); }
};

class ReaderBase : public eprosima::fastdds::dds::DataReaderListener {
 public:
  ReaderBase(Node& node, std::string topic, std::string role, double budget_ms)
      : node_(node), topic_(std::move(topic)), role_(std::move(role)), budget_ms_(budget_ms) {}
  ~ReaderBase() override = default;
  const std::string& topic() const { return topic_; }
  EndpointStats& stats() { return stats_; }

  void on_subscription_matched(eprosima::fastdds::dds::DataReader*,
                               const eprosima::fastdds::dds::SubscriptionMatchedStatus& s) override;
  void on_requested_deadline_missed(eprosima::fastdds::dds::DataReader*,
                                    const eprosima::fastdds::dds::RequestedDeadlineMissedStatus& s) override;
  void on_requested_incompatible_qos(eprosima::fastdds::dds::DataReader*,
                                     const eprosima::fastdds::dds::RequestedIncompatibleQosStatus& s) override;
  void on_liveliness_changed(eprosima::fastdds::dds::DataReader*,
                             const eprosima::fastdds::dds::LivelinessChangedStatus& s) override;
  void on_sample_lost(eprosima::fastdds::dds::DataReader*, const eprosima::fastdds::dds::SampleLostStatus& s) override;
  void on_sample_rejected(eprosima::fastdds::dds::DataReader*,
                          const eprosima::fastdds::dds::SampleRejectedStatus& s) override;

 protected:
  // Counts the sample, checks the latency budget; returns its meta.
  SampleMeta accept(const eprosima::fastdds::dds::SampleInfo& info);
  bool writer_matched(std::uint64_t writer) const;
  // Counts the sample's path (a loanable type's reader).
  void count_path(const eprosima::fastdds::dds::SampleInfo& info);
  void overwritten();  // counted, and alarmed as sample_lost
  template <class F>
  void guarded(F&& f) {
    // nothing thrown by a callback leaves Fast DDS's listener thread
    try {
      f();
    } catch (const std::exception& e) {
      failed(e.what());
    } catch (...) {
      failed("an exception that is not a std::exception");
    }
  }
  friend class Node;
  bool shares_ = false;  // this reader's data-sharing is not OFF
  mutable std::mutex matched_mutex_;
  std::set<std::uint64_t> matched_writers_;
  Node& node_;
  std::string topic_, role_;
  double budget_ms_;
  double deadline_ms_ = 0;  // the contract's requested deadline, read once at attach (checked every sample)
  void failed(const std::string& what);  // a callback threw: handler_failed on this topic
  void malformed();                      // a loaned sample that does not fit its type
  eprosima::fastdds::dds::DataReader* reader_ = nullptr;
  EndpointStats stats_;
};

template <class PubSub>
class Reader final : public ReaderBase {
 public:
  using T = typename PubSub::type;
  using Callback = std::function<void(T&, const SampleMeta&)>;
  Reader(Node& node, std::string topic, std::string role, double budget_ms, Callback cb)
      : ReaderBase(node, std::move(topic), std::move(role), budget_ms), callback_(std::move(cb)) {}

  void on_data_available(eprosima::fastdds::dds::DataReader* reader) override {
    if constexpr (is_loanable<PubSub>::value) {
      take_on_loan(reader);
    } else {
      eprosima::fastdds::dds::SampleInfo info;
      while (reader->take_next_sample(&sample_, &info) == ReturnCode_t::RETCODE_OK) {
        if (!info.valid_data) continue;
        const SampleMeta meta = accept(info);
        guarded([&] { callback_(sample_, meta); });
      }
    }
  }

 private:
  // A plain type is taken on loan: the sample is the payload itself (the writer's shared segment
  // with data-sharing), never deserialized. So it is checked here: its sequence must fit the
  // type, and a data-sharing sample must not have been overwritten by its writer, before the
  // callback (then it is not delivered) or during it (then what the callback read may be torn).
  // Both are counted and alarmed.
  void take_on_loan(eprosima::fastdds::dds::DataReader* reader) {
    eprosima::fastdds::dds::LoanableSequence<T> data;
    eprosima::fastdds::dds::SampleInfoSeq infos;
    while (reader->take(data, infos, 1) == ReturnCode_t::RETCODE_OK) {
      for (eprosima::fastdds::dds::LoanableCollection::size_type i = 0; i < infos.length(); ++i) {
        const eprosima::fastdds::dds::SampleInfo& info = infos[i];
        if (!info.valid_data) continue;
        T& sample = data[i];
        if (!sample.consistent()) {
          malformed();
          continue;
        }
        if (!reader->is_sample_valid(&sample, &info)) {
          overwritten();
          continue;
        }
        count_path(info);
        const SampleMeta meta = accept(info);
        guarded([&] { callback_(sample, meta); });
        if (!reader->is_sample_valid(&sample, &info)) overwritten();
      }
      reader->return_loan(data, infos);
    }
  }
  Callback callback_;
  std::conditional_t<is_loanable<PubSub>::value, char, T> sample_;  // reused (a loanable type is not copied)
};

// Control-rate tasks ask for SCHED_FIFO so a busy 2-core machine cannot delay an Alter by a
// whole period; where that is not permitted the task runs at normal priority and the report
// says so (`realtime: false`). MANYEYES_REALTIME=0 turns the request off.
enum class TaskPriority { kNormal, kRealtime };

struct TaskStats {
  std::string name;
  TimeNs period = 0;
  bool realtime = false;
  long ticks = 0, overruns = 0;
  long ticks_unrecorded = 0;  // ticks run while report() held the stats longer than kPendingTicks
  double max_exec_ms = 0, sum_exec_ms = 0;
  TickTiming timing{0};  // release lateness and period jitter, per tick
  nlohmann::json report() const;
};

class Node {
 public:
  Node(std::string component, const ContractSet& contracts, int domain_id, Clock& clock);
  ~Node();
  Node(const Node&) = delete;
  Node& operator=(const Node&) = delete;

  const std::string& name() const { return name_; }
  const ContractSet& contracts() const { return contracts_; }
  const TopicContract& contract(const std::string& role) const { return contracts_.role(role); }
  Clock& clock() const { return clock_; }
  AlarmBook& alarms() { return alarms_; }
  // "participant 'NAME' at ADDRESS" of a discovered participant (the writer of a sample).
  std::string peer(const eprosima::fastrtps::rtps::GuidPrefix_t& prefix) const { return peers_.describe(prefix); }
  void raise(AlarmKind kind, const std::string& topic, double measured, double contract,
             const std::string& detail = "") {
    alarms_.raise(kind, topic, measured, contract, clock_.now(), detail);
  }

  template <class PubSub>
  Writer<typename PubSub::type>& writer(const std::string& topic, const std::string& role) {
    auto w = std::make_unique<Writer<typename PubSub::type>>(*this, topic, role);
    auto& ref = *w;
    ref.stats_.loanable = is_loanable<PubSub>::value;
    attach_writer(ref, topic_for<PubSub>(topic), role);
    writers_.push_back(std::move(w));
    return ref;
  }

  template <class PubSub>
  Reader<PubSub>& reader(const std::string& topic, const std::string& role, typename Reader<PubSub>::Callback cb) {
    auto r =
        std::make_unique<Reader<PubSub>>(*this, topic, role, contract(role).reader.latency_budget_ms, std::move(cb));
    auto& ref = *r;
    ref.stats_.loanable = is_loanable<PubSub>::value;
    attach_reader(ref, topic_for<PubSub>(topic), role);
    std::lock_guard<std::mutex> lock(readers_mutex_);
    readers_.push_back(std::move(r));
    return ref;
  }

  // A reader of any workcell type that hands over the serialized payload (the recorder).
  // The topic must not have a typed endpoint on this node (one participant cannot register
  // two types of the same name); the node's own alarm writer owns the alarms topic.
  Reader<RawPubSubType>& raw_reader(const std::string& topic, const std::string& role, const TypeInfo& type,
                                    Reader<RawPubSubType>::Callback cb) {
    auto r = std::make_unique<Reader<RawPubSubType>>(*this, topic, role, contract(role).reader.latency_budget_ms,
                                                     std::move(cb));
    auto& ref = *r;
    attach_reader(ref, raw_topic(topic, type), role);
    std::lock_guard<std::mutex> lock(readers_mutex_);
    readers_.push_back(std::move(r));
    return ref;
  }
  // A writer of any workcell type from serialized payloads (the player).
  Writer<RawSample>& raw_writer(const std::string& topic, const std::string& role, const TypeInfo& type) {
    auto w = std::make_unique<Writer<RawSample>>(*this, topic, role);
    auto& ref = *w;
    attach_writer(ref, raw_topic(topic, type), role);
    writers_.push_back(std::move(w));
    return ref;
  }

  // A periodic task; ticks fall on multiples of `period` since the epoch of the synchronised
  // clock, so tasks with the same period in different processes tick together (the cameras'
  // shared vertical sync). Each tick is waited for on the monotonic clock: a step of the
  // synchronised clock never stalls a task, whose next tick falls on the grid as the stepped
  // clock reads it.
  void every(const std::string& task, TimeNs period, std::function<void(TimeNs)> fn,
             TaskPriority priority = TaskPriority::kNormal);
  // Called once per step of the synchronised clock (Clock::steps), with its size and the time
  // after it, from the first task that wakes after it; the step is alarmed as clock_step.
  // Set before start().
  void on_clock_step(std::function<void(TimeNs step, TimeNs now)> fn) { clock_step_ = std::move(fn); }
  void start();
  // Joins the tasks, deletes the readers (no callback runs after it returns) and flushes the
  // alarms; writers stay until destruction so a component can finish what it was doing.
  void stop();
  bool running() const { return running_; }

  nlohmann::json report() const;  // endpoints, tasks, alarm counts
  // The participant profile's lease: a remote participant that is there is discovered, or one
  // that has gone is noticed, within it.
  TimeNs participant_lease() const;

  // Calls `fn` with the topic of every remote writer discovered, those already known first;
  // from Fast DDS's discovery thread, so `fn` only notes it and returns.
  void watch_writers(std::function<void(const std::string& topic)> fn);
  // A writer this node matched (SampleMeta::writer): "participant 'NAME' at ADDRESS, writer GUID".
  std::string describe_writer(std::uint64_t writer) const;
  // Whether that writer is still matched with this node's reader of `topic`.
  bool writer_matched(const std::string& topic, std::uint64_t writer) const;
  // How a sample travels between one of this node's endpoints (its data-sharing on or off) and a
  // discovered endpoint (sample_path.hpp); one not yet discovered counts as not sharing.
  SamplePath path_with(const eprosima::fastrtps::rtps::GUID_t& remote, bool local_shares) const;

 private:
  template <class PubSub>
  eprosima::fastdds::dds::Topic* topic_for(const std::string& name) {
    if (auto it = topics_.find(name); it != topics_.end()) return topic_named(name, it->second->get_type_name());
    auto* type = new SafePubSubType<PubSub>();          // never throws from a listener thread
    eprosima::fastdds::dds::TypeSupport support(type);  // owns it from here
    const std::string type_name = support.get_type_name();
    if constexpr (is_loanable<PubSub>::value) {
      // a loaned sample is the payload's bytes: the registered type must be this plain one
      const auto registered = participant_->find_type(type_name);
      if (!registered.empty() && !dynamic_cast<SafePubSubType<PubSub>*>(registered.get()))
        throw std::logic_error("component " + name_ + ": topic " + name + ": type " + type_name +
                               " is registered on this node with another type support than the plain one");
    }
    if (participant_->find_type(type_name).empty()) {
      // No TypeObject in discovery: Fast DDS 2.9.1 segfaults building a dynamic type from a
      // remote endpoint's TypeObject (PDP::check_and_notify_type_discovery) when components
      // run in separate processes. Endpoints still match by type name.
      type->auto_fill_type_object(false);
      type->auto_fill_type_information(false);
      if (support.register_type(participant_) != eprosima::fastrtps::types::ReturnCode_t::RETCODE_OK)
        throw std::runtime_error("component " + name_ + ": cannot register type " + type_name);
      // The participant keeps the registered instance for its life; a second topic of the same
      // type reuses it (and its refusal counter), and this function's copy would be freed.
      std::lock_guard<std::mutex> lock(undecodable_mutex_);
      undecodable_.push_back({type_name, {}, &type->refused(), 0});
    }
    {
      std::lock_guard<std::mutex> lock(undecodable_mutex_);
      for (auto& u : undecodable_)
        if (u.type == type_name) u.topics.push_back(name);
    }
    return topic_named(name, type_name);
  }
  // the topic of that name, created with a registered type
  eprosima::fastdds::dds::Topic* topic_named(const std::string& name, const std::string& type_name);
  void require_new_topic(const std::string& name) const;
  eprosima::fastdds::dds::Topic* raw_topic(const std::string& name, const TypeInfo& type) {
    require_new_topic(name);
    eprosima::fastdds::dds::TypeSupport support(new RawPubSubType(type.name, type.max_serialized_size, type.bounded));
    if (participant_->find_type(type.name).empty() &&
        support.register_type(participant_) != eprosima::fastrtps::types::ReturnCode_t::RETCODE_OK)
      throw std::runtime_error("component " + name_ + ": cannot register type " + type.name);
    return topic_named(name, type.name);
  }
  void attach_writer(WriterBase& w, eprosima::fastdds::dds::Topic* topic, const std::string& role);
  void attach_reader(ReaderBase& r, eprosima::fastdds::dds::Topic* topic, const std::string& role);
  void publish_alarms(TimeNs now, bool flush);

  std::string name_;
  bool memory_locked_ = false;
  const ContractSet& contracts_;
  Clock& clock_;
  AlarmBook alarms_;
  // The participants this one has discovered: who wrote a sample, and from which host.
  struct PeerBook final : eprosima::fastdds::dds::DomainParticipantListener {
    void on_participant_discovery(eprosima::fastdds::dds::DomainParticipant*,
                                  eprosima::fastrtps::rtps::ParticipantDiscoveryInfo&& info) override;
    // a remote participant refused by authentication or access control: alarmed
    void onParticipantAuthentication(eprosima::fastdds::dds::DomainParticipant*,
                                     eprosima::fastrtps::rtps::ParticipantAuthenticationInfo&& info) override;
    void on_publisher_discovery(eprosima::fastdds::dds::DomainParticipant*,
                                eprosima::fastrtps::rtps::WriterDiscoveryInfo&& info) override;
    void on_subscriber_discovery(eprosima::fastdds::dds::DomainParticipant*,
                                 eprosima::fastrtps::rtps::ReaderDiscoveryInfo&& info) override;
    std::string describe(const eprosima::fastrtps::rtps::GuidPrefix_t& prefix) const;
    Node* node = nullptr;
    mutable std::mutex mutex;
    std::map<eprosima::fastrtps::rtps::GuidPrefix_t, std::string> peers;
    std::map<std::uint64_t, eprosima::fastrtps::rtps::GUID_t> writers;  // writer_id -> GUID
    std::set<std::string> writer_topics;
    std::map<eprosima::fastrtps::rtps::GUID_t, bool> shares;  // a discovered endpoint's data-sharing is not OFF
    std::function<void(const std::string&)> watcher;
  };
  PeerBook peers_;
  eprosima::fastdds::dds::DomainParticipant* participant_ = nullptr;
  eprosima::fastdds::dds::Publisher* publisher_ = nullptr;
  eprosima::fastdds::dds::Subscriber* subscriber_ = nullptr;
  std::map<std::string, eprosima::fastdds::dds::Topic*> topics_;
  // samples a type's deserializer refused (SafePubSubType), and how many were alarmed; one per
  // registered type, which lives as long as the participant
  struct Undecodable {
    std::string type;
    std::vector<std::string> topics;
    const std::atomic<long>* refused;
    long alarmed;
  };
  std::vector<Undecodable> undecodable_;
  std::mutex undecodable_mutex_;
  std::vector<std::unique_ptr<WriterBase>> writers_;
  mutable std::mutex readers_mutex_;  // a family's reader may be added while the node runs
  std::vector<std::unique_ptr<ReaderBase>> readers_;
  WriterBase* alarm_writer_ = nullptr;
  struct Task {
    TaskStats stats;
    TaskPriority priority = TaskPriority::kNormal;
    std::function<void(TimeNs)> fn;
    std::thread thread;
    std::atomic<TimeNs> busy_since{0};  // the running tick's start (0: sleeping)
    // Ticks the task recorded while report() held the stats: a task never waits for report(),
    // it keeps them here (its own thread's) and adds them at its next tick that finds the lock
    // free. Beyond kPendingTicks they are counted in `ticks_unrecorded`, never waited for.
    struct PendingTick {
      TimeNs release = 0, begin = 0;
      double exec_ms = 0;
      bool overrun = false;
    };
    static constexpr std::size_t kPendingTicks = 64;
    std::array<PendingTick, kPendingTicks> pending{};
    std::size_t pending_n = 0;
    long pending_lost = 0;
  };
  void record_tick(Task& t, const Task::PendingTick& tick);  // under report_mutex_
  void watch_for_stalls(const std::string& dir);
  std::thread watchdog_;
  std::vector<std::unique_ptr<Task>> tasks_;
  std::atomic<bool> running_{false};
  std::function<void(TimeNs, TimeNs)> clock_step_;
  std::atomic<std::uint64_t> clock_steps_handled_{0};
  void handle_clock_steps(const ClockSteps& steps);
  mutable std::mutex report_mutex_;
};

}  // namespace manyeyes::dds
