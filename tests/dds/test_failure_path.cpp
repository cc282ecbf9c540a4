// The one failure path on real Fast DDS (System::run_guarded, as in the discrete-event
// executor: tests/unit/test_systems.cpp): a commander whose handler throws goes silent and the
// robot's supervisor stops the tool at the Alter stream's lease; a robot whose handler throws
// goes to fault.
#include <gtest/gtest.h>

#include <thread>

#include "commander_system.hpp"
#include "controller_system.hpp"
#include "manyeyes/cell_config.hpp"
#include "manyeyes/dds/robot_limits.hpp"
#include "manyeyes/runtime/dds_executor.hpp"
#include "manyeyes/systems/ports.hpp"

using namespace manyeyes;

namespace {

const manyeyes::dds::ContractSet& contracts() {
  static const manyeyes::dds::ContractSet set =
      manyeyes::dds::ContractSet::load(std::string(MANYEYES_SOURCE_DIR) + "/qos/manyeyes_profiles.xml");
  return set;
}

std::string robot_state(runtime::SystemNode& robot) {
  return robot.report()["component"]["supervisor"]["state"].get<std::string>();
}

template <class F>
bool within(Clock& clock, TimeNs bound, F f) {
  const TimeNs until = clock.now() + bound;
  while (!f() && clock.now() < until) std::this_thread::sleep_for(std::chrono::milliseconds(5));
  return f();
}

}  // namespace

TEST(FailurePath, OnTheBusAThrowingCommanderGoesSilentAndTheRobotStopsAndAThrowingRobotFaults) {
  const CellConfig c = load_cell_config(std::string(MANYEYES_SOURCE_DIR) + "/tests/data/small_cell.yaml");
  SteadyClock clock;
  const SupervisorTiming st = manyeyes::dds::supervisor_timing(contracts(), c.robot, c.source_file, false);
  ControllerSystem robot(c, controller_timing(contracts(), c), st, false, clock.now(), 1, {},
                         contracts().role(ports::kSupervisorStatus.role).period());
  CommanderSystem commander(c.commander, lunge_timing(contracts(), c), c.table_height_m,
                            track_acceptance(contracts(), c));
  runtime::SystemNode robot_node(robot, contracts(), 191, clock);
  runtime::SystemNode commander_node(commander, contracts(), 191, clock);
  robot_node.start();
  commander_node.start();
  // every bound from the contracts: discovery within the participant lease, then every input
  // fresh for resume_after; the stop within the Alter lease, the blend and Δf, the lease again
  // for what a loaded machine adds
  const TimeNs lease = robot_node.node().participant_lease();
  ASSERT_TRUE(within(clock, lease + st.resume_after + st.alter_deadline, [&] { return robot_state(robot_node) == "running"; }))
      << "the robot did not run with the commander's Alters: " << robot_node.report()["component"]["supervisor"].dump();
  commander_node.inject_fault("alter");
  const TimeNs stop = st.alter_deadline + st.dc + 2 * st.stop_t_acc + st.motion_lag_max;
  const bool held = within(clock, stop + lease, [&] { return robot_state(robot_node) == "holding"; });
  const auto commander_report = commander_node.report();
  EXPECT_TRUE(held) << "the robot ran on after the commander failed: "
                    << robot_node.report()["component"]["supervisor"].dump();
  EXPECT_FALSE(commander_report["component"]["failed"].is_null()) << commander_report["component"].dump();
  EXPECT_EQ(commander_report["handler_failures"].get<long>(), 1);
  robot_node.inject_fault("supervisor");
  EXPECT_TRUE(within(clock, lease, [&] { return robot_state(robot_node) == "fault"; }))
      << robot_node.report()["component"]["supervisor"].dump();
  commander_node.stop();
  robot_node.stop();
  EXPECT_NE(robot.supervisor().cause().find("a fault injected into supervisor"), std::string::npos)
      << robot.supervisor().cause();
}
