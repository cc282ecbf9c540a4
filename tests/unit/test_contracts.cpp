#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <regex>
#include <sstream>

#include "manyeyes/dds/contracts.hpp"

using namespace manyeyes;
using namespace manyeyes::dds;

namespace {

const std::string kXml = std::string(MANYEYES_SOURCE_DIR) + "/qos/manyeyes_profiles.xml";

std::string read(const std::string& path) {
  std::ifstream f(path);
  std::stringstream s;
  s << f.rdbuf();
  return s.str();
}

// The shipped contracts with one profile's text edited: `from` -> `to` inside `profile`.
std::string variant(const std::string& name, const std::string& profile, const std::string& from,
                    const std::string& to) {
  std::string xml = read(kXml);
  const auto start = xml.find("profile_name=\"" + profile + "\"");
  EXPECT_NE(start, std::string::npos) << profile;
  const auto at = xml.find(from, start);
  EXPECT_NE(at, std::string::npos) << from;
  xml.replace(at, from.size(), to);
  const auto path = (std::filesystem::temp_directory_path() / ("manyeyes_contract_" + name + ".xml")).string();
  std::ofstream(path) << xml;
  return path;
}

std::string ns(double ms) {
  const long long n = std::llround(ms * 1e6);
  return "<sec>" + std::to_string(n / 1000000000) + "</sec><nanosec>" + std::to_string(n % 1000000000) + "</nanosec>";
}

void expect_violation(const std::string& path, const std::vector<std::string>& needles) {
  const auto v = ContractSet::check(path);
  ASSERT_FALSE(v.empty()) << "accepted " << path;
  std::string all;
  for (const auto& m : v) all += m + "\n";
  for (const auto& n : needles) EXPECT_NE(all.find(n), std::string::npos) << "missing '" << n << "' in:\n" << all;
  EXPECT_THROW(ContractSet::load(path), InputError);
}

}  // namespace

TEST(Contracts, TheShippedContractsHold) {
  EXPECT_TRUE(ContractSet::check(kXml).empty());
  const auto set = ContractSet::load(kXml);
  for (const auto& role : kTopicRoles) EXPECT_TRUE(set.roles().count(role)) << role;
  // the seed's timing model, read from the profiles
  EXPECT_NEAR(*set.role("camera_frame").period_ms, 33.333, 1e-9);                // Δs
  EXPECT_DOUBLE_EQ(*set.role("tracked_object").period_ms, 40);                   // Δq
  EXPECT_DOUBLE_EQ(*set.role("alter_command").period_ms, 4);                     // Δc
  EXPECT_DOUBLE_EQ(set.number("alter_command", "manyeyes.motion_lag_ms"), 130);  // Δf
  EXPECT_FALSE(set.role("alter_command").writer.keep_all);  // bounded: the Δc path never blocks
  EXPECT_DOUBLE_EQ(set.role("alter_command").writer.max_blocking_ms, 4);
  EXPECT_TRUE(set.role("alter_command").writer.reliable);
  EXPECT_FALSE(set.role("camera_frame").writer.reliable);
  EXPECT_EQ(set.role("camera_frame").writer.liveliness, 2);
  EXPECT_TRUE(set.role("object_detections").capture_stamped);
}

TEST(Contracts, RefusesADeadlineShorterThanThePeriod) {
  const auto p = variant("deadline", "camera_frame.writer", "<deadline><period>" + ns(50) + "</period>",
                         "<deadline><period>" + ns(30) + "</period>");
  expect_violation(p, {"camera_frame.writer", "deadline", "30 ms", "33.333 ms"});
}

TEST(Contracts, RefusesAReaderAskingForATighterDeadline) {
  const auto p = variant("tighter", "tracked_object.reader", "<deadline><period>" + ns(60) + "</period>",
                         "<deadline><period>" + ns(45) + "</period>");
  expect_violation(p, {"tracked_object.reader", "deadline", "45 ms", "tighter", "60 ms"});
}

TEST(Contracts, RefusesABudgetLargerThanThePeriod) {
  const auto p = variant("budget", "joint_state.reader", "<latencyBudget><duration>" + ns(8) + "</duration>",
                         "<latencyBudget><duration>" + ns(20) + "</duration>");
  expect_violation(p, {"joint_state.reader", "latencyBudget", "20 ms", "16 ms"});
}

