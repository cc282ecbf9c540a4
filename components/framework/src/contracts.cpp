#include "manyeyes/dds/contracts.hpp"

#include "manyeyes/dds/alarm_book.hpp"

#include <algorithm>
#include <cmath>
#include <fstream>
#include <sstream>

#include <fastrtps/attributes/PublisherAttributes.h>
#include <fastrtps/attributes/SubscriberAttributes.h>
#include <fastrtps/xmlparser/XMLProfileManager.h>
#include <tinyxml2.h>
#include <fastdds/dds/domain/DomainParticipantFactory.hpp>

namespace manyeyes::dds {

using namespace eprosima::fastdds::dds;
namespace xml = eprosima::fastrtps::xmlparser;

const std::vector<std::string> kTopicRoles = {
    "camera_frame",  "camera_info",    "joint_state",       "object_detections",
    "occupancy_map", "tracked_object", "alter_command",     "alarm",
    "sim_truth",     "lamp",           "supervisor_status", "protective_field"};

namespace {

double to_ms(const eprosima::fastrtps::Duration_t& d) {
  if (d == eprosima::fastrtps::c_TimeInfinite || d.seconds >= 0x7fffffff) return kInfinite;
  return d.seconds * 1e3 + d.nanosec / 1e6;
}

std::string fmt(double ms) {
  if (std::isinf(ms)) return "infinite";
  std::ostringstream s;
  s << ms << " ms";
  return s.str();
}

int liveliness_rank(LivelinessQosPolicyKind k) {
  switch (k) {
    case AUTOMATIC_LIVELINESS_QOS:
      return 0;
    case MANUAL_BY_PARTICIPANT_LIVELINESS_QOS:
      return 1;
    case MANUAL_BY_TOPIC_LIVELINESS_QOS:
      return 2;
  }
  return 0;
}

template <class Qos, class Topic>
EndpointContract endpoint(const std::string& profile, const Qos& q, const Topic& topic) {
  EndpointContract e;
  e.profile = profile;
  e.deadline_ms = to_ms(q.m_deadline.period);
  e.latency_budget_ms = to_ms(q.m_latencyBudget.duration);
  if (e.latency_budget_ms == 0) e.latency_budget_ms = kInfinite;  // 0, the DDS default: no budget
  e.reliable = q.m_reliability.kind == RELIABLE_RELIABILITY_QOS;
  e.durability = static_cast<int>(q.m_durability.kind);
  e.liveliness = liveliness_rank(q.m_liveliness.kind);
  e.lease_ms = to_ms(q.m_liveliness.lease_duration);
  e.keep_all = topic.historyQos.kind == KEEP_ALL_HISTORY_QOS;
  e.depth = topic.historyQos.depth;
  if (e.reliable) e.max_blocking_ms = to_ms(q.m_reliability.max_blocking_time);
  return e;
}

std::vector<std::string> split_words(const std::string& s) {
  std::istringstream in(s);
  std::vector<std::string> out;
  for (std::string w; in >> w;) out.push_back(w);
  return out;
}

// Every <data_writer>/<data_reader> element with this profile_name, wherever it sits.
void find_profiles(tinyxml2::XMLElement* e, const std::string& name, std::vector<tinyxml2::XMLElement*>& out) {
  for (auto* c = e->FirstChildElement(); c; c = c->NextSiblingElement()) {
    const char* pn = c->Attribute("profile_name");
    if (pn && name == pn && (std::string(c->Name()) == "data_writer" || std::string(c->Name()) == "data_reader"))
      out.push_back(c);
    find_profiles(c, name, out);
  }
}

tinyxml2::XMLElement* child_path(tinyxml2::XMLElement* e, std::initializer_list<const char*> path) {
  for (const char* p : path) {
    if (!e) return nullptr;
    e = e->FirstChildElement(p);
  }
  return e;
}

// A <sec>/<nanosec> duration scaled by `ratio`; infinite (or symbolic) durations stay.
void scale_duration(tinyxml2::XMLElement* d, double ratio) {
  if (!d) return;
  auto* sec = d->FirstChildElement("sec");
  auto* nsec = d->FirstChildElement("nanosec");
  int64_t s = 0, n = 0;
  if (sec && sec->QueryInt64Text(&s) != tinyxml2::XML_SUCCESS) return;
  if (nsec && nsec->QueryInt64Text(&n) != tinyxml2::XML_SUCCESS) return;
  if (!sec && !nsec) return;
  const int64_t total = std::llround(static_cast<double>(s * 1000000000LL + n) * ratio);
  if (!sec) sec = d->InsertNewChildElement("sec");
  if (!nsec) nsec = d->InsertNewChildElement("nanosec");
  sec->SetText(static_cast<int64_t>(total / 1000000000));
  nsec->SetText(static_cast<int64_t>(total % 1000000000));
}

tinyxml2::XMLElement* property_value(tinyxml2::XMLElement* writer, const std::string& name) {
  for (auto* p = child_path(writer, {"propertiesPolicy", "properties", "property"}); p;
       p = p->NextSiblingElement("property")) {
    auto* n = p->FirstChildElement("name");
    if (n && n->GetText() && name == n->GetText()) return p->FirstChildElement("value");
  }
  return nullptr;
}

std::string number_text(double v) {
  std::ostringstream s;
  s << v;
  return s.str();
}

}  // namespace

void ContractSet::write_edited(const std::string& path, const ContractEdit& edit, const std::string& out_path) {
  tinyxml2::XMLDocument doc;
  if (doc.LoadFile(path.c_str()) != tinyxml2::XML_SUCCESS)
    throw InputError(path, "(xml)", doc.ErrorStr() ? doc.ErrorStr() : "(unreadable)",
                     "must be a readable Fast DDS XML profiles file");
  auto profiles_of = [&](const std::string& role) {
    if (std::find(kTopicRoles.begin(), kTopicRoles.end(), role) == kTopicRoles.end())
      throw InputError(path, "topic role", role, "one of the workcell's topic roles (manyeyes contracts lists them)");
    std::vector<tinyxml2::XMLElement*> writer, reader;
    find_profiles(doc.RootElement(), role + ".writer", writer);
    find_profiles(doc.RootElement(), role + ".reader", reader);
    if (writer.size() != 1 || reader.size() != 1)
      throw InputError(path, "profiles of role " + role,
                       std::to_string(writer.size()) + " writer, " + std::to_string(reader.size()) + " reader",
                       "exactly one of each");
    return std::make_pair(writer[0], reader[0]);
  };
  for (const auto& [role, period_ms] : edit.periods_ms) {
    const auto [writer, reader] = profiles_of(role);
    auto* value = property_value(writer, "manyeyes.period_ms");
    double old_ms = 0;
    if (!value || value->QueryDoubleText(&old_ms) != tinyxml2::XML_SUCCESS || !(old_ms > 0))
      throw InputError(path, role + ".writer property manyeyes.period_ms",
                       value && value->GetText() ? value->GetText() : "(missing)",
                       "a role whose period is changed must have a period > 0");
    if (!(period_ms > 0) || !std::isfinite(period_ms))
      throw InputError(out_path, role + " period", number_text(period_ms) + " ms", "must be > 0");
    value->SetText(number_text(period_ms).c_str());
    const double ratio = period_ms / old_ms;
    for (auto* profile : {writer, reader}) {
      scale_duration(child_path(profile, {"qos", "deadline", "period"}), ratio);
      scale_duration(child_path(profile, {"qos", "liveliness", "lease_duration"}), ratio);
    }
  }
  for (const auto& [key, text] : edit.properties) {
    const auto [writer, reader] = profiles_of(key.first);
    auto* value = property_value(writer, key.second);
    if (!value)
      throw InputError(path, key.first + ".writer property " + key.second, "(missing)",
                       "only a property the contract defines can be changed");
    value->SetText(text.c_str());
  }
  if (doc.SaveFile(out_path.c_str()) != tinyxml2::XML_SUCCESS)
    throw InputError(out_path, "(file)", "(cannot write)", "the edited contract file must be writable");
}

TimeNs TopicContract::period() const {
  if (!period_ms) throw std::logic_error("topic role " + role + " has no manyeyes.period_ms");
  return ms_to_ns(*period_ms);
}

double ContractSet::number(const std::string& role_name, const std::string& property) const {
  const auto& c = role(role_name);
  const auto it = c.properties.find(property);
  if (it == c.properties.end())
    throw InputError(file_, c.writer.profile + " property " + property, "(missing)",
                     "the contract must define this property");
  try {
    std::size_t used = 0;
    const double v = std::stod(it->second, &used);
    if (used != it->second.size() || !std::isfinite(v)) throw std::invalid_argument("not a number");
    return v;
  } catch (const std::exception&) {
    throw InputError(file_, c.writer.profile + " property " + property, it->second, "must be a number");
  }
}

const char* to_string(Reaction r) {
  switch (r) {
    case Reaction::kLog:
      return "log";
    case Reaction::kHold:
      return "hold";
    case Reaction::kProtectiveStop:
      return "protective_stop";
  }
  return "?";
}

void ContractSet::read_reactions() {
  const auto& alarm = role("alarm");
  for (const auto& [k, v] : alarm.properties) {
    if (k.rfind(kReactionPrefix, 0) != 0) continue;
    const std::string kind = k.substr(std::string(kReactionPrefix).size());
    bool known = false;
    for (const auto& a : alarm_kind::kAll) known = known || kind == a;
    if (!known)
      throw InputError(file_, alarm.writer.profile + " property " + k, v,
                       "names no alarm kind of the registry (docs/qos-contracts.md lists them)");
    if (v == "log")
      reactions_[kind] = Reaction::kLog;
    else if (v == "hold")
      reactions_[kind] = Reaction::kHold;
    else if (v == "protective_stop")
      reactions_[kind] = Reaction::kProtectiveStop;
    else
      throw InputError(file_, alarm.writer.profile + " property " + k, v, "one of log, hold, protective_stop");
  }
  for (const auto& a : alarm_kind::kAll)
    if (!reactions_.count(a.name))
      throw InputError(file_, alarm.writer.profile + " property " + std::string(kReactionPrefix) + a.name, "(missing)",
                       "every alarm kind declares its reaction: log, hold or protective_stop");
  const auto tol = alarm.properties.find("manyeyes.clock_tolerance_ms");
  const std::string where = alarm.writer.profile + " property manyeyes.clock_tolerance_ms";
  if (tol == alarm.properties.end())
    throw InputError(file_, where, "(missing)", "how far ahead of a reader's clock a stamp may be, 0 < ms <= 1000");
  try {
    std::size_t used = 0;
    clock_tolerance_ms_ = std::stod(tol->second, &used);
    if (used != tol->second.size()) throw std::invalid_argument(tol->second);
  } catch (const std::exception&) {
    clock_tolerance_ms_ = -1;
  }
  if (!(clock_tolerance_ms_ > 0 && clock_tolerance_ms_ <= 1000))
    throw InputError(file_, where, tol->second, "a number of milliseconds, 0 < ms <= 1000");
}

Reaction ContractSet::reaction(const std::string& kind) const {
  const auto it = reactions_.find(kind);
  if (it == reactions_.end()) throw std::logic_error("no reaction for alarm kind " + kind);
  return it->second;
}

const TopicContract& ContractSet::role(const std::string& name) const {
  const auto it = roles_.find(name);
  if (it == roles_.end()) throw std::logic_error("no contract for topic role " + name);
  return it->second;
}

ContractSet ContractSet::read(const std::string& path) {
  if (!std::ifstream(path))
    throw InputError(path, "(file)", "(unreadable)", "the QoS contract file must exist and be readable");
  // Profiles are process-global in Fast DDS and a second file may not redefine a name, so a
  // (re)load starts from an empty profile store. Done once, before any entity exists.
  xml::XMLProfileManager::DeleteInstance();
  if (DomainParticipantFactory::get_instance()->load_XML_profiles_file(path) != ReturnCode_t::RETCODE_OK)
    throw InputError(path, "(xml)", "(rejected by Fast DDS's parser)", "must be a valid Fast DDS XML profiles file");
  ContractSet set;
  set.file_ = path;
  eprosima::fastrtps::ParticipantAttributes part;
  if (xml::XMLProfileManager::fillParticipantAttributes(kParticipantProfile, part, false) != xml::XMLP_ret::XML_OK)
    throw InputError(path, std::string("participant profile ") + kParticipantProfile, "(missing)",
                     "the contract file must define it");
  if (xml::XMLProfileManager::fillParticipantAttributes(kParticipantProfileUdp, part, false) != xml::XMLP_ret::XML_OK)
    throw InputError(path, std::string("participant profile ") + kParticipantProfileUdp, "(missing)",
                     "the contract file must define it (the UDP-only participant of a host of several)");
  for (const auto& role : kTopicRoles) {
    eprosima::fastrtps::PublisherAttributes pa;
    eprosima::fastrtps::SubscriberAttributes sa;
    const std::string wp = role + ".writer", rp = role + ".reader";
    if (xml::XMLProfileManager::fillPublisherAttributes(wp, pa, false) != xml::XMLP_ret::XML_OK)
      throw InputError(path, "data_writer profile " + wp, "(missing)", "every topic role needs a writer profile");
    if (xml::XMLProfileManager::fillSubscriberAttributes(rp, sa, false) != xml::XMLP_ret::XML_OK)
      throw InputError(path, "data_reader profile " + rp, "(missing)", "every topic role needs a reader profile");
    TopicContract c;
    c.role = role;
    c.writer = endpoint(wp, pa.qos, pa.topic);
    c.reader = endpoint(rp, sa.qos, sa.topic);
    for (const auto& p : pa.properties.properties()) c.properties[p.name()] = p.value();
    for (const auto& p : sa.properties.properties())
      throw InputError(path, rp + " property " + p.name(), p.value(),
                       "manyeyes properties belong on the writer profile only");
    set.roles_.emplace(role, std::move(c));
  }
  // properties that need parsing
  for (auto& [name, c] : set.roles_) {
    if (c.properties.count("manyeyes.period_ms")) {
      const double p = set.number(name, "manyeyes.period_ms");
      if (p <= 0)
        throw InputError(path, c.writer.profile + " property manyeyes.period_ms", c.properties["manyeyes.period_ms"],
                         "must be > 0");
      c.period_ms = p;
    }
    if (const auto it = c.properties.find("manyeyes.stamp"); it != c.properties.end()) {
      if (it->second != "capture")
        throw InputError(path, c.writer.profile + " property manyeyes.stamp", it->second,
                         "the only value is 'capture'");
      c.capture_stamped = true;
    }
    if (const auto it = c.properties.find("manyeyes.chain"); it != c.properties.end())
      c.chain = split_words(it->second);
    if (const auto it = c.properties.find("manyeyes.ownership"); it != c.properties.end()) {
      if (it->second != "first_writer")
        throw InputError(path, c.writer.profile + " property manyeyes.ownership", it->second,
                         "the only value is 'first_writer' (with EXCLUSIVE ownership on writer and reader)");
      c.first_writer_owns = true;
    }
    for (const auto& [k, v] : c.properties) {
      if (name == "alarm" && (k.rfind(kReactionPrefix, 0) == 0 || k == "manyeyes.clock_tolerance_ms")) continue;
      if (name == "protective_field" && k == "manyeyes.field_coverage") continue;  // robot_limits.hpp
      if (k != "manyeyes.period_ms" && k != "manyeyes.stamp" && k != "manyeyes.chain" &&
          k != "manyeyes.motion_lag_ms" && k != "manyeyes.ownership")
        throw InputError(
            path, c.writer.profile + " property " + k, v,
            "known properties: manyeyes.period_ms, manyeyes.stamp, manyeyes.chain, "
            "manyeyes.motion_lag_ms, manyeyes.ownership, and on alarm.writer manyeyes.reaction.<alarm kind> and "
            "manyeyes.clock_tolerance_ms, on protective_field.writer manyeyes.field_coverage");
    }
  }
  set.read_reactions();
  return set;
}

std::vector<std::string> ContractSet::violations() const {
  std::vector<std::string> out;
  auto bad = [&](const std::string& profile, const std::string& policy, const std::string& what) {
    out.push_back(file_ + ": " + profile + ": " + policy + ": " + what);
  };
  for (const auto& [name, c] : roles_) {
    const auto& w = c.writer;
    const auto& r = c.reader;
    if (c.period_ms) {
      if (w.deadline_ms < *c.period_ms)
        bad(w.profile, "deadline",
            fmt(w.deadline_ms) + " is shorter than the period " + fmt(*c.period_ms) +
                " (manyeyes.period_ms): every sample would miss it");
      if (!std::isinf(r.latency_budget_ms) && r.latency_budget_ms > *c.period_ms)
        bad(r.profile, "latencyBudget",
            fmt(r.latency_budget_ms) + " exceeds the period " + fmt(*c.period_ms) +
                ": samples would queue behind each other");
      if (w.liveliness > 0 && w.lease_ms < *c.period_ms)
        bad(w.profile, "liveliness lease_duration",
            fmt(w.lease_ms) + " is shorter than the period " + fmt(*c.period_ms) +
                ": a live writer would be declared dead");
    } else if (!std::isinf(w.deadline_ms)) {
      bad(w.profile, "deadline", fmt(w.deadline_ms) + " on a role without manyeyes.period_ms");
    }
    // request-versus-offer rules (the DDS RxO rules; Fast DDS does not check latency budget)
    if (r.deadline_ms < w.deadline_ms)
      bad(r.profile, "deadline",
          "the reader asks for " + fmt(r.deadline_ms) + ", tighter than the " + fmt(w.deadline_ms) + " its writer " +
              w.profile + " offers");
    if (r.latency_budget_ms < w.latency_budget_ms)
      bad(r.profile, "latencyBudget",
          "the reader asks for " + fmt(r.latency_budget_ms) + ", less than the " + fmt(w.latency_budget_ms) +
              " its writer " + w.profile + " offers");
    if (r.reliable && !w.reliable)
      bad(r.profile, "reliability", "the reader asks for RELIABLE, its writer " + w.profile + " offers BEST_EFFORT");
    if (r.durability > w.durability)
      bad(r.profile, "durability", "the reader asks for more durability than its writer " + w.profile + " offers");
    if (r.liveliness > w.liveliness || r.lease_ms < w.lease_ms)
      bad(r.profile, "liveliness",
          "the reader asks for kind " + std::to_string(r.liveliness) + " lease " + fmt(r.lease_ms) +
              ", more than its writer " + w.profile + " offers (kind " + std::to_string(w.liveliness) + ", lease " +
              fmt(w.lease_ms) + ")");
    // The Δc path: the commander's tick writes the Alters. A stalled reader must never block
    // it: KEEP_LAST (a reliable KEEP_ALL writer waits for acknowledgements once its history
    // is full) with room for the stream over the reader's lease (an older Alter is refused
    // anyway), and a write that may wait at most one period.
    if (name == "alter_command" && c.period_ms) {
      const double need = std::ceil(r.lease_ms / *c.period_ms);
      for (const auto* e : {&w, &r}) {
        if (e->keep_all)
          bad(e->profile, "history", "KEEP_ALL: a stalled reader would block the commander's Δc tick (KEEP_LAST, depth >= " +
                                         fmt(need) + ")");
        else if (e->depth < need)
          bad(e->profile, "history depth",
              std::to_string(e->depth) + " holds less than the reader's lease " + fmt(r.lease_ms) + " of Alters at " +
                  fmt(*c.period_ms) + " (at least " + fmt(need) + ")");
      }
      if (w.reliable && !(w.max_blocking_ms <= *c.period_ms))
        bad(w.profile, "reliability max_blocking_time",
            fmt(w.max_blocking_ms) + " is longer than the period " + fmt(*c.period_ms) +
                ": a write may hold the Δc tick past its period");
    }
    // a processing chain must fit within the period of the stage it ends in
    if (!c.chain.empty()) {
      if (!c.period_ms) bad(w.profile, "manyeyes.chain", "the chain's last role must have a period");
      double captured = 0, after = 0, last_captured = 0;
      std::string path;
      for (const auto& stage : c.chain) {
        const auto it = roles_.find(stage);
        if (it == roles_.end()) {
          bad(w.profile, "manyeyes.chain", "unknown role '" + stage + "'");
          continue;
        }
        const double b = it->second.reader.latency_budget_ms;
        path += (path.empty() ? "" : " + ") + stage + " " + fmt(b);
        if (it->second.capture_stamped) {
          // measured from capture: includes every earlier capture-stamped stage
          if (b < last_captured)
            bad(it->second.reader.profile, "latencyBudget",
                fmt(b) + " is measured from capture and cannot be less than the earlier stage's " + fmt(last_captured));
          last_captured = b;
          captured = b;
          after = 0;
        } else {
          after += b;
        }
      }
      const double total = captured + after;
      if (c.period_ms && total > *c.period_ms)
        bad(w.profile, "manyeyes.chain",
            "budgets add up to " + fmt(total) + " (" + path +
                ", capture-stamped stages counted once), more than the period " + fmt(*c.period_ms) + " they feed");
    }
  }
  return out;
}

ContractSet ContractSet::load(const std::string& path) {
  ContractSet set = read(path);
  const auto v = set.violations();
  if (!v.empty()) {
    std::string all;
    for (const auto& m : v) all += "\n  " + m;
    throw InputError(path, "(contracts)", std::to_string(v.size()) + " violation(s)", "refused:" + all);
  }
  return set;
}

std::vector<std::string> ContractSet::check(const std::string& path) { return read(path).violations(); }

}  // namespace manyeyes::dds
