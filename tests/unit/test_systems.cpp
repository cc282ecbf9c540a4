// The pipeline's systems run on the discrete-event executor: exact outputs at exact instants,
// no DDS, no threads, no sleeps.
#include <gtest/gtest.h>

#include <cmath>

#include "CameraFramePubSubTypes.h"
#include "commander_system.hpp"
#include "controller_system.hpp"
#include "manyeyes/dds/conversions.hpp"
#include "manyeyes/dds/raw_type.hpp"
#include "manyeyes/systems/discrete_event_executor.hpp"
#include "occupancy_systems.hpp"
#include "tracker_system.hpp"

using namespace manyeyes;
using systems::DiscreteEventExecutor;

namespace {

const std::string kSrc = MANYEYES_SOURCE_DIR;

const dds::ContractSet& contracts() {
  static const auto c = dds::ContractSet::load(kSrc + "/qos/manyeyes_profiles.xml");
  return c;
}

CellConfig cell() {
  CellConfig c = load_cell_config(kSrc + "/tests/data/small_cell.yaml");
  return c;
}

constexpr TimeNs kStart = 1'000'000'000'000;  // a whole second: every period's grid starts here

// A system that records what reaches it and ticks, for the executor's own rules.
class Probe final : public systems::System {
 public:
  explicit Probe(TimeNs period) : System("probe") {
    declare_input(ports::kJointState, 0, [this](const JointState& js, const systems::Receipt& r) {
      log.push_back("joint_state " + std::to_string(js.stamp_ns()) + " at " + std::to_string(r.reception));
    });
    declare_periodic("tick", period, [this](TimeNs t) { log.push_back("tick " + std::to_string(t)); });
  }
  void raise_undeclared() { raise(dds::alarm_kind::kAlterLost, "x", 0, 0); }
  std::vector<std::string> log;
};

JointState joint_state(TimeNs stamp, const Joints& q = {}) {
  JointState js;
  js.stamp_ns(static_cast<unsigned long long>(stamp));
  js.position_rad(q);
  return js;
}

// A field with no region, carved by every camera of the cell.
ProtectiveField covered_field(const CellConfig& c, std::uint64_t index, TimeNs capture) {
  ProtectiveField f;
  f.frame_index(index);
  f.capture_ns(static_cast<unsigned long long>(capture));
  for (const auto& cam : c.cameras) f.cameras_carved().push_back(static_cast<std::uint32_t>(cam.id));
  return f;
}

}  // namespace

TEST(DiscreteEventExecutor, TicksOnTheEpochGridAndDeliversBeforeTheTickAtTheSameInstant) {
  Probe p(10 * kNsPerMs);
  DiscreteEventExecutor ex(kStart);
  ex.add(p);
  ex.inject(ports::kJointState, 0, joint_state(7), 7, kStart + 20 * kNsPerMs);
  ex.run_until(kStart + 30 * kNsPerMs);
  const std::string s = std::to_string(kStart / kNsPerMs);
  EXPECT_EQ(p.log, (std::vector<std::string>{"tick " + std::to_string(kStart + 10 * kNsPerMs),
                                             "joint_state 7 at " + std::to_string(kStart + 20 * kNsPerMs),
                                             "tick " + std::to_string(kStart + 20 * kNsPerMs),
                                             "tick " + std::to_string(kStart + 30 * kNsPerMs)}));
  EXPECT_EQ(ex.now(), kStart + 30 * kNsPerMs);
}

TEST(DiscreteEventExecutor, RefusesAMessageInThePastAnUndeclaredAlarmAndATopicOfTwoTypes) {
  Probe p(10 * kNsPerMs);
  DiscreteEventExecutor ex(kStart);
  ex.add(p);
  ex.run_until(kStart + 5 * kNsPerMs);
  EXPECT_THROW(ex.inject(ports::kJointState, 0, joint_state(1), 1, kStart), std::invalid_argument);
  EXPECT_THROW(p.raise_undeclared(), std::logic_error);
  // a port on the joint_state topic with another type
  static constexpr systems::Port<::AlterCommand> kWrong{"alter_command", "AlterCommand", "manyeyes/robot/joint_state"};
  try {
    ex.inject(kWrong, 0, AlterCommand{}, 0, kStart + 6 * kNsPerMs);
    FAIL() << "a topic carried two types";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("manyeyes/robot/joint_state"), std::string::npos) << e.what();
  }
}

// A system with a queued (depth 2) and a latest joint-state input, for the delivery policy.
class Mailboxes final : public systems::System {
 public:
  Mailboxes() : System("mailboxes") {
    declare_input(
        ports::kJointState, 0, [this](const JointState& js, const systems::Receipt&) { queued.push_back(js.stamp_ns()); },
        systems::Delivery::queued(2, dds::alarm_kind::kInputDropped));
    declare_input(
        ports::kSupervisorStatus, 0,
        [this](const SupervisorStatus& st, const systems::Receipt&) { latest.push_back(st.stamp_ns()); },
        systems::Delivery::latest());
    declare_periodic("tick", 10 * kNsPerMs, [this](TimeNs) { ticks_saw.push_back(queued.size()); });
  }
  std::vector<unsigned long long> queued, latest;
  std::vector<std::size_t> ticks_saw;
};

// The discrete-event executor keeps the delivery policy the DDS executor keeps (mailbox.hpp):
// at one instant a queued input takes at most its depth, the oldest dropped, counted and
// alarmed; a latest input takes the newest, the others counted superseded; both are handled
// before the instant's ticks. (It delivered every message to every input at once.)
TEST(DiscreteEventExecutor, QueuedAndLatestInputsKeepTheDeliveryPolicyOfTheLiveExecutor) {
  Mailboxes m;
  DiscreteEventExecutor ex(kStart);
  ex.add(m);
  const TimeNs at = kStart + 10 * kNsPerMs;  // a tick's instant
  for (unsigned long long k = 1; k <= 4; ++k) {
    ex.inject(ports::kJointState, 0, joint_state(static_cast<TimeNs>(k)), 1, at);
    SupervisorStatus st;
    st.stamp_ns(k);
    ex.inject(ports::kSupervisorStatus, 0, st, 1, at);
  }
  ex.run_until(at);
  EXPECT_EQ(m.queued, (std::vector<unsigned long long>{3, 4})) << "the queue keeps its depth, the newest";
  EXPECT_EQ(m.latest, (std::vector<unsigned long long>{4})) << "latest: the newest only";
  EXPECT_EQ(ex.mailbox(m).dropped().at(ports::kJointState.topic()), 2);
  EXPECT_EQ(ex.mailbox(m).superseded().at(ports::kSupervisorStatus.topic()), 3);
  EXPECT_EQ(ex.alarm_counts(m).at(dds::alarm_kind::kInputDropped.name), 2);
  ASSERT_EQ(m.ticks_saw.size(), 1u);
  EXPECT_EQ(m.ticks_saw[0], 2u) << "the tick ran before the mailbox was handled";
  // one at a time: nothing dropped or superseded
  ex.inject(ports::kJointState, 0, joint_state(5), 1, at + kNsPerMs);
  ex.inject(ports::kJointState, 0, joint_state(6), 1, at + 2 * kNsPerMs);
  ex.run_until(at + 3 * kNsPerMs);
  EXPECT_EQ(m.queued.size(), 4u);
  EXPECT_EQ(ex.mailbox(m).dropped().at(ports::kJointState.topic()), 2);
}

// The simulated robot behind its supervisor, watching the track or not.
ControllerSystem robot_of(const CellConfig& c, bool watch_track = false) {
  return ControllerSystem(c, controller_timing(contracts(), c),
                          dds::supervisor_timing(contracts(), c.robot, c.source_file, watch_track), watch_track, kStart,
                          1, {}, contracts().role(ports::kSupervisorStatus.role).period());
}

TEST(DiscreteEventExecutor, ATransportModelDelaysOrLosesMessagesAndCountsTheLost) {
  ControllerSystem robot = robot_of(cell());
  Probe p(1000 * kNsPerMs);
  DiscreteEventExecutor ex(kStart);
  ex.add(robot);
  ex.add(p);
  long published = 0;
  ex.tap(ports::kJointState.topic(), [&](const void*, TimeNs) { ++published; });
  ex.set_transport([](const std::string&, const void* msg, TimeNs at) -> std::optional<TimeNs> {
    const auto& js = *static_cast<const JointState*>(msg);
    if ((js.stamp_ns() / 16'000'000) % 2) return std::nullopt;  // every other cycle lost
    return at + 3 * kNsPerMs;
  });
  ex.run_until(kStart + 16 * 10 * kNsPerMs + 3 * kNsPerMs);
  EXPECT_EQ(published, 10);
  EXPECT_EQ(ex.lost().at(ports::kJointState.topic()), 5);
  ASSERT_EQ(p.log.size(), 5u);
  const TimeNs first = kStart + 2 * 16 * kNsPerMs;  // kStart is an even multiple of 16 ms
  EXPECT_EQ(p.log[0], "joint_state " + std::to_string(first) + " at " + std::to_string(first + 3 * kNsPerMs));
}

// ---- the frame-set assembler -----------------------------------------------------------------

namespace {

// A frame built with the generated type and decoded as the plain one, as a reader on the bus
// would take it from a writer of the IDL type.
PlainCameraFrame& plain(const CameraFrame& f) {
  static thread_local std::unique_ptr<PlainCameraFrame> out(new PlainCameraFrame);
  CameraFrame copy = f;
  std::vector<std::uint8_t> bytes;
  EXPECT_TRUE(dds::encode_payload<CameraFramePubSubType>(copy, bytes));
  EXPECT_TRUE(dds::decode_payload<PlainCameraFramePubSubType>(bytes, *out));
  return *out;
}

CameraFrame idl_frame(int camera, std::uint64_t index, TimeNs capture, int w = 8, int h = 6) {
  CameraFrame f;
  f.camera_id(camera);
  f.frame_index(index);
  f.capture_ns(static_cast<unsigned long long>(capture));
  f.width(w);
  f.height(h);
  f.step(w);
  f.pixels().assign(static_cast<std::size_t>(w) * h, static_cast<unsigned char>(index));
  return f;
}

const PlainCameraFrame& frame(int camera, std::uint64_t index, TimeNs capture, int w = 8, int h = 6) {
  return plain(idl_frame(camera, index, capture, w, h));
}

struct AssemblerRig {
  CellConfig c = cell();
  FrameSetAssembler assembler{c, AssemblerTiming::from(contracts())};
  DiscreteEventExecutor ex{kStart};
  std::vector<AssembledFrameSet> released;
  TimeNs period = contracts().role("camera_frame").period();
  AssemblerRig() {
    ex.add(assembler);
    ex.tap(ports::kFrameSet.topic(),
           [this](const void* m, TimeNs) { released.push_back(*static_cast<const AssembledFrameSet*>(m)); });
  }
  void ready(std::size_t slot, TimeNs at) {
    ex.inject(ports::kCameraReady, 0, CameraReady{slot, c.cameras[slot].id, "test"}, at, at);
  }
  TimeNs capture(std::uint64_t index) const { return kStart + static_cast<TimeNs>(index) * period; }
  void frames(std::uint64_t index, const std::vector<int>& cameras, TimeNs delay = kNsPerMs) {
    for (int id : cameras)
      ex.inject(ports::kCameraFrame, id, frame(id, index, capture(index)), capture(index), capture(index) + delay);
  }
  // Start-up with every table ready before any frame: the first frame of set 0 makes its own
  // camera the only live one, so that set goes out at once and is dropped (too few cameras); the
  // rest of it waits until two newer sets began. After sets 0-2 every camera is live and nothing
  // is pending; what the test then sees is counted from here.
  void warm_up() {
    for (std::uint64_t i = 0; i < 3; ++i) frames(i, {0, 1, 2, 3, 4, 5});
    ex.run_until(capture(3));
    released.clear();
    baseline = assembler.typed_report();
    baseline_dropped_alarms = alarms(dds::alarm_kind::kFrameSetDropped);
  }
  AssemblerReport baseline;
  long baseline_dropped_alarms = 0;
  long alarms(dds::AlarmKind k) const {
    const auto counts = ex.alarm_counts(assembler);
    const auto it = counts.find(k.name);
    return it == counts.end() ? 0 : it->second;
  }
};

}  // namespace