TEST(Contracts, RefusesAChainThatCannotFitTheTrackingPeriod) {
  // capture -> detection 30 ms + detection -> tracked state 15 ms > Δq = 40 ms
  const auto p = variant("chain", "tracked_object.reader", "<latencyBudget><duration>" + ns(5) + "</duration>",
                         "<latencyBudget><duration>" + ns(15) + "</duration>");
  expect_violation(p, {"tracked_object.writer", "manyeyes.chain", "45 ms", "40 ms"});
  EXPECT_EQ(ContractSet::check(p).size(), 1u) << "only the chain is broken";
}

TEST(Contracts, RefusesAReaderAskingForReliabilityTheWriterDoesNotOffer) {
  const auto p = variant("reliable", "camera_frame.reader", "<kind>BEST_EFFORT</kind>", "<kind>RELIABLE</kind>");
  expect_violation(p, {"camera_frame.reader", "reliability", "BEST_EFFORT"});
}

// The Δc path is bounded: an Alter history that can hold a stalled reader's writes (KEEP_ALL),
// one too short for the reader's lease, or a write that may wait longer than Δc is refused.
TEST(Contracts, RefusesAnAlterStreamThatCouldBlockTheCommandersTick) {
  expect_violation(variant("alter_keep_all", "alter_command.writer", "<kind>KEEP_LAST</kind><depth>13</depth>",
                           "<kind>KEEP_ALL</kind>"),
                   {"alter_command.writer", "history", "KEEP_ALL"});
  expect_violation(variant("alter_depth", "alter_command.reader", "<depth>13</depth>", "<depth>4</depth>"),
                   {"alter_command.reader", "history depth", "at least 13"});
  expect_violation(variant("alter_blocking", "alter_command.writer", "<nanosec>4000000</nanosec></max_blocking_time>",
                           "<nanosec>100000000</nanosec></max_blocking_time>"),
                   {"alter_command.writer", "max_blocking_time", "longer than the period"});
}

TEST(Contracts, RefusesUnknownOrMalformedProperties) {
  const auto bad_period = variant("period", "tracked_object.writer", "<value>40</value>", "<value>forty</value>");
  try {
    ContractSet::check(bad_period);
    FAIL() << "accepted a malformed period";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("tracked_object.writer property manyeyes.period_ms"), std::string::npos)
        << e.what();
    EXPECT_NE(std::string(e.what()).find("forty"), std::string::npos);
  }
  const auto unknown =
      variant("unknown", "tracked_object.writer", "<name>manyeyes.chain</name>", "<name>manyeyes.chian</name>");
  EXPECT_THROW(ContractSet::check(unknown), InputError);
}

TEST(Contracts, MissingFileOrProfile) {
  EXPECT_THROW(ContractSet::check("/nonexistent/profiles.xml"), InputError);
  const auto p =
      variant("missing", "sim_truth.reader", "profile_name=\"sim_truth.reader\"", "profile_name=\"sim_truth.rdr\"");
  try {
    ContractSet::check(p);
    FAIL();
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("sim_truth.reader"), std::string::npos) << e.what();
  }
}

// docs/qos-contracts.md carries the contract table; it must say what the XML says.
TEST(Contracts, TheDocumentedTableMatchesTheXml) {
  const auto set = ContractSet::load(kXml);
  std::ifstream doc(std::string(MANYEYES_SOURCE_DIR) + "/docs/qos-contracts.md");
  ASSERT_TRUE(doc) << "docs/qos-contracts.md is missing";
  const std::regex row(
      R"(^\|\s*`(\w+)`\s*\|\s*([^|]+?)\s*\|\s*([^|]+?)\s*\|\s*([^|]+?)\s*\|\s*([^|]+?)\s*\|\s*([^|]+?)\s*\|\s*([^|]+?)\s*\|\s*([^|]+?)\s*\|)");
  auto num = [](double v) {
    if (std::isinf(v)) return std::string("-");
    std::ostringstream s;
    s << v;
    return s.str();
  };
  const char* dur[] = {"volatile", "transient local", "transient", "persistent"};
  const char* live[] = {"automatic", "manual by participant", "manual by topic"};
  std::set<std::string> seen;
  for (std::string line; std::getline(doc, line);) {
    std::smatch m;
    if (!std::regex_search(line, m, row)) continue;
    const std::string role = m[1];
    ASSERT_TRUE(set.roles().count(role)) << "documented role " << role << " has no contract";
    const auto& c = set.role(role);
    seen.insert(role);
    EXPECT_EQ(m[2].str(), c.period_ms ? num(*c.period_ms) : "event") << role << " period";
    EXPECT_EQ(m[3].str(), num(c.writer.deadline_ms)) << role << " deadline";
    EXPECT_EQ(m[4].str(), num(c.reader.latency_budget_ms)) << role << " latency budget";
    EXPECT_EQ(m[5].str(), c.writer.reliable ? "reliable" : "best effort") << role << " reliability";
    EXPECT_EQ(m[6].str(), c.writer.keep_all ? "keep all" : "keep last " + std::to_string(c.writer.depth)) << role;
    EXPECT_EQ(m[7].str(), dur[c.writer.durability]) << role << " durability";
    EXPECT_EQ(m[8].str(), std::string(live[c.writer.liveliness]) +
                              (std::isinf(c.writer.lease_ms) ? "" : ", " + num(c.writer.lease_ms)))
        << role << " liveliness";
  }
  for (const auto& role : kTopicRoles) EXPECT_TRUE(seen.count(role)) << "role " << role << " is not in the table";
}

