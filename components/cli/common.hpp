#pragma once
// What every subcommand of the command line shares: the common options, the cell-state
// options, signals, number formatting, and the subcommands' registration (one file each, as
// rosbag2's verbs: each registers its options and returns what runs it).
#include <atomic>
#include <functional>
#include <string>
#include <vector>

#include <CLI/CLI.hpp>
#include <nlohmann/json.hpp>

#include "manyeyes/dds/contracts.hpp"
#include "procedures.hpp"

namespace manyeyes::cli {

struct Common {
  std::string config = "config/cell.yaml";
  std::string qos = "qos/manyeyes_profiles.xml";
  int domain = 0;
  std::string out;
  std::string json;
  std::string calibration = "var/calibration";
  std::string collage = "var/collage";
  std::string pipeline_config;      // demo: the config the pipeline components get ("" = --config)
  std::string transport = "local";  // local (shared memory where it can) or udp (a host of several)
  std::string secure;               // --secure DIR: DDS Security from `manyeyes security init DIR` ("" = off)
  int bridge_port = -1;             // demo --bridge PORT: a Foxglove bridge beside the cell (-1: none)
  std::string clock_step;           // demo --step-clock SECONDS:MS: every process's clock steps then ("" = none)
};

// A clock step's SECONDS:MS (SECONDS >= 0 after the run's t = 0, |MS| from 10 to 60000), or
// InputError naming `option`, the value and that range.
std::pair<double, double> parse_clock_step(const std::string& value, const std::string& option);

// --secure DIR, on the commands that join a locked-down cell (run, demo, record, alarms).
void add_secure(CLI::App* app, std::string& dir);
// Applies --secure (before the command's first participant); checks the directory exists.
void apply_secure(const std::string& dir);

// --transport local|udp, on every command that joins a cell.
void add_transport(CLI::App* app, std::string& transport);

// A subcommand: its parsed app and what runs it (the exit status).
struct Verb {
  CLI::App* app = nullptr;
  std::function<int(const Common&)> run;
};

Verb add_demo(CLI::App& app, Common& c);
Verb add_run(CLI::App& app, Common& c);
Verb add_calibrate(CLI::App& app, Common& c);
Verb add_collage(CLI::App& app, Common& c);
Verb add_alarms(CLI::App& app, Common& c);
Verb add_timing(CLI::App& app, Common& c);
Verb add_experiment(CLI::App& app, Common& c);
Verb add_snapshot(CLI::App& app, Common& c);
Verb add_contracts(CLI::App& app, Common& c);
Verb add_bench(CLI::App& app, Common& c);
Verb add_record(CLI::App& app, Common& c);
Verb add_info(CLI::App& app, Common& c);
Verb add_replay(CLI::App& app, Common& c);
Verb add_security(CLI::App& app, Common& c);
Verb add_bridge(CLI::App& app, Common& c);
Verb add_export(CLI::App& app, Common& c);
Verb add_report(CLI::App& app, Common& c);
// `bench security`: the cell of processes unsecured, then secured, `seconds` each; hop
// latencies and component CPU side by side (docs/performance.md).
int bench_security_verb(const Common& c, double seconds);
// `bench latency`: the live cell's capture-to-command stages against their floors (bench_latency.cpp).
int bench_latency_verb(const Common& c, double seconds);
// `manyeyes bench frames`: the camera frames' copies and way to the builder, in one process and in two
int bench_frames_verb(const Common& c, double seconds);

extern std::atomic<bool> g_stop;  // Ctrl-C or SIGTERM (install_signals)
extern volatile bool g_stop_flag;
void install_signals();
void add_cell_state(CLI::App* app, Common& c);
void add_common(CLI::App* app, Common& c, bool with_config = true);
std::string default_run_dir();
std::vector<int> parse_ids(const std::string& s);
void sleep_s(double s);
std::string fixed1(double v);
std::string num(const nlohmann::json& v, int digits);
std::string fmt1(const nlohmann::json& v, const char* unit);
// The figures of `manyeyes run`: per component, its endpoints, tasks and alarms.
void print_components(const nlohmann::json& report, std::ostream& o);
void print_calibration(const nlohmann::json& r, std::ostream& o);
void print_collage(const nlohmann::json& r, std::ostream& o);
// A cell without its measured state gets it first, as a real one would: `manyeyes calibrate`
// when there is no calibration, `manyeyes collage` when there is no collage. Their reports.
nlohmann::json ensure_cell_state(const Common& c, const dds::ContractSet& contracts);
// The calibrate and collage procedures' options from the command line's.
SetupOptions setup_options(const Common& c, const dds::ContractSet& contracts, bool external);
// The path of this executable (component processes are spawned from it).
std::string self_path();

}  // namespace manyeyes::cli
