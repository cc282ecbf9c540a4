// Cameras that plug in to a running cell (docs/occupancy.md "Cameras that plug in"): the cell's
// processes run the config's six cameras; a camera host's process then brings camera 6, which no
// config of the occupancy builder lists. A probe on the domain watches the detections (how many
// cameras the fusion used), the alarms and camera 6's frames. Each step waits for its condition,
// bounded by the participant lease (qos/: a participant that is there is discovered, and one
// that has gone is noticed, within it), and names the condition that did not come.
#include <gtest/gtest.h>
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <atomic>
#include <chrono>
#include <mutex>
#include <set>
#include <thread>

#include "AlarmPubSubTypes.h"
#include "CameraFramePubSubTypes.h"
#include "ObjectDetectionsPubSubTypes.h"
#include "manyeyes/dds/node.hpp"
#include "manyeyes/dds/topics.hpp"
#include "support/camera_hosts.hpp"

using namespace manyeyes_test;
using manyeyes::TimeNs;

namespace {

// A `manyeyes` process in the background, killed (SIGKILL) if the test leaves it running.
class Process {
 public:
  Process(const std::string& args, const std::string& log) {
    pid_ = ::fork();
    if (pid_ == 0) {
      const std::string cmd = "exec " + kBin + " " + args + " > " + log + " 2>&1 < /dev/null";
      ::execl("/bin/sh", "sh", "-c", cmd.c_str(), static_cast<char*>(nullptr));
      ::_exit(127);
    }
  }
  ~Process() {
    if (pid_ > 0) {
      ::kill(pid_, SIGKILL);
      ::waitpid(pid_, nullptr, 0);
    }
  }
  Process(const Process&) = delete;
  Process& operator=(const Process&) = delete;
  void kill(int sig) {
    if (pid_ > 0) ::kill(pid_, sig);
  }
  int wait() {  // the exit code (-1: killed by a signal)
    int status = 0;
    ::waitpid(pid_, &status, 0);
    pid_ = -1;
    return WIFEXITED(status) ? WEXITSTATUS(status) : -1;
  }

 private:
  pid_t pid_ = -1;
};

const manyeyes::dds::ContractSet& contracts() {
  static const auto set = manyeyes::dds::ContractSet::load(kQos);
  return set;
}

// What the probe has seen on the domain.
struct Probe {
  manyeyes::SteadyClock clock;
  manyeyes::dds::Node node;
  std::mutex mutex;
  unsigned long cameras_used = 0;  // of the latest detections
  long detections = 0;
  long sets_from_seven = 0;  // detections fused from 7 cameras
  std::vector<std::pair<std::string, std::string>> alarms;  // (kind + " " + topic, detail)
  std::vector<std::uint64_t> camera6_writers;               // in the order their first frames came
  std::map<std::uint64_t, TimeNs> camera6_first;

  explicit Probe(int domain) : node("plug_in_probe", contracts(), domain, clock) {
    namespace topics = manyeyes::dds::topics;
    node.reader<ObjectDetectionsPubSubType>(topics::object_detections(), "object_detections",
                                            [this](ObjectDetections& d, const manyeyes::dds::SampleMeta&) {
                                              std::lock_guard<std::mutex> lock(mutex);
                                              cameras_used = d.cameras_used();
                                              ++detections;
                                              if (cameras_used == 7) ++sets_from_seven;
                                            });
    node.reader<AlarmPubSubType>(topics::alarms(), "alarm", [this](Alarm& a, const manyeyes::dds::SampleMeta&) {
      std::lock_guard<std::mutex> lock(mutex);
      alarms.emplace_back(a.kind() + " " + a.topic(), a.detail());
    });
    node.reader<CameraFramePubSubType>(topics::camera_frame(6), "camera_frame",
                                       [this](CameraFrame&, const manyeyes::dds::SampleMeta& m) {
                                         std::lock_guard<std::mutex> lock(mutex);
                                         if (camera6_first.emplace(m.writer, m.reception).second)
                                           camera6_writers.push_back(m.writer);
                                       });
    node.start();
  }
  unsigned long used() {
    std::lock_guard<std::mutex> lock(mutex);
    return cameras_used;
  }
  long seven() {
    std::lock_guard<std::mutex> lock(mutex);
    return sets_from_seven;
  }
  std::size_t writers() {
    std::lock_guard<std::mutex> lock(mutex);
    return camera6_writers.size();
  }
  TimeNs first_frame_of(std::size_t k) {
    std::lock_guard<std::mutex> lock(mutex);
    return camera6_first.at(camera6_writers.at(k));
  }
  std::optional<std::string> alarm(const std::string& kind_topic, std::size_t from = 0) {
    std::lock_guard<std::mutex> lock(mutex);
    for (std::size_t i = from; i < alarms.size(); ++i)
      if (alarms[i].first == kind_topic) return alarms[i].second;
    return std::nullopt;
  }
  std::size_t alarm_count() {
    std::lock_guard<std::mutex> lock(mutex);
    return alarms.size();
  }
};

// Waits for `what` until `bound` has passed; false (and the condition's name in the failure) if
// it did not come.
template <class F>
bool within(TimeNs bound, const std::string& what, F f) {
  const auto until = std::chrono::steady_clock::now() + std::chrono::nanoseconds(bound);
  while (std::chrono::steady_clock::now() < until) {
    if (f()) return true;
    std::this_thread::sleep_for(std::chrono::milliseconds(5));
  }
  if (f()) return true;
  ADD_FAILURE() << "did not come within " << manyeyes::ns_to_ms(bound) << " ms: " << what;
  return false;
}

// A process that is not yet running (loading, its participant being created) is no contract's:
// a start-up allowance of this many participant leases.
constexpr int kStartupLeases = 15;

}  // namespace

