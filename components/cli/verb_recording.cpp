// `manyeyes record`, `manyeyes info` and `manyeyes replay`: recordings (docs/recording.md).
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <CLI/CLI.hpp>
#include <atomic>
#include <chrono>
#include <cmath>
#include <condition_variable>
#include <csignal>
#include <ctime>
#include <filesystem>
#include <fstream>
#include <iomanip>
#include <iostream>
#include <optional>
#include <thread>

#include <fastdds/dds/log/Log.hpp>

#include "OccupancyMapPubSubTypes.h"
#include "bench.hpp"
#include "catch_experiment.hpp"
#include "common.hpp"
#include "evaluator.hpp"
#include "live_trial.hpp"
#include "manyeyes/assembly/cell.hpp"
#include "manyeyes/dds/contracts.hpp"
#include "manyeyes/dds/conversions.hpp"
#include "manyeyes/dds/topics.hpp"
#include "manyeyes/json_out.hpp"
#include "manyeyes/storage/mcap.hpp"
#include "procedures.hpp"
#include "recording_commands.hpp"
#include "timing_command.hpp"

namespace fs = std::filesystem;

namespace manyeyes::cli {

Verb add_record(CLI::App& app, Common& common) {
  auto rec_ptr = std::make_shared<RecordCommand>();
  auto& rec = *rec_ptr;
  auto* record = app.add_subcommand("record", "record workcell topics to an MCAP file (or --recover one)");
  record->add_option("--config", rec.config, "cell configuration (YAML): which cameras exist")
      ->default_val("config/cell.yaml");
  record->add_option("--qos", rec.qos, "timing contracts")->default_val("qos/manyeyes_profiles.xml");
  record->add_option("--domain", rec.domain, "DDS domain id")->check(CLI::Range(0, 232));
  add_transport(record, common.transport);
  record->add_option("--out", rec.out, "the MCAP file to write (default runs/<date-time>.mcap)");
  record->add_option("--topics", rec.topics, "topics or roles to record (default: every workcell topic)")
      ->delimiter(',');
  record->add_option("--duration", rec.duration, "stop after this many seconds");
  record->add_option("--zstd-level", rec.zstd_level, "chunk compression level (1 is fast; 9 for small test data)")
      ->check(CLI::Range(1, 19));
  record->add_option("--recover", rec.recover, "rebuild the summary of a file whose recorder was killed, into --out");
  record->add_option("--json", rec.json, "write the figures here");
  add_secure(record, common.secure);
  return {record, [rec_ptr](const Common& c) {
            apply_secure(c.secure);
            install_signals();
            return cmd_record(*rec_ptr, g_stop_flag);
          }};
}

Verb add_info(CLI::App& app, Common& common) {
  auto info_file = std::make_shared<std::string>();
  auto* info = app.add_subcommand("info", "summarise and check a recording: topics, types, counts, rates, QoS, gaps");
  info->add_option("file", *info_file, "the MCAP file")->required();
  info->add_option("--json", common.json, "write the summary here");
  return {info, [info_file](const Common& c) { return cmd_info(*info_file, c.json); }};
}

Verb add_replay(CLI::App& app, Common& common) {
  auto rep_ptr = std::make_shared<ReplayCommand>();
  auto& rep = *rep_ptr;
  auto* replay =
      app.add_subcommand("replay", "republish a recording on its topics with its recorded contracts and timing");
  replay->add_option("file", rep.file, "the MCAP file")->required();
  replay->add_option("--qos", rep.qos, "timing contracts")->default_val("qos/manyeyes_profiles.xml");
  replay->add_option("--domain", rep.domain, "DDS domain id")->check(CLI::Range(0, 232));
  add_transport(replay, common.transport);
  replay->add_option("--rate", rep.rate, "playback speed factor (2 = twice as fast)")->default_val(1.0);
  replay->add_option("--start", rep.start, "skip this many seconds of the recording")->default_val(0.0);
  replay->add_flag("--loop", rep.loop, "start again at the end, until Ctrl-C");
  replay->add_flag("--as-recorded", rep.as_recorded,
                   "send payloads byte for byte, without moving their stamps to the replay's present");
  replay
      ->add_option("--topics", rep.topics,
                   "topics or roles to replay (default: all recorded but the alarms and alter_command, which "
                   "would move a live robot: name it to replay it)")
      ->delimiter(',');
  replay->add_flag("--stepped", rep.stepped,
                   "no DDS: drive the pipeline's logic from the recording on a simulated clock (deterministic)");
  replay->add_option("--config", rep.config, "stepped: the recorded cell's configuration")->capture_default_str();
  replay->add_option("--backgrounds", rep.backgrounds,
                     "stepped: the directory with the recorded cell's background_<id>.png");
  replay->add_option("--json", rep.json, "write the figures (stepped: every output) here");
  return {replay, [rep_ptr](const Common&) {
            install_signals();
            return cmd_replay(*rep_ptr, g_stop_flag);
          }};
}

}  // namespace manyeyes::cli
