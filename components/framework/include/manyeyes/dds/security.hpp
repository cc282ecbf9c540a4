// DDS Security for a locked-down cell (docs/deployment.md, "A locked-down cell"): which
// identity each component runs as, what its permissions let it publish and subscribe, and the
// participant properties that apply them.
#pragma once

#include <string>
#include <vector>

#include <fastdds/dds/domain/qos/DomainParticipantQos.hpp>

namespace manyeyes::dds {

// One identity: a certificate, a key and a signed permissions document. Topic expressions
// are the permissions' fnmatch patterns.
struct SecurityIdentity {
  std::string name;
  std::vector<std::string> nodes;  // the Node names that run as it
  std::vector<std::string> publish, subscribe;
};

// Every identity `manyeyes security init` makes: only the commander publishes the Alter
// topic, only the camera drivers the camera topics, and the recorder only subscribes.
const std::vector<SecurityIdentity>& security_identities();
// The identity a Node of this name runs as; nullptr for none.
const SecurityIdentity* identity_for(const std::string& node_name);

// The topics whose samples are signed (the governance's SIGN rules): the Alters and the
// joint state, which move and describe the robot.
const std::vector<std::string>& signed_topics();

// The security directory of this process's participants ("" = unsecured). Set once, before
// the first Node (the CLI's --secure DIR).
void set_security_dir(const std::string& dir);
const std::string& security_dir();

// The identity's files in a security directory.
std::string identity_cert(const std::string& dir, const std::string& identity);
std::string identity_key(const std::string& dir, const std::string& identity);
std::string permissions_file(const std::string& dir, const std::string& identity);
std::string governance_file(const std::string& dir);
std::string ca_cert(const std::string& dir);

// Adds the PKI-DH, Access-Permissions and AES-GCM-GMAC properties for `node_name`'s identity.
// InputError naming the file or node when the directory lacks what it needs.
void apply_security(eprosima::fastdds::dds::DomainParticipantQos& qos, const std::string& node_name);

}  // namespace manyeyes::dds