TEST(FrameSetAssembler, ReleasesASetWhenEveryLiveCameraDeliveredWithTheJointStateNearestItsCapture) {
  AssemblerRig r;
  ASSERT_EQ(r.c.cameras.size(), 6u);
  for (std::size_t s = 0; s < 6; ++s) r.ready(s, kStart);
  // joint states every 16 ms; capture 1 lies 2 ms after one of them
  for (int k = 0; k < 8; ++k)
    r.ex.inject(ports::kJointState, 0, joint_state(kStart + k * 16 * kNsPerMs, Joints{double(k)}), 0,
                kStart + k * 16 * kNsPerMs);
  // start-up: set 0's first frame makes one camera live, so that set goes out at once with one
  // camera and is dropped (too few); from then on every camera is live
  r.frames(0, {0, 1, 2, 3, 4, 5});
  r.ex.run_until(r.capture(1));
  ASSERT_EQ(r.alarms(dds::alarm_kind::kFrameSetDropped), 1);
  r.released.clear();
  r.frames(1, {0, 1, 2, 3, 4});
  r.ex.run_until(r.capture(1) + 5 * kNsPerMs);
  EXPECT_TRUE(r.released.empty()) << "released before camera 5 delivered";
  r.frames(1, {5}, 6 * kNsPerMs);
  r.ex.run_until(r.capture(1) + 10 * kNsPerMs);
  EXPECT_EQ(r.ex.alarm_log().size(), 1u) << r.ex.alarm_log().back().kind << ": " << r.ex.alarm_log().back().detail;
  ASSERT_EQ(r.released.size(), 1u);
  const auto& set = r.released[0];
  EXPECT_EQ(set.index, 1u);
  EXPECT_EQ(set.capture, r.capture(1));
  EXPECT_TRUE(set.complete);
  EXPECT_EQ(set.count, 6);
  for (const auto& f : set.frames) EXPECT_EQ(f.at<unsigned char>(0, 0), 1);
  // the joint state nearest the capture
  const TimeNs nearest = ((r.capture(1) - kStart + 8 * kNsPerMs) / (16 * kNsPerMs)) * 16 * kNsPerMs + kStart;
  EXPECT_EQ(set.joints_stamp, nearest);
  EXPECT_EQ(set.joints[0], double((nearest - kStart) / (16 * kNsPerMs)));
}

TEST(FrameSetAssembler, AnIncompleteSetGoesWhenTwoNewerBeganAndTooFewCamerasIsDroppedAndAlarmed) {
  AssemblerRig r;
  for (std::size_t s = 0; s < 6; ++s) r.ready(s, kStart);
  for (int k = 0; k < 20; ++k)
    r.ex.inject(ports::kJointState, 0, joint_state(kStart + k * 16 * kNsPerMs), 0, kStart + k * 16 * kNsPerMs);
  r.warm_up();
  EXPECT_EQ(r.baseline.frame_sets_dropped, 1);  // set 0's first frame
  r.frames(4, {0, 1, 2, 3, 4, 5});
  r.frames(5, {0, 1, 2, 3});  // four of six: enough (min_cameras 3) once superseded
  r.frames(6, {0, 1});        // two: too few
  r.frames(7, {0, 1, 2, 3, 4, 5});
  r.frames(8, {0, 1, 2, 3, 4, 5});
  r.ex.run_until(r.capture(9));
  ASSERT_EQ(r.released.size(), 4u);
  EXPECT_EQ(r.released[0].index, 4u);
  EXPECT_EQ(r.released[1].index, 5u);
  EXPECT_FALSE(r.released[1].complete);
  EXPECT_EQ(r.released[1].count, 4);
  EXPECT_TRUE(r.released[1].frames[4].empty());
  EXPECT_EQ(r.released[2].index, 7u);
  EXPECT_EQ(r.released[3].index, 8u);
  EXPECT_EQ(r.alarms(dds::alarm_kind::kFrameSetDropped) - r.baseline_dropped_alarms, 1);
  const auto rep = r.assembler.typed_report();
  EXPECT_EQ(rep.frame_sets_incomplete - r.baseline.frame_sets_incomplete, 1);
  EXPECT_EQ(rep.frame_sets_dropped - r.baseline.frame_sets_dropped, 1);
}

TEST(FrameSetAssembler, FramesBeforeTheTableAreNotFusedAndASilentCameraLeavesAfterThreePeriods) {
  AssemblerRig r;
  for (int k = 0; k < 40; ++k)
    r.ex.inject(ports::kJointState, 0, joint_state(kStart + k * 16 * kNsPerMs), 0, kStart + k * 16 * kNsPerMs);
  r.frames(1, {0, 1, 2, 3, 4, 5});  // no camera ready yet
  r.ex.run_until(r.capture(2));
  EXPECT_TRUE(r.released.empty());
  EXPECT_EQ(r.alarms(dds::alarm_kind::kCameraUncalibrated), 6);  // once per camera
  for (std::size_t s = 0; s < 6; ++s) r.ready(s, r.capture(2));
  for (std::uint64_t i = 3; i < 10; ++i)
    r.frames(i, i < 5 ? std::vector<int>{0, 1, 2, 3, 4, 5} : std::vector<int>{0, 1, 2, 3, 4});
  r.ex.run_until(r.capture(10));
  const auto rep = r.assembler.typed_report();
  EXPECT_EQ(rep.cameras[0].frames_uncalibrated, 1);
  EXPECT_EQ(rep.cameras_joined, 6);
  EXPECT_EQ(rep.cameras_dropped, 1);
  EXPECT_EQ(r.alarms(dds::alarm_kind::kCameraDropped), 1);
  // sets 5 and 6 waited for camera 5 until superseded; from set 8 on it no longer counts
  ASSERT_FALSE(r.released.empty());
  EXPECT_EQ(r.released.back().index, 9u);
  EXPECT_TRUE(r.released.back().complete);
}

TEST(FrameSetAssembler, WithoutAJointStateNearTheCaptureTheSetIsDropped) {
  AssemblerRig r;
  for (std::size_t s = 0; s < 6; ++s) r.ready(s, kStart);
  r.warm_up();  // sets 0 (its remnant), 1 and 2 are released into no joint state at all
  EXPECT_TRUE(r.released.empty());
  EXPECT_EQ(r.alarms(dds::alarm_kind::kRobotPoseUnknown), 3);
  EXPECT_EQ(r.baseline.robot_pose_unknown, 3);
  // a malformed frame is counted and alarmed, never assembled
  CameraFrame bad = idl_frame(0, 3, r.capture(3));
  bad.pixels().pop_back();
  r.ex.inject(ports::kCameraFrame, 0, plain(bad), r.capture(3), r.capture(3));
  r.ex.run_until(r.capture(4));
  EXPECT_EQ(r.alarms(dds::alarm_kind::kMalformedSample), 1);
  EXPECT_EQ(r.assembler.typed_report().frames_malformed, 1);
}

// A frame's stamps are validated before they count: a capture far ahead of the clock (which
// kept its camera "live" for ever), one older than the live window, a frame_index that repeats
// or goes back, and a capture that is not its set's are refused and alarmed, and the camera
// that sends only such frames leaves the fusion after the live window like a silent one. A
// joint state that is not finite or goes back is refused: the arm is masked by it.
TEST(FrameSetAssembler, FramesWithStaleFutureOrInconsistentStampsAndBadJointStatesAreRefused) {
  AssemblerRig r;
  for (std::size_t s = 0; s < 6; ++s) r.ready(s, kStart);
  for (int k = 0; k < 60; ++k)
    r.ex.inject(ports::kJointState, 0, joint_state(kStart + k * 16 * kNsPerMs), 0, kStart + k * 16 * kNsPerMs);
  r.warm_up();
  const long malformed = r.assembler.typed_report().frames_malformed;
  // camera 5: a frame stamped an hour ahead, then one of another set's capture, then a repeat
  auto send5 = [&](std::uint64_t index, TimeNs capture, TimeNs at) {
    r.ex.inject(ports::kCameraFrame, 5, frame(5, index, capture), capture, at);
  };
  r.frames(3, {0, 1, 2, 3, 4});
  send5(3, r.capture(3) + 3600 * kNsPerSec, r.capture(3) + kNsPerMs);
  r.frames(4, {0, 1, 2, 3, 4});
  send5(4, r.capture(4) + 6 * r.period / 10, r.capture(4) + r.period);  // not set 4's capture
  r.frames(5, {0, 1, 2, 3, 4});
  send5(2, r.capture(2), r.capture(5) + kNsPerMs);  // an old frame: its index goes back
  for (std::uint64_t i = 6; i < 12; ++i) r.frames(i, {0, 1, 2, 3, 4});
  r.ex.run_until(r.capture(12));
  const auto rep = r.assembler.typed_report();
  EXPECT_EQ(rep.frames_malformed - malformed, 3);
  EXPECT_EQ(rep.cameras_dropped, 1) << "camera 5 sent only refused frames: it must leave the fusion";
  ASSERT_FALSE(r.released.empty());
  EXPECT_EQ(r.released.back().index, 11u);
  EXPECT_TRUE(r.released.back().complete) << "the sets still waited for camera 5";
  std::vector<std::string> why;
  for (const auto& a : r.ex.alarm_log())
    if (a.kind == dds::alarm_kind::kMalformedSample.name) why.push_back(a.detail);
  ASSERT_EQ(why.size(), 3u);
  EXPECT_NE(why[0].find("in the future"), std::string::npos) << why[0];
  EXPECT_NE(why[1].find("from the capture of frame set 4"), std::string::npos) << why[1];
  EXPECT_NE(why[2].find("goes back"), std::string::npos) << why[2];
  // joint states: not finite, and one that goes back
  JointState nan = joint_state(r.capture(12) + kNsPerMs, Joints{std::nan("")});
  r.ex.inject(ports::kJointState, 0, nan, r.capture(12) + kNsPerMs, r.capture(12) + kNsPerMs);
  JointState back = joint_state(kStart + 16 * kNsPerMs);
  r.ex.inject(ports::kJointState, 0, back, r.capture(12) + 2 * kNsPerMs, r.capture(12) + 2 * kNsPerMs);
  r.ex.run_until(r.capture(13));
  EXPECT_EQ(r.assembler.typed_report().joint_states_malformed, 2);
}

