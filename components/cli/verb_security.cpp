// `manyeyes security init DIR`: a CA, an identity per component, the governance and the
// permissions of a locked-down cell, made with openssl and signed the way Fast DDS expects
// (S/MIME, by the CA). docs/deployment.md says how to rotate and revoke them.
#include <CLI/CLI.hpp>
#include <chrono>
#include <ctime>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <sstream>

#include "common.hpp"
#include "hosts.hpp"
#include "manyeyes/dds/security.hpp"
#include "manyeyes/json_out.hpp"

namespace fs = std::filesystem;

namespace manyeyes::cli {

namespace {

constexpr const char* kOrganisation = "manyeyes";

std::string subject(const std::string& cn) { return "/C=XX/O=" + std::string(kOrganisation) + "/CN=" + cn; }
// the same name as the permissions' subject_name writes it
std::string subject_name(const std::string& cn) { return "CN=" + cn + ", O=" + std::string(kOrganisation) + ", C=XX"; }

std::string utc(std::chrono::system_clock::time_point t) {
  const std::time_t tt = std::chrono::system_clock::to_time_t(t);
  char buf[32];
  std::strftime(buf, sizeof buf, "%Y-%m-%dT%H:%M:%S", std::gmtime(&tt));
  return buf;
}

std::string topics_xml(const std::vector<std::string>& topics, const char* indent) {
  std::string s;
  for (const auto& t : topics) s += std::string(indent) + "<topic>" + t + "</topic>\n";
  return s;
}

// discovery and liveliness encrypted; the Alters and the joint state signed; every topic
// under access control, so that the permissions decide who publishes what
std::string governance_xml(int domain_min, int domain_max) {
  std::ostringstream g;
  g << "<?xml version=\"1.0\" encoding=\"utf-8\"?>\n"
    << "<!-- manyeyes governance: made by `manyeyes security init` -->\n"
    << "<dds xmlns:xsi=\"http://www.w3.org/2001/XMLSchema-instance\" "
       "xsi:noNamespaceSchemaLocation=\"omg_shared_ca_governance.xsd\">\n"
    << "  <domain_access_rules>\n    <domain_rule>\n"
    << "      <domains><id_range><min>" << domain_min << "</min><max>" << domain_max << "</max></id_range></domains>\n"
    << "      <allow_unauthenticated_participants>false</allow_unauthenticated_participants>\n"
    << "      <enable_join_access_control>true</enable_join_access_control>\n"
    << "      <discovery_protection_kind>ENCRYPT</discovery_protection_kind>\n"
    << "      <liveliness_protection_kind>ENCRYPT</liveliness_protection_kind>\n"
    << "      <rtps_protection_kind>NONE</rtps_protection_kind>\n"
    << "      <topic_access_rules>\n";
  auto rule = [&](const std::string& expr, const char* protection) {
    g << "        <topic_rule>\n"
      << "          <topic_expression>" << expr << "</topic_expression>\n"
      << "          <enable_discovery_protection>true</enable_discovery_protection>\n"
      << "          <enable_liveliness_protection>false</enable_liveliness_protection>\n"
      << "          <enable_read_access_control>true</enable_read_access_control>\n"
      << "          <enable_write_access_control>true</enable_write_access_control>\n"
      << "          <metadata_protection_kind>" << protection << "</metadata_protection_kind>\n"
      << "          <data_protection_kind>" << protection << "</data_protection_kind>\n"
      << "        </topic_rule>\n";
  };
  for (const auto& t : dds::signed_topics()) rule(t, "SIGN");
  rule("*", "NONE");  // camera frames at 55 MB/s: access-controlled, not signed (docs/deployment.md)
  g << "      </topic_access_rules>\n    </domain_rule>\n  </domain_access_rules>\n</dds>\n";
  return g.str();
}

std::string permissions_xml(const dds::SecurityIdentity& id, int domain_min, int domain_max, int days) {
  const auto now = std::chrono::system_clock::now();
  std::ostringstream p;
  p << "<?xml version=\"1.0\" encoding=\"utf-8\"?>\n"
    << "<!-- manyeyes permissions of " << id.name << ": made by `manyeyes security init` -->\n"
    << "<dds xmlns:xsi=\"http://www.w3.org/2001/XMLSchema-instance\" "
       "xsi:noNamespaceSchemaLocation=\"omg_shared_ca_permissions.xsd\">\n"
    << "  <permissions>\n    <grant name=\"" << id.name << "\">\n"
    << "      <subject_name>" << subject_name(id.name) << "</subject_name>\n"
    << "      <validity><not_before>" << utc(now - std::chrono::hours(24)) << "</not_before><not_after>"
    << utc(now + std::chrono::hours(24 * days)) << "</not_after></validity>\n"
    << "      <allow_rule>\n"
    << "        <domains><id_range><min>" << domain_min << "</min><max>" << domain_max
    << "</max></id_range></domains>\n";
  if (!id.publish.empty())
    p << "        <publish>\n          <topics>\n"
      << topics_xml(id.publish, "            ") << "          </topics>\n"
      << "        </publish>\n";
  if (!id.subscribe.empty())
    p << "        <subscribe>\n          <topics>\n"
      << topics_xml(id.subscribe, "            ") << "          </topics>\n        </subscribe>\n";
  p << "      </allow_rule>\n      <default>DENY</default>\n    </grant>\n  </permissions>\n</dds>\n";
  return p.str();
}

int cmd_security_init(const std::string& dir, int days, const std::string& json) {
  if (fs::exists(dds::ca_cert(dir)))
    throw InputError(dir, "ca_cert.pem", "(exists)",
                     "an empty or new directory: `security init` never overwrites a CA (docs/deployment.md, "
                     "rotating and revoking)");
  fs::create_directories(dir);
  const std::string ca_key = dir + "/ca_key.pem", ca = dds::ca_cert(dir);
  const std::string d = std::to_string(days);
  std::cout << "making the cell's CA in " << dir << " (openssl, ECDSA P-256)\n";
  run_checked({"openssl", "req", "-x509", "-new", "-newkey", "ec", "-pkeyopt", "ec_paramgen_curve:prime256v1", "-nodes",
               "-keyout", ca_key, "-out", ca, "-days", std::to_string(days * 10), "-sha256", "-subj",
               subject("manyeyes CA")});
  fs::permissions(ca_key, fs::perms::owner_read | fs::perms::owner_write, fs::perm_options::replace);
  auto sign = [&](const std::string& xml_path, const std::string& p7s) {
    run_checked({"openssl", "smime", "-sign", "-in", xml_path, "-text", "-out", p7s, "-signer", ca, "-inkey", ca_key});
  };
  const int dmin = 0, dmax = 232;
  std::ofstream(dir + "/governance.xml") << governance_xml(dmin, dmax);
  sign(dir + "/governance.xml", dds::governance_file(dir));
  nlohmann::json report;
  report["dir"] = dir;
  report["ca"] = ca;
  report["governance"] = dds::governance_file(dir);
  report["signed_topics"] = dds::signed_topics();
  report["valid_days"] = days;
  for (const auto& id : dds::security_identities()) {
    const std::string key = dds::identity_key(dir, id.name), cert = dds::identity_cert(dir, id.name);
    const std::string csr = dir + "/" + id.name + ".csr";
    run_checked({"openssl", "req", "-new", "-newkey", "ec", "-pkeyopt", "ec_paramgen_curve:prime256v1", "-nodes",
                 "-keyout", key, "-out", csr, "-subj", subject(id.name)});
    run_checked({"openssl", "x509", "-req", "-in", csr, "-CA", ca, "-CAkey", ca_key, "-CAcreateserial", "-out", cert,
                 "-days", d, "-sha256"});
    fs::remove(csr);
    fs::permissions(key, fs::perms::owner_read | fs::perms::owner_write, fs::perm_options::replace);
    const std::string xml = dir + "/permissions_" + id.name + ".xml";
    std::ofstream(xml) << permissions_xml(id, dmin, dmax, days);
    sign(xml, dds::permissions_file(dir, id.name));
    report["identities"][id.name] = {{"certificate", cert},
                                     {"permissions", dds::permissions_file(dir, id.name)},
                                     {"components", id.nodes},
                                     {"publish", id.publish},
                                     {"subscribe", id.subscribe}};
    std::cout << "  " << id.name << ": publishes " << (id.publish.empty() ? "nothing" : "");
    for (std::size_t i = 0; i < id.publish.size(); ++i) std::cout << (i ? ", " : "") << id.publish[i];
    std::cout << "\n";
  }
  std::cout << "governance: discovery and liveliness encrypted; signed:";
  for (const auto& t : dds::signed_topics()) std::cout << " " << t;
  std::cout << "\nkeep " << ca_key << " off the cell's hosts once the files are copied (docs/deployment.md)\n";
  write_json(json, report);
  return 0;
}

}  // namespace

Verb add_security(CLI::App& app, Common& common) {
  auto dir = std::make_shared<std::string>();
  auto days = std::make_shared<int>(365);
  auto* security = app.add_subcommand("security", "DDS Security for a locked-down cell");
  security->require_subcommand(1);
  auto* init = security->add_subcommand(
      "init", "make a CA, an identity per component, the governance and the permissions in DIR (openssl)");
  init->add_option("dir", *dir, "the directory to make (it must not hold a CA yet)")->required();
  init->add_option("--days", *days, "how long the identities and permissions are valid")
      ->check(CLI::Range(1, 3650))
      ->capture_default_str();
  init->add_option("--json", common.json, "write what was made here");
  return {security, [dir, days](const Common& c) { return cmd_security_init(*dir, *days, c.json); }};
}

}  // namespace manyeyes::cli
