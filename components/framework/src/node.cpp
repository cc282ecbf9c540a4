#include "manyeyes/dds/node.hpp"

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <cstring>
#include <iostream>

#include <pthread.h>
#include <sched.h>
#include <sys/mman.h>
#include <sys/resource.h>
#include <unistd.h>

#include <fstream>
#include <mutex>
#include <sstream>

#include <fastdds/rtps/builtin/data/ReaderProxyData.h>
#include <fastdds/rtps/builtin/data/WriterProxyData.h>
#include <fastdds/rtps/common/Locator.h>
#include <fastdds/rtps/participant/ParticipantDiscoveryInfo.h>
#include <fastdds/rtps/reader/ReaderDiscoveryInfo.h>
#include <fastdds/rtps/writer/WriterDiscoveryInfo.h>
#include <fastrtps/utils/IPLocator.h>
#include <fastrtps/xmlparser/XMLProfileManager.h>
#include <fastdds/dds/domain/DomainParticipantFactory.hpp>

#include "AlarmPubSubTypes.h"
#include "manyeyes/dds/security.hpp"
#include "manyeyes/dds/topics.hpp"

namespace manyeyes::dds {

using namespace eprosima::fastdds::dds;

namespace {

const char* policy_name(QosPolicyId_t id) {
  switch (id) {
    case DURABILITY_QOS_POLICY_ID:
      return "durability";
    case DEADLINE_QOS_POLICY_ID:
      return "deadline";
    case LATENCYBUDGET_QOS_POLICY_ID:
      return "latency_budget";
    case LIVELINESS_QOS_POLICY_ID:
      return "liveliness";
    case RELIABILITY_QOS_POLICY_ID:
      return "reliability";
    case OWNERSHIP_QOS_POLICY_ID:
      return "ownership";
    case DESTINATIONORDER_QOS_POLICY_ID:
      return "destination_order";
    case PRESENTATION_QOS_POLICY_ID:
      return "presentation";
    default:
      return "policy";
  }
}

constexpr std::size_t kLatencySamples = 20000;

// SCHED_FIFO for the calling thread; one warning per process when it is refused.
bool make_realtime(const std::string& what) {
  const char* env = std::getenv("MANYEYES_REALTIME");
  if (env && std::string(env) == "0") return false;
  sched_param sp{};
  sp.sched_priority = 20;
  const int rc = pthread_setschedparam(pthread_self(), SCHED_FIFO, &sp);
  if (rc != 0) {
    static std::atomic<bool> warned{false};
    if (!warned.exchange(true))
      std::cerr << "manyeyes: " << what << ": real-time priority refused (" << std::strerror(rc)
                << "); control tasks run at normal priority\n";
    return false;
  }
  return true;
}

// CAP_IPC_LOCK in this process's effective set (/proc/self/status CapEff, bit 14).
bool may_lock_without_limit() {
  rlimit lim{};
  if (getrlimit(RLIMIT_MEMLOCK, &lim) == 0 && lim.rlim_cur == RLIM_INFINITY) return true;
  std::ifstream status("/proc/self/status");
  for (std::string line; std::getline(status, line);)
    if (line.rfind("CapEff:", 0) == 0) {
      unsigned long long caps = 0;
      std::istringstream(line.substr(7)) >> std::hex >> caps;
      return (caps >> 14) & 1ULL;
    }
  return false;
}

}  // namespace

namespace {
// Fast DDS's deadline timer fired on an endpoint: a miss only if the gap since its last sample
// exceeds the deadline (EndpointStats::deadline_missed_at_timer), for writers and readers alike.
void raise_deadline_fire(Node& node, EndpointStats& stats, AlarmKind kind, const std::string& topic, double deadline_ms,
                         int fires, const char* verb) {
  const TimeNs now = node.clock().now();
  if (const auto gap = stats.deadline_missed_at_timer(now, deadline_ms))
    node.alarms().raise(
        kind, topic, *gap, deadline_ms, now,
        std::string("no sample ") + verb + " within the deadline (" + std::to_string(fires) + " timer fires so far)");
}
}  // namespace

bool lock_process_memory() {
  // Real-time practice: a page reclaimed under a DDS thread and faulted back stalls it, so every
  // process of the live cell keeps the pages it has touched. MCL_ONFAULT locks pages as they
  // are touched instead of populating every mapping (thread stacks, arenas) up front. Only with
  // CAP_IPC_LOCK or no memlock limit: under a limit, MCL_FUTURE would make allocations fail.
  static std::once_flag once;
  static bool locked = false;
  std::call_once(once, [] {
    const char* env = std::getenv("MANYEYES_REALTIME");
    if (env && std::string(env) == "0") return;
    if (!may_lock_without_limit()) {
      std::cerr << "manyeyes: memory not locked (no CAP_IPC_LOCK and a memlock limit): pages may be reclaimed "
                   "and faulted back during the run\n";
      return;
    }
    if (mlockall(MCL_CURRENT | MCL_FUTURE | MCL_ONFAULT) != 0) {
      std::cerr << "manyeyes: mlockall refused (" << std::strerror(errno) << "): pages may be reclaimed\n";
      return;
    }
    locked = true;
  });
  return locked;
}

void name_thread(const std::string& name) {
  // the kernel keeps 15 characters: the end of the name tells threads of one component apart
  const std::string n = name.size() > 15 ? name.substr(name.size() - 15) : name;
  pthread_setname_np(pthread_self(), n.c_str());
}

TimeNs EndpointStats::count(TimeNs t) {
  if (samples.fetch_add(1) == 0) first = t;
  return last.exchange(t);
}

std::optional<double> EndpointStats::deadline_missed_at_timer(TimeNs now, double deadline_ms) {
  const TimeNs previous = last.load();
  const double gap = previous ? ns_to_ms(now - previous) : deadline_ms;
  if (gap < deadline_ms) {
    ++early_deadline_fires;
    return std::nullopt;
  }
  miss_reported = true;
  return gap;
}

std::optional<double> EndpointStats::deadline_missed_at_sample(TimeNs previous, TimeNs now, double deadline_ms) {
  const bool reported = miss_reported.exchange(false);
  if (!previous || reported || std::isinf(deadline_ms)) return std::nullopt;
  const double gap = ns_to_ms(now - previous);
  if (gap <= deadline_ms) return std::nullopt;
  return gap;
}

void EndpointStats::latency(double ms) {
  std::lock_guard<std::mutex> lock(latency_mutex);
  if (latencies_ms.size() < kLatencySamples) latencies_ms.push_back(static_cast<float>(ms));
}

nlohmann::json EndpointStats::report() const {
  nlohmann::json j;
  j["topic"] = topic;
  j["role"] = role;
  j["direction"] = direction;
  j["samples"] = samples.load();
  j["matched"] = matched.load();
  const long n = samples.load();
  const TimeNs span = last.load() - first.load();
  j["rate_hz"] = (n > 1 && span > 0) ? (n - 1) / ns_to_s(span) : 0.0;
  if (early_deadline_fires.load()) j["deadline_timer_early"] = early_deadline_fires.load();
  if (loanable && direction == "out") {
    // the writer's own copy of a sample: none on a loan, one when serialized
    j["loaned"] = loaned.load();
    j["serialized"] = n - loaned.load();
    j["loans_refused"] = loans_refused.load();
  }
  if (loanable && direction == "in") {
    nlohmann::json paths;
    long taken = 0, copies = 0;
    for (const auto p : kSamplePaths) {
      const long k = by_path[static_cast<std::size_t>(p)].load();
      paths[path_name(p)] = k;
      taken += k;
      copies += k * path_copies(p);
    }
    j["paths"] = paths;
    // taken on loan: the reader adds no copy; the path's copies, per sample
    j["path_copies_per_sample"] = taken ? static_cast<double>(copies) / taken : 0.0;
    j["overwritten"] = overwritten.load();
  }
  auto& self = const_cast<EndpointStats&>(*this);
  std::lock_guard<std::mutex> lock(self.latency_mutex);
  if (!latencies_ms.empty()) {
    std::vector<float> v = latencies_ms;
    std::sort(v.begin(), v.end());
    j["latency_ms"] = {{"median", v[v.size() / 2]}, {"p95", v[v.size() * 95 / 100]}, {"max", v.back()}};
  }
  return j;
}

nlohmann::json TaskStats::report() const {
  return {{"name", name},
          {"realtime", realtime},
          {"period_ms", ns_to_ms(period)},
          {"ticks", ticks},
          {"overruns", overruns},
          {"ticks_unrecorded", ticks_unrecorded},
          {"mean_exec_ms", ticks ? sum_exec_ms / ticks : 0.0},
          {"max_exec_ms", max_exec_ms},
          // release to start (the wake-up's lateness) and |start-to-start - release-to-release|
          {"release_late_p99_ms", ns_to_ms(timing.release_late().quantile(0.99))},
          {"release_late_max_ms", ns_to_ms(timing.release_late().max())},
          {"period_jitter_p99_ms", ns_to_ms(timing.period_jitter().quantile(0.99))},
          {"period_jitter_max_ms", ns_to_ms(timing.period_jitter().max())}};
}

// ---- writer side -------------------------------------------------------------------------

void* WriterBase::lend() {
  if (!stats_.loanable || !shares_ || !readers_share_) return nullptr;
  void* sample = nullptr;
  if (writer_->loan_sample(sample) != ReturnCode_t::RETCODE_OK || !sample) {
    ++stats_.loans_refused;  // the pool's payloads are all in use: this sample is serialized
    return nullptr;
  }
  std::lock_guard<std::mutex> lock(loan_mutex_);
  loans_.insert(sample);
  return sample;
}

void WriterBase::unlend(void* sample) {
  {
    std::lock_guard<std::mutex> lock(loan_mutex_);
    if (!loans_.erase(sample)) return;
  }
  writer_->discard_loan(sample);
}

bool WriterBase::write_raw(void* sample, TimeNs stamp) {
  if (stamp == 0) stamp = node_.clock().now();
  const eprosima::fastrtps::Time_t t(static_cast<int32_t>(stamp / kNsPerSec), static_cast<uint32_t>(stamp % kNsPerSec));
  bool loaned = false;
  if (stats_.loanable) {
    std::lock_guard<std::mutex> lock(loan_mutex_);
    loaned = loans_.erase(sample) > 0;
  }
  const auto rc = writer_->write_w_timestamp(sample, HANDLE_NIL, t);
  if (rc != ReturnCode_t::RETCODE_OK) {
    if (loaned) writer_->discard_loan(sample);  // a failed write keeps the loan: handed back
    node_.raise(alarm_kind::kWriteFailed, topic_, static_cast<double>(rc()), 0, "DataWriter::write returned an error");
    return false;
  }
  if (loaned) ++stats_.loaned;
  const TimeNs now = node_.clock().now();
  if (const auto gap = stats_.deadline_missed_at_sample(stats_.count(now), now, deadline_ms_))
    node_.alarms().raise(alarm_kind::kDeadlineOffered, topic_, *gap, deadline_ms_, now,
                         "the gap before this sample exceeded the offered deadline");
  return true;
}

void WriterBase::on_publication_matched(DataWriter*, const PublicationMatchedStatus& s) {
  stats_.matched = s.current_count;
  try {
    eprosima::fastrtps::rtps::GUID_t reader;
    eprosima::fastrtps::rtps::iHandle2GUID(reader, s.last_subscription_handle);
    std::lock_guard<std::mutex> lock(loan_mutex_);
    if (s.current_count_change > 0)
      matched_readers_.insert(reader);
    else if (s.current_count_change < 0)
      matched_readers_.erase(reader);
    // a reader's data-sharing QoS is in the peer book before it is matched (PDP::addReaderProxyData
    // tells the participant's listener, then pairs it)
    bool share = true;
    for (const auto& r : matched_readers_) share = share && node_.path_with(r, shares_) == SamplePath::kDataSharing;
    readers_share_ = share;
  } catch (...) {  // nothing leaves a Fast DDS listener
  }
}

void WriterBase::on_offered_deadline_missed(DataWriter*, const OfferedDeadlineMissedStatus& s) {
  raise_deadline_fire(node_, stats_, alarm_kind::kDeadlineOffered, topic_, deadline_ms_, s.total_count, "written");
}

void WriterBase::on_offered_incompatible_qos(DataWriter*, const OfferedIncompatibleQosStatus& s) {
  node_.raise(alarm_kind::kIncompatibleQos, topic_, static_cast<double>(s.total_count), 0,
              std::string("a reader requested an incompatible ") + policy_name(s.last_policy_id) + " (policy id " +
                  std::to_string(s.last_policy_id) + "); profile " + node_.contract(role_).writer.profile);
}

void WriterBase::on_liveliness_lost(DataWriter*, const LivelinessLostStatus& s) {
  node_.raise(alarm_kind::kLivelinessLost, topic_, static_cast<double>(s.total_count),
              node_.contract(role_).writer.lease_ms, "this writer did not assert liveliness within its lease");
}

// ---- reader side -------------------------------------------------------------------------

std::uint64_t writer_id(const eprosima::fastrtps::rtps::InstanceHandle_t& handle) {
  std::uint64_t h = 1469598103934665603ULL;  // FNV-1a over the GUID's 16 bytes
  for (int i = 0; i < 16; ++i) h = (h ^ handle.value[i]) * 1099511628211ULL;
  return h ? h : 1;
}

SampleMeta ReaderBase::accept(const SampleInfo& info) {
  SampleMeta m;
  m.source = info.source_timestamp.to_ns();
  m.reception = info.reception_timestamp.to_ns() + node_.clock().system_correction();
  m.writer = writer_id(info.publication_handle);
  const TimeNs previous = stats_.count(m.reception);
  if (const auto gap = stats_.deadline_missed_at_sample(previous, m.reception, deadline_ms_))
    node_.alarms().raise(alarm_kind::kDeadlineRequested, topic_, *gap, deadline_ms_, m.reception,
                         "the gap before this sample exceeded the requested deadline");
  const double lat = m.latency_ms();
  stats_.latency(lat);
  // Stamped ahead of this host's clock: the writer's host runs ahead (or this one behind), and
  // every age and lease measured from its stamps is wrong by as much.
  if (-lat > node_.contracts().clock_tolerance_ms())
    node_.raise(alarm_kind::kClockOffset, topic_, -lat, node_.contracts().clock_tolerance_ms(),
                "a sample from " + node_.peer(info.sample_identity.writer_guid().guidPrefix) + " is stamped " +
                    std::to_string(-lat) +
                    " ms ahead of this host's clock: that host's clock is ahead, or this one's "
                    "behind");
  // Fast DDS carries latency_budget but never enforces it: this is the check.
  if (lat > budget_ms_)
    node_.raise(alarm_kind::kLatencyBudget, topic_, lat, budget_ms_,
                node_.contract(role_).capture_stamped ? "capture to reception" : "write to reception");
  return m;
}

void ReaderBase::count_path(const SampleInfo& info) {
  stats_.path(node_.path_with(info.sample_identity.writer_guid(), shares_));
}

void ReaderBase::overwritten() {
  ++stats_.overwritten;
  node_.alarms().raise(alarm_kind::kSampleLost, topic_, static_cast<double>(stats_.overwritten.load()), 0,
                       node_.clock().now(),
                       "a sample overwritten in its writer's shared segment before it was read to the end (the "
                       "reader fell a whole history behind)");
}

void ReaderBase::malformed() {
  node_.raise(alarm_kind::kMalformedSample, topic_, 0, 0,
              "a loaned sample whose sequence is longer than its type's bound: refused");
}

bool ReaderBase::writer_matched(std::uint64_t writer) const {
  std::lock_guard<std::mutex> lock(matched_mutex_);
  return matched_writers_.count(writer) > 0;
}

void ReaderBase::on_subscription_matched(DataReader* r, const SubscriptionMatchedStatus& s) {
  stats_.matched = s.current_count;
  try {
    const std::uint64_t w = writer_id(s.last_publication_handle);
    std::lock_guard<std::mutex> lock(matched_mutex_);
    if (s.current_count_change > 0)
      matched_writers_.insert(w);
    else if (s.current_count_change < 0)
      matched_writers_.erase(w);
  } catch (...) {  // nothing leaves a Fast DDS listener
  }
  // an exclusively owned stream (the Alters) with a second writer: the first is obeyed, and
  // the second is no accident
  if (s.current_count > 1 && s.current_count_change > 0 && r &&
      r->get_qos().ownership().kind == EXCLUSIVE_OWNERSHIP_QOS)
    node_.raise(alarm_kind::kSecondWriter, topic_, s.current_count, 1,
                std::to_string(s.current_count) +
                    " writers on an exclusively owned topic: only the strongest (the "
                    "first started) is taken, the others are ignored while it is alive");
}

void ReaderBase::on_requested_deadline_missed(DataReader*, const RequestedDeadlineMissedStatus& s) {
  raise_deadline_fire(node_, stats_, alarm_kind::kDeadlineRequested, topic_, deadline_ms_, s.total_count, "received");
}

void ReaderBase::on_requested_incompatible_qos(DataReader*, const RequestedIncompatibleQosStatus& s) {
  node_.raise(alarm_kind::kIncompatibleQos, topic_, static_cast<double>(s.total_count), 0,
              std::string("a writer offered an incompatible ") + policy_name(s.last_policy_id) + " (policy id " +
                  std::to_string(s.last_policy_id) + "); profile " + node_.contract(role_).reader.profile);
}

void ReaderBase::on_liveliness_changed(DataReader*, const LivelinessChangedStatus& s) {
  if (s.not_alive_count_change > 0)
    node_.raise(
        alarm_kind::kLivelinessChanged, topic_, static_cast<double>(s.not_alive_count),
        node_.contract(role_).reader.lease_ms,
        "a writer stopped asserting liveliness within its lease (" + std::to_string(s.alive_count) + " still alive)");
}

void ReaderBase::on_sample_lost(DataReader*, const SampleLostStatus& s) {
  node_.alarms().raise(alarm_kind::kSampleLost, topic_, static_cast<double>(s.total_count), 0, node_.clock().now(),
                       "samples lost in transport",
                       static_cast<std::uint32_t>(std::max<long>(1, static_cast<long>(s.total_count_change))));
}

void ReaderBase::on_sample_rejected(DataReader*, const SampleRejectedStatus& s) {
  node_.alarms().raise(alarm_kind::kSampleRejected, topic_, static_cast<double>(s.total_count), 0, node_.clock().now(),
                       "samples rejected (resource limits)",
                       static_cast<std::uint32_t>(std::max<long>(1, static_cast<long>(s.total_count_change))));
}

// ---- node --------------------------------------------------------------------------------

namespace {
std::atomic<Transport> g_transport{Transport::kLocal};
}  // namespace

std::uint32_t first_writer_strength(TimeNs start) {
  // 2^31 - 1 less the steps since 2026-01-01 (ties within a step go to the larger GUID, as DDS says)
  constexpr TimeNs kEpoch2026 = 1767225600LL * kNsPerSec;
  const long long steps = std::max<long long>(0, (start - kEpoch2026) / kOwnershipStep);
  return static_cast<std::uint32_t>(std::max<long long>(1, 2147483647LL - steps));
}

void set_transport(Transport t) { g_transport = t; }
Transport transport() { return g_transport; }
const char* transport_name(Transport t) { return t == Transport::kUdp ? "udp" : "local"; }

Node::Node(std::string component, const ContractSet& contracts, int domain_id, Clock& clock)
    : name_(std::move(component)), contracts_(contracts), clock_(clock), alarms_(name_) {
  memory_locked_ = lock_process_memory();
  auto* factory = DomainParticipantFactory::get_instance();
  DomainParticipantQos pqos;
  const char* profile = transport() == Transport::kUdp ? kParticipantProfileUdp : kParticipantProfile;
  if (factory->get_participant_qos_from_profile(profile, pqos) != ReturnCode_t::RETCODE_OK)
    throw std::runtime_error(contracts.file() + ": participant profile " + profile + " is not loaded");
  pqos.name(name_);
  apply_security(pqos, name_);  // --secure DIR: this component's identity and permissions
  peers_.node = this;
  participant_ = factory->create_participant(domain_id, pqos, &peers_, StatusMask::none());
  if (!participant_)
    throw std::runtime_error("component " + name_ + ": cannot create a DDS participant on domain " +
                             std::to_string(domain_id) + " (valid domains 0-232)" +
                             (security_dir().empty() ? std::string()
                                                     : "; or DDS Security refused the files in " + security_dir() +
                                                           " (the SECURITY error above says which)"));
  publisher_ = participant_->create_publisher(PUBLISHER_QOS_DEFAULT);
  subscriber_ = participant_->create_subscriber(SUBSCRIBER_QOS_DEFAULT);
  // an identity that may publish nothing (the recorder) keeps its alarms in its report
  const SecurityIdentity* id = security_dir().empty() ? nullptr : identity_for(name_);
  if (!id || !id->publish.empty()) alarm_writer_ = &writer<AlarmPubSubType>(topics::alarms(), "alarm");
}

void Node::PeerBook::on_participant_discovery(DomainParticipant*,
                                              eprosima::fastrtps::rtps::ParticipantDiscoveryInfo&& info) {
  using Status = eprosima::fastrtps::rtps::ParticipantDiscoveryInfo::DISCOVERY_STATUS;
  try {
    std::string where;
    for (const auto& l : info.info.default_locators.unicast)
      if (l.kind == LOCATOR_KIND_UDPv4) {
        where = eprosima::fastrtps::rtps::IPLocator::toIPv4string(l);
        break;
      }
    std::string d = "participant '" + std::string(info.info.m_participantName.c_str()) + "'";
    d += where.empty() ? " on this host (shared memory)" : " at " + where;
    std::lock_guard<std::mutex> lock(mutex);
    if (info.status == Status::REMOVED_PARTICIPANT || info.status == Status::DROPPED_PARTICIPANT)
      return;  // kept: a late sample of a participant that left still names it
    peers[info.info.m_guid.guidPrefix] = d;
  } catch (...) {  // nothing leaves a Fast DDS listener
  }
}

void Node::PeerBook::onParticipantAuthentication(DomainParticipant*,
                                                 eprosima::fastrtps::rtps::ParticipantAuthenticationInfo&& info) {
  using Status = eprosima::fastrtps::rtps::ParticipantAuthenticationInfo::AUTHENTICATION_STATUS;
  if (info.status != Status::UNAUTHORIZED_PARTICIPANT || !node) return;
  try {
    std::ostringstream o;
    o << "a participant failed authentication and was refused (GUID prefix " << info.guid.guidPrefix
      << "): no certificate of this cell's CA, or permissions it does not sign";
    node->raise(alarm_kind::kUnauthorizedParticipant, "", 1, 0, o.str());
  } catch (...) {  // nothing leaves a Fast DDS listener
  }
}

void Node::PeerBook::on_publisher_discovery(DomainParticipant*, eprosima::fastrtps::rtps::WriterDiscoveryInfo&& info) {
  using Status = eprosima::fastrtps::rtps::WriterDiscoveryInfo::DISCOVERY_STATUS;
  try {
    const std::string topic = info.info.topicName().to_string();
    std::function<void(const std::string&)> fn;
    {
      std::lock_guard<std::mutex> lock(mutex);
      const eprosima::fastrtps::rtps::GUID_t& guid = info.info.guid();
      writers[writer_id(eprosima::fastrtps::rtps::InstanceHandle_t(guid))] =
          guid;  // kept after it goes: a late alarm still names it
      shares[guid] = info.info.m_qos.data_sharing.kind() != OFF;
      if (info.status != Status::DISCOVERED_WRITER || !writer_topics.insert(topic).second) return;
      fn = watcher;
    }
    if (fn) fn(topic);
  } catch (...) {  // nothing leaves a Fast DDS listener
  }
}

void Node::PeerBook::on_subscriber_discovery(DomainParticipant*, eprosima::fastrtps::rtps::ReaderDiscoveryInfo&& info) {
  try {
    std::lock_guard<std::mutex> lock(mutex);
    shares[info.info.guid()] = info.info.m_qos.data_sharing.kind() != OFF;
  } catch (...) {  // nothing leaves a Fast DDS listener
  }
}

std::string Node::PeerBook::describe(const eprosima::fastrtps::rtps::GuidPrefix_t& prefix) const {
  std::lock_guard<std::mutex> lock(mutex);
  const auto it = peers.find(prefix);
  if (it != peers.end()) return it->second;
  std::ostringstream o;
  o << "an undiscovered participant (GUID prefix " << prefix << ")";
  return o.str();
}

Node::~Node() {
  stop();
  if (participant_) {
    for (auto& w : writers_)
      if (w->writer_) w->writer_->set_listener(nullptr);
    participant_->delete_contained_entities();
    DomainParticipantFactory::get_instance()->delete_participant(participant_);
  }
}

void Node::require_new_topic(const std::string& name) const {
  if (topics_.count(name))
    throw std::logic_error("component " + name_ + ": topic " + name + " already has a typed endpoint on this node");
}

Topic* Node::topic_named(const std::string& name, const std::string& type_name) {
  if (auto it = topics_.find(name); it != topics_.end()) {
    if (it->second->get_type_name() != type_name)
      throw std::logic_error("component " + name_ + ": topic " + name + " is of type " + it->second->get_type_name() +
                             ", not " + type_name);
    return it->second;
  }
  Topic* t = participant_->create_topic(name, type_name, TOPIC_QOS_DEFAULT);
  if (!t) throw std::runtime_error("component " + name_ + ": cannot create topic " + name);
  topics_[name] = t;
  return t;
}

void Node::attach_writer(WriterBase& w, Topic* topic, const std::string& role) {
  const auto& c = contract(role);
  w.stats_.topic = w.topic_;
  w.stats_.role = role;
  w.stats_.direction = "out";
  // Every writer gets its own listener with the deadline mask: Fast DDS 2.9.1 crashes when a
  // writer's deadline miss falls through to the publisher/participant listener.
  w.deadline_ms_ = c.writer.deadline_ms;
  DataWriterQos qos;
  if (publisher_->get_datawriter_qos_from_profile(c.writer.profile, qos) != ReturnCode_t::RETCODE_OK)
    throw std::runtime_error(contracts_.file() + ": writer profile " + c.writer.profile + " is not loaded");
  // the network, not a shared segment; and data-sharing would bypass the security plugins
  if (transport() == Transport::kUdp || !security_dir().empty()) qos.data_sharing().off();
  if (c.first_writer_owns) {
    if (qos.ownership().kind != EXCLUSIVE_OWNERSHIP_QOS)
      throw std::runtime_error(contracts_.file() + ": " + c.writer.profile +
                               " has manyeyes.ownership = first_writer but not EXCLUSIVE ownership");
    qos.ownership_strength().value = first_writer_strength(clock_.now());
  }
  w.shares_ = qos.data_sharing().kind() != OFF;
  w.writer_ = publisher_->create_datawriter(topic, qos, &w, StatusMask::all());
  if (!w.writer_)
    throw std::runtime_error("component " + name_ + ": cannot create writer on " + w.topic_ + " with profile " +
                             c.writer.profile + " of " + contracts_.file());
}

void Node::attach_reader(ReaderBase& r, Topic* topic, const std::string& role) {
  const auto& c = contract(role);
  r.stats_.topic = r.topic_;
  r.stats_.role = role;
  r.stats_.direction = "in";
  r.deadline_ms_ = c.reader.deadline_ms;
  DataReaderQos qos;
  if (subscriber_->get_datareader_qos_from_profile(c.reader.profile, qos) != ReturnCode_t::RETCODE_OK)
    throw std::runtime_error(contracts_.file() + ": reader profile " + c.reader.profile + " is not loaded");
  if (transport() == Transport::kUdp || !security_dir().empty()) qos.data_sharing().off();
  // A sample read on loan is never deserialized: its buffer must hold the type's largest sample
  // whatever its writer sent, so a frame that claims more pixels than it carries is read within it
  const auto policy = qos.endpoint().history_memory_policy;
  if (r.stats_.loanable && policy != eprosima::fastrtps::rtps::PREALLOCATED_MEMORY_MODE &&
      policy != eprosima::fastrtps::rtps::PREALLOCATED_WITH_REALLOC_MEMORY_MODE)
    throw std::runtime_error(contracts_.file() + ": reader profile " + c.reader.profile +
                             ": historyMemoryPolicy must be PREALLOCATED or PREALLOCATED_WITH_REALLOC for a type "
                             "read on loan (" +
                             topic->get_type_name() + ")");
  r.shares_ = qos.data_sharing().kind() != OFF;
  r.reader_ = subscriber_->create_datareader(topic, qos, &r, StatusMask::all());
  if (!r.reader_)
    throw std::runtime_error("component " + name_ + ": cannot create reader on " + r.topic_ + " with profile " +
                             c.reader.profile + " of " + contracts_.file());
}

void ReaderBase::failed(const std::string& what) {
  try {
    node_.raise(alarm_kind::kHandlerFailed, topic_, 1, 0, node_.name() + " (reader " + topic_ + "): " + what);
  } catch (...) {
  }
}

void Node::every(const std::string& task, TimeNs period, std::function<void(TimeNs)> fn, TaskPriority priority) {
  if (period <= 0) throw std::invalid_argument("task " + task + ": period must be > 0");
  auto t = std::make_unique<Task>();
  t->stats.name = task;
  t->stats.period = period;
  t->stats.timing = TickTiming(period);
  t->priority = priority;
  t->fn = std::move(fn);
  tasks_.push_back(std::move(t));
}

void Node::publish_alarms(TimeNs now, bool flush) {
  std::unique_lock<std::mutex> undecodable_lock(undecodable_mutex_);
  for (auto& u : undecodable_) {
    const long n = u.refused->load();
    if (n == u.alarmed) continue;
    std::string topics;
    for (const auto& t : u.topics) topics += (topics.empty() ? "" : ", ") + t;
    alarms_.raise(alarm_kind::kMalformedSample, u.topics.size() == 1 ? u.topics.front() : u.type,
                  static_cast<double>(n - u.alarmed), 0, now,
                  "refused: " + std::to_string(n - u.alarmed) + " sample(s) that do not decode as " + u.type + " (on " +
                      topics + "; the deserializer threw or ran out)",
                  static_cast<std::uint32_t>(n - u.alarmed));
    u.alarmed = n;
  }
  undecodable_lock.unlock();
  for (auto& a : alarms_.take(now, flush)) {
    Alarm s;
    s.source(a.source);
    s.topic(a.topic);
    s.kind(a.kind);
    s.measured(a.measured);
    s.contract(std::isinf(a.contract) ? -1.0 : a.contract);
    s.stamp_ns(static_cast<unsigned long long>(a.stamp));
    s.count(a.count);
    s.detail(a.detail);
    s.episode_start_ns(static_cast<unsigned long long>(a.episode_start));
    s.episode_events(a.episode_events);
    s.episode_worst(a.episode_worst);
    s.episode_ended(a.episode_closed);
    // stamped on this node's clock like every other sample (Fast DDS's own stamp would be the
    // system clock's, off by any step injected here)
    if (alarm_writer_)
      alarm_writer_->raw()->write_w_timestamp(
          &s, HANDLE_NIL,
          eprosima::fastrtps::Time_t(static_cast<int32_t>(now / kNsPerSec), static_cast<uint32_t>(now % kNsPerSec)));
  }
}

void Node::start() {
  if (running_.exchange(true)) return;
  if (const char* dir = std::getenv("MANYEYES_STALL_DUMP")) watch_for_stalls(dir);
  every("alarms", 50 * kNsPerMs, [this](TimeNs now) { publish_alarms(now, false); });
  for (auto& tp : tasks_) {
    Task* t = tp.get();
    t->thread = std::thread([this, t] {
      name_thread(name_ + "/" + t->stats.name);
      if (t->priority == TaskPriority::kRealtime) t->stats.realtime = make_realtime(name_ + "/" + t->stats.name);
      const TimeNs p = t->stats.period;
      TimeNs next = (clock_.now() / p + 1) * p;
      std::uint64_t steps_seen = clock_.steps().count;
      while (running_) {
        // the wait runs on the monotonic clock, to the tick's time as the synchronised clock
        // reads now: a step during it moves neither the wake-up nor, stalling, the task
        bool stopped = false;
        for (;;) {
          const TimeNs left = next - clock_.now();       // reading the clock finds its steps:
          if (left <= 0 || clock_.steps().count != steps_seen) break;  // a step is handled below
          if (!clock_.sleep_until_monotonic(clock_.monotonic() + left)) {
            stopped = true;
            break;
          }
        }
        if (stopped || !running_) break;
        if (const ClockSteps steps = clock_.steps(); steps.count != steps_seen) {
          steps_seen = steps.count;
          handle_clock_steps(steps);
          // the grid as the stepped clock reads it: this tick is its latest point
          next = (clock_.now() / p) * p;
        }
        const TimeNs release = next, begin = clock_.now();
        t->busy_since = begin;
        // nothing thrown by a task leaves its thread: alarmed, and the task ticks on
        try {
          t->fn(next);
        } catch (const std::exception& e) {
          raise(alarm_kind::kHandlerFailed, t->stats.name, 1, 0, name_ + " (task " + t->stats.name + "): " + e.what());
        } catch (...) {
          raise(alarm_kind::kHandlerFailed, t->stats.name, 1, 0,
                name_ + " (task " + t->stats.name + "): unknown exception");
        }
        const TimeNs end = clock_.now();
        t->busy_since = 0;
        const double exec = ns_to_ms(end - begin);
        bool overrun = false;
        next += p;
        if (end >= next) {  // the tick ran into the next one: skip to the next free slot
          overrun = true;
          next = (end / p + 1) * p;
        }
        {
          // the stats are report()'s too: never waited for (Task::pending)
          const Task::PendingTick tick{release, begin, exec, overrun};
          std::unique_lock<std::mutex> lock(report_mutex_, std::try_to_lock);
          if (lock.owns_lock()) {
            for (std::size_t i = 0; i < t->pending_n; ++i) record_tick(*t, t->pending[i]);
            t->pending_n = 0;
            t->stats.ticks_unrecorded += t->pending_lost;
            t->pending_lost = 0;
            record_tick(*t, tick);
          } else if (t->pending_n < Task::kPendingTicks) {
            t->pending[t->pending_n++] = tick;
          } else {
            ++t->pending_lost;
          }
        }
        // measured: the tick's response time, release to end (a late wake-up counts, as it does
        // for whatever waits on the task), with the execution time in the detail
        if (overrun)
          raise(alarm_kind::kPeriodOverrun, t->stats.name, ns_to_ms(end - release), ns_to_ms(p),
                "task " + t->stats.name + " ended its tick " + std::to_string(ns_to_ms(end - release)) +
                    " ms after its release (" + std::to_string(ns_to_ms(begin - release)) + " ms late, ran " +
                    std::to_string(exec) + " ms), past its period");
      }
    });
  }
}

void Node::record_tick(Task& t, const Task::PendingTick& tick) {
  ++t.stats.ticks;
  t.stats.timing.tick(tick.release, tick.begin);
  t.stats.sum_exec_ms += tick.exec_ms;
  t.stats.max_exec_ms = std::max(t.stats.max_exec_ms, tick.exec_ms);
  if (tick.overrun) ++t.stats.overruns;
}

void Node::handle_clock_steps(const ClockSteps& steps) {
  // once per step, by the first task that sees it; nothing thrown leaves the task
  std::uint64_t handled = clock_steps_handled_.load();
  while (handled < steps.count)
    if (clock_steps_handled_.compare_exchange_weak(handled, steps.count)) {
      try {
        raise(alarm_kind::kClockStep, "clock", ns_to_ms(steps.last), ClockStepDetector::kThreshold / 1e6,
              "the synchronised clock stepped " + std::to_string(ns_to_ms(steps.last)) + " ms (" +
                  std::to_string(steps.count - handled) +
                  " step(s) since the last seen): periods go on, on the monotonic clock, on the stepped clock's grid");
        if (clock_step_) clock_step_(steps.last, clock_.now());
      } catch (const std::exception& e) {
        raise(alarm_kind::kHandlerFailed, "clock", 1, 0, name_ + " (clock step): " + e.what());
      }
      return;
    }
}

void Node::watch_for_stalls(const std::string& dir) {
  // Diagnosis (MANYEYES_STALL_DUMP=DIR): a task busy in one tick for ten of its periods, and at
  // least 100 ms, gets every thread's stack written to DIR by gdb, at most three times a process.
  watchdog_ = std::thread([this, dir] {
    name_thread(name_ + "/watchdog");
    int dumps = 0;
    while (running_ && dumps < 3) {
      std::this_thread::sleep_for(std::chrono::milliseconds(20));
      const TimeNs now = clock_.now();
      for (auto& t : tasks_) {
        const TimeNs since = t->busy_since.load();
        if (since == 0 || now - since < std::max<TimeNs>(10 * t->stats.period, 100 * kNsPerMs)) continue;
        const std::string file = dir + "/stall_" + std::to_string(::getpid()) + "_" + std::to_string(dumps) + ".txt";
        std::cerr << "manyeyes: " << name_ << "/" << t->stats.name << " busy for " << ns_to_ms(now - since)
                  << " ms: thread stacks in " << file << "\n";
        const std::string cmd =
            "gdb -p " + std::to_string(::getpid()) + " -batch -ex 'thread apply all bt' > " + file + " 2>&1";
        if (std::system(cmd.c_str()) != 0) std::cerr << "manyeyes: gdb could not attach\n";
        ++dumps;
        break;
      }
    }
  });
}

void Node::stop() {
  const bool was_running = running_.exchange(false);
  if (watchdog_.joinable()) watchdog_.join();
  for (auto& t : tasks_)
    if (t->thread.joinable()) t->thread.join();
  {
    std::lock_guard<std::mutex> lock(report_mutex_);  // what the tasks kept while report() ran
    for (auto& t : tasks_) {
      for (std::size_t i = 0; i < t->pending_n; ++i) record_tick(*t, t->pending[i]);
      t->pending_n = 0;
      t->stats.ticks_unrecorded += t->pending_lost;
      t->pending_lost = 0;
    }
  }
  // Deleting a reader waits for its listener to return, so after this no callback can reach
  // a component that is about to be destroyed.
  std::unique_lock<std::mutex> readers_lock(readers_mutex_);
  for (auto& r : readers_)
    if (r->reader_) {
      r->reader_->set_listener(nullptr);
      subscriber_->delete_datareader(r->reader_);
      r->reader_ = nullptr;
    }
  readers_lock.unlock();
  if (was_running) publish_alarms(clock_.now(), true);
}

void Node::watch_writers(std::function<void(const std::string& topic)> fn) {
  std::set<std::string> known;
  {
    std::lock_guard<std::mutex> lock(peers_.mutex);
    peers_.watcher = fn;
    known = peers_.writer_topics;
  }
  for (const auto& t : known) fn(t);
}

SamplePath Node::path_with(const eprosima::fastrtps::rtps::GUID_t& remote, bool local_shares) const {
  PathFacts f;
  const auto self = participant_->guid();
  f.same_process = self.is_on_same_process_as(remote);
  f.same_host = self.is_on_same_host_as(remote);
  f.intraprocess_delivery =
      eprosima::fastrtps::xmlparser::XMLProfileManager::library_settings().intraprocess_delivery !=
      eprosima::fastrtps::INTRAPROCESS_OFF;
  f.reader_shares = local_shares;  // one end is ours; which end does not change the path
  {
    std::lock_guard<std::mutex> lock(peers_.mutex);
    const auto it = peers_.shares.find(remote);
    f.writer_shares = it != peers_.shares.end() && it->second;
  }
  return sample_path(f);
}

std::string Node::describe_writer(std::uint64_t writer) const {
  eprosima::fastrtps::rtps::GUID_t guid;
  {
    std::lock_guard<std::mutex> lock(peers_.mutex);
    const auto it = peers_.writers.find(writer);
    if (it == peers_.writers.end()) return "an undiscovered writer (" + std::to_string(writer) + ")";
    guid = it->second;
  }
  std::ostringstream o;
  o << peer(guid.guidPrefix) << ", writer " << guid;
  return o.str();
}

bool Node::writer_matched(const std::string& topic, std::uint64_t writer) const {
  std::lock_guard<std::mutex> lock(readers_mutex_);
  for (const auto& r : readers_)
    if (r->topic() == topic && r->writer_matched(writer)) return true;
  return false;
}

TimeNs Node::participant_lease() const {
  const auto& d = participant_->get_qos().wire_protocol().builtin.discovery_config.leaseDuration;
  return static_cast<TimeNs>(d.seconds) * kNsPerSec + static_cast<TimeNs>(d.nanosec);
}

nlohmann::json Node::report() const {
  nlohmann::json j;
  j["component"] = name_;
  j["memory_locked"] = memory_locked_;
  for (const auto& w : writers_) j["endpoints"].push_back(w->stats_.report());
  {
    std::lock_guard<std::mutex> lock(readers_mutex_);
    for (const auto& r : readers_) j["endpoints"].push_back(r->stats_.report());
  }
  {
    // copied under the lock, written out after it: the tasks do not wait for it anyway
    std::vector<TaskStats> stats;
    stats.reserve(tasks_.size());
    {
      std::lock_guard<std::mutex> lock(report_mutex_);
      for (const auto& t : tasks_) stats.push_back(t->stats);
    }
    for (const auto& st : stats) j["tasks"].push_back(st.report());
  }
  j["alarms"] = alarms_.counts();
  return j;
}

}  // namespace manyeyes::dds
