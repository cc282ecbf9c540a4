// Who may move the robot: one commander at a time (exclusive ownership of the Alters), and
// under DDS Security only the commander's identity. Real Fast DDS in one process; each test
// on its own domain id.
#include <gtest/gtest.h>

#include <iostream>

#include <atomic>
#include <cstdlib>
#include <filesystem>
#include <mutex>
#include <set>
#include <thread>

#include "AlterCommandPubSubTypes.h"
#include "manyeyes/dds/node.hpp"
#include "manyeyes/dds/security.hpp"
#include "manyeyes/dds/topics.hpp"

using namespace manyeyes;
using namespace manyeyes::dds;
namespace fs = std::filesystem;

namespace {

const ContractSet& contracts() {
  static const ContractSet set = ContractSet::load(std::string(MANYEYES_SOURCE_DIR) + "/qos/manyeyes_profiles.xml");
  return set;
}

long count(Node& n, const std::string& kind) {
  const auto c = n.alarms().counts();
  const auto it = c.find(kind);
  return it == c.end() ? 0 : it->second;
}

// Waits for a condition, up to `limit`; false if it never came.
template <class F>
bool eventually(F f, TimeNs limit) {
  const auto end = std::chrono::steady_clock::now() + std::chrono::nanoseconds(limit);
  while (std::chrono::steady_clock::now() < end) {
    if (f()) return true;
    std::this_thread::sleep_for(std::chrono::milliseconds(10));
  }
  return f();
}

// The robot's side: which writers' Alters it took (the sequence numbers' thousands).
struct AlterSink {
  std::mutex m;
  std::multiset<int> from;  // sequence / 1000
  long total() {
    std::lock_guard<std::mutex> l(m);
    return static_cast<long>(from.size());
  }
  long of(int source) {
    std::lock_guard<std::mutex> l(m);
    return static_cast<long>(from.count(source));
  }
  // the robot node's Alter reader, before it starts
  void listen(Node& robot) {
    reader = &robot.reader<AlterCommandPubSubType>(topics::alter_command(), "alter_command",
                                                   [this](AlterCommand& a, const SampleMeta&) {
                                                     std::lock_guard<std::mutex> l(m);
                                                     from.insert(static_cast<int>(a.sequence_number() / 1000));
                                                   });
  }
  // The reader's deadline timer fires so far: a miss (alarmed) or a fire up to 1 ms early (Fast
  // DDS 2.9 truncates the deadline to whole ms; counted, not alarmed). Either way Fast DDS has
  // taken the stream from its owner (DataReaderInstance::deadline_missed).
  long deadline_fires(Node& robot) {
    return count(robot, alarm_kind::kDeadlineRequested) + reader->stats().early_deadline_fires.load();
  }
  ReaderBase* reader = nullptr;
};

// One Alter per contract period from `source` (sequence source*1000 + i) while `run`.
std::thread commander_loop(Writer<AlterCommand>& w, int source, std::atomic<bool>& run, Clock& clock) {
  return std::thread([&w, source, &run, &clock] {
    const TimeNs period = contracts().role("alter_command").period();
    AlterCommand a;
    for (int i = 0; run; ++i) {
      a.sequence_number(static_cast<std::uint64_t>(source) * 1000 + static_cast<std::uint64_t>(i % 1000));
      w.write(a);
      clock.sleep_until(clock.now() + period);
    }
  });
}

// Discovery, and under security the handshakes of a pair of participants, within a participant
// lease's worth of announcements many times over; the limit of every wait below.
TimeNs discovery_limit(const Node& n, int factor) { return factor * n.participant_lease(); }

std::string security_dir(const std::string& name) {
  const fs::path dir = fs::temp_directory_path() / "manyeyes_security_tests" / name;
  if (!fs::exists(dir / "ca_cert.pem")) {
    fs::remove_all(dir);
    const std::string cmd = std::string(MANYEYES_BINARY) + " security init " + dir.string() + " > /dev/null";
    EXPECT_EQ(std::system(cmd.c_str()), 0) << cmd;
  }
  return dir.string();
}

}  // namespace

