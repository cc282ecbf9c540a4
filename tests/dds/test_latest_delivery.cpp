// Delivery::latest on real Fast DDS in one process (intraprocess delivery, as in the
// in-process cell): a writer is never held up by the reading system's lock, and the system
// handles the newest message once the lock is free.
#include <gtest/gtest.h>

#include <condition_variable>
#include <mutex>
#include <thread>
#include <vector>

#include "JointStatePubSubTypes.h"
#include "manyeyes/dds/node.hpp"
#include "manyeyes/runtime/dds_executor.hpp"
#include "manyeyes/systems/ports.hpp"
#include "manyeyes/systems/system.hpp"

using namespace manyeyes;

namespace {

const manyeyes::dds::ContractSet& contracts() {
  static const manyeyes::dds::ContractSet set =
      manyeyes::dds::ContractSet::load(std::string(MANYEYES_SOURCE_DIR) + "/qos/manyeyes_profiles.xml");
  return set;
}

// A system whose first tick holds its lock until the test lets it go (a capture that takes
// long), with the joint state as its latest input.
class SlowReader final : public systems::System {
 public:
  SlowReader() : System("slow_reader") {
    declare_input(
        ports::kJointState, 0,
        [this](const JointState& js, const systems::Receipt&) {
          std::lock_guard<std::mutex> lock(m);
          handled.push_back(js.stamp_ns());
          cv.notify_all();
        },
        systems::Delivery::latest());
    declare_periodic("tick", 10 * kNsPerMs, [this](TimeNs) {
      std::unique_lock<std::mutex> lock(m);
      if (ticked) return;
      ticked = true;
      cv.notify_all();
      cv.wait(lock, [this] { return released; });
    });
  }
  std::mutex m;
  std::condition_variable cv;
  bool ticked = false, released = false;
  std::vector<unsigned long long> handled;
};

template <class F>
bool within(std::unique_lock<std::mutex>& lock, std::condition_variable& cv, TimeNs bound, F f) {
  return cv.wait_for(lock, std::chrono::nanoseconds(bound), f);
}

// For a condition nothing signals (a match, an endpoint's count): looked at every 5 ms until
// it holds or `bound` has passed; the bound is the caller's, from the contracts.
template <class F>
bool polled_within(Clock& clock, TimeNs bound, F f) {
  const TimeNs until = clock.now() + bound;
  while (!f() && clock.now() < until) std::this_thread::sleep_for(std::chrono::milliseconds(5));
  return f();
}

}  // namespace

TEST(LatestDelivery, AWriterIsNotHeldByTheReadersLockAndTheNewestIsHandled) {
  SteadyClock clock;
  SlowReader sys;
  runtime::SystemNode reader(sys, contracts(), 108, clock);
  manyeyes::dds::Node robot("robot", contracts(), 108, clock);
  auto& w = robot.writer<JointStatePubSubType>(ports::kJointState.topic(0), "joint_state");
  robot.start();
  reader.start();
  // every bound from the contracts: the participant lease for discovery and a match
  const TimeNs lease = robot.participant_lease();
  {
    std::unique_lock<std::mutex> lock(sys.m);
    ASSERT_TRUE(within(lock, sys.cv, lease, [&] { return sys.ticked; })) << "the reader's first tick did not come";
  }
  ASSERT_TRUE(polled_within(clock, lease, [&] { return w.matched() > 0; }))
      << "the joint-state writer did not match the reader within the participant lease";
  // three joint states while the reader's tick holds its lock: each write returns (a writer
  // that waited for the lock would wait until `released`, which comes only after the writes)
  std::mutex done_m;
  std::condition_variable done_cv;
  int written = 0;
  std::thread writer([&] {
    for (unsigned long long k = 1; k <= 3; ++k) {
      JointState js;
      js.stamp_ns(k);
      w.write(js);
      std::lock_guard<std::mutex> lock(done_m);
      ++written;
      done_cv.notify_all();
    }
  });
  bool all_written = false;
  {
    std::unique_lock<std::mutex> lock(done_m);
    all_written = done_cv.wait_for(lock, std::chrono::nanoseconds(lease), [&] { return written == 3; });
  }
  // the reader received them all before its tick let go (its endpoint's own count, from the
  // node: the system's report would wait for the held lock)
  auto received = [&] {
    const auto report = reader.node().report();
    for (const auto& e : report["endpoints"])
      if (e["topic"] == ports::kJointState.topic(0)) return e["samples"].get<long>();
    return 0L;
  };
  const bool all_received = all_written && polled_within(clock, lease, [&] { return received() >= 3; });
  bool handled_while_held = false;
  {
    std::lock_guard<std::mutex> lock(sys.m);
    handled_while_held = !sys.handled.empty();  // the tick held the system's lock all along
    sys.released = true;
  }
  sys.cv.notify_all();
  writer.join();
  ASSERT_TRUE(all_written) << "a joint-state write waited for the reading system's lock";
  ASSERT_TRUE(all_received) << "the reader did not receive the three joint states within the participant lease";
  ASSERT_EQ(received(), 3);
  EXPECT_FALSE(handled_while_held) << "a joint state was handled while the system's tick held its lock";
  {
    std::unique_lock<std::mutex> lock(sys.m);
    ASSERT_TRUE(within(lock, sys.cv, lease, [&] { return !sys.handled.empty(); }))
        << "the newest joint state was not handled after the tick let go of the lock";
    EXPECT_EQ(sys.handled, std::vector<unsigned long long>{3}) << "only the newest, once";
  }
  const auto r = reader.report();
  EXPECT_EQ(r["inputs_superseded"][ports::kJointState.topic(0)].get<long>(), 2);
  reader.stop();
  robot.stop();
}