// A camera no config lists joins the fusion once the carver has its table, up to
// occupancy.max_cameras; one beyond it is refused and alarmed, and its frames are never fused.
TEST(FrameSetAssembler, ACameraNoConfigListsJoinsOnceReadyAndOneBeyondTheMaximumIsRefused) {
  AssemblerRig r;
  ASSERT_EQ(r.c.occupancy.max_cameras, 12);
  for (std::size_t s = 0; s < 6; ++s) r.ready(s, kStart);
  for (int k = 0; k < 40; ++k)
    r.ex.inject(ports::kJointState, 0, joint_state(kStart + k * 16 * kNsPerMs), 0, kStart + k * 16 * kNsPerMs);
  r.warm_up();
  r.frames(3, {0, 1, 2, 3, 4, 5, 9});  // camera 9: delivering, not yet calibrated
  r.ex.run_until(r.capture(4));
  EXPECT_EQ(r.alarms(dds::alarm_kind::kCameraUncalibrated), 1);
  r.ex.inject(ports::kCameraReady, 0, CameraReady{6, 9, "camera_9.yaml"}, r.capture(4), r.capture(4));
  for (std::uint64_t i = 4; i < 8; ++i) r.frames(i, {0, 1, 2, 3, 4, 5, 9});
  r.ex.run_until(r.capture(8));
  ASSERT_FALSE(r.released.empty());
  EXPECT_EQ(r.released.back().count, 7);
  ASSERT_EQ(r.released.back().frames.size(), 7u);
  EXPECT_FALSE(r.released.back().frames[6].empty()) << "camera 9's frame in its slot";
  const auto rep = r.assembler.typed_report();
  ASSERT_EQ(rep.cameras.size(), 7u);
  EXPECT_EQ(rep.cameras[6].id, 9);
  EXPECT_FALSE(rep.cameras[6].configured);
  EXPECT_TRUE(rep.cameras[0].configured);
  EXPECT_EQ(rep.cameras[6].camera_info, "camera_9.yaml");
  EXPECT_GT(rep.cameras[6].first_fused, rep.cameras[6].first_frame);
  // five more fill the twelve; the thirteenth is refused and never becomes a camera of the fusion
  for (int id = 10; id < 16; ++id) r.frames(8, {id});
  r.ex.run_until(r.capture(9));
  const auto full = r.assembler.typed_report();
  EXPECT_EQ(full.cameras.size(), 12u);
  EXPECT_EQ(full.cameras_refused, 1);
  EXPECT_EQ(r.alarms(dds::alarm_kind::kCameraRefused), 1);
  const auto& log = r.ex.alarm_log();
  const auto refused = std::find_if(log.begin(), log.end(), [](const auto& a) { return a.kind == "camera_refused"; });
  ASSERT_NE(refused, log.end());
  EXPECT_EQ(refused->topic, ports::kCameraFrame.topic(15));
  EXPECT_NE(refused->detail.find("occupancy.max_cameras = 12"), std::string::npos) << refused->detail;
}

// Two writers of one camera id: while the first delivers the second is refused (counted, and
// alarmed once naming both); once the first has been silent three frame periods (a camera
// killed and restarted) the second is the camera.
TEST(FrameSetAssembler, ASecondWriterOfACameraIdIsRefusedWhileTheFirstDeliversAndTakesOverWhenItStops) {
  AssemblerRig r;
  for (std::size_t s = 0; s < 6; ++s) r.ready(s, kStart);
  for (int k = 0; k < 60; ++k)
    r.ex.inject(ports::kJointState, 0, joint_state(kStart + k * 16 * kNsPerMs), 0, kStart + k * 16 * kNsPerMs);
  auto frames_by = [&](std::uint64_t index, std::uint64_t writer) {
    r.ex.inject(ports::kCameraFrame, 0, frame(0, index, r.capture(index)), r.capture(index),
                r.capture(index) + 2 * kNsPerMs, writer);
    for (int id = 1; id < 6; ++id)
      r.ex.inject(ports::kCameraFrame, id, frame(id, index, r.capture(index)), r.capture(index),
                  r.capture(index) + kNsPerMs, 100 + id);
  };
  for (std::uint64_t i = 0; i < 6; ++i) {
    frames_by(i, 1);
    if (i >= 3) frames_by(i, 2);  // a second camera 0 from set 3 on
  }
  r.ex.run_until(r.capture(6));
  auto rep = r.assembler.typed_report();
  EXPECT_EQ(rep.cameras[0].frames_refused_duplicate, 3);
  EXPECT_EQ(r.alarms(dds::alarm_kind::kDuplicateCamera), 1);
  const auto& log = r.ex.alarm_log();
  const auto dup = std::find_if(log.begin(), log.end(), [](const auto& a) { return a.kind == "duplicate_camera"; });
  ASSERT_NE(dup, log.end());
  EXPECT_NE(dup->detail.find("writer 1 of this assembly (in use)"), std::string::npos) << dup->detail;
  EXPECT_NE(dup->detail.find("writer 2 of this assembly (refused"), std::string::npos) << dup->detail;
  // the first stops: within three periods the second is still refused, then it is camera 0
  for (std::uint64_t i = 6; i < 12; ++i) frames_by(i, 2);
  r.ex.run_until(r.capture(12));
  rep = r.assembler.typed_report();
  EXPECT_EQ(rep.cameras[0].owner_changes, 1);
  EXPECT_EQ(rep.cameras[0].frames_refused_duplicate, 3 + 3);  // sets 6-8: up to three periods after the first's last
  ASSERT_FALSE(r.released.empty());
  EXPECT_EQ(r.released.back().index, 11u);
  EXPECT_EQ(r.released.back().count, 6);
  EXPECT_EQ(r.alarms(dds::alarm_kind::kDuplicateCamera), 1) << "alarmed once per pair";
}

// The table builder: a camera info of an id no config lists gets the next slot; an owner's new
// resolution rebuilds the table; a second writer's different calibration is held back and
// alarmed naming both while the owner is matched, and built once the owner has gone.
TEST(TableBuilder, APluggedInCameraGetsASlotANewResolutionRebuildsAndASecondWriterWaitsForTheOwnerToGo) {
  CellConfig c = cell();
  const TimeNs period = contracts().role("camera_frame").period();
  TableBuilder tables(c, period);
  DiscreteEventExecutor ex{kStart};
  ex.add(tables);
  std::vector<CameraTableBuilt> built;
  ex.tap(ports::kCameraTable.topic(),
         [&](const void* m, TimeNs) { built.push_back(*static_cast<const CameraTableBuilt*>(m)); });
  const int id0 = c.cameras[0].id;
  const CameraModel model = c.true_model(id0);
  auto info = [&](int id, const CameraModel& m) {
    return dds::to_camera_info(id, m, "camera_" + std::to_string(id), kStart);
  };
  ex.inject(ports::kCameraInfo, id0, info(id0, model), kStart, kStart + kNsPerMs, 1);
  ex.inject(ports::kCameraInfo, 9, info(9, model), kStart, kStart + kNsPerMs, 9);
  ex.run_until(kStart + 10 * kNsPerMs);
  ASSERT_EQ(built.size(), 2u);
  EXPECT_EQ(built[0].slot, 0u);
  EXPECT_EQ(built[1].camera_id, 9);
  EXPECT_EQ(built[1].slot, c.cameras.size()) << "the first slot after the config's";
  // the same calibration again from a restarted writer while the old one is matched: held, no rebuild
  ex.inject(ports::kCameraInfo, id0, info(id0, model), kStart, kStart + 20 * kNsPerMs, 2);
  // a different calibration from a third writer: held and alarmed naming both
  CameraIntrinsics k = model.intrinsics();
  k.fx *= 1.01;
  const CameraModel other(k, model.rotation(), model.translation());
  ex.inject(ports::kCameraInfo, id0, info(id0, other), kStart, kStart + 30 * kNsPerMs, 3);
  ex.run_until(kStart + 40 * kNsPerMs + 3 * period);
  EXPECT_EQ(built.size(), 2u);
  EXPECT_EQ(ex.alarm_counts(tables).at("duplicate_camera"), 1);
  EXPECT_EQ(tables.report()["camera_infos_held"], 2);
  // the owner goes (its lease ran out): the held calibration is built
  ex.writer_gone(1);
  ex.run_until(ex.now() + 2 * period);
  ASSERT_EQ(built.size(), 3u) << tables.report().dump() << ex.alarm_log().back().detail;
  EXPECT_EQ(built[2].slot, 0u);
  EXPECT_DOUBLE_EQ(built[2].model.intrinsics().fx, k.fx);
  // the new owner (writer 3) at half the resolution: the table is rebuilt for it
  CameraIntrinsics half = k;
  half.width /= 2;
  half.height /= 2;
  half.fx /= 2;
  half.fy /= 2;
  half.cx /= 2;
  half.cy /= 2;
  ex.inject(ports::kCameraInfo, id0, info(id0, CameraModel(half, model.rotation(), model.translation())), kStart,
            ex.now() + kNsPerMs, 3);
  ex.run_until(ex.now() + 10 * kNsPerMs);
  ASSERT_EQ(built.size(), 4u);
  EXPECT_EQ(built[3].model.intrinsics().width, half.width);
  EXPECT_EQ(built[3].table->image, cv::Size(half.width, half.height));
  EXPECT_EQ(tables.report()["tables_built"], 4);
}

// ---- the tracker -------------------------------------------------------------------------------

