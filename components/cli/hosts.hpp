// A cell of hosts on one PC: Linux network namespaces joined by a bridge, one namespace per
// host of docs/deployment.md, so the components talk over UDP as they would across PCs.
#pragma once

#include <sys/types.h>

#include <map>
#include <string>
#include <vector>

namespace manyeyes::cli {

// One host of the layout and the `manyeyes run` argument lists it runs (one process each).
struct HostPlan {
  std::string name;
  std::vector<std::vector<std::string>> processes;
};

// docs/deployment.md's placement on `hosts` hosts (2 to 5): with 5, cameras on two hosts,
// vision (occupancy, tracker), control (robot, commander) and sim (world); fewer hosts merge
// them. One process per camera, as a real camera driver would be.
std::vector<HostPlan> host_layout(int hosts, const std::vector<int>& camera_ids);

struct HostNetOptions {
  int mtu = 9000;                 // jumbo frames, as a camera network uses
  bool firewall = false;          // nftables in each host: only the ports docs/deployment.md lists
  bool discovery_server = false;  // `fastdds discovery` on the sim host instead of multicast
  std::string rules_dir;          // where the nftables rule files are written (the run directory)
};

// The namespaces, bridge and links. Built by the constructor (root only: a clear refusal
// otherwise), removed by the destructor and, should this process die any other way, by a
// janitor process that outlives it. Every `ip`/`nft` failure throws naming the command.
class HostNet {
 public:
  HostNet(int domain, const std::vector<std::string>& hosts, HostNetOptions options);
  ~HostNet();
  HostNet(const HostNet&) = delete;
  HostNet& operator=(const HostNet&) = delete;

  // The monitor host: the demo's own evaluator, as `manyeyes alarms` on any PC would be.
  static constexpr const char* kMonitor = "monitor";
  const std::string& netns(const std::string& host) const;
  std::string address(const std::string& host) const;
  // The calling thread, and every thread it starts afterwards, joins that host's network (the
  // destructor brings the constructing thread back: call both on one thread).
  void enter(const std::string& host) const;
  // Link down or up between a host and the bridge (a partition).
  void set_link(const std::string& host, bool up) const;
  // Cuts (or restores) every datagram between two hosts, both ways: a partition that the
  // other hosts (and the monitor) do not share.
  void set_partition(const std::string& a, const std::string& b, bool cut) const;
  // Random loss of `percent` of the UDP datagrams the host sends (nftables numgen); 0 removes it.
  void set_loss(const std::string& host, double percent) const;
  // "ip:port" of the discovery server, or "" with multicast discovery.
  std::string discovery_server() const;
  // What was built, for the run report.
  std::string describe() const;
  int domain() const { return domain_; }
  const std::vector<std::string>& hosts() const { return hosts_; }
  // The nftables rules of a host with --firewall (docs/deployment.md's port list); `participants`
  // is how many participants the host may hold.
  static std::string firewall_rules(int domain, int participants, bool discovery_server);

  // Removes the namespaces that a manyeyes process which no longer exists left behind.
  static int remove_stale();

 private:
  void teardown() noexcept;
  int domain_;
  std::vector<std::string> hosts_;  // the monitor last
  HostNetOptions options_;
  std::string prefix_, bridge_ns_;
  std::map<std::string, std::string> netns_;
  std::map<std::string, int> index_;
  pid_t janitor_ = -1, discovery_pid_ = -1;
  int janitor_pipe_ = -1;
  int home_netns_ = -1;  // the constructing thread's own network namespace
};

// Runs a command (no shell) and throws naming it and what it printed when it fails.
void run_checked(const std::vector<std::string>& argv, const std::string& stdin_text = "");

}  // namespace manyeyes::cli
