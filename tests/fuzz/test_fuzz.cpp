// Hostile samples (docs/testing.md, "fuzz"): for every IDL type, random bytes through its
// generated deserializer (as the DDS listener runs it, SafePubSubType), and a seeded generator
// of hostile values (NaN, inf, huge, negative, zero and future stamps, repeated and backward
// sequence numbers, wrong camera ids) through encode, decode, the entry validation and the
// logic of every system that reads the type. Nothing may throw or crash; the refusals are
// counted by kind and printed. Run in the sanitizer pass too.
#include <gtest/gtest.h>

#include <cmath>
#include <fstream>
#include <iostream>
#include <limits>
#include <map>
#include <memory>
#include <random>
#include <sstream>

#include <fastdds/rtps/common/SerializedPayload.h>

#include "AlarmPubSubTypes.h"
#include "AlterCommandPubSubTypes.h"
#include "CameraFramePubSubTypes.h"
#include "CameraInfoPubSubTypes.h"
#include "JointStatePubSubTypes.h"
#include "LampCommandPubSubTypes.h"
#include "ObjectDetectionsPubSubTypes.h"
#include "ProtectiveFieldPubSubTypes.h"
#include "OccupancyMapPubSubTypes.h"
#include "SimTruthPubSubTypes.h"
#include "SupervisorStatusPubSubTypes.h"
#include "TrackedObjectPubSubTypes.h"
#include "commander_system.hpp"
#include "controller_system.hpp"
#include "manyeyes/dds/contracts.hpp"
#include "manyeyes/dds/raw_type.hpp"
#include "manyeyes/dds/robot_limits.hpp"
#include "manyeyes/dds/safe_type.hpp"
#include "manyeyes/systems/discrete_event_executor.hpp"
#include "occupancy_systems.hpp"
#include "tracker_system.hpp"

using namespace manyeyes;
using eprosima::fastrtps::rtps::SerializedPayload_t;

namespace {

const std::string kSrc = MANYEYES_SOURCE_DIR;
constexpr int kSamples = 100000;  // per type
constexpr TimeNs kStart = 1'000'000'000'000;

const dds::ContractSet& contracts() {
  static const auto c = dds::ContractSet::load(kSrc + "/qos/manyeyes_profiles.xml");
  return c;
}

// ---- random bytes ----------------------------------------------------------------------

struct ByteCounts {
  long decoded = 0, refused = 0;
};

template <class PubSub, class T>
ByteCounts random_bytes(std::mt19937_64& rng) {
  dds::SafePubSubType<PubSub> type;
  ByteCounts n;
  std::uniform_int_distribution<int> byte(0, 255);
  for (int i = 0; i < kSamples; ++i) {
    // mostly short (every field's boundary), some long enough for a whole sample
    const std::uint32_t len =
        i % 10 == 0 ? 64 + static_cast<std::uint32_t>(rng() % 4096) : 4 + static_cast<std::uint32_t>(rng() % 256);
    SerializedPayload_t payload(len);
    for (std::uint32_t k = 0; k < len; ++k) payload.data[k] = static_cast<unsigned char>(byte(rng));
    if (i % 2) {  // half with a valid CDR little-endian encapsulation, so the body is read
      payload.data[0] = 0;
      payload.data[1] = 1;
      payload.data[2] = payload.data[3] = 0;
    }
    payload.length = len;
    std::unique_ptr<T> data(new T);  // on the heap: a plain camera frame is 1.3 MB
    (type.deserialize(&payload, data.get()) ? n.decoded : n.refused)++;
  }
  EXPECT_EQ(type.refused().load(), n.refused);
  return n;
}

// ---- hostile values ----------------------------------------------------------------------

struct Hostile {
  std::mt19937_64 rng;
  explicit Hostile(std::uint64_t seed) : rng(seed) {}
  bool chance(double p) { return std::uniform_real_distribution<double>(0, 1)(rng) < p; }
  // a plausible value most of the time, otherwise one of the values that break things
  double num(double lo, double hi) {
    if (!chance(0.3)) return std::uniform_real_distribution<double>(lo, hi)(rng);
    static const double bad[] = {std::numeric_limits<double>::quiet_NaN(),
                                 std::numeric_limits<double>::infinity(),
                                 -std::numeric_limits<double>::infinity(),
                                 0.0,
                                 -0.0,
                                 1e308,
                                 -1e308,
                                 4e6,
                                 -1e3,
                                 1e-300,
                                 std::numeric_limits<double>::denorm_min()};
    return bad[rng() % (sizeof bad / sizeof bad[0])];
  }
  unsigned long long stamp(TimeNs now) {
    switch (rng() % 8) {
      case 0:
        return 0;
      case 1:
        return std::numeric_limits<unsigned long long>::max();
      case 2:
        return static_cast<unsigned long long>(now + 3600 * kNsPerSec);  // the future
      case 3:
        return static_cast<unsigned long long>(now - 3600 * kNsPerSec);  // long ago
      default:
        return static_cast<unsigned long long>(now - static_cast<TimeNs>(rng() % (20 * kNsPerMs)));
    }
  }
  template <std::size_t N>
  void fill(std::array<double, N>& a, double lo, double hi) {
    for (auto& x : a) x = num(lo, hi);
  }
};

// encode, then decode as a reader would: what the logic sees is what crossed the wire
template <class PubSub, class T>
bool roundtrip(T& in, T& out) {
  PubSub type;
  SerializedPayload_t payload(type.getSerializedSizeProvider(&in)());
  if (!type.serialize(&in, &payload)) return false;
  dds::SafePubSubType<PubSub> safe;
  return safe.deserialize(&payload, &out);
}

// the alarms the systems raised, by kind, and what was sent through each type
struct Tally {
  std::map<std::string, long> by_kind;
  std::map<std::string, long> sent, undecodable;
  void print(std::ostream& o) const {
    o << "hostile samples through the systems, by type:";
    for (const auto& [t, n] : sent) o << " " << t << " " << n;
    o << "\nrefusals and reactions, by alarm kind:";
    for (const auto& [k, n] : by_kind) o << " " << k << " " << n;
    o << "\n";
  }
};

}  // namespace