namespace {

ObjectDetections detections_of(std::uint64_t index, TimeNs capture, const Vec3& centroid) {
  DetectedRegion g;
  g.centroid = centroid;
  g.bbox_min = centroid - Vec3(0.035, 0.035, 0.04);
  g.bbox_max = centroid + Vec3(0.035, 0.035, 0.04);
  g.voxels = 120;
  g.volume_m3 = 120 * 0.015 * 0.015 * 0.015;
  std::size_t truncated = 0;
  return dds::to_object_detections({index, capture, capture, 6, 120}, {g}, truncated);
}

}  // namespace

// The system is its logic on the contract's Δq grid: the same detections at the same instants
// give the same estimates, to the bit, as TrackerLogic driven by hand.
TEST(TrackerSystem, EstimatesEveryDeltaQAsItsLogicDrivenByHand) {
  const CellConfig c = cell();
  TrackerSystem tracker(c.tracker, c.table_height_m, TrackerTiming::from(contracts()));
  DiscreteEventExecutor ex(kStart);
  ex.add(tracker);
  std::vector<TrackedObject> out;
  ex.tap(ports::kTrackedObject.topic(),
         [&](const void* m, TimeNs) { out.push_back(*static_cast<const TrackedObject*>(m)); });
  const TimeNs dq = contracts().role("tracked_object").period();  // Δq
  const TimeNs ds = contracts().role("camera_frame").period();    // Δs
  const TimeNs lag = 17 * kNsPerMs;                               // Δl of every set
  TrackerLogic by_hand(c.tracker, c.table_height_m, TrackerTiming::from(contracts()).lease);
  std::vector<std::pair<TimeNs, DetectionSet>> arrivals;
  for (int i = 1; i <= 40; ++i) {
    const TimeNs capture = kStart + i * ds;
    const Vec3 p(0.8, -0.3 + 0.09 * ns_to_s(capture - kStart), 0.04);
    const ObjectDetections d = detections_of(i, capture, p);
    ex.inject(ports::kObjectDetections, 0, d, capture, capture + lag);
    arrivals.emplace_back(capture + lag, dds::to_detection_set(d, capture + lag));
  }
  const TimeNs end = kStart + 41 * ds + lag;
  ex.run_until(end);
  std::size_t next = 0, k = 0;
  for (TimeNs t = (kStart / dq + 1) * dq; t <= end; t += dq, ++k) {
    while (next < arrivals.size() && arrivals[next].first <= t) by_hand.on_detections(arrivals[next++].second);
    const auto e = by_hand.tick(t);
    ASSERT_LT(k, out.size());
    EXPECT_EQ(static_cast<TimeNs>(out[k].stamp_ns()), t);
    ASSERT_EQ(out[k].valid(), e && e->valid) << "tick " << k;
    if (!out[k].valid()) continue;
    const TrackEstimate got = dds::to_track_estimate(out[k]);
    for (int j = 0; j < 6; ++j) EXPECT_EQ(got.state[j], e->state[j]) << "tick " << k << " state " << j;
  }
  EXPECT_EQ(out.size(), k);
  EXPECT_GT(tracker.typed_report().valid_estimates, 20);
  EXPECT_NEAR(dds::to_track_estimate(out.back()).state[4], 0.09, 0.005);
}

// ---- the commander -----------------------------------------------------------------------------

// The robot as the commander hears it: a joint state with `goal` every joint_state period and
// its supervisor's status (`state`; empty: none) every supervisor_status period, over [from, to)
// (`joints` false: no joint state).
void feed_robot(DiscreteEventExecutor& ex, TimeNs from, TimeNs to, const Vec3& goal,
                const std::string& state = "running", bool joints = true) {
  const TimeNs joint = contracts().role("joint_state").period(), status = contracts().role("supervisor_status").period();
  for (TimeNs t = from; joints && t < to; t += joint) {
    JointState js = joint_state(t);
    js.goal_position_m(dds::to_array(goal));
    ex.inject(ports::kJointState, 0, js, t, t + 1);
  }
  for (TimeNs t = from; !state.empty() && t < to; t += status) {
    SupervisorStatus st;
    st.stamp_ns(static_cast<unsigned long long>(t));
    st.state(state);
    ex.inject(ports::kSupervisorStatus, 0, st, t, t + 1);
  }
}

TEST(CommanderSystem, SendsNothingBeforeTheGoalThenOneAlterEveryDeltaCInSequence) {
  const CellConfig c = cell();
  CommanderSystem commander(c.commander, lunge_timing(contracts(), c), c.table_height_m,
                            track_acceptance(contracts(), c));
  DiscreteEventExecutor ex(kStart);
  ex.add(commander);
  std::vector<AlterCommand> alters;
  ex.tap(ports::kAlterCommand.topic(),
         [&](const void* m, TimeNs) { alters.push_back(*static_cast<const AlterCommand*>(m)); });
  const TimeNs dc = contracts().role("alter_command").period();  // Δc
  ex.run_until(kStart + 10 * dc);
  EXPECT_TRUE(alters.empty()) << "Alters are relative: none before the robot's goal is known";
  feed_robot(ex, kStart + 10 * dc, kStart + 1012 * dc, Vec3(0.8, -0.2, 0.5));
  // a resting object: the commander moves over it, at most d per axis and Alter
  TrackEstimate e;
  e.valid = true;
  e.fresh = true;  // a measurement every estimate
  e.state << 0.85, -0.25, 0.04, 0, 0, 0;
  e.extent = Vec3(0.07, 0.07, 0.08);
  e.covariance = Mat6::Identity() * 1e-8;
  for (int i = 0; i < 100; ++i) {
    const TimeNs t = kStart + 11 * dc + i * 10 * dc;
    e.stamp = e.capture = e.received = t;
    ex.inject(ports::kTrackedObject, 0, dds::to_tracked_object(1, t, e), t, t + 1);
  }
  ex.run_until(kStart + 1011 * dc);
  ASSERT_EQ(alters.size(), 1001u);
  Vec3 sum = Vec3::Zero();
  for (std::size_t i = 0; i < alters.size(); ++i) {
    EXPECT_EQ(alters[i].sequence_number(), i + 1);
    EXPECT_EQ(static_cast<TimeNs>(alters[i].stamp_ns()), kStart + static_cast<TimeNs>(11 + i) * dc);
    const Vec3 step(alters[i].dx_m(), alters[i].dy_m(), alters[i].dz_m());
    EXPECT_LE(step.cwiseAbs().maxCoeff(), c.robot.alter_max_step_m + 1e-12);  // d per axis (eq. 3.6)
    sum += step;
  }
  const CommanderReport rep = commander.typed_report();
  EXPECT_LT((Vec3(0.8, -0.2, 0.5) + sum - rep.commanded).norm(), 1e-12);
  EXPECT_EQ(rep.replans, 100);
  ASSERT_FALSE(rep.phase_changes.empty());
  // the first estimate arrived 1 ns after the tick at 11 Δc: the next tick acts on it
  EXPECT_EQ(rep.phase_changes.front().first, kStart + 12 * dc);
}

TEST(CommanderSystem, AnObjectFasterThanDOverDeltaCIsAlarmedNotChased) {
  const CellConfig c = cell();
  CommanderSystem commander(c.commander, lunge_timing(contracts(), c), c.table_height_m,
                            track_acceptance(contracts(), c));
  DiscreteEventExecutor ex(kStart);
  ex.add(commander);
  const TimeNs dc = contracts().role("alter_command").period();
  feed_robot(ex, kStart, kStart + 6 * dc, Vec3(0.8, -0.2, 0.5));
  TrackEstimate e;
  e.valid = true;
  e.fresh = true;
  const double limit = c.robot.alter_max_step_m / ns_to_s(dc);  // d/Δc (eq. 3.6)
  e.state << 0.85, -0.25, 0.04, 0, 1.5 * limit, 0;
  e.extent = Vec3(0.07, 0.07, 0.08);
  e.covariance = Mat6::Identity() * 1e-8;
  e.stamp = e.capture = e.received = kStart + dc;
  ex.inject(ports::kTrackedObject, 0, dds::to_tracked_object(1, e.stamp, e), e.stamp, e.stamp + 1);
  ex.run_until(kStart + 5 * dc);
  EXPECT_EQ(ex.alarm_counts(commander).at(dds::alarm_kind::kInterceptConstraint.name), 1);
  EXPECT_EQ(commander.typed_report().constraint_violations, 1);
}

