#include "manyeyes/host_stalls.hpp"

#include <algorithm>
#include <cstring>
#include <map>

#include <pthread.h>
#include <sched.h>
#include <time.h>

namespace manyeyes {

namespace {

TimeNs clock_ns(clockid_t c) {
  timespec t{};
  clock_gettime(c, &t);
  return static_cast<TimeNs>(t.tv_sec) * kNsPerSec + t.tv_nsec;
}

// above the cell's control tasks (SCHED_FIFO 20), so the probe measures the platform
constexpr int kProbePriority = 30;

}  // namespace

std::optional<AlarmSpan> alarm_span(const std::string& kind, double measured_ms, double contract_ms,
                                    std::optional<double> period_ms, TimeNs first, TimeNs stamp) {
  AlarmSpan s;
  s.first = std::min(first, stamp);
  s.stamp = stamp;
  if (kind == "latency_budget" || kind == "period_overrun" || kind == "processing_over_budget") {
    if (!(measured_ms > contract_ms) || contract_ms < 0) return std::nullopt;
    s.window = ms_to_ns(measured_ms);
    s.excess = ms_to_ns(measured_ms - contract_ms);
    return s;
  }
  if (kind == "liveliness_lost" || kind == "writer_not_alive") {
    // contract: the lease; the writer asserts with every sample, so a pause explains a lapse
    // when it covers all of the lease but one period
    if (!period_ms || !(contract_ms > *period_ms)) return std::nullopt;
    s.window = ms_to_ns(contract_ms);
    s.excess = ms_to_ns(contract_ms - *period_ms);
    return s;
  }
  if (kind == "deadline_missed_requested" || kind == "deadline_missed_offered" || kind == "robot_pose_unknown") {
    // measured: the gap since the last sample, when the miss was noticed (at least the deadline)
    const double gap = std::max(measured_ms, contract_ms);
    if (!period_ms || !(contract_ms > *period_ms)) return std::nullopt;
    s.window = ms_to_ns(gap);
    s.excess = ms_to_ns(gap - *period_ms);
    return s;
  }
  return std::nullopt;
}

std::optional<StallOverlap> largest_overlap(const AlarmSpan& span, const std::vector<HostStall>& stalls) {
  const TimeNs from = span.first - span.window, to = span.stamp;
  // sorted by start: scan back from the last stall starting before `to`; no pause lasts a minute
  auto it = std::upper_bound(stalls.begin(), stalls.end(), to,
                             [](TimeNs t, const HostStall& s) { return t < s.start; });
  std::map<int, StallOverlap> per_cpu;
  std::map<int, TimeNs> covered_from;  // per CPU, the earliest start counted so far (stalls may overlap)
  while (it != stalls.begin()) {
    --it;
    if (it->start < from - 60 * kNsPerSec) break;
    const TimeNs a = std::max(it->start, from);
    TimeNs b = std::min(it->end, to);
    const auto c = covered_from.find(it->cpu);
    if (c != covered_from.end()) b = std::min(b, c->second);  // later stalls of this CPU already counted
    if (b <= a) continue;
    auto& o = per_cpu[it->cpu];
    o.cpu = it->cpu;
    o.overlap += b - a;
    ++o.stalls;
    covered_from[it->cpu] = a;
  }
  std::optional<StallOverlap> best;
  for (const auto& [cpu, o] : per_cpu)
    if (!best || o.overlap > best->overlap) best = o;
  return best;
}

bool explained_by_stalls(const AlarmSpan& span, const std::vector<HostStall>& stalls) {
  const auto o = largest_overlap(span, stalls);
  return o && o->overlap >= span.excess;
}

HostStallMonitor::HostStallMonitor() {
  cpu_set_t allowed;
  CPU_ZERO(&allowed);
  if (sched_getaffinity(0, sizeof allowed, &allowed) != 0) CPU_SET(0, &allowed);
  for (int cpu = 0; cpu < CPU_SETSIZE; ++cpu)
    if (CPU_ISSET(cpu, &allowed)) threads_.emplace_back([this, cpu] { probe(cpu); });
}

HostStallMonitor::~HostStallMonitor() {
  running_ = false;
  for (auto& t : threads_) t.join();
}

std::string HostStallMonitor::why_not_realtime() const {
  std::lock_guard<std::mutex> lock(mutex_);
  return refused_;
}

std::vector<HostStall> HostStallMonitor::stalls() const {
  std::vector<HostStall> v;
  {
    std::lock_guard<std::mutex> lock(mutex_);
    v = stalls_;
  }
  std::sort(v.begin(), v.end(), [](const HostStall& a, const HostStall& b) { return a.start < b.start; });
  return v;
}

void HostStallMonitor::probe(int cpu) {
  pthread_setname_np(pthread_self(), ("host_probe/" + std::to_string(cpu)).c_str());
  cpu_set_t one;
  CPU_ZERO(&one);
  CPU_SET(cpu, &one);
  std::string refused;
  if (int rc = pthread_setaffinity_np(pthread_self(), sizeof one, &one); rc != 0)
    refused = "cannot pin a probe to CPU " + std::to_string(cpu) + ": " + std::strerror(rc);
  sched_param sp{};
  sp.sched_priority = kProbePriority;
  if (int rc = pthread_setschedparam(pthread_self(), SCHED_FIFO, &sp); rc != 0 && refused.empty())
    refused = std::string("SCHED_FIFO refused: ") + std::strerror(rc);
  if (!refused.empty()) {
    realtime_ = false;
    std::lock_guard<std::mutex> lock(mutex_);
    if (refused_.empty()) refused_ = refused;
  }
  // lateness on the monotonic clock (it cannot step); stamps on the system clock, as the cell's
  TimeNs next = clock_ns(CLOCK_MONOTONIC) + kPeriod, last_sys = clock_ns(CLOCK_REALTIME);
  while (running_) {
    const timespec at{static_cast<time_t>(next / kNsPerSec), static_cast<long>(next % kNsPerSec)};
    if (clock_nanosleep(CLOCK_MONOTONIC, TIMER_ABSTIME, &at, nullptr) != 0) continue;
    const TimeNs mono = clock_ns(CLOCK_MONOTONIC), sys = clock_ns(CLOCK_REALTIME);
    ++wakeups_;
    const TimeNs late = mono - next;
    if (late >= kThreshold) {
      ++count_;
      std::lock_guard<std::mutex> lock(mutex_);
      if (stalls_.size() < kKept) stalls_.push_back({cpu, last_sys, sys});
    }
    last_sys = sys;
    next = std::max(next, mono) + kPeriod;
  }
}

}  // namespace manyeyes