TEST(PlugIn, ACameraNoConfigListsJoinsRejoinsAfterARestartAndADuplicateIsRefused) {
  constexpr int kDomain = 178;
  clean_shm();
  const std::string out = tmp("plug_in");
  fs::remove_all(out);
  fs::create_directories(out);
  const std::string collage = merged_collage("plug_in_collage");
  Probe probe(kDomain);
  const TimeNs lease = probe.node.participant_lease();
  const std::string cell_args = "run world robot cameras occupancy --config " + kConfig + " --qos " + kQos +
                                " --domain " + std::to_string(kDomain) + " --calibration " + kCalibration +
                                " --collage " + collage + " --out " + out + " --json " + out + "/cell.json";
  Process cell(cell_args, out + "/cell.log");
  ASSERT_TRUE(within(kStartupLeases * lease, "detections from the config's six cameras", [&] {
    return probe.used() == 6;
  })) << read(out + "/cell.log");

  const std::string camera_config = camera_host_config("plug_in_camera6.yaml", {6});
  const std::string camera_args = "run cameras --cameras 6 --config " + camera_config + " --qos " + kQos +
                                  " --domain " + std::to_string(kDomain) + " --calibration " + kPlugInCalibration;
  TimeNs joined_ms[2] = {0, 0};
  for (int start = 0; start < 2; ++start) {  // first start, then after a SIGKILL
    SCOPED_TRACE(start == 0 ? "camera 6 started" : "camera 6 restarted");
    Process camera(camera_args, out + "/camera6_" + std::to_string(start) + ".log");
    ASSERT_TRUE(within(kStartupLeases * lease, "camera 6's first frame from its process",
                       [&] { return probe.writers() == static_cast<std::size_t>(start) + 1; }));
    const TimeNs first = probe.first_frame_of(start);
    ASSERT_TRUE(within(lease, "detections fused from 7 cameras (camera 6 joined)", [&] { return probe.used() == 7; }))
        << read(out + "/camera6_" + std::to_string(start) + ".log");
    joined_ms[start] = (probe.clock.now() - first) / manyeyes::kNsPerMs;
    if (start == 1) {
      // a second camera 6 while the first delivers: refused, and alarmed naming both publishers
      const std::size_t alarms_before = probe.alarm_count();
      Process duplicate(camera_args, out + "/camera6_duplicate.log");
      ASSERT_TRUE(
          within(kStartupLeases * lease, "the duplicate camera 6's first frame", [&] { return probe.writers() == 3; }));
      std::optional<std::string> detail;
      ASSERT_TRUE(within(lease, "a duplicate_camera alarm on camera 6's frames", [&] {
        return (detail = probe.alarm("duplicate_camera " + manyeyes::dds::topics::camera_frame(6), alarms_before))
            .has_value();
      }));
      EXPECT_NE(detail->find("two publishers of camera 6"), std::string::npos) << *detail;
      const auto in_use = detail->find("(in use) and ");
      ASSERT_NE(in_use, std::string::npos) << *detail;
      EXPECT_NE(detail->find(", writer ", in_use), std::string::npos) << "the second publisher named: " << *detail;
      // the fusion goes on with the first camera 6 (a single set may miss a late camera under
      // load, so the condition is a fresh set from all seven, not the latest set's count)
      const long seven_before = probe.seven();
      EXPECT_TRUE(within(lease, "detections fused from 7 cameras while the duplicate publishes",
                         [&] { return probe.seven() > seven_before; }));
      duplicate.kill(SIGKILL);
      duplicate.wait();
    }
    const std::size_t alarms_before = probe.alarm_count();
    camera.kill(SIGKILL);
    camera.wait();
    ASSERT_TRUE(within(lease, "a camera_dropped alarm for camera 6 after its process was killed", [&] {
      return probe.alarm("camera_dropped " + manyeyes::dds::topics::camera_frame(6), alarms_before).has_value();
    }));
    ASSERT_TRUE(within(lease, "detections fused from the six again", [&] { return probe.used() == 6; }));
  }
  cell.kill(SIGINT);
  ASSERT_EQ(cell.wait(), 0) << read(out + "/cell.log");
  const auto report = load_json(out + "/cell.json");
  ASSERT_TRUE(report.contains("occupancy")) << report.dump().substr(0, 2000);
  const nlohmann::json* occupancy = &report["occupancy"]["component"];
  const nlohmann::json* six = nullptr;
  for (const auto& c : (*occupancy)["cameras"])
    if (c["id"] == 6) six = &c;
  ASSERT_NE(six, nullptr) << (*occupancy)["cameras"].dump();
  EXPECT_FALSE((*six)["configured"].get<bool>());
  EXPECT_GE((*six)["owner_changes"].get<long>(), 1) << "the restarted camera took over from the killed one";
  EXPECT_GT((*six)["frames_refused_duplicate"].get<long>(), 0);
  ASSERT_TRUE((*six)["join_ms"].is_number());
  EXPECT_LE((*six)["join_ms"].get<double>(), manyeyes::ns_to_ms(lease));
  std::cout << "camera 6 joined " << joined_ms[0] << " ms after its first frame reached the probe, rejoined "
            << joined_ms[1] << " ms after its restart's first frame; the builder's own join_ms " << (*six)["join_ms"]
            << "\n";
  clean_shm();
}
