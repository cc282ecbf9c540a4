// manyeyes: the many-eyed workcell's command-line program. One file per subcommand
// (verb_*.cpp), each registering its options; this file only dispatches.
#include <cstdlib>
#include <iostream>

#include <CLI/CLI.hpp>
#include <fastdds/dds/log/Log.hpp>

#include "common.hpp"
#include "manyeyes/dds/contracts.hpp"
#include "manyeyes/errors.hpp"
#include "manyeyes/storage/mcap.hpp"

int main(int argc, char** argv) {
  using namespace manyeyes::cli;
  // Fast DDS warnings include a line per unmatched proxy at every shutdown; errors only
  // unless asked (MANYEYES_DDS_WARNINGS=1), as our own listeners report the QoS events.
  eprosima::fastdds::dds::Log::SetVerbosity(std::getenv("MANYEYES_DDS_WARNINGS") ? eprosima::fastdds::dds::Log::Warning
                                                                                 : eprosima::fastdds::dds::Log::Error);
  CLI::App app{"manyeyes: a camera-networked robot workcell over Fast DDS"};
  app.require_subcommand(1);
  Common common;
  const Verb verbs[] = {add_demo(app, common),       add_run(app, common),      add_calibrate(app, common),
                        add_collage(app, common),    add_alarms(app, common),   add_timing(app, common),
                        add_experiment(app, common), add_snapshot(app, common), add_contracts(app, common),
                        add_bench(app, common),      add_record(app, common),   add_info(app, common),
                        add_replay(app, common),     add_security(app, common), add_bridge(app, common),
                        add_export(app, common),     add_report(app, common)};
  CLI11_PARSE(app, argc, argv);
  try {
    // before the verb's first participant
    manyeyes::dds::set_transport(common.transport == "udp" ? manyeyes::dds::Transport::kUdp
                                                           : manyeyes::dds::Transport::kLocal);
    for (const auto& v : verbs)
      if (v.app->parsed()) return v.run(common);
  } catch (const manyeyes::storage::McapError& e) {
    std::cerr << "manyeyes: error: " << e.what() << "\n";
    return 2;
  } catch (const manyeyes::InputError& e) {
    std::cerr << "manyeyes: error: " << e.what() << "\n";
    return 2;
  } catch (const std::exception& e) {
    std::cerr << "manyeyes: error: " << e.what() << "\n";
    return 1;
  }
  return 0;
}