// Every robot input the commander acts on has a lease and a validation: a joint state that is
// not finite, is outside the fence or is stale does not start the plan; the plan starts from
// the newest valid goal, not the first heard; nothing moving is sent while the robot's
// supervisor is unheard (before, an unheard supervisor counted as running), not running, or
// its status or the joint state is older than its lease, and the commander replans from the
// goal once the robot is heard again.
TEST(CommanderSystem, MovesOnlyWhileTheRobotsJointStateAndRunningSupervisorAreFreshAndValid) {
  const CellConfig c = cell();
  const TrackAcceptance acc = track_acceptance(contracts(), c);
  CommanderSystem commander(c.commander, lunge_timing(contracts(), c), c.table_height_m, acc);
  DiscreteEventExecutor ex(kStart);
  ex.add(commander);
  std::vector<AlterCommand> alters;
  ex.tap(ports::kAlterCommand.topic(),
         [&](const void* m, TimeNs) { alters.push_back(*static_cast<const AlterCommand*>(m)); });
  const TimeNs dc = contracts().role("alter_command").period();
  // a resting object away from the tool: the commander moves towards it whenever it may
  TimeNs next_track = kStart + dc;
  auto tracks_until = [&](TimeNs to) {
    TrackEstimate e;
    e.valid = e.fresh = true;
    e.state << 0.85, -0.25, 0.04, 0, 0, 0;
    e.extent = Vec3(0.07, 0.07, 0.08);
    e.covariance = Mat6::Identity() * 1e-8;
    for (; next_track < to; next_track += 10 * dc) {
      e.stamp = e.capture = e.received = next_track;
      ex.inject(ports::kTrackedObject, 0, dds::to_tracked_object(1, next_track, e), next_track, next_track + 1);
    }
  };
  // the clock on by `span`, with the object's estimates meanwhile
  TimeNs t = kStart;
  auto advance = [&](TimeNs span) {
    t += span;
    tracks_until(t);
    ex.run_until(t);
  };
  auto moving_since = [&](std::size_t from) {
    long n = 0;
    for (std::size_t i = from; i < alters.size(); ++i)
      n += Vec3(alters[i].dx_m(), alters[i].dy_m(), alters[i].dz_m()).norm() > 0;
    return n;
  };
  // hostile and stale joint states: refused, and nothing is sent
  JointState bad = joint_state(kStart + 2);
  bad.goal_position_m({std::nan(""), 0, 0.5});
  ex.inject(ports::kJointState, 0, bad, kStart + 2, kStart + 3);
  JointState outside = joint_state(kStart + 4);
  outside.goal_position_m({c.robot.fence_max.x() + 0.5, 0, 0.5});
  ex.inject(ports::kJointState, 0, outside, kStart + 4, kStart + 5);
  JointState old = joint_state(kStart + 6 - acc.robot_lease - kNsPerMs);
  old.goal_position_m({0.8, -0.2, 0.5});
  ex.inject(ports::kJointState, 0, old, static_cast<TimeNs>(old.stamp_ns()), kStart + 7);
  advance(20 * dc);
  EXPECT_TRUE(alters.empty()) << "the commander started from a joint state it refused";
  EXPECT_EQ(commander.typed_report().joint_states_refused, 3);
  // valid joint states, but no supervisor heard: zero Alters only (they keep the robot's lease
  // on the stream fresh); the plan starts from the newest valid goal
  const TimeNs joint = contracts().role("joint_state").period();
  const Vec3 first(0.8, -0.2, 0.5), goal(0.8, -0.1, 0.5);
  auto joint_states = [&](TimeNs from, TimeNs to, const Vec3& g) {
    for (TimeNs j = from; j < to; j += joint) {
      JointState js = joint_state(j);
      js.goal_position_m(dds::to_array(j == from ? first : g));
      ex.inject(ports::kJointState, 0, js, j, j + 1);
    }
  };
  joint_states(t, t + 300 * kNsPerMs, goal);
  advance(300 * kNsPerMs);
  ASSERT_FALSE(alters.empty()) << "no Alters with the robot's goal known";
  std::size_t mark = 0;
  EXPECT_EQ(moving_since(mark), 0) << "it moved with the robot's supervisor never heard";
  // the supervisor runs: the commander follows, from the newest goal
  mark = alters.size();
  feed_robot(ex, t, t + 300 * kNsPerMs, goal, "running");
  advance(300 * kNsPerMs);
  EXPECT_GT(moving_since(mark), 0) << "running and fresh: it follows";
  Vec3 sum = Vec3::Zero();
  for (const auto& a : alters) sum += Vec3(a.dx_m(), a.dy_m(), a.dz_m());
  EXPECT_LT((goal + sum - commander.typed_report().commanded).norm(), 1e-9) << "the plan did not start from the newest goal";
  // the supervisor stops being heard: after its lease nothing moving
  feed_robot(ex, t, t + 600 * kNsPerMs, commander.typed_report().commanded, "");
  advance(acc.status_lease + 2 * dc);
  mark = alters.size();
  advance(300 * kNsPerMs);
  EXPECT_EQ(moving_since(mark), 0) << "it moved with the supervisor unheard for its lease";
  // heard again, but holding: still nothing moving
  const Vec3 at = commander.typed_report().commanded;
  feed_robot(ex, t, t + 300 * kNsPerMs, at, "holding");
  advance(300 * kNsPerMs);
  EXPECT_EQ(moving_since(mark), 0) << "it moved while the supervisor held";
  // running again, but the joint state stops: moving until the joint state's lease, then not
  feed_robot(ex, t, t + 800 * kNsPerMs, at, "running", false);
  advance(acc.robot_lease + 2 * dc);
  mark = alters.size();
  advance(300 * kNsPerMs);
  EXPECT_EQ(moving_since(mark), 0) << "it moved with the robot's joint state older than its lease";
  // a status of no state the supervisor has is refused
  SupervisorStatus odd;
  odd.stamp_ns(static_cast<unsigned long long>(t));
  odd.state("runing");
  ex.inject(ports::kSupervisorStatus, 0, odd, t, t + 1);
  ex.run_until(t + dc);
  EXPECT_EQ(commander.typed_report().statuses_refused, 1);
}

// ---- the controller ----------------------------------------------------------------------------

TEST(ControllerSystem, ReportsItsJointsEveryCycleAndRefusesOversizedAndAlarmsLostAlters) {
  const CellConfig c = cell();
  const ControllerTiming timing = controller_timing(contracts(), c);
  ControllerSystem robot = robot_of(c);
  DiscreteEventExecutor ex(kStart);
  ex.add(robot);
  std::vector<JointState> states;
  ex.tap(ports::kJointState.topic(),
         [&](const void* m, TimeNs) { states.push_back(*static_cast<const JointState*>(m)); });
  ex.run_until(kStart + 4 * timing.cycle);
  ASSERT_EQ(states.size(), 4u);
  const Vec3 home(states[0].goal_position_m()[0], states[0].goal_position_m()[1], states[0].goal_position_m()[2]);
  for (std::size_t i = 0; i < states.size(); ++i)
    EXPECT_EQ(static_cast<TimeNs>(states[i].stamp_ns()), kStart + static_cast<TimeNs>(i + 1) * timing.cycle);
  auto alter = [&](std::uint64_t seq, const Vec3& d, TimeNs at) {
    AlterCommand a;
    a.sequence_number(seq);
    a.stamp_ns(static_cast<unsigned long long>(at));
    a.dx_m(d.x());
    a.dy_m(d.y());
    a.dz_m(d.z());
    ex.inject(ports::kAlterCommand, 0, a, at, at);
  };
  // the supervisor runs once the Alter stream has been fresh for its lease: zero Alters first
  const TimeNs dc = contracts().role("alter_command").period();
  const auto st = dds::supervisor_timing(contracts(), c.robot, c.source_file, false);
  std::uint64_t seq = 0;
  TimeNs t = kStart + 4 * timing.cycle;
  for (; t < kStart + 4 * timing.cycle + st.resume_after + 2 * dc; t += dc) alter(++seq, Vec3::Zero(), t);
  ex.run_until(t);
  ASSERT_EQ(robot.supervisor().state(), SupervisorState::kRunning);
  const TimeNs t0 = t;
  alter(seq + 1, Vec3(0.001, 0, 0), t0);
  alter(seq + 2, Vec3(0.01, 0, 0), t0 + 4 * kNsPerMs);   // over d: refused
  alter(seq + 4, Vec3(0, 0.001, 0), t0 + 8 * kNsPerMs);  // seq + 3 never came
  // the stream goes on with zero Alters (had it stopped, the supervisor would have brought the
  // goal to rest itself: ControllerSystem.AStoppedStreamEndsInTheSupervisorsSmoothStop)
  seq += 4;
  const TimeNs end = t0 + timing.motion_lag + 3 * timing.cycle;
  for (TimeNs z = t0 + 12 * kNsPerMs; z <= end; z += dc) alter(++seq, Vec3::Zero(), z);
  ex.run_until(end);
  const auto& last = states.back();
  EXPECT_NEAR(last.goal_position_m()[0], home.x() + 0.001, 1e-12);
  EXPECT_NEAR(last.goal_position_m()[1], home.y() + 0.001, 1e-12);
  EXPECT_EQ(last.alters_rejected(), 1u);
  EXPECT_EQ(last.last_alter_sequence(), seq - (end - t0 - 12 * kNsPerMs) / dc - 1);  // the last that moved
  // Δf after the last Alter the arm is there
  EXPECT_NEAR(last.tool_position_m()[0], home.x() + 0.001, 1e-6);
  EXPECT_EQ(ex.alarm_counts(robot).at(dds::alarm_kind::kAlterRejected.name), 1);
  EXPECT_EQ(ex.alarm_counts(robot).at(dds::alarm_kind::kAlterLost.name), 1);
  // every Alter but the refused one and the one that never came: applied, or held (zero, while
  // the supervisor waited for the stream to be fresh for its lease)
  const ControllerReport rep = robot.typed_report();
  EXPECT_EQ(rep.alters_applied + rep.alters_held, static_cast<long>(seq) - 2);
  EXPECT_GT(rep.alters_held, 0);
  EXPECT_EQ(rep.alters_refused, 0);
}

// ---- enforcement: leases, refusals, the supervisor on the contracts -----------------------------

namespace {

// A commander on the contracts, its Alters and alarms collected, the robot's goal known.
struct CommanderRig {
  CellConfig c = cell();
  std::unique_ptr<CommanderSystem> commander;
  DiscreteEventExecutor ex{kStart};
  std::vector<AlterCommand> alters;
  TimeNs dc = contracts().role("alter_command").period();
  explicit CommanderRig(double follow_s = 1.5) {
    c.commander.follow_s = follow_s;
    commander = std::make_unique<CommanderSystem>(c.commander, lunge_timing(contracts(), c), c.table_height_m,
                                                  track_acceptance(contracts(), c));
    ex.add(*commander);
    ex.tap(ports::kAlterCommand.topic(),
           [&](const void* m, TimeNs) { alters.push_back(*static_cast<const AlterCommand*>(m)); });
    feed_robot(ex, kStart, kStart + 20 * kNsPerSec, Vec3(0.85, -0.25, 0.40));  // longer than any test here
  }
  // an estimate at t of the object on the belt at 90 mm/s along +y
  TrackedObject track(TimeNs t, bool fresh) const {
    TrackEstimate e;
    e.valid = true;
    e.fresh = fresh;
    e.updates = 20;
    e.stamp = t;
    e.capture = e.received = fresh ? t - 10 * kNsPerMs : t - 100 * kNsPerMs;
    e.state << 0.85, -0.25 + 0.09 * ns_to_s(t - kStart), 0.0, 0, 0.09, 0;
    e.extent = Vec3(0.07, 0.07, 0.06);
    e.covariance = Mat6::Identity() * 1e-8;
    return dds::to_tracked_object(1, t, e);
  }
  long alarms(dds::AlarmKind k) {
    const auto a = ex.alarm_counts(*commander);
    return a.count(k.name) ? a.at(k.name) : 0;
  }
};

}  // namespace

