#include "manyeyes/dds/security.hpp"

#include <algorithm>
#include <filesystem>

#include "manyeyes/dds/topics.hpp"
#include "manyeyes/errors.hpp"

namespace manyeyes::dds {

namespace {
std::string g_security_dir;  // set before the first participant, read-only afterwards
}  // namespace

const std::vector<SecurityIdentity>& security_identities() {
  const std::string alarms = topics::alarms();
  static const std::vector<SecurityIdentity> ids = {
      {"cameras",
       {"cameras"},
       {"manyeyes/camera/*", alarms},
       {topics::joint_state(), topics::lamp(), topics::sim_truth(), alarms}},
      {"world", {"world"}, {"manyeyes/sim/*", alarms}, {alarms}},
      {"robot",
       {"robot"},
       {topics::joint_state(), topics::supervisor_status(), alarms},
       {topics::alter_command(), topics::tracked_object(), topics::protective_field(), alarms}},
      {"commander",
       {"commander"},
       {topics::alter_command(), alarms},
       {topics::joint_state(), topics::supervisor_status(), topics::tracked_object(), alarms}},
      {"occupancy",
       {"occupancy", "occupancy_tables", "occupancy_carve"},
       {"manyeyes/occupancy/*", alarms},
       {"manyeyes/camera/*", topics::joint_state(), alarms}},
      {"tracker", {"tracker"}, {topics::tracked_object(), alarms}, {topics::object_detections(), alarms}},
      // who watches the cell: the demo's evaluator, `manyeyes alarms`, `manyeyes snapshot`
      {"monitor", {"evaluator", "alarm-monitor", "snapshot", "bridge"}, {alarms}, {"manyeyes/*"}},
      {"recorder", {"recorder"}, {}, {"manyeyes/*"}},
  };
  return ids;
}

const SecurityIdentity* identity_for(const std::string& node_name) {
  for (const auto& id : security_identities())
    if (std::find(id.nodes.begin(), id.nodes.end(), node_name) != id.nodes.end()) return &id;
  return nullptr;
}

const std::vector<std::string>& signed_topics() {
  static const std::vector<std::string> t = {topics::alter_command(), topics::joint_state()};
  return t;
}

void set_security_dir(const std::string& dir) { g_security_dir = dir; }
const std::string& security_dir() { return g_security_dir; }

std::string identity_cert(const std::string& dir, const std::string& identity) {
  return dir + "/" + identity + "_cert.pem";
}
std::string identity_key(const std::string& dir, const std::string& identity) {
  return dir + "/" + identity + "_key.pem";
}
std::string permissions_file(const std::string& dir, const std::string& identity) {
  return dir + "/permissions_" + identity + ".p7s";
}
std::string governance_file(const std::string& dir) { return dir + "/governance.p7s"; }
std::string ca_cert(const std::string& dir) { return dir + "/ca_cert.pem"; }

void apply_security(eprosima::fastdds::dds::DomainParticipantQos& qos, const std::string& node_name) {
  const std::string& dir = g_security_dir;
  if (dir.empty()) return;
  const SecurityIdentity* id = identity_for(node_name);
  if (!id) {
    std::string known;
    for (const auto& i : security_identities())
      for (const auto& n : i.nodes) known += (known.empty() ? "" : ", ") + n;
    throw InputError(dir, "identity for component", node_name,
                     "a component with an identity (" + known + "); this one cannot join a secured cell");
  }
  const std::vector<std::string> files = {ca_cert(dir), identity_cert(dir, id->name), identity_key(dir, id->name),
                                          governance_file(dir), permissions_file(dir, id->name)};
  for (const auto& f : files)
    if (!std::filesystem::exists(f))
      throw InputError(f, "(file)", "(missing)", "made by `manyeyes security init " + dir + "`");
  // Fast DDS takes file:// and the path after it
  auto file = [](const std::string& p) { return "file://" + std::filesystem::absolute(p).string(); };
  auto& props = qos.properties().properties();
  props.emplace_back("dds.sec.auth.plugin", "builtin.PKI-DH");
  props.emplace_back("dds.sec.auth.builtin.PKI-DH.identity_ca", file(ca_cert(dir)));
  props.emplace_back("dds.sec.auth.builtin.PKI-DH.identity_certificate", file(identity_cert(dir, id->name)));
  props.emplace_back("dds.sec.auth.builtin.PKI-DH.private_key", file(identity_key(dir, id->name)));
  props.emplace_back("dds.sec.access.plugin", "builtin.Access-Permissions");
  props.emplace_back("dds.sec.access.builtin.Access-Permissions.permissions_ca", file(ca_cert(dir)));
  props.emplace_back("dds.sec.access.builtin.Access-Permissions.governance", file(governance_file(dir)));
  props.emplace_back("dds.sec.access.builtin.Access-Permissions.permissions", file(permissions_file(dir, id->name)));
  props.emplace_back("dds.sec.crypto.plugin", "builtin.AES-GCM-GMAC");
}

}  // namespace manyeyes::dds