TEST(Fuzz, RandomBytesThroughEveryDeserializerAreDecodedOrRefusedNeverThrown) {
  std::mt19937_64 rng(20261217);
  std::map<std::string, ByteCounts> counts;
  counts["Alarm"] = random_bytes<AlarmPubSubType, Alarm>(rng);
  counts["AlterCommand"] = random_bytes<AlterCommandPubSubType, AlterCommand>(rng);
  counts["CameraFrame"] = random_bytes<CameraFramePubSubType, CameraFrame>(rng);
  counts["CameraFrame (plain)"] = random_bytes<PlainCameraFramePubSubType, PlainCameraFrame>(rng);
  counts["CameraInfo"] = random_bytes<CameraInfoPubSubType, CameraInfo>(rng);
  counts["JointState"] = random_bytes<JointStatePubSubType, JointState>(rng);
  counts["LampCommand"] = random_bytes<LampCommandPubSubType, LampCommand>(rng);
  counts["ObjectDetections"] = random_bytes<ObjectDetectionsPubSubType, ObjectDetections>(rng);
  counts["OccupancyMap"] = random_bytes<OccupancyMapPubSubType, OccupancyMap>(rng);
  counts["ProtectiveField"] = random_bytes<ProtectiveFieldPubSubType, ProtectiveField>(rng);
  counts["SimTruth"] = random_bytes<SimTruthPubSubType, SimTruth>(rng);
  counts["SupervisorStatus"] = random_bytes<SupervisorStatusPubSubType, SupervisorStatus>(rng);
  counts["TrackedObject"] = random_bytes<TrackedObjectPubSubType, TrackedObject>(rng);
  std::cout << "random bytes per type (" << kSamples << " each): decoded / refused\n";
  for (const auto& [t, n] : counts) {
    std::cout << "  " << t << " " << n.decoded << " / " << n.refused << "\n";
    EXPECT_EQ(n.decoded + n.refused, kSamples) << t;
    EXPECT_GT(n.refused, 0) << t << ": random bytes always decoded";
  }
  // a sample of only a bool field's byte out of range: Fast CDR throws BadParamException
  TrackedObject t;
  TrackedObjectPubSubType plain;
  SerializedPayload_t payload(plain.getSerializedSizeProvider(&t)());
  ASSERT_TRUE(plain.serialize(&t, &payload));
  payload.data[payload.length - 2] = 7;  // `valid`
  TrackedObject out;
  dds::SafePubSubType<TrackedObjectPubSubType> safe;
  EXPECT_FALSE(safe.deserialize(&payload, &out)) << "a bool of 7 was accepted";
}