// The tracker's estimates stop carrying measurements (valid, coasting): after the track's lease
// the following ends, the tool comes to rest smoothly, and nothing moves after that. The same
// early in a lunge, whose impact is further from the last measurement than max_blind.
TEST(CommanderSystem, ATrackLostForLongerThanItsLeaseStopsTheFollowingAndTheLunge) {
  const TimeNs dq = contracts().role("tracked_object").period();
  const TimeNs lease = ms_to_ns(contracts().role("tracked_object").reader.lease_ms);
  for (const bool in_lunge : {false, true}) {
    CommanderRig rig(in_lunge ? 0.2 : 5.0);
    TimeNs t = kStart + dq;
    // fresh until the commander follows (or lunges) and the tool moves
    for (; t < kStart + 3 * kNsPerSec; t += dq) {
      rig.ex.inject(ports::kTrackedObject, 0, rig.track(t, true), t, t + 1);
      rig.ex.run_until(t + dq - 1);
      const CommandPhase want = in_lunge ? CommandPhase::kLunging : CommandPhase::kFollowing;
      if (rig.commander->typed_report().phase == want && t > kStart + 10 * dq) break;
    }
    ASSERT_EQ(rig.commander->typed_report().phase, in_lunge ? CommandPhase::kLunging : CommandPhase::kFollowing);
    const Vec3 moving(rig.alters.back().dx_m(), rig.alters.back().dy_m(), rig.alters.back().dz_m());
    ASSERT_GT(moving.norm(), 0) << "the tool must be moving when the track goes";
    const TimeNs lost_from = t + dq;
    // coasting estimates, every Δq, with no new measurement
    for (t = lost_from; t < lost_from + 2 * lease; t += dq)
      rig.ex.inject(ports::kTrackedObject, 0, rig.track(t, false), t, t + 1);
    rig.ex.run_until(lost_from + 2 * lease);
    const CommanderReport r = rig.commander->typed_report();
    EXPECT_EQ(r.tracks_lost, 1) << (in_lunge ? "lunge" : "following");
    EXPECT_EQ(rig.alarms(dds::alarm_kind::kTrackLost), 1);
    EXPECT_EQ(r.phase, CommandPhase::kWaiting);
    // after the stop, nothing moves; the stop itself never steps the velocity by more than d
    std::size_t lost_at = 0;
    while (lost_at < rig.alters.size() && static_cast<TimeNs>(rig.alters[lost_at].stamp_ns()) < lost_from + lease)
      ++lost_at;
    const CellConfig& c = rig.c;
    Vec3 prev = moving;
    double moved_after = 0;
    for (std::size_t i = lost_at; i < rig.alters.size(); ++i) {
      const Vec3 s(rig.alters[i].dx_m(), rig.alters[i].dy_m(), rig.alters[i].dz_m());
      EXPECT_LE((s - prev).cwiseAbs().maxCoeff(), c.robot.alter_max_step_m);
      if (static_cast<TimeNs>(rig.alters[i].stamp_ns()) >
          lost_from + lease + s_to_ns(2 * c.robot.stop_t_acc_ms / 1e3) + rig.dc)
        moved_after += s.norm();
      prev = s;
    }
    EXPECT_EQ(moved_after, 0.0) << "Alters moved the tool after the stop";
  }
}

// Each kind of bad sample is refused where it enters, alarmed, and changes nothing.
TEST(CommanderSystem, RefusesMalformedTracksAndKeepsItsStateFinite) {
  CommanderRig rig(5.0);
  const TimeNs dq = contracts().role("tracked_object").period();
  TimeNs t = kStart + dq;
  for (int i = 0; i < 5; ++i, t += dq) rig.ex.inject(ports::kTrackedObject, 0, rig.track(t, true), t, t + 1);
  rig.ex.run_until(t);
  const Vec3 before = rig.commander->typed_report().commanded;
  const long refused_before = rig.commander->typed_report().tracks_refused;
  const double nan = std::nan("");
  std::vector<std::pair<std::string, TrackedObject>> bad;
  auto with = [&](const std::string& field, auto edit) {
    TrackedObject m = rig.track(t, true);
    edit(m);
    bad.emplace_back(field, m);
  };
  with("position_m[0]", [&](TrackedObject& m) { m.position_m()[0] = nan; });
  with("position_m[1]", [&](TrackedObject& m) { m.position_m()[1] = 4e6; });
  with("velocity_m_s[1]", [&](TrackedObject& m) { m.velocity_m_s()[1] = 1e3; });
  with("extent_m[2]", [&](TrackedObject& m) { m.extent_m()[2] = -0.5; });
  with("stamp_ns", [&](TrackedObject& m) { m.stamp_ns(0); });
  with("stamp_ns", [&](TrackedObject& m) { m.stamp_ns(static_cast<unsigned long long>(t + kNsPerSec)); });
  with("covariance", [&](TrackedObject& m) { m.covariance()[8] = std::numeric_limits<double>::infinity(); });
  for (const auto& [field, m] : bad) {
    rig.ex.inject(ports::kTrackedObject, 0, m, t, t + 1);
    rig.ex.run_until(t + rig.dc);
    t += rig.dc;
    const auto log = rig.ex.alarm_log();
    ASSERT_FALSE(log.empty());
    EXPECT_EQ(log.back().kind, dds::alarm_kind::kMalformedSample.name) << field;
    EXPECT_NE(log.back().detail.find("TrackedObject." + field), std::string::npos) << log.back().detail;
  }
  const CommanderReport r = rig.commander->typed_report();
  EXPECT_EQ(r.tracks_refused - refused_before, static_cast<long>(bad.size()));
  EXPECT_TRUE(r.commanded.allFinite());
  EXPECT_LT((r.commanded - before).norm(), 0.1) << "no plan was made from a refused sample";
  for (const auto& a : rig.alters) {
    EXPECT_TRUE(std::isfinite(a.dx_m()) && std::isfinite(a.dy_m()) && std::isfinite(a.dz_m()));
    EXPECT_LE(std::max({std::abs(a.dx_m()), std::abs(a.dy_m()), std::abs(a.dz_m())}),
              rig.c.robot.alter_max_step_m + 1e-12);
  }
}

// One set stamped in the future is refused: it would otherwise hold every later one out of order.
TEST(TrackerSystem, AFutureStampedSetIsRefusedAndLaterSetsStillFuse) {
  const CellConfig c = cell();
  TrackerSystem tracker(c.tracker, c.table_height_m, TrackerTiming::from(contracts()));
  DiscreteEventExecutor ex(kStart);
  ex.add(tracker);
  const TimeNs ds = contracts().role("camera_frame").period();
  const Vec3 p(0.8, -0.3, 0.04);
  ex.inject(ports::kObjectDetections, 0, detections_of(1, kStart + 3600 * kNsPerSec, p), kStart + ds, kStart + ds + 1);
  for (int i = 2; i <= 20; ++i) {
    const TimeNs capture = kStart + i * ds;
    ex.inject(ports::kObjectDetections, 0, detections_of(i, capture, p), capture, capture + 5 * kNsPerMs);
  }
  ex.run_until(kStart + 22 * ds);
  const TrackerReport r = tracker.typed_report();
  EXPECT_EQ(r.detections_refused, 1);
  EXPECT_EQ(r.counters.out_of_order, 0);
  EXPECT_EQ(r.counters.measurements, 19);
  EXPECT_GT(r.valid_estimates, 0);
  EXPECT_EQ(ex.alarm_counts(tracker).at(dds::alarm_kind::kMalformedSample.name), 1);
}

// Alters whose sequence repeats or goes back, that are stale, from the future or not finite are
// refused by the robot; the stream's good Alters still move it, and when the stream stops while
// the goal moves the supervisor brings it to rest itself.
TEST(ControllerSystem, RefusesBadAltersAndAStoppedStreamEndsInTheSupervisorsSmoothStop) {
  const CellConfig c = cell();
  ControllerSystem robot = robot_of(c);
  DiscreteEventExecutor ex(kStart);
  ex.add(robot);
  std::vector<JointState> states;
  ex.tap(ports::kJointState.topic(),
         [&](const void* m, TimeNs) { states.push_back(*static_cast<const JointState*>(m)); });
  const TimeNs dc = contracts().role("alter_command").period();
  std::uint64_t seq = 0;
  auto alter = [&](std::uint64_t s, const Vec3& d, TimeNs at, TimeNs stamp) {
    AlterCommand a;
    a.sequence_number(s);
    a.stamp_ns(static_cast<unsigned long long>(stamp));
    a.dx_m(d.x());
    a.dy_m(d.y());
    a.dz_m(d.z());
    ex.inject(ports::kAlterCommand, 0, a, stamp, at);
  };
  TimeNs t = kStart + dc;
  for (; t < kStart + 400 * kNsPerMs; t += dc) alter(++seq, Vec3::Zero(), t, t);
  ex.run_until(t);
  ASSERT_EQ(robot.supervisor().state(), SupervisorState::kRunning);
  const Vec3 v(0.001, 0, 0);
  for (int i = 0; i < 20; ++i, t += dc) alter(++seq, v, t, t);
  const double nan = std::nan("");
  alter(seq, v, t, t);                        // repeated sequence
  alter(seq - 5, v, t + 1, t);                // backwards
  alter(seq + 1, v, t + 2, t - kNsPerSec);    // stale
  alter(seq + 2, v, t + 3, t + kNsPerSec);    // from the future
  alter(seq + 3, Vec3(nan, 0, 0), t + 4, t);  // not finite
  seq += 3;
  ex.run_until(t + dc);
  const auto log = ex.alarm_log();
  int malformed = 0;
  for (const auto& a : log) malformed += a.kind == dds::alarm_kind::kMalformedSample.name;
  EXPECT_EQ(malformed, 5);
  EXPECT_EQ(robot.typed_report().alters_invalid, 5);
  // the stream stops while the goal moves at 1 mm per Δc
  const Vec3 goal_at_stop = dds::to_vec3(states.back().goal_position_m());
  ex.run_until(t + 2 * kNsPerSec);
  EXPECT_EQ(robot.supervisor().state(), SupervisorState::kHolding);
  const ControllerReport r = robot.typed_report();
  EXPECT_EQ(r.stop_steps, 2 * static_cast<long>(ms_to_ns(c.robot.stop_t_acc_ms) / dc));
  EXPECT_LE(r.max_stop_step_m, 0.001 + 1e-12);
  const Vec3 end = dds::to_vec3(states.back().goal_position_m());
  // the goal ran on by t_acc v (Paul's case 3), plus what it moved before the stop began
  EXPECT_NEAR(end.x() - goal_at_stop.x(), 0.001 / ns_to_s(dc) * c.robot.stop_t_acc_ms / 1e3, 0.0035);
  EXPECT_LT((dds::to_vec3(states.back().tool_position_m()) - end).norm(), 1e-6) << "the arm is at rest at the goal";
  EXPECT_EQ(ex.alarm_counts(robot).at(dds::alarm_kind::kInputStale.name), 1);
}

// A camera info that cannot be the camera's is refused before a voxel table is built from it.
TEST(TableBuilder, RefusesACameraInfoInconsistentWithItsTopicOrNotACamera) {
  const CellConfig c = cell();
  const int id = c.cameras.front().id;
  const CameraInfo good = dds::to_camera_info(id, c.true_model(id), "test", kStart);
  EXPECT_FALSE(camera_info_refusal(good, id).has_value());
  std::vector<std::pair<std::string, CameraInfo>> bad;
  auto with = [&](const std::string& field, auto edit) {
    CameraInfo ci = good;
    edit(ci);
    bad.emplace_back(field, ci);
  };
  with("camera_id", [&](CameraInfo& ci) { ci.camera_id(id + 1); });
  with("width", [&](CameraInfo& ci) { ci.width(0); });
  with("fx", [&](CameraInfo& ci) { ci.fx(std::nan("")); });
  with("cx", [&](CameraInfo& ci) { ci.cx(-5); });
  with("rotation_world_to_camera", [&](CameraInfo& ci) { ci.rotation_world_to_camera()[0] += 0.5; });
  with("distortion[1]", [&](CameraInfo& ci) { ci.distortion()[1] = std::numeric_limits<double>::infinity(); });
  for (const auto& [field, ci] : bad) {
    const auto why = camera_info_refusal(ci, id);
    ASSERT_TRUE(why.has_value()) << field;
    EXPECT_NE(why->find("CameraInfo." + field), std::string::npos) << *why;
  }
}

