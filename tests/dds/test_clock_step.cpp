// A step of the synchronised clock on real Fast DDS and real threads: the robot's periodic
// tasks, its Δc supervisor among them, wait on the monotonic clock, so a step back of one
// second never stalls them; the step is alarmed with its size, and the robot is told.
#include <gtest/gtest.h>

#include <thread>

#include "controller_system.hpp"
#include "manyeyes/cell_config.hpp"
#include "manyeyes/dds/robot_limits.hpp"
#include "manyeyes/runtime/dds_executor.hpp"
#include "manyeyes/systems/ports.hpp"

using namespace manyeyes;

namespace {

const manyeyes::dds::ContractSet& contracts() {
  static const manyeyes::dds::ContractSet set = manyeyes::dds::ContractSet::load(std::string(MANYEYES_SOURCE_DIR) + "/qos/manyeyes_profiles.xml");
  return set;
}

long task_ticks(runtime::SystemNode& n, const std::string& task) {
  const auto report = n.node().report();
  for (const auto& t : report["tasks"])
    if (t["name"] == task) return t["ticks"].get<long>();
  return -1;
}

// Looked at every 2 ms until it holds or `bound` has passed, on the monotonic clock (the test
// steps the other).
template <class F>
bool within(Clock& clock, TimeNs bound, F f) {
  const TimeNs until = clock.monotonic() + bound;
  while (!f() && clock.monotonic() < until) std::this_thread::sleep_for(std::chrono::milliseconds(2));
  return f();
}

}  // namespace

TEST(ClockStep, TheRobotsSupervisorTicksOnThroughAStepBackOfOneSecondAndTheStepIsAlarmed) {
  const CellConfig c = load_cell_config(std::string(MANYEYES_SOURCE_DIR) + "/tests/data/small_cell.yaml");
  SteadyClock clock;
  const TimeNs dc = contracts().role(ports::kAlterCommand.role).period();  // Δc: the supervisor's period
  ControllerSystem robot(c, controller_timing(contracts(), c),
                         manyeyes::dds::supervisor_timing(contracts(), c.robot, c.source_file, false), false, clock.now(), 1,
                         contracts().reactions(), contracts().role(ports::kSupervisorStatus.role).period());
  runtime::SystemNode node(robot, contracts(), 190, clock);
  node.start();
  const TimeNs lease = node.node().participant_lease();
  ASSERT_TRUE(within(clock, lease, [&] { return task_ticks(node, "supervisor") >= 10; }))
      << "the supervisor's task did not tick 10 times within the participant lease";
  const long before = task_ticks(node, "supervisor"), cycles_before = task_ticks(node, "joint_state");
  constexpr TimeNs kStep = -kNsPerSec;
  clock.inject_step(kStep);
  // 25 more of its periods within half the step: a task held until the clock caught up again
  // would tick none of them for the whole second
  const bool ticked_on = within(clock, -kStep / 2, [&] { return task_ticks(node, "supervisor") >= before + 25; });
  const long after = task_ticks(node, "supervisor"), cycles_after = task_ticks(node, "joint_state");
  const auto alarms = node.node().report()["alarms"];
  node.stop();
  EXPECT_TRUE(ticked_on) << "the supervisor ticked " << after - before << " times in the " << ns_to_ms(-kStep / 2)
                         << " ms after the step (Δc " << ns_to_ms(dc) << " ms)";
  EXPECT_GT(cycles_after, cycles_before) << "the controller's joint_state cycle stalled";
  EXPECT_EQ(clock.steps().count, 1u);
  EXPECT_NEAR(static_cast<double>(clock.steps().last), static_cast<double>(kStep), 1e6);
  ASSERT_TRUE(alarms.contains(manyeyes::dds::alarm_kind::kClockStep.name)) << alarms.dump();
  EXPECT_EQ(alarms[manyeyes::dds::alarm_kind::kClockStep.name].get<long>(), 1);
  // the robot was told, and took the step's declared reaction
  const auto taken = robot.typed_report().reactions;
  EXPECT_EQ(taken.count("hold clock_step"), 1u) << "the robot did not take clock_step's reaction";
}