TEST(Fuzz, HostileSamplesThroughValidationAndTheLogicCrashNothingAndAreCounted) {
  CellConfig cell = load_cell_config(kSrc + "/tests/data/small_cell.yaml");
  Hostile h(20261217);
  Tally tally;
  // the systems that read each type, on one simulated clock
  // the robot watches the protective field too: the hostile detection sets go to it as well
  const FieldWatch field = field_watch(contracts(), cell, 0.0);
  ControllerSystem robot(cell, controller_timing(contracts(), cell),
                         dds::supervisor_timing(contracts(), cell.robot, cell.source_file, true, true), true, kStart, 1,
                         contracts().reactions(), contracts().role(ports::kSupervisorStatus.role).period(), field);
  CommanderSystem commander(cell.commander, lunge_timing(contracts(), cell), cell.table_height_m,
                            track_acceptance(contracts(), cell));
  TrackerSystem tracker(cell.tracker, cell.table_height_m, TrackerTiming::from(contracts()));
  FrameSetAssembler assembler(cell, AssemblerTiming::from(contracts()));
  systems::DiscreteEventExecutor ex(kStart);
  for (systems::System* s : std::initializer_list<systems::System*>{&robot, &commander, &tracker, &assembler})
    ex.add(*s);
  TimeNs now = kStart;
  std::uint64_t seq = 0;
  const int camera = cell.cameras.front().id;
  std::unique_ptr<PlainCameraFrame> plain(new PlainCameraFrame);
  for (int i = 0; i < kSamples; ++i) {
    now += 100'000;  // 10 kHz: every Δc tick of the robot and the commander sees some
    {
      AlterCommand a, b;
      seq = h.chance(0.2) ? h.rng() % (seq + 2) : seq + 1;  // repeated, backward, gaps
      a.sequence_number(seq);
      a.stamp_ns(h.stamp(now));
      a.dx_m(h.num(-0.002, 0.002));
      a.dy_m(h.num(-0.002, 0.002));
      a.dz_m(h.num(-0.002, 0.002));
      a.rx_rad(h.chance(0.9) ? 0 : h.num(-0.02, 0.02));
      a.ry_rad(0);
      a.rz_rad(0);
      a.basis_ns(h.chance(0.5) ? 0 : h.stamp(now));
      a.committed_until_ns(h.chance(0.7) ? 0 : h.stamp(now + kNsPerSec));
      if (roundtrip<AlterCommandPubSubType>(a, b)) ex.inject(ports::kAlterCommand, 0, b, now, now);
      ++tally.sent["AlterCommand"];
    }
    {
      TrackedObject a, b;
      a.track_id(static_cast<std::uint32_t>(h.rng()));
      a.stamp_ns(h.stamp(now));
      a.capture_ns(h.stamp(now));
      a.received_ns(h.stamp(now));
      a.position_m({h.num(0.3, 1.3), h.num(-0.7, 0.7), h.num(0, 0.5)});
      h.fill(a.velocity_m_s(), -0.5, 0.5);
      for (auto& c : a.covariance()) c = h.chance(0.95) ? 1e-6 : h.num(-1, 1);
      a.extent_m({h.num(0, 0.1), h.num(0, 0.1), h.num(-0.1, 0.1)});
      a.updates(static_cast<std::uint32_t>(h.rng() % 100));
      a.valid(h.chance(0.8));
      a.fresh(h.chance(0.7));
      if (roundtrip<TrackedObjectPubSubType>(a, b)) ex.inject(ports::kTrackedObject, 0, b, now, now);
      ++tally.sent["TrackedObject"];
    }
    {
      ObjectDetections a, b;
      a.frame_index(h.rng());
      a.capture_ns(h.stamp(now));
      a.processed_ns(h.stamp(now));
      a.cameras_used(static_cast<std::uint32_t>(h.rng() % 8));
      a.occupied_voxels(static_cast<std::uint32_t>(h.rng()));
      const int n = static_cast<int>(h.rng() % 4);
      for (int k = 0; k < n; ++k) {
        Detection d;
        d.centroid_m({h.num(0.3, 1.3), h.num(-0.7, 0.7), h.num(0, 0.5)});
        d.bbox_min_m({d.centroid_m()[0] - h.num(0, 0.1), d.centroid_m()[1] - 0.03, 0});
        d.bbox_max_m({d.centroid_m()[0] + h.num(0, 0.1), d.centroid_m()[1] + 0.03, h.num(0, 0.5)});
        d.volume_m3(h.num(0, 1e-3));
        d.voxels(static_cast<std::uint32_t>(h.rng() % 1000));
        a.detections().push_back(d);
      }
      if (roundtrip<ObjectDetectionsPubSubType>(a, b)) ex.inject(ports::kObjectDetections, 0, b, now, now);
      ++tally.sent["ObjectDetections"];
    }
    {
      ProtectiveField a, b;
      a.frame_index(h.rng());
      a.capture_ns(h.stamp(now));
      a.processed_ns(h.stamp(now));
      for (int k = static_cast<int>(h.rng() % 8); k > 0; --k) a.cameras_carved().push_back(static_cast<std::uint32_t>(h.rng() % 8));
      for (int k = static_cast<int>(h.rng() % 3); k > 0; --k) a.cameras_unseen().push_back(static_cast<std::uint32_t>(h.rng() % 8));
      a.occupied_voxels(static_cast<std::uint32_t>(h.rng()));
      const int n = static_cast<int>(h.rng() % 4);
      a.regions_found(static_cast<std::uint32_t>(n + h.rng() % 2));
      for (int k = 0; k < n; ++k) {
        FieldBox d;
        d.bbox_min_m({h.num(-0.8, 2.0), h.num(-1.4, 1.4), h.num(0, 1.0)});
        d.bbox_max_m({d.bbox_min_m()[0] + h.num(-0.1, 0.5), d.bbox_min_m()[1] + h.num(0, 0.5), h.num(0, 1.0)});
        d.voxels(static_cast<std::uint32_t>(h.rng() % 1000));
        a.regions().push_back(d);
      }
      if (roundtrip<ProtectiveFieldPubSubType>(a, b)) ex.inject(ports::kProtectiveField, 0, b, now, now);
      ++tally.sent["ProtectiveField"];
    }
    {
      JointState a, b;
      a.stamp_ns(h.stamp(now));
      h.fill(a.position_rad(), -3, 3);
      h.fill(a.tool_position_m(), -1, 1);
      h.fill(a.goal_position_m(), -1, 1);
      a.last_alter_sequence(h.rng() % (seq + 2));
      a.last_alter_ns(h.stamp(now));
      a.alters_rejected(h.rng() % 4);
      if (roundtrip<JointStatePubSubType>(a, b)) ex.inject(ports::kJointState, 0, b, now, now);
      ++tally.sent["JointState"];
    }
    {
      SupervisorStatus a, b;
      static const char* states[] = {"running", "holding", "protective_stop", "fault", "", "\x01garbage"};
      a.stamp_ns(h.stamp(now));
      a.state(states[h.rng() % 6]);
      a.cause("fuzz");
      a.stop_max_step_m(h.num(0, 0.002));
      if (roundtrip<SupervisorStatusPubSubType>(a, b)) ex.inject(ports::kSupervisorStatus, 0, b, now, now);
      ++tally.sent["SupervisorStatus"];
    }
    {
      Alarm a, b;
      static const char* kinds[] = {"intrusion", "handler_failed", "alter_lost", "latency_budget", "no_such_kind"};
      a.source(h.chance(0.1) ? "robot" : "fuzz");
      a.kind(kinds[h.rng() % 5]);
      a.stamp_ns(h.stamp(now));
      a.measured(h.num(0, 10));
      a.episode_ended(h.chance(0.3));
      if (roundtrip<AlarmPubSubType>(a, b)) ex.inject(ports::kAlarm, 0, b, now, now);
      ++tally.sent["Alarm"];
    }
    {  // small frames, every shape of wrong
      CameraFrame a;
      a.camera_id(h.chance(0.8) ? camera : static_cast<std::uint32_t>(h.rng() % 100));
      a.frame_index(h.rng() % 1000);
      a.capture_ns(h.stamp(now));
      const std::uint32_t w = h.chance(0.8) ? 32 : static_cast<std::uint32_t>(h.rng() % 64);
      const std::uint32_t hh = h.chance(0.8) ? 24 : static_cast<std::uint32_t>(h.rng() % 64);
      a.width(w);
      a.height(hh);
      a.step(h.chance(0.9) ? w : w + 1);
      a.pixels().assign(static_cast<std::size_t>(h.chance(0.9) ? w * hh : h.rng() % 4096), 0);
      // written as the IDL type, read as the plain one (the wire between them)
      std::vector<std::uint8_t> bytes;
      if (dds::encode_payload<CameraFramePubSubType>(a, bytes) &&
          dds::decode_payload<dds::SafePubSubType<PlainCameraFramePubSubType>>(bytes, *plain))
        ex.inject(ports::kCameraFrame, camera, *plain, now, now);
      ++tally.sent["CameraFrame"];
    }
    {
      // camera info: the table builder's validation (building a voxel table per sample would
      // take the run hours; the builder calls exactly this before it builds)
      CameraInfo a, b;
      a.camera_id(h.chance(0.8) ? camera : static_cast<std::uint32_t>(h.rng() % 100));
      a.width(static_cast<std::uint32_t>(h.chance(0.8) ? 320 : h.rng() % 10000));
      a.height(static_cast<std::uint32_t>(h.chance(0.8) ? 240 : h.rng() % 10000));
      a.fx(h.num(100, 500));
      a.fy(h.num(100, 500));
      a.cx(h.num(0, 320));
      a.cy(h.num(0, 240));
      h.fill(a.distortion(), -0.1, 0.1);
      a.rotation_world_to_camera({1, 0, 0, 0, 1, 0, 0, 0, 1});
      if (h.chance(0.3)) h.fill(a.rotation_world_to_camera(), -1, 1);
      h.fill(a.translation_world_to_camera(), -2, 2);
      if (roundtrip<CameraInfoPubSubType>(a, b) && camera_info_refusal(b, camera))
        ++tally.by_kind["malformed_sample (CameraInfo)"];
      ++tally.sent["CameraInfo"];
    }
    {
      // decoded only: the lamp schedule, the truth and the map reach the simulator's cameras and
      // the evaluator, not the pipeline's systems
      LampCommand l, l2;
      l.stamp_ns(h.stamp(now));
      l.mode(static_cast<std::uint32_t>(h.rng() % 5));
      l.origin_ns(h.stamp(now));
      l.half_period_ns(h.rng());
      ++tally.sent["LampCommand"];
      if (!roundtrip<LampCommandPubSubType>(l, l2)) ++tally.undecodable["LampCommand"];
      SimTruth s, s2;
      s.stamp_ns(h.stamp(now));
      TruthObject o;
      h.fill(o.position_m(), -1, 1);
      o.radius_m(h.num(0, 0.1));
      s.objects().push_back(o);
      ++tally.sent["SimTruth"];
      if (!roundtrip<SimTruthPubSubType>(s, s2)) ++tally.undecodable["SimTruth"];
      OccupancyMap m, m2;
      m.capture_ns(h.stamp(now));
      m.resolution_m(h.num(0.005, 0.05));
      m.octomap_binary().assign(h.rng() % 64, static_cast<unsigned char>(h.rng()));
      ++tally.sent["OccupancyMap"];
      if (!roundtrip<OccupancyMapPubSubType>(m, m2)) ++tally.undecodable["OccupancyMap"];
    }
    if (i % 1000 == 999) ex.run_until(now);  // nothing thrown: the test would stop here
  }
  ex.run_until(now + kNsPerSec);
  for (systems::System* s : std::initializer_list<systems::System*>{&robot, &commander, &tracker, &assembler})
    for (const auto& [k, n] : ex.alarm_counts(*s)) tally.by_kind[k + " (" + s->name() + ")"] += n;
  tally.print(std::cout);
  EXPECT_EQ(tally.sent.size(), 12u) << "every IDL type";
  for (const auto& [t, n] : tally.sent) EXPECT_GE(n, kSamples) << t;
  // the counts, for the suite's output (tools/manyeyes test prints this file)
  std::ofstream(std::string(MANYEYES_BINARY_DIR) + "/fuzz_counts.txt") << [&] {
    std::ostringstream o;
    tally.print(o);
    return o.str();
  }();
  EXPECT_TRUE(tally.undecodable.empty());
  // the robot refused what it must, and never moved on it: its goal is finite and in the fence
  const ControllerReport r = robot.typed_report();
  EXPECT_GT(r.alters_invalid, kSamples / 10);
  EXPECT_GT(r.tracks_invalid, kSamples / 10);
  const Vec3 goal = robot.controller().goal().position;
  ASSERT_TRUE(goal.allFinite());
  for (int k = 0; k < 3; ++k) {
    EXPECT_GE(goal[k], cell.robot.fence_min[k]);
    EXPECT_LE(goal[k], cell.robot.fence_max[k]);
  }
  EXPECT_GE(goal.z(), cell.table_height_m);
  EXPECT_TRUE(commander.typed_report().commanded.allFinite());
  EXPECT_GT(commander.typed_report().tracks_refused, kSamples / 10);
  EXPECT_GT(tracker.typed_report().detections_refused, 0);
}