// The protective field at the robot: an intruder region within S_p of the arm is a protective
// stop (alarmed as intrusion, measured against S_p), a part on the table is not, the stop
// resumes once the field has been clear for protective_clear, and a field that stops coming
// holds the robot at its lease.
TEST(ControllerSystem, AnIntruderWithinTheSeparationDistanceIsAProtectiveStopAndAPartIsNot) {
  const CellConfig c = cell();
  const FieldWatch fw = field_watch(contracts(), c, 0.0);
  ControllerSystem robot(c, controller_timing(contracts(), c),
                         dds::supervisor_timing(contracts(), c.robot, c.source_file, false, true), false, kStart, 1, {},
                         contracts().role(ports::kSupervisorStatus.role).period(), fw);
  DiscreteEventExecutor ex(kStart);
  ex.add(robot);
  const TimeNs dc = contracts().role("alter_command").period();
  const TimeNs frame = contracts().role("camera_frame").period();
  const Vec3 tool = robot.controller().kinematics().forward(c.robot.home).position;
  std::uint64_t seq = 0, frame_index = 0;
  // zero Alters every Δc, and a field every frame period with the regions `regions()` gives
  std::vector<std::pair<Vec3, Vec3>> regions;
  TimeNs t = kStart + dc, next_field = kStart + frame;
  auto run_for = [&](TimeNs span) {
    const TimeNs end = t + span;
    for (; t < end; t += dc) {
      AlterCommand a;
      a.sequence_number(++seq);
      a.stamp_ns(static_cast<unsigned long long>(t));
      ex.inject(ports::kAlterCommand, 0, a, t, t);
      if (t >= next_field && next_field > 0) {
        ProtectiveField f = covered_field(c, ++frame_index, t - 5 * kNsPerMs);
        for (const auto& [lo, hi] : regions) {
          FieldBox d;
          d.bbox_min_m(dds::to_array(lo));
          d.bbox_max_m(dds::to_array(hi));
          d.voxels(8);
          f.regions().push_back(d);
        }
        f.regions_found(static_cast<std::uint32_t>(f.regions().size()));
        ex.inject(ports::kProtectiveField, 0, f, t - 5 * kNsPerMs, t);
        next_field += frame;
      }
    }
    ex.run_until(t);
  };
  run_for(500 * kNsPerMs);
  ASSERT_EQ(robot.supervisor().state(), SupervisorState::kRunning) << robot.supervisor().cause();
  // a part on the table right under the tool
  regions = {{Vec3(tool.x() - 0.06, tool.y() - 0.06, 0), Vec3(tool.x() + 0.06, tool.y() + 0.06, 0.1)}};
  run_for(300 * kNsPerMs);
  EXPECT_EQ(robot.supervisor().state(), SupervisorState::kRunning) << robot.supervisor().cause();
  EXPECT_EQ(robot.typed_report().fields_intruded, 0);
  // an arm-sized body 0.3 m beside the tool (S_p at rest is above 0.7 m)
  const ProtectiveSeparation sp = protective_separation(fw.timing, fw.geometry, 0);
  ASSERT_GT(sp.total_m, 0.35);
  regions = {{Vec3(tool.x() - 0.05, tool.y() - 0.40, 0.2), Vec3(tool.x() + 0.05, tool.y() - 0.30, 0.7)}};
  run_for(100 * kNsPerMs);
  ASSERT_EQ(robot.supervisor().state(), SupervisorState::kProtectiveStop);
  EXPECT_NE(robot.supervisor().cause().find("intrusion"), std::string::npos) << robot.supervisor().cause();
  bool alarmed = false;
  for (const auto& a : ex.alarm_log())
    if (a.kind == dds::alarm_kind::kIntrusion.name) {
      alarmed = true;
      EXPECT_LT(a.measured, a.contract);
      EXPECT_NEAR(a.contract, sp.total_m, 0.01);  // the arm at rest: S_p at v_r = 0 (+ the field's 5 ms age)
    }
  EXPECT_TRUE(alarmed) << "no intrusion alarm";
  // it stays for 0.5 s, then leaves: the stop holds for protective_clear after the last sight
  run_for(500 * kNsPerMs);
  EXPECT_EQ(robot.supervisor().state(), SupervisorState::kProtectiveStop);
  regions.clear();
  run_for(s_to_ns(c.robot.protective_clear_s) - 100 * kNsPerMs);
  EXPECT_EQ(robot.supervisor().state(), SupervisorState::kProtectiveStop) << "resumed before the cause was clear";
  run_for(500 * kNsPerMs);
  EXPECT_EQ(robot.supervisor().state(), SupervisorState::kRunning) << robot.supervisor().cause();
  const ControllerReport r = robot.typed_report();
  EXPECT_TRUE(r.field_watched);
  EXPECT_GT(r.fields_intruded, 0);
  EXPECT_NEAR(r.min_separation_m, 0.30 - c.robot.geometry.tool_radius_m, 0.05);
  // the field stops coming: held at its lease
  next_field = 0;
  run_for(ms_to_ns(contracts().role("protective_field").reader.lease_ms) + 100 * kNsPerMs);
  EXPECT_EQ(robot.supervisor().state(), SupervisorState::kHolding);
  EXPECT_NE(robot.supervisor().cause().find("protective_field"), std::string::npos) << robot.supervisor().cause();
}

// S_p's v_r is the arm's own speed, taken from the cycles the controller runs, while the arm
// moves and while it stops: in a stop the goal slows at once, but the arm, Δf behind it, runs
// on at the speed it had. Every field's v_r must be at least the fastest tool speed the
// published joint states show over the cycles from its reception to Δf_max on.
TEST(ControllerSystem, TheSeparationDistanceUsesTheArmsRealSpeedWhileItMovesAndStops) {
  const CellConfig c = cell();
  const FieldWatch fw = field_watch(contracts(), c, 0.0);
  ControllerSystem robot(c, controller_timing(contracts(), c),
                         dds::supervisor_timing(contracts(), c.robot, c.source_file, false, true), false, kStart, 1, {},
                         contracts().role(ports::kSupervisorStatus.role).period(), fw);
  DiscreteEventExecutor ex(kStart);
  ex.add(robot);
  std::vector<std::pair<TimeNs, Vec3>> tool;  // the controller's own cycle states
  ex.tap(ports::kJointState.topic(), [&](const void* m, TimeNs) {
    const auto& js = *static_cast<const JointState*>(m);
    tool.emplace_back(static_cast<TimeNs>(js.stamp_ns()), dds::to_vec3(js.tool_position_m()));
  });
  const TimeNs dc = contracts().role("alter_command").period();
  const TimeNs frame = contracts().role("camera_frame").period();
  const TimeNs cycle = fw.timing.joint_period;
  struct Seen {
    TimeNs at;
    double v_r, goal_speed;
  };
  std::vector<Seen> seen;
  std::uint64_t seq = 0, frame_index = 0;
  TimeNs t = kStart + dc, next_field = kStart + frame;
  auto run_for = [&](TimeNs span, const Vec3& step, bool alters) {
    for (const TimeNs end = t + span; t < end; t += dc) {
      if (alters) {
        AlterCommand a;
        a.sequence_number(++seq);
        a.stamp_ns(static_cast<unsigned long long>(t));
        a.dx_m(step.x());
        a.dy_m(step.y());
        a.dz_m(step.z());
        ex.inject(ports::kAlterCommand, 0, a, t, t);
      }
      const bool field_due = t >= next_field;
      if (field_due) {  // an empty field: nothing near, S_p is still worked out
        const ProtectiveField f = covered_field(c, ++frame_index, t - 5 * kNsPerMs);
        ex.inject(ports::kProtectiveField, 0, f, t - 5 * kNsPerMs, t);
        next_field += frame;
      }
      ex.run_until(t);
      if (field_due) seen.push_back({t, robot.last_separation().robot_speed_m_s, robot.supervisor().goal_speed()});
    }
  };
  run_for(500 * kNsPerMs, Vec3::Zero(), true);
  ASSERT_EQ(robot.supervisor().state(), SupervisorState::kRunning) << robot.supervisor().cause();
  const std::size_t moving_from = seen.size();
  run_for(400 * kNsPerMs, Vec3(0, 0.5 * c.robot.alter_max_step_m, 0), true);  // the arm moves
  ASSERT_EQ(robot.supervisor().state(), SupervisorState::kRunning) << robot.supervisor().cause();
  run_for(800 * kNsPerMs, Vec3::Zero(), false);  // the Alters stop: the supervisor stops the arm
  ASSERT_NE(robot.supervisor().state(), SupervisorState::kRunning);
  // the arm's speed over the cycles that start in (at - cycle, at + Δf_max], from its states
  auto arm_speed = [&](TimeNs at) {
    double v = 0;
    for (std::size_t k = 0; k + 1 < tool.size(); ++k)
      if (tool[k].first > at - cycle && tool[k].first <= at + fw.timing.motion_lag_max)
        v = std::max(v, (tool[k + 1].second - tool[k].second).norm() / ns_to_s(tool[k + 1].first - tool[k].first));
    return v;
  };
  int moving = 0, stopping = 0;
  for (std::size_t i = moving_from; i < seen.size(); ++i) {
    if (seen[i].at + fw.timing.motion_lag_max + cycle > tool.back().first) break;  // its cycles not all published
    const double v = arm_speed(seen[i].at);
    EXPECT_GE(seen[i].v_r, v * (1 - 1e-9)) << "field at +" << ns_to_ms(seen[i].at - kStart) << " ms";
    if (v > 0.1) ++moving;
    if (v > 0.1 && seen[i].goal_speed < 0.5 * v) ++stopping;  // the goal has slowed, the arm not yet
  }
  EXPECT_GT(moving, 5) << "the arm never moved";
  EXPECT_GT(stopping, 2) << "no field came while the goal had slowed and the arm had not";
}