// A second commander (started later, so weaker) is matched and alarmed but not obeyed while the
// first is alive; once the first is gone (its liveliness lease ends), the second takes over.
TEST(Ownership, ASecondCommanderDoesNotTakeOverWhileTheFirstIsAlive) {
  set_security_dir("");
  SteadyClock clock;
  Node robot("robot", contracts(), 106, clock);
  AlterSink sink;
  sink.listen(robot);
  robot.start();
  auto first = std::make_unique<Node>("commander", contracts(), 106, clock);
  auto& w1 = first->writer<AlterCommandPubSubType>(topics::alter_command(), "alter_command");
  first->start();
  std::atomic<bool> run1{true}, run2{true};
  std::thread t1 = commander_loop(w1, 1, run1, clock);
  ASSERT_TRUE(eventually([&] { return sink.of(1) >= 50; }, discovery_limit(robot, 2)))
      << "the first commander's Alters never reached the robot";
  // the second commander starts once its strength is below the first's (a step later)
  const std::uint32_t first_strength = w1.raw()->get_qos().ownership_strength().value;
  ASSERT_TRUE(eventually([&] { return first_writer_strength(clock.now()) < first_strength; }, 2 * kOwnershipStep))
      << "the ownership strength did not fall within two of its steps";
  const long fires_before = sink.deadline_fires(robot);
  Node second("commander", contracts(), 106, clock);
  auto& w2 = second.writer<AlterCommandPubSubType>(topics::alter_command(), "alter_command");
  second.start();
  std::thread t2 = commander_loop(w2, 2, run2, clock);
  ASSERT_TRUE(eventually([&] { return w2.matched() > 0; }, discovery_limit(robot, 2)))
      << "the second commander never matched the robot";
  ASSERT_TRUE(eventually([&] { return count(robot, alarm_kind::kSecondWriter) > 0; }, discovery_limit(robot, 2)))
      << "no second_writer alarm at the robot";
  // while the first lives, as many more of its Alters again, none of the second's
  const long first_then = sink.of(1);
  ASSERT_TRUE(eventually([&] { return sink.of(1) >= first_then + 100; }, discovery_limit(robot, 2)));
  // DDS hands an exclusively owned stream to the next writer when its owner misses the deadline,
  // and a busy machine can hold the first commander's (normal priority) thread that long: the
  // second is obeyed then, and only then
  const long fires = sink.deadline_fires(robot) - fires_before;
  if (fires == 0)
    EXPECT_EQ(sink.of(2), 0) << "the robot took a second commander's Alters while the first was alive and on time";
  else
    std::cout << "the first commander missed its deadline " << fires << " time(s) beside the second; the second's "
              << sink.of(2) << " Alter(s) taken then\n";
  // the first dies: its lease runs out and the second owns the stream
  run1 = false;
  t1.join();
  first.reset();
  EXPECT_TRUE(eventually([&] { return sink.of(2) > 10; }, discovery_limit(robot, 2)))
      << "the second commander never took over once the first was gone";
  run2 = false;
  t2.join();
}

// A secured robot takes Alters from the commander's identity only: not from a participant
// without a certificate, not from one whose certificate another CA signed (refused and
// alarmed at the robot), and an identity whose permissions lack the Alter topic cannot even
// create the writer.
TEST(Security, OnlyTheCommandersIdentityMovesTheRobot) {
  const std::string cell = security_dir("cell"), foreign = security_dir("foreign");
  SteadyClock clock;
  set_security_dir(cell);
  Node robot("robot", contracts(), 107, clock);
  AlterSink sink;
  sink.listen(robot);
  robot.start();
  // no certificate at all (started first: were it heard, ownership would even prefer it)
  set_security_dir("");
  Node bare("commander", contracts(), 107, clock);
  auto& w_bare = bare.writer<AlterCommandPubSubType>(topics::alter_command(), "alter_command");
  bare.start();
  // a certificate and permissions of another CA
  set_security_dir(foreign);
  Node stranger("commander", contracts(), 107, clock);
  auto& w_stranger = stranger.writer<AlterCommandPubSubType>(topics::alter_command(), "alter_command");
  stranger.start();
  // the tracker's identity may not publish Alters: refused at once, locally
  set_security_dir(cell);
  {
    Node tracker("tracker", contracts(), 107, clock);
    EXPECT_THROW(tracker.writer<AlterCommandPubSubType>(topics::alter_command(), "alter_command"), std::exception);
  }
  std::atomic<bool> run{true};
  std::thread t_bare = commander_loop(w_bare, 3, run, clock);
  std::thread t_stranger = commander_loop(w_stranger, 4, run, clock);
  // the real commander, last and so the weakest: its Alters arriving shows the robot listens
  Node commander("commander", contracts(), 107, clock);
  auto& w = commander.writer<AlterCommandPubSubType>(topics::alter_command(), "alter_command");
  commander.start();
  std::thread t_ok = commander_loop(w, 5, run, clock);
  const TimeNs limit = discovery_limit(robot, 10);  // PKI-DH handshakes and key exchange
  const bool heard = eventually([&] { return sink.of(5) >= 100; }, limit);
  const bool refused = eventually([&] { return count(robot, alarm_kind::kUnauthorizedParticipant) > 0; }, limit);
  run = false;
  t_bare.join();
  t_stranger.join();
  t_ok.join();
  set_security_dir("");
  ASSERT_TRUE(heard) << "the secured commander's Alters never reached the secured robot";
  EXPECT_EQ(sink.of(3), 0) << "a participant without a certificate moved the robot";
  EXPECT_EQ(sink.of(4), 0) << "a participant of another CA moved the robot";
  EXPECT_EQ(w_bare.matched(), 0);
  EXPECT_EQ(w_stranger.matched(), 0);
  EXPECT_TRUE(refused) << "the robot never alarmed the foreign participant's failed authentication";
}
