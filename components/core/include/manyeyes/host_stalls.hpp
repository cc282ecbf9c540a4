#pragma once
// Pauses of the machine itself, told apart from the cell's own misses.
//
// On a virtual machine the host can deschedule a virtual CPU for several milliseconds while the
// guest has work ready: perf shows the CPU idle in the guest while a timer fires 3-15 ms late.
// No guest software keeps a 4 ms contract through such a pause. HostStallMonitor measures them
// the way cyclictest does: one thread per CPU, pinned, at a real-time priority above every
// task of the cell, wakes every half millisecond and records each wake-up that came late.
// Only a probe that outranks the cell measures the platform rather than the cell's own load, so
// without real-time priority the monitor reports that it cannot attribute anything. On a kernel
// without preemption (`Dynamic Preempt: none`, as on the issue-11 VM) a late wake-up can also be
// a stretch of kernel code that would not yield: the probe says the platform could not run a
// real-time thread, not why.
#include <atomic>
#include <cstdint>
#include <mutex>
#include <optional>
#include <string>
#include <thread>
#include <vector>

#include "manyeyes/time.hpp"

namespace manyeyes {

// A late wake-up of the probe on `cpu`: it last ran at `start` and woke again only at `end`
// (system clock, ns since the epoch, like every stamp of the cell), at least kThreshold later
// than it should have. The pause lay inside [start, end] and lasted at least
// duration() - kPeriod: the probe cannot tell where in its sleep the CPU was taken away.
struct HostStall {
  int cpu = 0;
  TimeNs start = 0, end = 0;
  TimeNs duration() const { return end - start; }
};

// What an alarm sample says about the time it covers, for attribution.
struct AlarmSpan {
  TimeNs first = 0;    // the first event of the sample's episode
  TimeNs stamp = 0;    // when the (last) event was raised
  TimeNs window = 0;   // how far before `first` the cause can lie (the measured time, or the gap)
  TimeNs excess = 0;   // how much of that window a pause must cover to explain the alarm
};

// The span an alarm covers, by kind: a time-valued alarm (latency_budget, period_overrun,
// processing_over_budget) measured `measured_ms` against `contract_ms`, and a pause of at least
// the excess inside the measured time explains it; a deadline miss had no sample for a gap of
// `measured_ms` (at least the deadline), and a pause explains it when it covers all of the gap
// but one period: without it, the sample would have come on time (robot_pose_unknown, a
// joint state older than its deadline at a frame set's capture, is one too). A lapsed
// liveliness lease (liveliness_lost, writer_not_alive; contract: the lease) is explained by a
// pause covering all of the lease but one period. Other kinds (drops, dead writers, bad data) are never the host's doing:
// empty.
std::optional<AlarmSpan> alarm_span(const std::string& kind, double measured_ms, double contract_ms,
                                    std::optional<double> period_ms, TimeNs first, TimeNs stamp);

// How long one CPU was paused within [first - window, stamp]: the CPU whose stalls (`stalls`
// sorted by start) cover most of the span, and that cover. A thread that stays on a CPU loses
// every pause of it, so one CPU's pauses add up; two CPUs' do not. Empty when none touches it.
struct StallOverlap {
  int cpu = 0;
  TimeNs overlap = 0;
  int stalls = 0;  // how many of that CPU's stalls the cover is made of
};
std::optional<StallOverlap> largest_overlap(const AlarmSpan& span, const std::vector<HostStall>& stalls);
// Whether a pause explains `span`: one CPU was paused for at least `excess` within it.
bool explained_by_stalls(const AlarmSpan& span, const std::vector<HostStall>& stalls);

class HostStallMonitor {
 public:
  static constexpr TimeNs kPeriod = kNsPerMs / 2;     // the probe's sleep: its resolution
  static constexpr TimeNs kThreshold = 1 * kNsPerMs;  // a wake-up this late is a stall
  static constexpr std::size_t kKept = 100000;        // stalls kept (all are counted)
  HostStallMonitor();  // starts one probe per CPU this process may run on
  ~HostStallMonitor();
  HostStallMonitor(const HostStallMonitor&) = delete;
  HostStallMonitor& operator=(const HostStallMonitor&) = delete;

  bool realtime() const { return realtime_.load(); }  // every probe got SCHED_FIFO
  std::string why_not_realtime() const;
  std::vector<HostStall> stalls() const;  // sorted by start
  long wakeups() const { return wakeups_.load(); }
  long stall_count() const { return count_.load(); }
  int cpus() const { return static_cast<int>(threads_.size()); }

 private:
  void probe(int cpu);
  std::vector<std::thread> threads_;
  std::atomic<bool> running_{true}, realtime_{true};
  std::atomic<long> wakeups_{0}, count_{0};
  mutable std::mutex mutex_;
  std::vector<HostStall> stalls_;
  std::string refused_;
};

}  // namespace manyeyes
