#include "manyeyes/platform.hpp"

#include <filesystem>
#include <fstream>
#include <sstream>

#include <sched.h>

namespace manyeyes {

namespace {
std::string first_line(const std::filesystem::path& p) {
  std::ifstream f(p);
  std::string line;
  std::getline(f, line);
  return line;
}
}  // namespace

PlatformFacts read_platform_facts() {
  PlatformFacts p;
  std::ifstream cpuinfo("/proc/cpuinfo");
  for (std::string line; std::getline(cpuinfo, line);) {
    if (p.cpu_model.empty() && line.rfind("model name", 0) == 0) {
      const auto colon = line.find(':');
      if (colon != std::string::npos) p.cpu_model = line.substr(line.find_first_not_of(' ', colon + 1));
    }
    if (line.rfind("flags", 0) == 0 && line.find(" hypervisor") != std::string::npos) p.virtual_machine = true;
  }
  cpu_set_t set;
  CPU_ZERO(&set);
  if (sched_getaffinity(0, sizeof set, &set) == 0) p.cpus = CPU_COUNT(&set);
  p.clocksource = first_line("/sys/devices/system/clocksource/clocksource0/current_clocksource");
  const std::filesystem::path kdamonds = "/sys/kernel/mm/damon/admin/kdamonds";
  std::error_code ec;
  for (const auto& d : std::filesystem::directory_iterator(kdamonds, ec)) {
    if (!d.is_directory() || first_line(d.path() / "state") != "on") continue;
    p.damon_on = true;
    for (const auto& c : std::filesystem::directory_iterator(d.path() / "contexts", ec)) {
      const std::string us = first_line(c.path() / "monitoring_attrs/intervals/sample_us");
      try {
        const double ms = std::stod(us) / 1e3;
        if (!p.damon_sample_ms || ms < *p.damon_sample_ms) p.damon_sample_ms = ms;
      } catch (const std::exception&) {
      }
    }
  }
  return p;
}

}  // namespace manyeyes
