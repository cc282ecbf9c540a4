#include "hosts.hpp"

#include <fcntl.h>
#include <sched.h>
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cerrno>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <stdexcept>

#include "manyeyes/errors.hpp"

namespace fs = std::filesystem;

namespace manyeyes::cli {

namespace {

constexpr const char* kNetnsDir = "/run/netns";
constexpr const char* kPrefix = "manyeyes-";
constexpr int kDiscoveryServerPort = 11811;

std::string joined(const std::vector<std::string>& argv) {
  std::string s;
  for (const auto& a : argv) s += (s.empty() ? "" : " ") + a;
  return s;
}

bool process_exists(pid_t pid) { return ::kill(pid, 0) == 0 || errno == EPERM; }

}  // namespace

void run_checked(const std::vector<std::string>& argv, const std::string& stdin_text) {
  int out[2], in[2];
  if (pipe2(out, O_CLOEXEC) != 0 || pipe2(in, O_CLOEXEC) != 0) throw std::runtime_error("pipe failed");
  std::vector<char*> args;
  for (const auto& a : argv) args.push_back(const_cast<char*>(a.c_str()));
  args.push_back(nullptr);
  const pid_t pid = fork();
  if (pid < 0) throw std::runtime_error("fork failed for `" + joined(argv) + "`");
  if (pid == 0) {
    dup2(in[0], 0);
    dup2(out[1], 1);
    dup2(out[1], 2);
    execvp(args[0], args.data());
    _exit(127);
  }
  close(in[0]);
  close(out[1]);
  // a short text (nftables rules) into a pipe buffer; a failure shows as the command's own error
  if (!stdin_text.empty() && write(in[1], stdin_text.data(), stdin_text.size()) < 0)
    std::perror(("manyeyes: writing to `" + joined(argv) + "`").c_str());
  close(in[1]);
  std::string text;
  char buf[512];
  for (ssize_t n; (n = read(out[0], buf, sizeof buf)) > 0;) text.append(buf, static_cast<std::size_t>(n));
  close(out[0]);
  int status = 0;
  waitpid(pid, &status, 0);
  if (!WIFEXITED(status) || WEXITSTATUS(status) != 0) {
    while (!text.empty() && (text.back() == '\n' || text.back() == ' ')) text.pop_back();
    throw std::runtime_error(
        "`" + joined(argv) + "` failed (" +
        (WIFEXITED(status) ? "exit " + std::to_string(WEXITSTATUS(status)) : std::string("killed")) +
        (text.empty() ? ")" : "): " + text));
  }
}

std::vector<HostPlan> host_layout(int hosts, const std::vector<int>& camera_ids) {
  if (hosts < 2 || hosts > 5)
    throw InputError("--hosts", "value", std::to_string(hosts),
                     "2 to 5 (5 is docs/deployment.md's layout: two camera hosts, vision, control, sim)");
  auto camera = [](int id) { return std::vector<std::string>{"run", "cameras", "--cameras", std::to_string(id)}; };
  const std::vector<std::string> occupancy = {"run", "occupancy"}, tracker = {"run", "tracker"},
                                 robot = {"run", "robot"}, commander = {"run", "commander"}, world = {"run", "world"};
  std::vector<HostPlan> plan;
  if (hosts == 5) {
    HostPlan a{"cameras-a", {}}, b{"cameras-b", {}};
    const std::size_t half = (camera_ids.size() + 1) / 2;
    for (std::size_t i = 0; i < camera_ids.size(); ++i) (i < half ? a : b).processes.push_back(camera(camera_ids[i]));
    plan = {a, b, {"vision", {occupancy, tracker}}, {"control", {robot, commander}}, {"sim", {world}}};
  } else {
    HostPlan cams{hosts == 4 ? "cameras" : "cameras-sim", {}};
    for (int id : camera_ids) cams.processes.push_back(camera(id));
    if (hosts == 4) {
      plan = {cams, {"vision", {occupancy, tracker}}, {"control", {robot, commander}}, {"sim", {world}}};
    } else {
      cams.processes.push_back(world);
      if (hosts == 3)
        plan = {cams, {"vision", {occupancy, tracker}}, {"control", {robot, commander}}};
      else
        plan = {cams, {"vision-control", {occupancy, tracker, robot, commander}}};
    }
  }
  return plan;
}

std::string HostNet::firewall_rules(int domain, int participants, bool discovery_server) {
  // docs/deployment.md, "Discovery and data ports": port base 7400, domain gain 250, participant
  // gain 2; d0 = 0 and d2 = 1 (metatraffic multicast and unicast), d1 = 1 and d3 = 11 (user data)
  const int base = 7400 + 250 * domain;
  std::ostringstream r;
  r << "# manyeyes: the ports of docs/deployment.md for domain " << domain << ", participants 0-" << participants - 1
    << "\n"
    << "table inet manyeyes_firewall {\n"
    << "  chain input {\n"
    << "    type filter hook input priority 0; policy drop;\n"
    << "    iif lo accept\n";
  // a discovery server replaces multicast discovery: its port instead of the multicast ones
  if (discovery_server)
    r << "    udp dport " << kDiscoveryServerPort << " accept  # the discovery server\n";
  else
    r << "    udp dport " << base << " accept  # discovery, multicast\n"
      << "    udp dport " << base + 1 << " accept  # user data, multicast\n";
  std::string disc, data;
  for (int p = 0; p < participants; ++p) {
    disc += (p ? ", " : "") + std::to_string(base + 10 + 2 * p);
    data += (p ? ", " : "") + std::to_string(base + 11 + 2 * p);
  }
  r << "    udp dport { " << disc << " } accept  # discovery, unicast\n"
    << "    udp dport { " << data << " } accept  # user data, unicast\n";
  r << "    counter comment \"dropped\"\n"
    << "  }\n"
    << "}\n";
  return r.str();
}

int HostNet::remove_stale() {
  int removed = 0;
  std::error_code ec;
  if (!fs::is_directory(kNetnsDir, ec)) return 0;
  for (const auto& e : fs::directory_iterator(kNetnsDir, ec)) {
    const std::string name = e.path().filename().string();
    if (name.rfind(kPrefix, 0) != 0) continue;
    const std::string rest = name.substr(std::strlen(kPrefix));
    const pid_t pid = static_cast<pid_t>(std::atol(rest.c_str()));
    if (pid <= 0 || process_exists(pid)) continue;
    try {
      run_checked({"sh", "-c", "ip netns pids " + name + " | xargs -r kill -9; ip netns del " + name});
      ++removed;
    } catch (const std::exception&) {
    }
  }
  return removed;
}

HostNet::HostNet(int domain, const std::vector<std::string>& hosts, HostNetOptions options)
    : domain_(domain), hosts_(hosts), options_(std::move(options)) {
  if (geteuid() != 0)
    throw InputError("--hosts", "user", "uid " + std::to_string(geteuid()),
                     "root (network namespaces and links need CAP_NET_ADMIN; run it as root or with sudo)");
  if (options_.mtu < 1280 || options_.mtu > 65535)
    throw InputError("--mtu", "value", std::to_string(options_.mtu), "1280 to 65535 bytes");
  remove_stale();
  hosts_.push_back(kMonitor);
  prefix_ = kPrefix + std::to_string(getpid()) + "-";
  bridge_ns_ = prefix_ + "net";
  // the janitor: holds the names and removes them once this process is gone, however it goes
  // (its stdin is a pipe only this process writes to; Ctrl-C and SIGTERM do not reach it)
  std::string names = bridge_ns_;
  for (const auto& h : hosts_) names += " " + prefix_ + h;
  int p[2];
  if (pipe2(p, O_CLOEXEC) != 0) throw std::runtime_error("pipe failed");
  const std::string self = std::to_string(getpid());
  const std::string script = "trap '' INT TERM HUP; cat >/dev/null; for ns in " + names + "; do ip netns pids $ns " +
                             "2>/dev/null | grep -vx " + self + " | xargs -r kill -9; ip netns del $ns 2>/dev/null; " +
                             "done; exit 0";
  home_netns_ = open("/proc/thread-self/ns/net", O_RDONLY | O_CLOEXEC);
  if (home_netns_ < 0)
    throw std::runtime_error(std::string("cannot open this thread's network namespace: ") + std::strerror(errno));
  janitor_ = fork();
  if (janitor_ < 0) throw std::runtime_error("fork failed (the namespace janitor)");
  if (janitor_ == 0) {
    dup2(p[0], 0);
    setsid();  // out of the terminal's process group
    execl("/bin/sh", "sh", "-c", script.c_str(), static_cast<char*>(nullptr));
    _exit(127);
  }
  close(p[0]);
  janitor_pipe_ = p[1];
  try {
    run_checked({"ip", "netns", "add", bridge_ns_});
    run_checked({"ip", "-n", bridge_ns_, "link", "add", "br0", "type", "bridge", "mcast_snooping", "0"});
    run_checked({"ip", "-n", bridge_ns_, "link", "set", "br0", "mtu", std::to_string(options_.mtu), "up"});
    for (std::size_t k = 0; k < hosts_.size(); ++k) {
      const std::string& h = hosts_[k];
      const std::string ns = prefix_ + h, port = "h" + std::to_string(k);
      netns_[h] = ns;
      index_[h] = static_cast<int>(k);
      run_checked({"ip", "netns", "add", ns});
      run_checked({"ip", "link", "add", "eth0", "netns", ns, "mtu", std::to_string(options_.mtu), "type", "veth",
                   "peer", "name", port, "netns", bridge_ns_, "mtu", std::to_string(options_.mtu)});
      run_checked({"ip", "-n", bridge_ns_, "link", "set", port, "master", "br0", "up"});
      run_checked({"ip", "-n", ns, "addr", "add", address(h) + "/24", "dev", "eth0"});
      run_checked({"ip", "-n", ns, "link", "set", "lo", "up"});
      run_checked({"ip", "-n", ns, "link", "set", "eth0", "up"});
      run_checked({"ip", "-n", ns, "route", "add", "224.0.0.0/4", "dev", "eth0"});
      if (options_.firewall) {
        // every host may hold up to 8 participants (a camera host of several camera processes)
        const std::string rules = firewall_rules(domain_, 8, options_.discovery_server);
        if (!options_.rules_dir.empty()) {
          fs::create_directories(options_.rules_dir);
          std::ofstream(options_.rules_dir + "/firewall_" + h + ".nft") << rules;
        }
        run_checked({"ip", "netns", "exec", ns, "nft", "-f", "-"}, rules);
      }
    }
    if (options_.discovery_server) {
      // on the monitor host, which no partition test cuts off
      const std::string self_ns = std::string(kNetnsDir) + "/" + netns_.at(kMonitor);
      discovery_pid_ = fork();
      if (discovery_pid_ < 0) throw std::runtime_error("fork failed (the discovery server)");
      if (discovery_pid_ == 0) {
        const int fd = open(self_ns.c_str(), O_RDONLY | O_CLOEXEC);
        if (fd < 0 || setns(fd, CLONE_NEWNET) != 0) _exit(126);
        const int null = open("/dev/null", O_WRONLY);
        if (null >= 0) dup2(null, 1);
        execlp("fastdds", "fastdds", "discovery", "-i", "0", "-l", address(kMonitor).c_str(), "-p",
               std::to_string(kDiscoveryServerPort).c_str(), static_cast<char*>(nullptr));
        _exit(127);
      }
      // a server that cannot start (no fastdds, a port in use) says so at once
      for (int i = 0; i < 10; ++i) {
        int status = 0;
        if (waitpid(discovery_pid_, &status, WNOHANG) == discovery_pid_) {
          discovery_pid_ = -1;
          throw std::runtime_error("the discovery server (`fastdds discovery -i 0 -l " + address(kMonitor) + " -p " +
                                   std::to_string(kDiscoveryServerPort) + "`, from fastdds-tools) exited at once (" +
                                   (WIFEXITED(status) ? "exit " + std::to_string(WEXITSTATUS(status)) : "a signal") +
                                   ")");
        }
        usleep(50000);
      }
    }
  } catch (...) {
    teardown();
    throw;
  }
}

HostNet::~HostNet() { teardown(); }

void HostNet::teardown() noexcept {
  // back to this PC's own network first: a namespace this thread is in cannot be removed
  if (home_netns_ >= 0) {
    if (setns(home_netns_, CLONE_NEWNET) != 0) std::perror("manyeyes: leaving the monitor host's namespace");
    close(home_netns_);
    home_netns_ = -1;
  }
  if (discovery_pid_ > 0) {
    ::kill(discovery_pid_, SIGTERM);
    waitpid(discovery_pid_, nullptr, 0);
    discovery_pid_ = -1;
  }
  // every process left in a host but this one (its main thread may have joined the monitor)
  const std::string self = std::to_string(getpid());
  for (const auto& [h, ns] : netns_) {
    try {
      run_checked(
          {"sh", "-c", "ip netns pids " + ns + " | grep -vx " + self + " | xargs -r kill -9; ip netns del " + ns});
    } catch (const std::exception&) {
    }
  }
  netns_.clear();
  if (!bridge_ns_.empty()) {
    try {
      run_checked({"ip", "netns", "del", bridge_ns_});
    } catch (const std::exception&) {
    }
    bridge_ns_.clear();
  }
  if (janitor_pipe_ >= 0) {
    close(janitor_pipe_);  // the janitor finds nothing left to remove
    janitor_pipe_ = -1;
  }
  if (janitor_ > 0) {
    waitpid(janitor_, nullptr, 0);
    janitor_ = -1;
  }
}

const std::string& HostNet::netns(const std::string& host) const {
  const auto it = netns_.find(host);
  if (it == netns_.end()) throw std::invalid_argument("no host named " + host + " in this cell");
  return it->second;
}

std::string HostNet::address(const std::string& host) const {
  const auto it = index_.find(host);
  if (it == index_.end()) throw std::invalid_argument("no host named " + host + " in this cell");
  return "10.77.0." + std::to_string(10 + it->second);
}

void HostNet::enter(const std::string& host) const {
  const std::string path = std::string(kNetnsDir) + "/" + netns(host);
  const int fd = open(path.c_str(), O_RDONLY | O_CLOEXEC);
  if (fd < 0) throw std::runtime_error("cannot open " + path + ": " + std::strerror(errno));
  const int rc = setns(fd, CLONE_NEWNET);
  close(fd);
  if (rc != 0) throw std::runtime_error("cannot join " + path + ": " + std::strerror(errno));
}

void HostNet::set_link(const std::string& host, bool up) const {
  run_checked({"ip", "-n", bridge_ns_, "link", "set", "h" + std::to_string(index_.at(host)), up ? "up" : "down"});
}

void HostNet::set_partition(const std::string& a, const std::string& b, bool cut) const {
  // in both hosts, so that neither hears the other (multicast discovery included)
  for (const auto& [self, peer] : {std::pair(a, b), std::pair(b, a)}) {
    const std::string ns = netns(self);
    if (!cut) {
      run_checked({"ip", "netns", "exec", ns, "nft", "delete", "table", "ip", "manyeyes_partition"});
      continue;
    }
    const std::string from = address(peer);
    const std::string rules =
        "table ip manyeyes_partition {\n"
        "  chain input {\n    type filter hook input priority -10;\n"
        "    ip saddr " +
        from +
        " counter drop\n  }\n"
        "  chain output {\n    type filter hook output priority -10;\n"
        "    ip daddr " +
        from + " counter drop\n  }\n}\n";
    run_checked({"ip", "netns", "exec", ns, "nft", "-f", "-"}, rules);
  }
}

void HostNet::set_loss(const std::string& host, double percent) const {
  if (!(percent >= 0 && percent <= 100)) throw InputError("--loss", "percent", std::to_string(percent), "0 to 100");
  const std::string ns = netns(host);
  try {
    run_checked({"ip", "netns", "exec", ns, "nft", "delete", "table", "ip", "manyeyes_loss"});
  } catch (const std::exception&) {  // none yet
  }
  if (percent <= 0) return;
  // per ten thousand, so that 0.5 % is expressible
  const long per10k = std::lround(percent * 100);
  const std::string rules =
      "table ip manyeyes_loss {\n  chain output {\n    type filter hook output priority 0;\n"
      "    oif eth0 meta l4proto udp numgen random mod 10000 < " +
      std::to_string(per10k) + " counter drop\n  }\n}\n";
  run_checked({"ip", "netns", "exec", ns, "nft", "-f", "-"}, rules);
}

std::string HostNet::discovery_server() const {
  if (discovery_pid_ <= 0) return "";
  return address(kMonitor) + ":" + std::to_string(kDiscoveryServerPort);
}

std::string HostNet::describe() const {
  std::ostringstream o;
  for (const auto& h : hosts_) o << h << " " << address(h) << " (netns " << netns(h) << ")\n";
  return o.str();
}

}  // namespace manyeyes::cli
