#pragma once
// What a run's figures were measured on: the CPU, whether it is a virtual machine, and the
// kernel settings that were seen to cost the cell its timing.
#include <optional>
#include <string>

namespace manyeyes {

struct PlatformFacts {
  std::string cpu_model;        // /proc/cpuinfo "model name"
  int cpus = 0;                 // CPUs this process may run on
  bool virtual_machine = false;  // the "hypervisor" CPU flag
  std::string clocksource;      // /sys/devices/system/clocksource/clocksource0/current_clocksource
  // The kernel's DAMON monitor (kdamond): when on, it samples memory accesses every
  // `damon_sample_ms`. On the issue-11 VM its sampling delayed the threads of a many-process
  // cell by 10-20 ms twice a second (docs/performance.md).
  bool damon_on = false;
  std::optional<double> damon_sample_ms;
};

// Read from /proc and /sys; what cannot be read stays empty.
PlatformFacts read_platform_facts();

}  // namespace manyeyes
