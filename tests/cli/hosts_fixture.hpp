// The fixture of the tests that run the cell on several hosts (demo --hosts): root only, no
// namespace left behind, and the run's report.
#pragma once
#include <gtest/gtest.h>
#include <unistd.h>

#include <cstdio>
#include <iostream>
#include <string>
#include <vector>

#include "support/cli.hpp"

namespace manyeyes_test {

// The namespaces a demo of this process's tests may have left (none may be left).
inline std::string manyeyes_namespaces() {
  std::string names;
  if (FILE* p = popen("ip netns list 2>/dev/null | grep '^manyeyes-' || true", "r")) {
    char buf[256];
    while (fgets(buf, sizeof buf, p)) names += buf;
    pclose(p);
  }
  return names;
}

class Hosts : public ::testing::Test {
 protected:
  void SetUp() override {
    if (geteuid() != 0) GTEST_SKIP() << "network namespaces need root (CI runs as root)";
  }
  // none of the namespaces this test's demos made may be left (their names carry the demo's pid)
  void TearDown() override {
    const std::string left = manyeyes_namespaces();
    for (const auto& prefix : prefixes_) EXPECT_EQ(left.find(prefix), std::string::npos) << "left behind:\n" << left;
  }
  std::vector<std::string> prefixes_;

  // demo --hosts N ARGS; its report
  // (cell: the config and cell state options; default the default cell's)
  nlohmann::json demo(const std::string& tag, int domain, const std::string& args, Result* result = nullptr,
                      const std::string& cell = "") {
    const auto out = tmp("hosts_" + tag);
    fs::remove_all(out);
    const auto r = run_cli(
        "demo" + (cell.empty() ? common(domain) : cell) + " --out " + out + " --json " + out + "/r.json " + args, tag);
    if (result) *result = r;
    if (const auto at = r.out.find("(netns manyeyes-"); at != std::string::npos) {
      const auto from = at + 7, dash = r.out.find('-', from + 9);
      if (dash != std::string::npos) prefixes_.push_back(r.out.substr(from, dash - from + 1));  // manyeyes-PID-
    }
    EXPECT_TRUE(fs::exists(out + "/r.json")) << r.out << r.err;
    if (!fs::exists(out + "/r.json")) return {};
    return load_json(out + "/r.json");
  }
};

inline void print_hops(const std::string& what, const nlohmann::json& j) {
  std::cout << what << " (" << j.value("hosts", 0) << " hosts, " << j.value("transport", std::string()) << ", "
            << j.value("discovery", std::string("multicast")) << "): caught " << j.value("caught", false) << "\n";
  for (const auto& [key, h] : j["hops"].items())
    if (!h["latency_median_ms"].is_null())
      std::cout << "  " << key << " " << h["writer_hosts"].get<std::string>() << " > "
                << h["reader_hosts"].get<std::string>() << ": median " << h["latency_median_ms"].get<double>()
                << " ms, p95 " << h["latency_p95_ms"].get<double>() << " ms\n";
}

}  // namespace manyeyes_test