// Alter sequence numbers count per writer: a commander that takes over (restarted, or a
// standby) starts its own count at 1 and is taken at once, while a replay of the old writer's
// Alters is refused. With one count for all writers the new commander's Alters were refused
// until its count passed the old one.
TEST(ControllerSystem, ACommanderThatTakesOverIsAcceptedAtOnceAndAnOldWritersReplayIsNot) {
  const CellConfig c = cell();
  ControllerSystem robot(c, controller_timing(contracts(), c),
                         dds::supervisor_timing(contracts(), c.robot, c.source_file, false, false), false, kStart, 1, {},
                         contracts().role(ports::kSupervisorStatus.role).period());
  DiscreteEventExecutor ex(kStart);
  ex.add(robot);
  const TimeNs dc = contracts().role("alter_command").period();
  constexpr std::uint64_t kFirst = 11, kSecond = 12;  // the two commanders' writers
  TimeNs t = kStart + dc;
  auto send = [&](std::uint64_t writer, std::uint64_t seq) {
    AlterCommand a;
    a.sequence_number(seq);
    a.stamp_ns(static_cast<unsigned long long>(t));
    a.dy_m(0.1e-3);
    ex.inject(ports::kAlterCommand, 0, a, t, t, writer);
    ex.run_until(t);
    t += dc;
  };
  for (std::uint64_t i = 1; i <= 300; ++i) send(kFirst, i);
  ASSERT_EQ(robot.supervisor().state(), SupervisorState::kRunning) << robot.supervisor().cause();
  const long applied = robot.typed_report().alters_applied;
  ASSERT_GT(applied, 200);
  ex.writer_gone(kFirst);
  for (std::uint64_t i = 1; i <= 50; ++i) send(kSecond, i);  // the new commander counts from 1
  EXPECT_EQ(robot.typed_report().alters_invalid, 0) << "the new commander's Alters were refused";
  EXPECT_EQ(robot.typed_report().alters_applied, applied + 50);
  EXPECT_EQ(robot.supervisor().state(), SupervisorState::kRunning) << robot.supervisor().cause();
  EXPECT_EQ(robot.typed_report().alters_lost, 0u) << "a new writer's count is no gap in the old one's";
  send(kFirst, 250);  // the old writer's sequence, replayed
  EXPECT_EQ(robot.typed_report().alters_invalid, 1);
  EXPECT_EQ(robot.typed_report().alters_applied, applied + 50);
  send(kSecond, 50);  // and the new writer's own count does not go back either
  EXPECT_EQ(robot.typed_report().alters_invalid, 2);
  bool alarmed = false;
  for (const auto& a : ex.alarm_log())
    if (a.kind == dds::alarm_kind::kMalformedSample.name && a.detail.find("sequence_number = 250") != std::string::npos)
      alarmed = true;
  EXPECT_TRUE(alarmed) << "the replay was not alarmed";
}

// A field renews the robot's lease only when the cameras its contract requires carved it
// (manyeyes.field_coverage: all of the cell's): a field without camera 0 holds the robot at
// the field's lease, with the cause saying so; the space only the missing camera sees comes as
// a region (unseen is occupied), and one within S_p is a protective stop; a truncated field is
// an intrusion. Before, a field that no camera carved renewed the lease.
TEST(ControllerSystem, AFieldTooFewCamerasCarvedHoldsAndItsUnseenSpaceOrATruncationStops) {
  const CellConfig c = cell();
  const FieldWatch fw = field_watch(contracts(), c, 0.0);
  ASSERT_EQ(fw.coverage.declared, "all");
  ASSERT_EQ(fw.coverage.required.size(), c.cameras.size());
  ControllerSystem robot(c, controller_timing(contracts(), c),
                         dds::supervisor_timing(contracts(), c.robot, c.source_file, false, true), false, kStart, 1, {},
                         contracts().role(ports::kSupervisorStatus.role).period(), fw);
  DiscreteEventExecutor ex(kStart);
  ex.add(robot);
  const TimeNs dc = contracts().role("alter_command").period();
  const TimeNs frame = contracts().role("camera_frame").period();
  const Vec3 tool = robot.controller().kinematics().forward(c.robot.home).position;
  std::uint64_t seq = 0, frame_index = 0;
  // what the next fields are: carved by which cameras, with which regions, how many found
  std::vector<int> carved, unseen;
  for (const auto& cam : c.cameras) carved.push_back(cam.id);
  std::vector<std::pair<Vec3, Vec3>> regions;
  std::uint32_t extra_found = 0;
  TimeNs t = kStart + dc, next_field = kStart + frame;
  auto run_for = [&](TimeNs span) {
    for (const TimeNs end = t + span; t < end; t += dc) {
      AlterCommand a;
      a.sequence_number(++seq);
      a.stamp_ns(static_cast<unsigned long long>(t));
      ex.inject(ports::kAlterCommand, 0, a, t, t);
      if (t >= next_field) {
        std::vector<DetectedRegion> rs;
        for (const auto& [lo, hi] : regions) {
          DetectedRegion r;
          r.bbox_min = lo;
          r.bbox_max = hi;
          r.voxels = 8;
          rs.push_back(r);
        }
        ProtectiveField f = dds::to_protective_field({++frame_index, t - 5 * kNsPerMs, t, carved.size(), 0}, rs, carved, unseen);
        f.regions_found(f.regions_found() + extra_found);
        ex.inject(ports::kProtectiveField, 0, f, t - 5 * kNsPerMs, t);
        next_field += frame;
      }
    }
    ex.run_until(t);
  };
  const TimeNs lease = robot.supervisor().timing().field_deadline;  // the supervisor's lease on the field
  run_for(500 * kNsPerMs);
  ASSERT_EQ(robot.supervisor().state(), SupervisorState::kRunning) << robot.supervisor().cause();
  // camera 0 stops carving: the fields still come, every frame period, but renew no lease
  carved.erase(carved.begin());
  unseen = {c.cameras.front().id};
  run_for(lease + 2 * dc);
  ASSERT_EQ(robot.supervisor().state(), SupervisorState::kHolding) << robot.supervisor().cause();
  EXPECT_NE(robot.supervisor().cause().find("no field carved by the cameras its contract requires"), std::string::npos)
      << robot.supervisor().cause();
  EXPECT_GT(robot.typed_report().fields_uncovered, 0);
  EXPECT_GT(ex.alarm_counts(robot).count(dds::alarm_kind::kFieldCoverage.name), 0u);
  // it carves again: the robot resumes once every input has been fresh for resume_after
  carved.insert(carved.begin(), c.cameras.front().id);
  unseen.clear();
  run_for(robot.supervisor().timing().resume_after + 300 * kNsPerMs);
  ASSERT_EQ(robot.supervisor().state(), SupervisorState::kRunning) << robot.supervisor().cause();
  // camera 0 drops again and what only it sees, beside the tool, comes as a region: a stop at once
  carved.erase(carved.begin());
  unseen = {c.cameras.front().id};
  regions = {{Vec3(tool.x() - 0.05, tool.y() - 0.40, 0.2), Vec3(tool.x() + 0.05, tool.y() - 0.30, 0.7)}};
  run_for(2 * frame);
  ASSERT_EQ(robot.supervisor().state(), SupervisorState::kProtectiveStop) << robot.supervisor().cause();
  EXPECT_NE(robot.supervisor().cause().find("did not carve this field"), std::string::npos) << robot.supervisor().cause();
  // all cameras again, no region, but the field was cut short: an intrusion, the stop stays
  carved.insert(carved.begin(), c.cameras.front().id);
  unseen.clear();
  regions.clear();
  extra_found = 1;
  run_for(s_to_ns(c.robot.protective_clear_s) + 300 * kNsPerMs);
  EXPECT_EQ(robot.supervisor().state(), SupervisorState::kProtectiveStop) << robot.supervisor().cause();
  EXPECT_GT(robot.typed_report().fields_truncated, 0);
  extra_found = 0;
  run_for(s_to_ns(c.robot.protective_clear_s) + robot.supervisor().timing().resume_after + 300 * kNsPerMs);
  EXPECT_EQ(robot.supervisor().state(), SupervisorState::kRunning) << robot.supervisor().cause();
}

// One failure path for both executors (System::run_guarded): a handler that throws takes its
// system to its safe state. On the simulated clock: the commander's tick throws (its Alter's
// transport fails) and it goes silent, so the robot stops the tool smoothly at the Alter
// stream's lease; the robot's own cycle throws and it goes to fault and stays there. (A
// handler's exception left the discrete-event executor, and a commander that threw ticked on.)
TEST(FailurePath, AThrowingHandlerTakesItsSystemToItsSafeStateAndTheRobotStops) {
  const CellConfig c = cell();
  for (const bool in_commander : {true, false}) {
    CommanderSystem commander(c.commander, lunge_timing(contracts(), c), c.table_height_m,
                              track_acceptance(contracts(), c));
    ControllerSystem robot = robot_of(c);
    DiscreteEventExecutor ex(kStart);
    ex.add(robot);
    ex.add(commander);
    const std::string failing = in_commander ? ports::kAlterCommand.topic() : ports::kJointState.topic();
    bool fail = false;
    ex.set_transport([&](const std::string& topic, const void*, TimeNs at) -> std::optional<TimeNs> {
      if (fail && topic == failing) throw std::runtime_error("the transport failed");
      return at;
    });
    std::vector<AlterCommand> alters;
    ex.tap(ports::kAlterCommand.topic(),
           [&](const void* m, TimeNs) { alters.push_back(*static_cast<const AlterCommand*>(m)); });
    ex.run_until(kStart + kNsPerSec);
    ASSERT_EQ(robot.supervisor().state(), SupervisorState::kRunning) << robot.supervisor().cause();
    fail = true;
    const TimeNs failed_at = ex.now();
    ex.run_until(failed_at + 20 * kNsPerMs);
    fail = false;  // only the first throw counts: the failed system must stay in its safe state
    const std::size_t sent = alters.size();
    const auto& log = ex.alarm_log();
    const bool alarmed = std::any_of(log.begin(), log.end(), [&](const auto& a) {
      return a.kind == dds::alarm_kind::kHandlerFailed.name && a.system == (in_commander ? "commander" : "robot");
    });
    EXPECT_TRUE(alarmed) << "no handler_failed alarm";
    const SupervisorTiming st = robot.supervisor().timing();
    ex.run_until(failed_at + st.alter_deadline + 2 * st.stop_t_acc + st.motion_lag_max + 10 * st.dc);
    if (in_commander) {
      EXPECT_FALSE(commander.typed_report().failed.empty());
      EXPECT_LE(alters.size(), sent) << "the commander sent Alters after its handler threw";
      EXPECT_EQ(robot.supervisor().state(), SupervisorState::kHolding) << robot.supervisor().cause();
      EXPECT_NE(robot.supervisor().cause().find("alter_command"), std::string::npos) << robot.supervisor().cause();
    } else {
      EXPECT_EQ(robot.supervisor().state(), SupervisorState::kFault) << robot.supervisor().cause();
    }
    EXPECT_FALSE(robot.supervisor().stopping()) << "the tool is not at rest";
  }
}
