#pragma once
// Timing contracts: one Fast DDS XML file (qos/manyeyes_profiles.xml) holds, per topic role,
// a writer profile "<role>.writer" and a reader profile "<role>.reader". It is the only place
// timing numbers live: endpoints are created from these profiles, and components read their
// periods and budgets from the values parsed here.
#include <limits>
#include <map>
#include <optional>
#include <string>
#include <vector>

#include "manyeyes/errors.hpp"
#include "manyeyes/time.hpp"

namespace manyeyes::dds {

// The topic roles of the workcell; every one must have a contract.
extern const std::vector<std::string> kTopicRoles;
constexpr const char* kParticipantProfile = "manyeyes.participant";
// The profile of a participant on one host of several: UDPv4 only, no data-sharing.
constexpr const char* kParticipantProfileUdp = "manyeyes.participant.udp";

// How this process's participants reach the others: on one host, shared memory and
// data-sharing where they can (kLocal); one host of several, UDP only (kUdp).
enum class Transport { kLocal, kUdp };
// manyeyes.ownership = first_writer: the earlier a writer starts, the stronger it is, in
// steps of kOwnershipStep.
constexpr TimeNs kOwnershipStep = 100'000'000;
std::uint32_t first_writer_strength(TimeNs start);

// Set once per process, before its first Node (the CLI's --transport).
void set_transport(Transport t);
Transport transport();
const char* transport_name(Transport t);
constexpr double kInfinite = std::numeric_limits<double>::infinity();

// What the robot's supervisor does about an alarm of a kind (docs/safety.md), declared once per
// kind on the alarm writer profile as manyeyes.reaction.<kind>; every kind of the registry has
// one, checked at load.
enum class Reaction { kLog, kHold, kProtectiveStop };
const char* to_string(Reaction r);
constexpr const char* kReactionPrefix = "manyeyes.reaction.";

// The policies of one endpoint profile that the contract checks reason about.
struct EndpointContract {
  std::string profile;
  double deadline_ms = kInfinite;
  double latency_budget_ms = kInfinite;  // none set
  bool reliable = false;
  int durability = 0;  // 0 volatile, 1 transient local, 2 transient, 3 persistent
  int liveliness = 0;  // 0 automatic, 1 manual by participant, 2 manual by topic
  double lease_ms = kInfinite;
  bool keep_all = false;
  int depth = 1;
  double max_blocking_ms = kInfinite;  // reliability's max_blocking_time (reliable only)
};

struct TopicContract {
  std::string role;
  EndpointContract writer;
  EndpointContract reader;
  std::optional<double> period_ms;                // manyeyes.period_ms
  bool capture_stamped = false;                   // manyeyes.stamp = capture
  std::vector<std::string> chain;                 // manyeyes.chain
  bool first_writer_owns = false;                 // manyeyes.ownership = first_writer (exclusive)
  std::map<std::string, std::string> properties;  // of the writer profile

  // The nominal period; throws std::logic_error when the role is not periodic.
  TimeNs period() const;
};

// Changes to a contract file, for a run that needs other timing than the checked-in file's
// (an experiment's Δq or Δf). A role's new period carries its deadlines and liveliness leases
// with it, in the same ratio to the period as in the source file, so the edited contract is as
// tight as the original rather than broken by the change.
struct ContractEdit {
  std::map<std::string, double> periods_ms;                               // role -> manyeyes.period_ms
  std::map<std::pair<std::string, std::string>, std::string> properties;  // (role, property) -> value
};

class ContractSet {
 public:
  // Loads the XML into Fast DDS (so endpoints can be created from its profiles), reads every
  // role and checks the contracts; throws InputError naming the file, profile, policy and
  // values of the first contract that cannot hold.
  static ContractSet load(const std::string& xml_path);
  // Every violation, one message each (empty when the contracts hold). Throws InputError when
  // the file cannot be read at all.
  static std::vector<std::string> check(const std::string& xml_path);
  // Writes xml_path with `edit` applied to out_path (the rest of the file as it was). Throws
  // InputError naming the file and role for an unknown role, a role without a period, a
  // period <= 0 or a property the role's writer profile does not have; the result is checked
  // when it is loaded.
  static void write_edited(const std::string& xml_path, const ContractEdit& edit, const std::string& out_path);

  const TopicContract& role(const std::string& name) const;
  const std::string& file() const { return file_; }
  const std::map<std::string, TopicContract>& roles() const { return roles_; }
  // A numeric property of a role's writer profile; InputError when missing or malformed.
  double number(const std::string& role, const std::string& property) const;
  // How far ahead of a reader's clock a sample's source stamp may be (clock_offset beyond).
  double clock_tolerance_ms() const { return clock_tolerance_ms_; }
  // The declared reaction to an alarm kind (std::logic_error for a kind not in the registry).
  Reaction reaction(const std::string& kind) const;
  const std::map<std::string, Reaction>& reactions() const { return reactions_; }

 private:
  static ContractSet read(const std::string& xml_path);
  std::vector<std::string> violations() const;
  void read_reactions();
  std::string file_;
  std::map<std::string, Reaction> reactions_;
  double clock_tolerance_ms_ = 2;
  std::map<std::string, TopicContract> roles_;
};

}  // namespace manyeyes::dds