// An experiment's run with another Δq and Δf: the edited copy carries the new period with its
// deadlines and leases in the same ratio, the new property, and nothing else changed.
TEST(Contracts, AnEditedCopyMovesThePeriodWithItsDeadlinesAndLeases) {
  const auto out = (std::filesystem::temp_directory_path() / "manyeyes_contract_edited.xml").string();
  ContractEdit edit;
  edit.periods_ms["tracked_object"] = 80;
  edit.properties[{"alter_command", "manyeyes.motion_lag_ms"}] = "260";
  ContractSet::write_edited(kXml, edit, out);
  const auto base = ContractSet::load(kXml);
  const auto base_tracked = base.role("tracked_object");
  const auto base_detections = base.role("object_detections");
  const auto set = ContractSet::load(out);  // checked like any contract file
  const auto& t = set.role("tracked_object");
  EXPECT_DOUBLE_EQ(*t.period_ms, 80.0);
  const double ratio = 80.0 / *base_tracked.period_ms;
  EXPECT_NEAR(t.writer.deadline_ms, base_tracked.writer.deadline_ms * ratio, 1e-6);
  EXPECT_NEAR(t.reader.deadline_ms, base_tracked.reader.deadline_ms * ratio, 1e-6);
  EXPECT_NEAR(t.writer.lease_ms, base_tracked.writer.lease_ms * ratio, 1e-6);
  EXPECT_NEAR(t.reader.lease_ms, base_tracked.reader.lease_ms * ratio, 1e-6);
  EXPECT_DOUBLE_EQ(t.reader.latency_budget_ms, base_tracked.reader.latency_budget_ms);  // budgets stay
  EXPECT_DOUBLE_EQ(set.number("alter_command", "manyeyes.motion_lag_ms"), 260.0);
  // every other role as it was
  EXPECT_DOUBLE_EQ(*set.role("object_detections").period_ms, *base_detections.period_ms);
  EXPECT_DOUBLE_EQ(set.role("object_detections").writer.deadline_ms, base_detections.writer.deadline_ms);
  EXPECT_DOUBLE_EQ(*set.role("alter_command").period_ms, *base.role("alter_command").period_ms);
}

TEST(Contracts, AnEditThatCannotApplyIsRefusedByName) {
  const auto out = (std::filesystem::temp_directory_path() / "manyeyes_contract_bad_edit.xml").string();
  auto refused = [&](const ContractEdit& e, const std::string& needle) {
    try {
      ContractSet::write_edited(kXml, e, out);
      ADD_FAILURE() << "accepted an edit that should name " << needle;
    } catch (const InputError& err) {
      EXPECT_NE(std::string(err.what()).find(needle), std::string::npos) << err.what();
    }
  };
  ContractEdit unknown;
  unknown.periods_ms["tracked_objects"] = 80;
  refused(unknown, "tracked_objects");
  ContractEdit no_period;
  no_period.periods_ms["alarm"] = 80;  // an event topic
  refused(no_period, "alarm.writer property manyeyes.period_ms");
  ContractEdit zero;
  zero.periods_ms["tracked_object"] = 0;
  refused(zero, "must be > 0");
  ContractEdit property;
  property.properties[{"tracked_object", "manyeyes.motion_lag_ms"}] = "1";
  refused(property, "tracked_object.writer property manyeyes.motion_lag_ms");
  // an edit that writes fine but breaks the contracts is refused when loaded: a Δq of 20 ms
  // cannot hold the detection chain's budgets
  ContractEdit tight;
  tight.periods_ms["tracked_object"] = 20;
  ContractSet::write_edited(kXml, tight, out);
  expect_violation(out, {"tracked_object.writer", "manyeyes.chain"});
}
