// The manyeyes program as a user runs it: exit codes, messages, and whole runs across
// several processes over real Fast DDS (each test its own domain id).
#include <gtest/gtest.h>

#include <chrono>
#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <map>
#include <nlohmann/json.hpp>

#include <opencv2/imgproc.hpp>
#include <opencv2/videoio.hpp>
#include <sstream>
#include <thread>
#include <utility>

#include "CameraFramePubSubTypes.h"
#include "JointStatePubSubTypes.h"
#include "ObjectDetectionsPubSubTypes.h"
#include "SimTruthPubSubTypes.h"
#include "TrackedObjectPubSubTypes.h"
#include "manyeyes/cell_config.hpp"
#include "manyeyes/dds/alarm_book.hpp"
#include "manyeyes/dds/contracts.hpp"
#include "manyeyes/storage/mcap.hpp"
#include "support/cli.hpp"
#include "support/recordings.hpp"

namespace fs = std::filesystem;
using namespace manyeyes_test;

namespace {

void expect_rate(const nlohmann::json& report, const std::string& topic, double hz) {
  ASSERT_TRUE(report["topics"].contains(topic)) << topic;
  EXPECT_NEAR(report["topics"][topic]["rate_hz"].get<double>(), hz, 0.1 * hz) << topic;
}

}  // namespace

TEST(Cli, EveryCommandHasHelp) {
  for (const std::string cmd :
       {"", "demo", "run", "alarms", "contracts", "calibrate", "collage", "timing", "experiment", "snapshot", "bench",
        "record", "info", "replay", "security", "bridge", "export", "report"}) {
    const auto r = run_cli(cmd + " --help", "help");
    EXPECT_EQ(r.code, 0) << cmd;
    EXPECT_NE(r.out.find("Usage"), std::string::npos) << cmd << ": " << r.out;
  }
}

TEST(Cli, ABadConfigGivesAClearErrorAndNonZeroExit) {
  const auto bad = write("bad_cell2.yaml",
                         "cameras:\n  - {id: 0, position_m: [2, 0, 2.5], look_at_m: [0.8, 0, 0.1]}\n"
                         "occupancy: {voxel_m: 0.0001, min_cameras: 1}\n");
  const auto r = run_cli("run world --duration 1 --domain 130 --qos " + kQos + " --config " + bad, "badcfg");
  EXPECT_EQ(r.code, 2);
  EXPECT_NE(r.err.find(bad), std::string::npos) << r.err;
  EXPECT_NE(r.err.find("occupancy.voxel_m"), std::string::npos) << r.err;
  EXPECT_NE(r.err.find("must be in [0.002, 0.5]"), std::string::npos) << r.err;
  const auto missing =
      run_cli("run world --duration 1 --domain 130 --qos " + kQos + " --config /nonexistent.yaml", "nocfg");
  EXPECT_EQ(missing.code, 2);
  EXPECT_NE(missing.err.find("/nonexistent.yaml"), std::string::npos) << missing.err;
}

TEST(Cli, AContractThatCannotHoldIsRefusedAtStartUp) {
  std::string xml = read(kQos);
  const std::string from = "<deadline><period><sec>0</sec><nanosec>60000000</nanosec></period></deadline>";
  const auto at = xml.find(from, xml.find("profile_name=\"tracked_object.reader\""));
  ASSERT_NE(at, std::string::npos);
  xml.replace(at, from.size(), "<deadline><period><sec>0</sec><nanosec>45000000</nanosec></period></deadline>");
  const auto bad = write("tighter.xml", xml);
  const auto r = run_cli("run tracker --duration 1 --domain 131 --config " + kConfig + " --qos " + bad, "badqos");
  EXPECT_EQ(r.code, 2);
  EXPECT_NE(r.err.find("tracked_object.reader: deadline"), std::string::npos) << r.err;
  EXPECT_NE(r.err.find("45 ms"), std::string::npos) << r.err;
  const auto check = run_cli("contracts --qos " + bad, "contracts_bad");
  EXPECT_EQ(check.code, 1);
  EXPECT_NE(check.err.find("tighter than the 60 ms"), std::string::npos) << check.err;
}

TEST(Cli, ContractsTableAsJson) {
  const auto json = tmp("contracts.json");
  const auto r = run_cli("contracts --qos " + kQos + " --config " + kConfig + " --json " + json, "contracts");
  ASSERT_EQ(r.code, 0) << r.err;
  EXPECT_NE(r.out.find("contracts hold"), std::string::npos);
  const auto j = load_json(json);
  EXPECT_DOUBLE_EQ(j["roles"]["alter_command"]["period_ms"].get<double>(), 4.0);
  EXPECT_TRUE(j["violations"].empty());
  // every alarm kind's reaction, and the supervisor's stop bound for each input it watches
  EXPECT_EQ(j["reactions"].size(), std::size(manyeyes::dds::alarm_kind::kAll));
  EXPECT_EQ(j["reactions"]["intrusion"], "protective_stop");
  ASSERT_EQ(j["stop_bounds"].size(), 4u);  // alter_command, joint_state, tracked_object, protective_field
  for (const auto& b : j["stop_bounds"]) {
    EXPECT_DOUBLE_EQ(b["bound_ms"].get<double>(), b["lease_ms"].get<double>() + b["tick_ms"].get<double>() +
                                                      b["blend_ms"].get<double>() +
                                                      b["motion_lag_max_ms"].get<double>())
        << b.dump();
    EXPECT_DOUBLE_EQ(b["max_step_m"].get<double>(), 0.002);
  }
  // S_p at the arm's fastest, its terms from the contract chain: T_r = Δs + the field's budget
  // + Δc + Δf_max, T_s = 2 t_acc, v_h = 1.6 m/s
  const auto& sp = j["protective_separation"];
  const double tr = j["roles"]["camera_frame"]["period_ms"].get<double>() +
                    j["roles"]["protective_field"]["latency_budget_ms"].get<double>() + 4 + 138;
  EXPECT_NEAR(sp["reaction_ms"].get<double>(), tr, 1e-3) << sp.dump();
  EXPECT_NEAR(sp["s_h_m"].get<double>(), 1.6 * (tr + sp["stop_ms"].get<double>()) / 1e3, 1e-9) << sp.dump();
  EXPECT_NEAR(sp["total_m"].get<double>(),
              sp["s_h_m"].get<double>() + sp["s_r_m"].get<double>() + sp["s_s_m"].get<double>() +
                  sp["c_m"].get<double>() + sp["z_d_m"].get<double>() + sp["z_r_m"].get<double>(),
              1e-9);
}

// A reaction that is not one, or a kind without one, is refused when the contracts load.
TEST(Cli, ContractsRefuseAnUnknownReactionAndAKindWithoutOne) {
  std::string xml = read(kQos);
  const std::string key = "<name>manyeyes.reaction.intrusion</name><value>protective_stop</value>";
  const auto at = xml.find(key);
  ASSERT_NE(at, std::string::npos);
  std::string bad = xml;
  bad.replace(at, key.size(), "<name>manyeyes.reaction.intrusion</name><value>ignore</value>");
  auto r = run_cli("contracts --config " + kConfig + " --qos " + write("bad_reaction.xml", bad), "bad_reaction");
  EXPECT_NE(r.code, 0);
  EXPECT_NE((r.out + r.err).find("manyeyes.reaction.intrusion"), std::string::npos) << r.out << r.err;
  EXPECT_NE((r.out + r.err).find("one of log, hold, protective_stop"), std::string::npos) << r.out << r.err;
  std::string missing = xml;
  missing.replace(at - std::string("<property>").size(),
                  std::string("<property>").size() + key.size() + std::string("</property>").size(), "");
  r = run_cli("contracts --config " + kConfig + " --qos " + write("missing_reaction.xml", missing), "missing_reaction");
  EXPECT_NE(r.code, 0);
  EXPECT_NE((r.out + r.err).find("every alarm kind declares its reaction"), std::string::npos) << r.out << r.err;
}

TEST(Cli, UnknownComponentIsRefused) {
  const auto r = run_cli("run gripper" + common(132), "unknown");
  EXPECT_EQ(r.code, 2);
  EXPECT_NE(r.err.find("gripper"), std::string::npos);
}

// A reader whose profile asks for more than the writer offers never matches; both sides raise
// incompatible_qos alarms.
TEST(Cli, AMismatchedProfileRaisesAnIncompatibleQosAlarm) {
  std::string xml = read(kQos);
  for (const std::string profile : {"camera_frame.writer", "camera_frame.reader"}) {
    const auto at = xml.find("<kind>BEST_EFFORT</kind>", xml.find("profile_name=\"" + profile + "\""));
    xml.replace(at, 24, "<kind>RELIABLE</kind>");
  }
  const auto reliable = write("reliable_frames.xml", xml);  // consistent in itself
  const auto out = tmp("incompatible");
  fs::remove_all(out);
  fs::create_directories(out);
  const std::string cam =
      kBin + " run cameras --cameras 0 --duration 5" + common(133) + " --out " + out + " --json " + out + "/cam.json";
  const std::string occ = kBin + " run occupancy --duration 4 --config " + kConfig + " --qos " + reliable +
                          " --domain 133 --out " + out + " --json " + out + "/occ.json";
  const std::string watch =
      kBin + " alarms --duration 5 --qos " + kQos + " --domain 133 --json " + out + "/alarms.json";
  const int status = std::system(("(" + watch + " > " + out + "/alarms.txt 2>/dev/null & " + cam +
                                  " > /dev/null 2>&1 & " + occ + " > " + out + "/occ.txt 2>/dev/null; wait)")
                                     .c_str());
  ASSERT_TRUE(WIFEXITED(status) && WEXITSTATUS(status) == 0);
  // `manyeyes alarms` saw them live, one line each
  const auto lines = read(out + "/alarms.txt");
  EXPECT_NE(lines.find("incompatible_qos"), std::string::npos) << lines;
  EXPECT_NE(lines.find("manyeyes/camera/0/frame"), std::string::npos) << lines;
  EXPECT_NE(lines.find("reliability"), std::string::npos) << lines;  // the detail names the policy
  bool listed = false;
  const auto seen = load_json(out + "/alarms.json");
  for (const auto& a : seen["alarms"]) listed = listed || a["kind"] == "incompatible_qos";
  EXPECT_TRUE(listed);
  // `manyeyes run` printed its figures
  EXPECT_NE(read(out + "/occ.txt").find("alarm incompatible_qos"), std::string::npos) << read(out + "/occ.txt");
  const auto occ_report = load_json(out + "/occ.json");
  const auto cam_report = load_json(out + "/cam.json");
  EXPECT_GE(occ_report["occupancy"]["alarms"].value("incompatible_qos", 0), 1) << occ_report["occupancy"]["alarms"];
  EXPECT_GE(cam_report["cameras"]["alarms"].value("incompatible_qos", 0), 1) << cam_report["cameras"]["alarms"];
}

// The acceptance run: every component (and each camera) in its own process.
// The pipeline's config lists the cameras by id only: no placement, focal length, principal
// point or distortion of the simulator reaches the occupancy builder, tracker or commander.
std::string pipeline_config_without_truth() {
  std::string text = read(kConfig), out;
  std::istringstream in(text);
  for (std::string line; std::getline(in, line);) {
    const auto at = line.find("- {id: ");
    if (at != std::string::npos && line.find("position_m") != std::string::npos)
      line = line.substr(0, at) + "- {id: " + line.substr(at + 7, line.find(',') - at - 7) + "}";
    out += line + "\n";
  }
  EXPECT_EQ(out.find("position_m"), std::string::npos);
  return write("pipeline_cell.yaml", out);
}

TEST(Cli, TheWholePipelineAcrossProcessesCatchesTheObject) {
  const auto out = tmp("multiprocess");
  fs::remove_all(out);
  const auto r = run_cli("demo --processes" + common(134) + " --pipeline-config " + pipeline_config_without_truth() +
                             " --out " + out + " --json " + out + "/r.json",
                         "multi");
  EXPECT_EQ(r.code, 0) << r.out << r.err;
  const auto j = load_json(out + "/r.json");
  EXPECT_TRUE(j["caught"].get<bool>()) << j["lunge_error_mm"];
  EXPECT_LT(j["lunge_error_mm"].get<double>(), j["catch_tolerance_mm"].get<double>());
  EXPECT_EQ(j["component_process_failures"].get<int>(), 0);
  for (int cam = 0; cam < 6; ++cam) expect_rate(j, "manyeyes/camera/" + std::to_string(cam) + "/frame", 30.0);
  expect_rate(j, "manyeyes/occupancy/detections", 30.0);
  expect_rate(j, "manyeyes/tracker/object", 25.0);
  expect_rate(j, "manyeyes/robot/alter", 250.0);
  expect_rate(j, "manyeyes/robot/joint_state", 62.5);
  // lags measured from stamps: ours is a few ms (the seed's was 151 ms); Δf near the contract's
  ASSERT_FALSE(j["lags_ms"]["processing"]["measured"].is_null());
  EXPECT_LT(j["lags_ms"]["processing"]["measured"].get<double>(), 30.0);
  EXPECT_GT(j["lags_ms"]["processing"]["measured"].get<double>(), 0.0);
  ASSERT_FALSE(j["lags_ms"]["motion"]["measured"].is_null());
  const double df = manyeyes::dds::ContractSet::load(kQos).number("alter_command", "manyeyes.motion_lag_ms");
  EXPECT_NEAR(j["lags_ms"]["motion"]["measured"].get<double>(), df, 20.0);
  EXPECT_DOUBLE_EQ(j["lags_ms"]["motion"]["model"].get<double>(), df);
  EXPECT_TRUE(fs::exists(out + "/final_map.bt"));
  EXPECT_EQ(read(out + "/final_map.bt").rfind("# Octomap OcTree binary file", 0), 0u);
  // what the occupancy builder used: every camera model from its calibration file, every
  // background from the collage, and no background anywhere else
  const auto occ = load_json(out + "/component_occupancy.json")["occupancy"]["component"];
  ASSERT_EQ(occ["cameras"].size(), 6u) << occ.dump();
  for (const auto& c : occ["cameras"]) {
    const std::string id = std::to_string(c["id"].get<int>());
    EXPECT_EQ(c["camera_info"], "calibration:" + kCalibration + "/camera_" + id + ".yaml");
    EXPECT_EQ(c["background"], kCollage + "/background_" + id + ".png");
  }
  for (const auto& f : fs::directory_iterator(out))
    EXPECT_EQ(f.path().filename().string().find("background"), std::string::npos) << f.path();
}

TEST(Cli, TheDemoCalibratesAndCollagesFirstWhenTheCellHasNeither) {
  // a quicker calibration than the default 64 positions, so the test stays short; and a
  // seventh camera looking up at the ceiling, which never sees the lamp
  std::string text = read(kConfig);
  const auto cam5 = text.find("  - {id: 5,");
  ASSERT_NE(cam5, std::string::npos);
  text.insert(text.find('\n', cam5) + 1,
              "  - {id: 6, position_m: [0.85, 0.0, 2.5], look_at_m: [0.85, 0.0, 5.0], focal_px: 520}\n");
  const auto cal = text.find("\ncalibration:");
  ASSERT_NE(cal, std::string::npos);
  text = text.substr(0, cal) +
         "\ncalibration: {grid: [3, 3, 3], frames_per_state: 3}\ncollage: {frames_per_pose: 3, positions_m: "
         "[[0.95, 0.0, 0.45], [0.55, 0.85, 0.55], [0.55, -0.85, 0.55]]}\n";
  const auto config = write("quick_cell.yaml", text);
  const auto out = tmp("fresh_cell");
  fs::remove_all(out);
  const auto r =
      run_cli("demo --config " + config + " --qos " + kQos + " --domain 145 --calibration " + out +
                  "/calibration --collage " + out + "/collage --out " + out + "/run --json " + out + "/r.json",
              "fresh_cell");
  EXPECT_EQ(r.code, 0) << r.out << r.err;
  EXPECT_NE(r.out.find("calibrating the cameras first"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("assembling it first"), std::string::npos) << r.out;
  const auto j = load_json(out + "/r.json");
  EXPECT_TRUE(j["caught"].get<bool>());
  EXPECT_EQ(j["setup"]["calibration"]["positions"].get<int>(), 27);
  EXPECT_EQ(j["setup"]["calibration"]["cameras_calibrated"].get<int>(), 6);
  // the camera that never saw the lamp fails with its reason; the others still calibrate
  const auto& up = j["setup"]["calibration"]["cameras"][6];
  EXPECT_FALSE(up["ok"].get<bool>());
  EXPECT_NE(up["reason"].get<std::string>().find("only 0 positions seen the lamp"), std::string::npos) << up;
  EXPECT_NE(r.out.find("FAILED: only 0 positions seen the lamp"), std::string::npos) << r.out;
  EXPECT_FALSE(fs::exists(out + "/calibration/camera_6.yaml"));
  EXPECT_EQ(j["setup"]["collage"]["skipped"][0]["camera"].get<int>(), 6);
  for (int cam = 0; cam < 6; ++cam) {
    EXPECT_TRUE(fs::exists(out + "/calibration/camera_" + std::to_string(cam) + ".yaml")) << cam;
    EXPECT_TRUE(fs::exists(out + "/collage/revealed_" + std::to_string(cam) + ".png")) << cam;
  }
  // a second demo finds both and goes straight to the catch
  const auto again = run_cli("demo --config " + config + " --qos " + kQos + " --domain 145 --calibration " + out +
                                 "/calibration --collage " + out + "/collage --duration 1 --out " + out + "/run2",
                             "fresh_cell2");
  EXPECT_EQ(again.out.find("first"), std::string::npos) << again.out;
}

TEST(Cli, ACorruptOrMissingCalibrationIsNamedWithItsField) {
  const auto dir = tmp("bad_calibration");
  fs::remove_all(dir);
  fs::copy(kCalibration, dir);
  std::string text = read(dir + "/camera_2.yaml");
  text.replace(text.find("camera_matrix"), 13, "camera_matrx");
  std::ofstream(dir + "/camera_2.yaml") << text;
  const auto r = run_cli("run cameras --duration 1" + without_cell_state(146) + " --calibration " + dir, "badcal");
  EXPECT_EQ(r.code, 2) << r.out << r.err;
  EXPECT_NE(r.err.find(dir + "/camera_2.yaml: camera_matrix = (missing)"), std::string::npos) << r.err;
  std::ofstream(dir + "/camera_2.yaml") << "%YAML:1.0\ncamera_id: 2\nimage_width: [unclosed\n";
  const auto s = run_cli("run cameras --duration 1" + without_cell_state(146) + " --calibration " + dir, "badcal2");
  EXPECT_EQ(s.code, 2) << s.out << s.err;
  EXPECT_NE(s.err.find(dir + "/camera_2.yaml"), std::string::npos) << s.err;
  // the collage needs a calibration
  const auto empty = tmp("no_calibration");
  fs::remove_all(empty);
  fs::create_directories(empty);
  const auto c =
      run_cli("collage" + without_cell_state(146) + " --calibration " + empty + " --collage " + empty, "nocal");
  EXPECT_NE(c.code, 0);
  EXPECT_NE(c.err.find("run `manyeyes calibrate` first"), std::string::npos) << c.err;
}

TEST(Cli, KillingACameraRaisesALivelinessAlarmWithinItsLease) {
  const auto out = tmp("killcam");
  fs::remove_all(out);
  // the demo kills camera 3 no earlier than 2.5 s, and only once its frames have reached the
  // occupancy builder (a set fused from every camera): there is a lease to expire
  const auto r = run_cli(
      "demo --processes --kill-camera 3@2.5" + common(135) + " --out " + out + " --json " + out + "/r.json", "killcam");
  const auto j = load_json(out + "/r.json");
  ASSERT_TRUE(j.contains("fault")) << r.out << r.err;
  const auto& f = j["fault"];
  ASSERT_FALSE(f.contains("not_injected")) << f["not_injected"] << "\n" << r.out;
  EXPECT_GT(f["frames_before_kill"].get<long>(), 0);
  ASSERT_FALSE(f["liveliness_alarm_after_ms"].is_null())
      << "no writer_not_alive alarm after the kill, in the " << f["seconds_after"] << " s the run went on\n"
      << r.out;
  // within the lease, plus one frame period for the listener's event to be stamped
  const auto contracts = manyeyes::dds::ContractSet::load(kQos);
  const double frame_period_ms = manyeyes::ns_to_ms(contracts.role("camera_frame").period());
  EXPECT_LE(f["liveliness_alarm_after_ms"].get<double>(), f["lease_ms"].get<double>() + frame_period_ms);
  EXPECT_GE(j["alarms"].value("writer_not_alive", 0), 1);
  // the rest keeps running: detections continue at the frame rate and nothing else died
  EXPECT_GT(f["detections_after"].get<double>(), 0.8 * 1000.0 / frame_period_ms * f["seconds_after"].get<double>());
  EXPECT_EQ(j["component_process_failures"].get<int>(), 0);
  clean_shm();
}

// A pipeline component killed while the robot follows: the robot's supervisor sees its input go
// stale and brings the tool to rest itself, within the bound the contracts give (manyeyes
// contracts prints it), never stepping more than d.
class KillComponent : public ::testing::TestWithParam<std::pair<const char*, int>> {
 protected:
  // a SIGKILLed process leaves its shared-memory files: removed once nothing maps them
  void TearDown() override { clean_shm(); }
};

TEST_P(KillComponent, TheSupervisorBringsTheToolToRestWithinTheBound) {
  const auto [name, domain] = GetParam();
  const auto out = tmp(std::string("kill_") + name);
  fs::remove_all(out);
  // killed at 1.5 s at the earliest, and only once its output has been seen and the tool moves
  const auto r = run_cli("demo --processes --kill " + std::string(name) + "@1.5" + common(domain) + " --out " + out +
                             " --json " + out + "/r.json",
                         std::string("kill_") + name);
  const auto j = load_json(out + "/r.json");
  ASSERT_TRUE(j.contains("safety") && j["safety"].contains("stale_stop")) << r.out << r.err;
  const auto& s = j["safety"]["stale_stop"];
  ASSERT_FALSE(s.contains("not_injected")) << s["not_injected"] << "\n" << r.out;
  ASSERT_TRUE(s["moving_at_kill"].get<bool>()) << "the tool was already at rest when " << name << " was killed\n"
                                               << s.dump(1);
  ASSERT_TRUE(s["supervisor_stopped"].get<bool>()) << "the supervisor never left running after the kill\n"
                                                   << s.dump(1) << "\n"
                                                   << r.out;
  EXPECT_LE(s["at_rest_after_ms"].get<double>(), s["bound_ms"].get<double>()) << s.dump(1);
  EXPECT_LE(s["max_step_m"].get<double>(), s["d_m"].get<double>() * (1 + 1e-9)) << s.dump(1);
  // after the stop began the goal moved only by the stop: at most t_acc v_max (Paul's case 3)
  const auto contracts = manyeyes::dds::ContractSet::load(kQos);
  const auto cell = manyeyes::load_cell_config(kConfig);
  const double v_max =
      std::sqrt(3.0) * s["d_m"].get<double>() / manyeyes::ns_to_s(contracts.role("alter_command").period());
  ASSERT_FALSE(s["goal_moved_after_stop_m"].is_null()) << s.dump(1);
  EXPECT_LE(s["goal_moved_after_stop_m"].get<double>(), v_max * cell.robot.stop_t_acc_ms / 1e3 + 1e-6) << s.dump(1);
  EXPECT_TRUE(s["within_bound"].get<bool>()) << s.dump(1);
}

// A commander restarted while the robot follows: the robot stops the tool at the old one's
// lease, takes the new one up once its Alters have been fresh for resume_after (Alter counts are
// per writer: nothing waits for the new count to pass the old one's), and the catch goes on.
// Before, the robot refused the new commander's Alters until its count passed the old one's.
TEST(Cli, ARestartedCommanderIsTakenUpAndTheObjectIsStillCaught) {
  const auto out = tmp("restart_commander");
  fs::remove_all(out);
  const auto r = run_cli("demo --processes --restart commander@1.5" + common(193) + " --out " + out + " --json " +
                             out + "/r.json",
                         "restart_commander");
  clean_shm();
  const auto j = load_json(out + "/r.json");
  ASSERT_TRUE(j.contains("safety") && j["safety"].contains("stale_stop")) << r.out << r.err;
  const auto& s = j["safety"]["stale_stop"];
  ASSERT_FALSE(s.contains("not_injected")) << s["not_injected"] << "\n" << r.out;
  ASSERT_TRUE(s["supervisor_stopped"].get<bool>()) << s.dump(1);
  const auto& rs = s["restart"];
  EXPECT_EQ(rs["alter_writers_first_s"].size(), 2u) << "the old and the new commander's writers: " << rs.dump(1);
  ASSERT_FALSE(rs["first_alter_s"].is_null()) << "no Alter from the new commander\n" << r.out;
  EXPECT_FALSE(rs["running_after_first_alter_ms"].is_null())
      << "the robot's supervisor never ran again with the new commander\n"
      << rs.dump(1);
  EXPECT_FALSE(rs["tool_moving_after_first_alter_ms"].is_null()) << rs.dump(1);
  EXPECT_TRUE(j["caught"].get<bool>()) << r.out;
  EXPECT_LE(s["max_step_m"].get<double>(), s["d_m"].get<double>() * (1 + 1e-9)) << s.dump(1);
}

// A simulated intruder walks in at the ISO approach speed on seeded paths: the protective field
// sees it, the robot's supervisor stops within what S_p was computed for (T_r + T_s from the
// moment the truth came within S_p), and the cell resumes once it has gone.
TEST(Cli, TheIntruderDemoStopsTheRobotWithinWhatTheSeparationDistanceAllows) {
  const auto out = tmp("intruder");
  fs::remove_all(out);
  const int runs = 2;  // the acceptance's 10 are in the closing note; two paths here (+y and +x)
  const auto r = run_cli(
      "demo --intruder --runs " + std::to_string(runs) + common(157) + " --out " + out + " --json " + out + "/r.json",
      "intruder");
  const auto j = load_json(out + "/r.json");
  ASSERT_TRUE(j.contains("safety") && j["safety"].contains("intrusion")) << r.out << r.err;
  const auto& in = j["safety"]["intrusion"];
  ASSERT_EQ(in["runs"].size(), static_cast<std::size_t>(runs)) << r.out;
  for (const auto& run : in["runs"]) {
    ASSERT_TRUE(run["came_within_required"].get<bool>()) << "the intruder never came within S_p\n" << run.dump(1);
    ASSERT_GE(run["protective_stops"].get<long>(), 1) << run.dump(1) << "\n" << r.out;
    const auto& sp = run["required_separation_m"];
    EXPECT_NEAR(sp["total_m"].get<double>(),
                sp["s_h_m"].get<double>() + sp["s_r_m"].get<double>() + sp["s_s_m"].get<double>() +
                    sp["c_m"].get<double>() + sp["z_d_m"].get<double>() + sp["z_r_m"].get<double>(),
                1e-9);
    EXPECT_DOUBLE_EQ(sp["human_speed_m_s"].get<double>(), 1.6);
    EXPECT_LE(run["at_rest_after_ms"].get<double>(), run["bound_ms"].get<double>()) << run.dump(1);
    EXPECT_GT(run["min_separation_m"].get<double>(), 0) << run.dump(1);
    EXPECT_TRUE(run["stopped_in_time"].get<bool>()) << run.dump(1);
    ASSERT_FALSE(run["resumed_at_s"].is_null()) << "the cell never resumed after the intruder left\n" << run.dump(1);
    EXPECT_GE(run["resumed_after_clear_s"].get<double>(), 0) << run.dump(1);
  }
  EXPECT_EQ(in["stopped_in_time"].get<int>(), runs);
  EXPECT_EQ(r.code, 0) << r.out << r.err;
}

INSTANTIATE_TEST_SUITE_P(Cli, KillComponent,
                         ::testing::Values(std::make_pair("occupancy", 154), std::make_pair("tracker", 155),
                                           std::make_pair("commander", 156)),
                         [](const auto& p) { return std::string(p.param.first); });

TEST(Cli, InProcessDemoWritesTheDocumentedReport) {
  const auto out = tmp("inprocess");
  fs::remove_all(out);
  const auto r = run_cli("demo" + common(136) + " --out " + out + " --json " + out + "/r.json", "inprocess");
  EXPECT_EQ(r.code, 0) << r.out << r.err;
  EXPECT_NE(r.out.find("caught:            YES"), std::string::npos) << r.out;
  const auto j = load_json(out + "/r.json");
  // the protective field was watched and nothing in it was taken for an intruder
  const auto& watched = j["components"]["robot"]["component"]["protective_field"];
  ASSERT_TRUE(watched.is_object()) << j["components"]["robot"]["component"].dump(1);
  EXPECT_GT(watched["fields_seen"].get<long>(), 0);
  EXPECT_EQ(watched["fields_intruded"].get<long>(), 0) << watched.dump(1);
  EXPECT_FALSE(j["alarms"].contains("intrusion")) << j["alarms"].dump();
  for (const char* key :
       {"caught", "lunge_error_mm", "lags_ms", "topics", "alarms", "alarms_steady_state", "alarms_by_topic",
        "alarm_episodes", "per_minute", "rss_mb", "components", "map_file", "report_file",
        "alarms_steady_state_host_stall", "alarms_steady_state_unexplained", "host_stalls", "warmup", "platform"})
    EXPECT_TRUE(j.contains(key)) << key;
  // Steady state splits into what a pause of the machine explains and the rest, kind by kind.
  for (const auto& [kind, n] : j["alarms_steady_state"].items())
    EXPECT_EQ(n.get<long>(), j["alarms_steady_state_host_stall"].value(kind, 0L) +
                                 j["alarms_steady_state_unexplained"].value(kind, 0L))
        << kind;
  // The pause probe ran on every CPU; as root (CI) at real-time priority, and otherwise it
  // says why not and attributes nothing.
  const auto& stalls = j["host_stalls"];
  EXPECT_TRUE(stalls["monitored"].get<bool>());
  EXPECT_GE(stalls["cpus"].get<int>(), 1);
  EXPECT_GT(stalls["wakeups"].get<long>(), 0);
  if (!stalls["realtime"].get<bool>()) {
    EXPECT_TRUE(j["alarms_steady_state_host_stall"].empty()) << stalls.dump();
  }
  EXPECT_FALSE(j["platform"]["cpu_model"].get<std::string>().empty());
  // every alarm event belongs to exactly one episode, and per topic the counts add up too
  long events = 0, by_kind = 0, by_topic = 0;
  for (const auto& e : j["alarm_episodes"]) events += e["events"].get<long>();
  for (const auto& [kind, n] : j["alarms"].items()) by_kind += n.get<long>();
  for (const auto& [topic, kinds] : j["alarms_by_topic"].items())
    for (const auto& [kind, n] : kinds.items()) by_topic += n.get<long>();
  if (j["alarm_episodes_total"].get<std::size_t>() == j["alarm_episodes"].size()) {
    EXPECT_EQ(events, by_kind);
  }
  EXPECT_EQ(by_topic, by_kind);
  ASSERT_EQ(j["per_minute"].size(), 1u);  // a 7 s run: one partial minute
  EXPECT_GT(j["per_minute"][0]["rates_hz"]["manyeyes/camera/0/frame"].get<double>(), 0);
  EXPECT_GT(j["rss_mb"]["peak"].get<double>(), 0);
  for (const char* lag : {"processing", "motion"})
    for (const char* field : {"measured", "model"}) EXPECT_TRUE(j["lags_ms"][lag].contains(field)) << lag << field;
  // Δu from the detections' stamps: positive, within the contract's budget at the median
  ASSERT_FALSE(j["lags_ms"]["detection"]["measured"].is_null());
  EXPECT_GT(j["lags_ms"]["detection"]["measured"].get<double>(), 0.0);
  EXPECT_LT(j["lags_ms"]["detection"]["measured"].get<double>(), j["lags_ms"]["detection"]["model_max"].get<double>());
  EXPECT_GT(j["lags_ms"]["detection"]["distribution"]["samples"].get<long>(), 100);
  // No sustained deadline misses in steady state. A contract the cell cannot keep misses every
  // period, one episode as long as the run. This 2-core VM stalls the whole process for 50-100
  // ms in about one 7 s run in ten (every task late at once, cause outside the pipeline: seen
  // with the clock's sleeps lock-free too), which misses on every endpoint at once (26-66
  // alarms, one short episode): reported in the alarms, not hidden, and not a broken contract.
  // How many such episodes a run has depends on the machine's load (with one of the two cores
  // kept busy, 3 of 1-3 ms each in a 7 s run): what a broken contract shows is their time, so
  // the episodes together may cover at most 5 % of the steady state, none longer than 400 ms.
  const auto& episodes = j["deadline_miss_episodes"];
  const double steady_ms = 1e3 * (j["measured_s"].get<double>() - j["warmup_s"].get<double>());
  EXPECT_LE(episodes["total_ms"].get<double>(), 0.05 * steady_ms)
      << "deadline misses covered more than 5 % of the " << steady_ms << " ms of steady state\n"
      << episodes.dump() << j["alarm_log"].dump(1);
  EXPECT_LE(episodes["longest_ms"].get<double>(), 400.0) << episodes.dump() << j["alarm_log"].dump(1);
  for (const auto& [kind, n] : j["alarms_steady_state"].items())
    EXPECT_LE(n.get<long>(), j["alarms"].value(kind, 0L)) << kind;
}

// ---- recordings ----------------------------------------------------------------------------

using manyeyes::test_support::decode_topic;

namespace {
const std::string kCheck = kSrc + "/tests/mcap-check/check.mjs";
}

// Record a demo run, then open the file with Foxglove's MCAP reader and decode every message
// with the IDL embedded in it (tests/mcap-check, not our code).
TEST(Cli, ARecordingOfADemoRunOpensWithAnIndependentReader) {
  const auto out = tmp("record");
  fs::remove_all(out);
  fs::create_directories(out);
  // The recorder runs from before the demo until the demo has ended (then Ctrl-C), so it sees
  // every frame the camera array says it published once their endpoints have matched.
  const std::string rec = kBin + " record" + without_cell_state(137) + " --out " + out + "/run.mcap --json " + out +
                          "/rec.json > " + out + "/rec.txt 2>&1";
  const std::string demo = kBin + " demo" + common(137) + " --out " + out + "/demo > " + out + "/demo.txt 2>&1";
  // The demo starts once the recorder has announced its readers (its start line), not after a
  // guessed pause; 60 s bounds the wait, and its absence is named.
  const std::string ready = "grep -q \"manyeyes record:\" " + out + "/rec.txt";
  const int status = std::system(("bash -c '" + rec + " & rec=$!; for i in $(seq 1200); do " + ready +
                                  " && break; sleep 0.05; done; " + ready + " || { kill $rec; exit 3; }; " + demo +
                                  "; kill -INT $rec; wait $rec'")
                                     .c_str());
  ASSERT_TRUE(WIFEXITED(status)) << read(out + "/rec.txt");
  ASSERT_NE(WEXITSTATUS(status), 3) << "the recorder never announced its readers within 60 s:\n"
                                    << read(out + "/rec.txt");
  const auto r = load_json(out + "/rec.json");
  EXPECT_EQ(r["dropped"].get<long>(), 0) << read(out + "/rec.txt");
  EXPECT_EQ(r["alarms"].value("sample_lost", 0L), 0) << "frames lost in transport";
  const int check = std::system(
      ("node " + kCheck + " " + out + "/run.mcap --json " + out + "/check.json > " + out + "/check.txt 2>&1").c_str());
  ASSERT_TRUE(WIFEXITED(check) && WEXITSTATUS(check) == 0) << read(out + "/check.txt");
  const auto c = load_json(out + "/check.json");
  EXPECT_EQ(c["messages"].get<long>(), r["messages"].get<long>());
  EXPECT_EQ(c["statistics_messages"].get<long>(), c["messages"].get<long>());
  EXPECT_EQ(c["topics"].size(),
            22u);  // 6 x (frame, info) + 10 cell topics: the lamp, the supervisor, the field among them
  long frames0 = c["topics"]["manyeyes/camera/0/frame"]["messages"].get<long>();
  // against what the camera array says it published: all of them but those written before the
  // recorder matched the camera's writer (at most a liveliness lease's worth of frames)
  const auto demo_report = load_json(out + "/demo/report.json");
  long published0 = -1;
  for (const auto& e : demo_report["components"]["cameras"]["endpoints"])
    if (e["topic"] == "manyeyes/camera/0/frame") published0 = e["samples"].get<long>();
  ASSERT_GT(published0, 0) << "the demo's report names no frames published on camera 0";
  const auto contracts = manyeyes::dds::ContractSet::load(kQos);
  const auto& frame_contract = contracts.role("camera_frame");
  const long before_match =
      std::lround(std::ceil(frame_contract.reader.lease_ms / manyeyes::ns_to_ms(frame_contract.period())));
  EXPECT_LE(frames0, published0);
  EXPECT_GE(frames0, published0 - before_match) << "recorded " << frames0 << " of the " << published0 << " published";
  for (int cam = 1; cam < 6; ++cam)
    EXPECT_NEAR(c["topics"]["manyeyes/camera/" + std::to_string(cam) + "/frame"]["messages"].get<long>(), frames0, 2)
        << cam;
  EXPECT_EQ(c["topics"]["manyeyes/robot/alter"]["metadata"]["history"], "keep_last 13");
  EXPECT_EQ(c["topics"]["manyeyes/camera/0/frame"]["first"]["width"], 640);
  // and our own reader agrees, with every CRC and index checked
  const auto info = run_cli("info " + out + "/run.mcap --json " + out + "/info.json", "info");
  ASSERT_EQ(info.code, 0) << info.err;
  EXPECT_EQ(load_json(out + "/info.json")["messages"].get<long>(), c["messages"].get<long>());

  // The run's timing from its own stamps, per image, and its diagram: the terms add up and Δk
  // stays below Δq (it can be slightly negative: a tick that ran late fused a detection
  // received after the tick's scheduled time, which stamps the estimate).
  const auto timing = run_cli("timing --recording " + out + "/run.mcap --qos " + kQos + " --svg " + out +
                                  "/timing.svg --json " + out + "/timing.json",
                              "timing_recording");
  ASSERT_EQ(timing.code, 0) << timing.out << timing.err;
  const auto tj = load_json(out + "/timing.json");
  EXPECT_GT(tj["images"].get<long>(), 50);
  for (const auto& im : tj["per_image"]) {
    EXPECT_GE(im["detection_ms"].get<double>(), 0);
    EXPECT_GE(im["to_tracker_ms"].get<double>(), 0);
    EXPECT_LT(im["pickup_wait_ms"].get<double>(), 40.0 + 1e-6);
    EXPECT_NEAR(im["processing_lag_ms"].get<double>(),
                im["detection_ms"].get<double>() + im["to_tracker_ms"].get<double>(), 1e-6);
  }
  EXPECT_GT(tj["pickup_wait_ms"]["median"].get<double>(), 0);  // one clock: the stamps and Fast DDS's receptions
  EXPECT_EQ(read(out + "/timing.svg").rfind("<svg", 0), 0u);
  // a recording without a tracker's estimates is refused, naming the file and the topic
  const std::string empty = out + "/empty.mcap";
  manyeyes::storage::McapWriter(empty).close();
  const auto no_track = run_cli("timing --recording " + empty + " --qos " + kQos, "timing_no_track");
  EXPECT_EQ(no_track.code, 2) << no_track.err;
  EXPECT_NE(no_track.err.find(empty), std::string::npos) << no_track.err;
  EXPECT_NE(no_track.err.find("manyeyes/tracker/object"), std::string::npos) << no_track.err;

  // The stepped replay: the recorded frames through the occupancy builder, tracker and
  // commander on a simulated clock. The same recording gives the same result every run ...
  const std::string stepped = "replay " + out + "/run.mcap --stepped --config " + kConfig + " --qos " + kQos +
                              " --backgrounds " + kCollage + " --json ";
  ASSERT_EQ(run_cli(stepped + out + "/stepped1.json", "stepped1").code, 0);
  ASSERT_EQ(run_cli(stepped + out + "/stepped2.json", "stepped2").code, 0);
  EXPECT_EQ(read(out + "/stepped1.json"), read(out + "/stepped2.json"));
  // ... and it runs the live cell's own systems: every frame set the live builder published
  // from frames the recording holds whole gives the same regions to 1 mm, and the lunge puts
  // the bowl where the live commander did, to 1 mm
  const auto s = load_json(out + "/stepped1.json");
  const auto live = decode_topic<ObjectDetectionsPubSubType>(out + "/run.mcap", "manyeyes/occupancy/detections");
  std::map<unsigned long long, int> frames_of;
  for (int cam = 0; cam < 6; ++cam)
    for (const auto& f :
         decode_topic<CameraFramePubSubType>(out + "/run.mcap", "manyeyes/camera/" + std::to_string(cam) + "/frame"))
      ++frames_of[f.frame_index()];
  std::map<unsigned long long, nlohmann::json> stepped_sets;
  for (const auto& d : s["detections"]) stepped_sets[d["frame_index"].get<unsigned long long>()] = d;
  std::size_t compared = 0;
  for (const auto& d : live) {
    if (frames_of[d.frame_index()] < 6) continue;  // the recorder missed a frame of it
    ++compared;
    ASSERT_TRUE(stepped_sets.count(d.frame_index())) << "frame set " << d.frame_index() << " was not carved stepped";
    const auto& regions = stepped_sets[d.frame_index()]["regions"];
    ASSERT_EQ(regions.size(), d.detections().size()) << "frame set " << d.frame_index();
    for (std::size_t k = 0; k < regions.size(); ++k)
      for (int j = 0; j < 3; ++j)
        EXPECT_NEAR(regions[k]["centroid_m"][j].get<double>(), d.detections()[k].centroid_m()[j], 1e-3)
            << "frame set " << d.frame_index() << " region " << k << " axis " << j;
  }
  std::cout << "stepped: " << compared << " whole frame sets compared with the live detections\n";
  EXPECT_GT(compared, 120u);  // about 5 s of frame sets
  // ... and the stepped tracker's estimates are the live ones, to 1 mm, at every live stamp
  std::map<unsigned long long, nlohmann::json> stepped_tracks;
  for (const auto& t : s["tracks"]) stepped_tracks[t["stamp_ns"].get<unsigned long long>()] = t;
  std::size_t tracks = 0;
  for (const auto& t : decode_topic<TrackedObjectPubSubType>(out + "/run.mcap", "manyeyes/tracker/object")) {
    if (!t.valid()) continue;
    ++tracks;
    ASSERT_TRUE(stepped_tracks.count(t.stamp_ns())) << "no stepped estimate at the live stamp " << t.stamp_ns();
    for (int j = 0; j < 3; ++j)
      EXPECT_NEAR(stepped_tracks[t.stamp_ns()]["position_m"][j].get<double>(), t.position_m()[j], 1e-3)
          << "estimate at " << t.stamp_ns() << " axis " << j;
  }
  EXPECT_GT(tracks, 50u);
  // ... and its lunge lands on the object: the recorded truth where the bowl arrives, Δf after
  // the lunge's last step, within the catch tolerance (bowl radius - object radius = 10 mm)
  ASSERT_FALSE(s["lunge_target_m"].is_null()) << "the stepped commander never committed a lunge";
  const auto truth = decode_topic<SimTruthPubSubType>(out + "/run.mcap", "manyeyes/sim/truth");
  // (the contracts loaded above)
  const long long df = std::llround(contracts.number("alter_command", "manyeyes.motion_lag_ms") * 1e6);  // Δf
  const long long arrival = s["last_step_ns"].get<long long>() + df;
  const SimTruth* at = nullptr;
  for (const auto& t : truth)
    if (static_cast<long long>(t.stamp_ns()) <= arrival) at = &t;
  ASSERT_NE(at, nullptr);
  const auto& obj = at->objects()[0];
  const double dt = (arrival - static_cast<long long>(at->stamp_ns())) / 1e9;
  const double ex = s["lunge_target_m"][0].get<double>() - (obj.position_m()[0] + dt * obj.velocity_m_s()[0]);
  const double ey = s["lunge_target_m"][1].get<double>() - (obj.position_m()[1] + dt * obj.velocity_m_s()[1]);
  const auto js = decode_topic<JointStatePubSubType>(out + "/run.mcap", "manyeyes/robot/joint_state");
  ASSERT_FALSE(js.empty());
  const auto goal = js.back().goal_position_m();  // where the live commander sent the bowl
  std::cout << "stepped: lunge error against the truth " << 1e3 * std::hypot(ex, ey) << " mm; stepped target ("
            << s["lunge_target_m"][0] << ", " << s["lunge_target_m"][1] << "), live goal (" << goal[0] << ", "
            << goal[1] << ") m\n";
  EXPECT_LT(std::hypot(ex, ey), 0.010);
  for (int j = 0; j < 3; ++j) EXPECT_NEAR(s["lunge_target_m"][j].get<double>(), goal[j], 1e-3) << "axis " << j;
  // Replayed without --topics, the recording's Alters are not sent (they would move a live
  // robot); named, they are, every one of them
  const auto plain =
      run_cli("replay " + out + "/run.mcap --rate 20 --qos " + kQos + " --domain 137 --json " + out + "/replay.json",
              "record_replay");
  ASSERT_EQ(plain.code, 0) << plain.err;
  const auto pj = load_json(out + "/replay.json");
  EXPECT_FALSE(pj["topics"].contains("manyeyes/robot/alter")) << pj["topics"].dump();
  EXPECT_TRUE(pj["topics"].contains("manyeyes/robot/joint_state")) << pj["topics"].dump();
  EXPECT_NE(pj["notes"].dump().find("manyeyes/robot/alter"), std::string::npos) << pj["notes"].dump();
  const auto named = run_cli("replay " + out + "/run.mcap --rate 20 --topics alter_command --qos " + kQos +
                                 " --domain 137 --json " + out + "/replay_alter.json",
                             "record_replay_alter");
  ASSERT_EQ(named.code, 0) << named.err;
  const auto nj = load_json(out + "/replay_alter.json");
  ASSERT_TRUE(nj["topics"].contains("manyeyes/robot/alter")) << nj["topics"].dump();
  EXPECT_EQ(nj["topics"]["manyeyes/robot/alter"]["sent"].get<long>(),
            c["topics"]["manyeyes/robot/alter"]["messages"].get<long>());
}

TEST(Cli, AKilledRecordersFileIsRecovered) {
  const auto out = tmp("recover");
  fs::remove_all(out);
  fs::create_directories(out);
  const std::string cell = kBin + " run world robot --duration 6" + common(138) + " --out " + out + " > /dev/null 2>&1";
  const std::string rec = kBin + " record --topics sim_truth,joint_state" + without_cell_state(138) + " --out " + out +
                          "/killed.mcap > /dev/null 2>&1 & pid=$!; sleep 4; kill -9 $pid";
  const int status = std::system(("(" + cell + " & " + rec + "; wait)").c_str());
  clean_shm();  // the recorder was SIGKILLed
  ASSERT_TRUE(WIFEXITED(status));
  const auto unclosed = run_cli("info " + out + "/killed.mcap", "info_killed");
  EXPECT_EQ(unclosed.code, 2);
  EXPECT_NE(unclosed.err.find(out + "/killed.mcap"), std::string::npos) << unclosed.err;
  EXPECT_NE(unclosed.err.find("--recover"), std::string::npos) << unclosed.err;
  const auto fixed = run_cli(
      "record --recover " + out + "/killed.mcap --out " + out + "/fixed.mcap --json " + out + "/fixed.json", "recover");
  ASSERT_EQ(fixed.code, 0) << fixed.err;
  const auto j = load_json(out + "/fixed.json");
  EXPECT_GT(j["messages"].get<long>(), 0);  // the chunks completed before the kill
  const auto info = run_cli("info " + out + "/fixed.mcap", "info_fixed");
  EXPECT_EQ(info.code, 0) << info.err;
  const int check = std::system(("node " + kCheck + " " + out + "/fixed.mcap > " + out + "/check.txt 2>&1").c_str());
  EXPECT_TRUE(WIFEXITED(check) && WEXITSTATUS(check) == 0) << read(out + "/check.txt");
}

TEST(Cli, InfoRefusesWhatIsNotAGoodRecording) {
  const auto text = write("not_a_recording.mcap", "hello\n");
  const auto r = run_cli("info " + text, "info_text");
  EXPECT_EQ(r.code, 2);
  EXPECT_NE(r.err.find(text), std::string::npos) << r.err;
  EXPECT_NE(r.err.find("not an MCAP file"), std::string::npos) << r.err;
  const auto missing = run_cli("info /nonexistent.mcap", "info_missing");
  EXPECT_EQ(missing.code, 2);
  EXPECT_NE(missing.err.find("/nonexistent.mcap"), std::string::npos);
}

// Record a live run; replay its inputs (frames, camera info, joint states) into a fresh
// occupancy builder and tracker; their outputs must match the live ones. The live cell has
// no commander: the object crosses the cell the whole time, so whichever stretch the
// recorder catches after discovery holds it (with the catch demo, a slow start-up left a
// recording of the caught object under the bowl only).
TEST(Cli, ReplayReproducesTheLiveDetectionsAndTracks) {
  const auto out = tmp("replay");
  fs::remove_all(out);
  fs::create_directories(out);
  const std::string cell = kBin + " run world robot cameras occupancy tracker --duration 10" + common(139) + " --out " +
                           out + "/demo > " + out + "/cell.txt 2>&1";
  const std::string rec = kBin + " record --duration 8" + without_cell_state(139) + " --out " + out + "/live.mcap > " +
                          out + "/rec.txt 2>&1";
  int status = std::system(("(" + cell + " & sleep 1; " + rec + "; wait)").c_str());
  ASSERT_TRUE(WIFEXITED(status));
  // the replay: a fresh occupancy builder and tracker on the same calibration and collage (the
  // replayer takes a few seconds to index the recording before it sends)
  const std::string pipeline =
      kBin + " run occupancy tracker --duration 17" + common(140) + " --out " + out + "/demo > /dev/null 2>&1";
  const std::string rec2 = kBin + " record --topics object_detections,tracked_object --duration 16" +
                           without_cell_state(140) + " --out " + out + "/replayed.mcap > " + out + "/rec2.txt 2>&1";
  const std::string play = "sleep 2; " + kBin + " replay " + out +
                           "/live.mcap --topics camera_frame,camera_info,joint_state" + " --qos " + kQos +
                           " --domain 140 --json " + out + "/replay.json > /dev/null 2>&1";
  status = std::system(("(" + pipeline + " & " + rec2 + " & " + play + "; wait)").c_str());
  ASSERT_TRUE(WIFEXITED(status));
  const auto live = decode_topic<ObjectDetectionsPubSubType>(out + "/live.mcap", "manyeyes/occupancy/detections");
  const auto replayed =
      decode_topic<ObjectDetectionsPubSubType>(out + "/replayed.mcap", "manyeyes/occupancy/detections");
  ASSERT_GT(live.size(), 150u) << read(out + "/rec.txt");
  std::map<unsigned long long, const ObjectDetections*> by_frame;
  for (const auto& d : replayed) by_frame[d.frame_index()] = &d;
  // only frame sets the live recording holds whole can be replayed (best-effort frames the
  // recorder lost in transport are its own figure, tested with the recorder)
  std::map<unsigned long long, int> recorded_frames;
  for (int cam = 0; cam < 6; ++cam)
    for (const auto& f :
         decode_topic<CameraFramePubSubType>(out + "/live.mcap", "manyeyes/camera/" + std::to_string(cam) + "/frame"))
      ++recorded_frames[f.frame_index()];
  std::size_t with_object = 0, matched = 0, same = 0, incomplete = 0, replayed_empty = 0;
  std::string first_difference;
  for (const auto& d : live) {
    if (d.detections().empty()) continue;  // the object not seen (no live set is without it)
    if (recorded_frames[d.frame_index()] < 6) {
      ++incomplete;
      continue;
    }
    ++with_object;
    const auto it = by_frame.find(d.frame_index());
    if (it == by_frame.end()) continue;
    ++matched;
    const auto& a = d.detections()[0];
    const auto& b = it->second->detections();
    if (b.empty()) {
      ++replayed_empty;
      continue;
    }
    double e = 0;
    for (int k = 0; k < 3; ++k) e = std::max(e, std::abs(a.centroid_m()[k] - b[0].centroid_m()[k]));
    if (e < 1e-3 && a.voxels() == b[0].voxels())
      ++same;
    else if (first_difference.empty())
      first_difference = "frame set " + std::to_string(d.frame_index()) + ": live " +
                         std::to_string(d.detections().size()) + " regions, first " + std::to_string(a.voxels()) +
                         " voxels; replayed " + std::to_string(b.size()) + " regions, first " +
                         std::to_string(b[0].voxels()) + " voxels, centroids differ by " + std::to_string(1e3 * e) +
                         " mm";
  }
  // Tolerance: the same frames give the same hull; only a different nearest joint state
  // (arrival order) can change the robot mask, so at least 95% of frame sets must agree to 1 mm.
  std::cout << "replay: " << with_object << " live frame sets with the object recorded whole (" << incomplete
            << " not), " << matched << " replayed, " << same << " identical to 1 mm; frame sets live "
            << (live.empty() ? 0 : live.front().frame_index()) << ".." << (live.empty() ? 0 : live.back().frame_index())
            << ", replayed " << (replayed.empty() ? 0 : replayed.front().frame_index()) << ".."
            << (replayed.empty() ? 0 : replayed.back().frame_index()) << "\n";
  EXPECT_GT(with_object, live.size() / 2) << "the live builder saw the object in too few frame sets\n"
                                          << read(out + "/cell.txt");
  EXPECT_GT(matched, with_object * 9 / 10) << "frame sets of the live run missing from the replay";
  EXPECT_GE(same, matched * 95 / 100) << same << " of " << matched << "; " << replayed_empty << " replayed sets empty; "
                                      << first_difference << "\nthe replay pipeline: "
                                      << read(out + "/demo/component_occupancy+tracker.json").substr(0, 3000);
  // tracked states: the same measurements give the same velocity (tick phase differs, so
  // positions are compared through the velocity estimate)
  const auto live_t = decode_topic<TrackedObjectPubSubType>(out + "/live.mcap", "manyeyes/tracker/object");
  const auto rep_t = decode_topic<TrackedObjectPubSubType>(out + "/replayed.mcap", "manyeyes/tracker/object");
  auto final_velocity = [](const std::vector<TrackedObject>& v) {
    std::array<double, 3> last{};
    for (const auto& t : v)
      if (t.valid()) last = t.velocity_m_s();
    return last;
  };
  const auto vl = final_velocity(live_t), vr = final_velocity(rep_t);
  std::cout << "replay: final velocity live (" << vl[0] << ", " << vl[1] << "), replayed (" << vr[0] << ", " << vr[1]
            << ") m/s\n";
  for (int k = 0; k < 2; ++k) EXPECT_NEAR(vl[k], vr[k], 0.01) << "axis " << k;
}

// Replay options on the small recorded sample: rate, start offset, topic filter, loop; and a
// recording with a type this build does not know is refused before anything is sent.
TEST(Cli, ReplayHonoursRateStartTopicsAndLoop) {
  const std::string file = kSrc + "/tests/data/catch_small.mcap";
  const auto out = tmp("replay_options");
  fs::remove_all(out);
  fs::create_directories(out);
  const auto t0 = std::chrono::steady_clock::now();
  const auto r = run_cli("replay " + file + " --rate 4 --start 1 --topics joint_state --qos " + kQos +
                             " --domain 141 --json " + out + "/r.json",
                         "replay_rate");
  const double wall = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  ASSERT_EQ(r.code, 0) << r.err;
  const auto j = load_json(out + "/r.json");
  ASSERT_EQ(j["topics"].size(), 1u);
  const long sent = j["topics"]["manyeyes/robot/joint_state"]["sent"].get<long>();
  const double recorded = j["recording_s"].get<double>();
  // the joint states the recording holds after its first second, counted from the file
  std::uint64_t first = UINT64_MAX;
  std::vector<std::uint64_t> joint_times;
  manyeyes::storage::McapReader(file).read(
      [&](const manyeyes::storage::Message& m, const manyeyes::storage::Channel& c, const manyeyes::storage::Schema*) {
        first = std::min(first, m.log_time);
        if (c.topic == "manyeyes/robot/joint_state") joint_times.push_back(m.log_time);
      });
  const long after_first_second = static_cast<long>(std::count_if(
      joint_times.begin(), joint_times.end(), [&](std::uint64_t t) { return t >= first + 1'000'000'000; }));
  EXPECT_EQ(sent, after_first_second);
  // (recorded - 1) / 4 s of playback plus a second for discovery, with slack for a busy machine
  EXPECT_LT(wall, (recorded - 1.0) / 4 + 1.0 + 1.5);
  EXPECT_GT(wall, (recorded - 1.0) / 4 + 0.8);
  // looping until interrupted
  const int status =
      std::system(("timeout -s INT 4 " + kBin + " replay " + file + " --loop --rate 8 --topics sim_truth --qos " +
                   kQos + " --domain 141 --json " + out + "/loop.json > /dev/null 2>&1")
                      .c_str());
  ASSERT_TRUE(WIFEXITED(status)) << status;
  EXPECT_GE(load_json(out + "/loop.json")["loops"].get<long>(), 2);
}

TEST(Cli, ReplayRefusesAnUnknownSchema) {
  const auto path = tmp("unknown_type.mcap");
  {
    manyeyes::storage::McapWriter w(path);
    const auto s = w.add_schema("Gripper", "omgidl", "struct Gripper { double width_m; };");
    const auto c = w.add_channel(s, "manyeyes/gripper", "cdr", {{"role", "joint_state"}});
    manyeyes::storage::Message m;
    m.channel_id = c;
    m.log_time = m.publish_time = 1000;
    m.data = {0, 1, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0};
    w.write(m);
    w.close();
  }
  const auto r = run_cli("replay " + path + " --qos " + kQos + " --domain 142", "replay_unknown");
  EXPECT_EQ(r.code, 2);
  EXPECT_NE(r.err.find(path), std::string::npos) << r.err;
  EXPECT_NE(r.err.find("Gripper"), std::string::npos) << r.err;
}

// A real camera behind the same topic: a video file through OpenCV capture, received by the
// recorder like any camera's frames.
TEST(Cli, AVideoFileCameraPublishesOnTheCameraTopic) {
  const auto out = tmp("capture");
  fs::remove_all(out);
  fs::create_directories(out);
  const std::string video = out + "/clip.avi";
  {
    cv::VideoWriter w(video, cv::VideoWriter::fourcc('M', 'J', 'P', 'G'), 30, cv::Size(320, 240), true);
    ASSERT_TRUE(w.isOpened());
    for (int i = 0; i < 30; ++i) {
      cv::Mat m(240, 320, CV_8UC3, cv::Scalar(40, 80, 120));
      cv::circle(m, {10 * i, 120}, 15, cv::Scalar(255, 255, 255), -1);
      w.write(m);
    }
  }
  // The recorder runs until the capture has finished (then Ctrl-C); the file source plays once
  // its first reader has matched, so every frame it publishes has a reader.
  const std::string rec = kBin + " record --topics manyeyes/camera/3/frame" + without_cell_state(143) + " --out " +
                          out + "/cap.mcap --json " + out + "/rec.json > " + out + "/rec.txt 2>&1";
  const std::string cap = kBin + " run capture --source " + video + " --cameras 3 --until-ended" +
                          without_cell_state(143) + " --out " + out + " --json " + out + "/cap.json > " + out +
                          "/cap.txt 2>&1";
  const int status = std::system(("bash -c '" + rec + " & rec=$!; " + cap + "; kill -INT $rec; wait $rec'").c_str());
  ASSERT_TRUE(WIFEXITED(status)) << read(out + "/rec.txt") << read(out + "/cap.txt");
  const auto c = load_json(out + "/cap.json");
  EXPECT_EQ(c["capture"]["component"]["published"].get<long>(), 30);
  EXPECT_TRUE(c["capture"]["component"]["ended"].get<bool>());
  EXPECT_EQ(c["capture"]["alarms"].value("source_ended", 0L), 1);
  // Against what the capture says it published: every frame from the first the recorder
  // received to the last one published, none missing in between. The capture plays once its
  // writer has matched the recorder's reader; under load the reader side can match the writer
  // a few frames later, and best-effort frames sent before that are not for it.
  const auto frames = decode_topic<CameraFramePubSubType>(out + "/cap.mcap", "manyeyes/camera/3/frame");
  ASSERT_FALSE(frames.empty());
  const auto first = c["capture"]["component"]["first_frame_index"].get<unsigned long long>();
  const auto last = c["capture"]["component"]["last_frame_index"].get<unsigned long long>();
  EXPECT_EQ(last - first + 1, 30u);  // one frame per period, none skipped by the capture
  EXPECT_EQ(frames.back().frame_index(), last) << "the last published frame was not recorded";
  for (std::size_t i = 1; i < frames.size(); ++i)
    EXPECT_EQ(frames[i].frame_index(), frames[i - 1].frame_index() + 1) << "a frame lost after the first received";
  std::cout << "capture: " << frames.size() << " of 30 frames recorded, from frame "
            << frames.front().frame_index() - first << " on\n";
  EXPECT_EQ(frames[0].width(), 320u);
  EXPECT_EQ(frames[0].height(), 240u);
  EXPECT_EQ(frames[0].pixels().size(), 320u * 240u);
  const auto bad = run_cli(
      "run capture --source " + out + "/missing.avi --cameras 3 --duration 1" + without_cell_state(143), "capture_bad");
  EXPECT_EQ(bad.code, 2);
  EXPECT_NE(bad.err.find("missing.avi"), std::string::npos) << bad.err;
}

// A camera driver that starts uncalibrated publishes its calibration as soon as the file
// appears (as after `manyeyes calibrate --external` on a running cell), and the occupancy
// builder in another process takes it up.
TEST(Cli, ACalibrationFileThatAppearsIsPublishedToARunningCell) {
  const auto out = tmp("late_calibration");
  fs::remove_all(out);
  fs::create_directories(out + "/calibration");
  const std::string dirs = " --calibration " + out + "/calibration --collage " + kCollage;
  const std::string cams = kBin + " run cameras --cameras 0 --duration 5" + without_cell_state(147) + dirs + " --out " +
                           out + " --json " + out + "/cams.json > " + out + "/cams.txt 2>&1";
  const std::string occ = kBin + " run occupancy --duration 5" + without_cell_state(147) + dirs + " --out " + out +
                          " --json " + out + "/occ.json > " + out + "/occ.txt 2>&1";
  const std::string copy = "sleep 2; cp " + kCalibration + "/camera_0.yaml " + out + "/calibration/";
  const int status = std::system(("(" + cams + " & " + occ + " & " + copy + "; wait)").c_str());
  ASSERT_TRUE(WIFEXITED(status));
  EXPECT_NE(read(out + "/cams.txt").find("camera 0: no calibration"), std::string::npos) << read(out + "/cams.txt");
  const auto cams_report = load_json(out + "/cams.json");
  EXPECT_EQ(cams_report["cameras"]["component"]["cameras"][0]["camera_info"],
            "calibration:" + out + "/calibration/camera_0.yaml");
  const auto occ_report = load_json(out + "/occ.json");
  EXPECT_EQ(occ_report["occupancy"]["component"]["cameras"][0]["camera_info"],
            "calibration:" + out + "/calibration/camera_0.yaml")
      << occ_report.dump(1);
}

// Cameras come and go across processes: a camera that starts late is taken into the fusion
// (its table built off the hot path: no deadline miss of the detections), a camera killed
// mid-run is dropped with an alarm and the fusion goes on with the rest.
TEST(Cli, CamerasJoinAndLeaveTheFusionWhileItRuns) {
  const auto out = tmp("join_leave");
  fs::remove_all(out);
  fs::create_directories(out);
  const std::string c = common(148) + " --out " + out;
  auto bg = [&](const std::string& args, const std::string& name) {
    return kBin + " " + args + c + " --json " + out + "/" + name + ".json > " + out + "/" + name + ".txt 2>&1";
  };
  const std::string script =
      "(" + bg("run world robot --duration 10", "cell") + " & " + bg("run occupancy --duration 9", "occ") + " & " +
      kBin + " alarms --duration 9.5 --qos " + kQos + " --domain 148 --json " + out + "/alarms.json > " + out +
      "/alarms.txt 2>&1 & " + bg("run cameras --cameras 0,1,3,4 --duration 10", "cams") + " & sleep 1; " +
      bg("run cameras --cameras 2 --duration 9", "cam2") + " & pid2=$!; sleep 2.5; " +
      bg("run cameras --cameras 5 --duration 7", "cam5") + " & sleep 1.5; " + kBin + " snapshot --qos " + kQos +
      " --domain 148 --out " + out + "/snap.bt --json " + out + "/snap.json > " + out +
      "/snap.txt 2>&1; sleep 1.5; kill -9 $pid2; date +%s%N > " + out + "/killed_at; wait)";
  const int status = std::system(("bash -c '" + script + "'").c_str());
  clean_shm();  // a camera was SIGKILLed
  ASSERT_TRUE(WIFEXITED(status));
  const auto occ = load_json(out + "/occ.json")["occupancy"];
  const auto& comp = occ["component"];
  EXPECT_EQ(comp["tables_built"].get<long>(), 6) << comp.dump(1);
  EXPECT_EQ(comp["cameras_joined"].get<long>(), 6) << comp.dump(1);
  EXPECT_EQ(comp["cameras_dropped"].get<long>(), 1) << comp.dump(1);
  EXPECT_GE(occ["alarms"].value("camera_dropped", 0L), 1);
  // the fusion kept its rate throughout: about 30 frame sets a second for ~8 s
  EXPECT_GT(comp["frame_sets_processed"].get<long>(), 200) << comp.dump(1);
  // a .bt snapshot of the running cell's map, on request
  EXPECT_EQ(read(out + "/snap.bt").rfind("# Octomap OcTree binary file", 0), 0u) << read(out + "/snap.txt");
  EXPECT_DOUBLE_EQ(load_json(out + "/snap.json")["resolution_m"].get<double>(), 0.015);
  // no deadline of the occupancy builder's outputs (its writers' offered deadlines) was missed
  // while camera 5 joined: its table is built off the fusion's path. (Its inputs' requested
  // deadlines depend on five other processes sharing two cores, and are not its contract.)
  const long long killed = std::stoll(read(out + "/killed_at"));
  const auto alarms = load_json(out + "/alarms.json")["alarms"];
  ASSERT_FALSE(alarms.empty());
  for (const auto& a : alarms) {
    if (a["source"] != "occupancy" || a["stamp_ns"].get<long long>() > killed) continue;
    EXPECT_NE(a["kind"].get<std::string>(), manyeyes::dds::alarm_kind::kDeadlineOffered) << a.dump();
  }
}

TEST(Cli, TheOccupancyBenchmarkWritesItsDocumentedRows) {
  const auto out = tmp("bench_occupancy");
  fs::remove_all(out);
  const auto r = run_cli(
      "bench occupancy --cameras 3,6 --voxel-cm 4 --frame-sets 3 --config " + kConfig + " --json " + out + "/b.json",
      "bench_occ");
  ASSERT_EQ(r.code, 0) << r.out << r.err;
  EXPECT_NE(r.out.find("== occupancy builder"), std::string::npos) << r.out;
  const auto j = load_json(out + "/b.json");
  ASSERT_EQ(j["rows"].size(), 4u);  // 2 camera counts x 1 voxel size x 1 and 2 threads
  for (const auto& row : j["rows"]) {
    for (const char* f : {"cameras", "voxel_cm", "threads", "median_ms", "p99_ms", "peak_rss_mb", "speedup_vs_baseline",
                          "cpu_cores", "centroid_error_mm", "ghost_voxels_per_set"})
      EXPECT_TRUE(row.contains(f)) << f;
    EXPECT_GT(row["median_ms"].get<double>(), 0);
    EXPECT_EQ(row["robot_regions"].get<long>(), 0);
  }
  EXPECT_EQ(j["rows"][0]["baseline_sweep_mismatches"].get<long>(), 0);
}

// The builder checks its own side of the detections' latency budget on every frame set: with a
// contract of 1 ms from capture (less than rendering takes) every frame set is over it. (The
// contracts refuse a later stage with less budget than an earlier one: frames get 0.5 ms.)
// The renderer benchmark's documented fields; the incremental frames are the full renderer's
// pixel for pixel (its speed is a figure for docs/performance.md, not asserted here).
TEST(Cli, TheRenderBenchmarkReportsItsSpeedUpAndPixelAgreement) {
  const auto out = tmp("bench_render");
  fs::create_directories(out);
  const auto r =
      run_cli("bench render --frame-sets 3 --config " + kConfig + " --json " + out + "/r.json", "bench_render");
  ASSERT_EQ(r.code, 0) << r.out << r.err;
  const auto j = load_json(out + "/r.json");
  for (const char* key :
       {"full_render_ms_median", "incremental_render_ms_median", "incremental_speedup_single_thread", "array_ms_median",
        "speedup_vs_full_render", "static_pixels_identical", "pixels_identical_fraction", "noise_sigma_static",
        "noise_sigma_dynamic", "gain_flicker_sigma"})
    EXPECT_TRUE(j.contains(key)) << key;
  EXPECT_EQ(j["cameras"].get<int>(), 6);
  EXPECT_TRUE(j["static_pixels_identical"].get<bool>());
  EXPECT_DOUBLE_EQ(j["pixels_identical_fraction"].get<double>(), 1.0);
  EXPECT_EQ(j["noise_sigma_static"]["full"], j["noise_sigma_static"]["incremental"]);
  EXPECT_GT(j["speedup_vs_full_render"].get<double>(), 0.0);
}

TEST(Cli, TheOccupancyBuilderAlarmsWhenAFrameSetIsOverItsBudget) {
  std::string xml = read(kQos);
  const std::string frames =
      "<latencyBudget><duration><sec>0</sec><nanosec>10000000</nanosec></duration></latencyBudget>";
  for (auto b = xml.find(frames); b != std::string::npos; b = xml.find(frames))
    xml.replace(b, frames.size(),
                "<latencyBudget><duration><sec>0</sec><nanosec>500000</nanosec></duration></latencyBudget>");
  const std::string budget =
      "<latencyBudget><duration><sec>0</sec><nanosec>30000000</nanosec></duration></latencyBudget>";
  const auto at = xml.find("profile_name=\"object_detections.writer\"");
  ASSERT_NE(at, std::string::npos);
  for (int i = 0; i < 2; ++i) {  // the writer's and the reader's
    const auto b = xml.find(budget, at);
    ASSERT_NE(b, std::string::npos);
    xml.replace(b, budget.size(),
                "<latencyBudget><duration><sec>0</sec><nanosec>1000000</nanosec></duration></latencyBudget>");
  }
  const auto qos = write("tight_budget.xml", xml);
  const auto out = tmp("over_budget");
  fs::remove_all(out);
  const auto r = run_cli("run world robot cameras occupancy --duration 3 --config " + kConfig + " --qos " + qos +
                             " --domain 149" + cell_state() + " --out " + out + " --json " + out + "/r.json",
                         "over_budget");
  ASSERT_EQ(r.code, 0) << r.out << r.err;
  const auto j = load_json(out + "/r.json");
  const auto& occ = j["occupancy"];
  EXPECT_GT(occ["component"]["frame_sets_processed"].get<long>(), 40);
  EXPECT_EQ(occ["component"]["frame_sets_over_budget"].get<long>(),
            occ["component"]["frame_sets_processed"].get<long>());
  EXPECT_GE(occ["alarms"].value("processing_over_budget", 0L), 1);
}

TEST(Cli, TimingPrototypeReproducesThePublishedFigures) {
  const auto out = tmp("timing");
  fs::remove_all(out);
  fs::create_directories(out);
  const auto r =
      run_cli("timing --prototype --qos " + kQos + " --svg " + out + "/t.svg --json " + out + "/t.json", "timing");
  ASSERT_EQ(r.code, 0) << r.out << r.err;
  EXPECT_NE(r.out.find("seed (published)"), std::string::npos) << r.out;
  const auto j = load_json(out + "/t.json");
  EXPECT_NEAR(j["rate_hz"].get<double>(), 22.7, 0.05);
  EXPECT_NEAR(j["processing_lag_mean_ms"].get<double>(), 151.0, 1e-6);
  ASSERT_EQ(j["grabber_wait_ms"].size(), j["host_wait_ms"].size());
  ASSERT_EQ(j["grabber_wait_ms"].size(), j["processing_lag_ms"].size());
  EXPECT_DOUBLE_EQ(j["host_wait_ms"].back().get<double>(), 39.0);
  EXPECT_DOUBLE_EQ(j["terms_ms"]["df"].get<double>(), 130.0);
  EXPECT_EQ(read(out + "/t.svg").rfind("<svg", 0), 0u);
}

// Table 3.2 with ten runs per cell on the measured cell: every cell caught at 100 %, the belt
// at about the seed's speeds, the plot written; a shorter run repeats the same runs exactly.
TEST(Cli, TheCatchExperimentReproducesTable32) {
  const auto out = tmp("experiment_catch");
  fs::remove_all(out);
  fs::create_directories(out);
  const auto r = run_cli("experiment catch --runs 10" + common(150) + " --out " + out + " --json " + out + "/c.json",
                         "experiment_catch");
  ASSERT_EQ(r.code, 0) << r.out << r.err;
  EXPECT_NE(r.out.find("Table 3.2"), std::string::npos) << r.out;
  const auto j = load_json(out + "/c.json");
  ASSERT_EQ(j["cells"].size(), 6u);
  std::map<double, int> per_dq;
  for (const auto& c : j["cells"]) {
    ++per_dq[c["dq_ms"].get<double>()];
    const double nominal = c["nominal_speed_mm_s"].get<double>();
    EXPECT_EQ(c["runs"].get<int>(), 10);
    EXPECT_EQ(c["caught"].get<int>(), 10) << c.dump();
    EXPECT_DOUBLE_EQ(c["catch_rate_pct"].get<double>(), 100.0);
    EXPECT_NEAR(c["speed_mm_s"].get<double>(), nominal, 0.06 * nominal);
    EXPECT_GE(c["speed_stdev_mm_s_range"][0].get<double>(), 0.2);
    EXPECT_LE(c["speed_stdev_mm_s_range"][1].get<double>(), 5.0);
    EXPECT_LT(c["error_mm"].value("max", 1e9), c["tolerance_mm"].get<double>());
    // the seed's lags: its pipeline's Δl (151 ms in steady state) and 23 Hz
    EXPECT_NEAR(c["lags_ms"]["processing"]["median"].get<double>(), 151.0, 12.0);
  }
  EXPECT_EQ(per_dq[40.0], 3);
  EXPECT_EQ(per_dq[80.0], 3);
  EXPECT_GT(j["faster_than_real_time"].get<double>(), 1.0);
  EXPECT_EQ(read(out + "/catch_table.svg").rfind("<svg", 0), 0u);
  // repeatable: the first two runs of every cell again, alone
  const auto again = run_cli(
      "experiment catch --runs 2 --jobs 1" + common(150) + " --out " + out + "/again --json " + out + "/again.json",
      "experiment_catch_again");
  ASSERT_EQ(again.code, 0) << again.err;
  const auto k = load_json(out + "/again.json");
  for (std::size_t c = 0; c < 6; ++c)
    for (std::size_t run = 0; run < 2; ++run)
      EXPECT_EQ(k["cells"][c]["runs_detail"][run]["error_mm"], j["cells"][c]["runs_detail"][run]["error_mm"])
          << "cell " << c << " run " << run;
}

// In real time over DDS: every Table 3.2 cell, each run a live cell (every component on its own
// participant) with the run's Δq written into its own contracts; the lags are the pipeline's,
// measured, and the Δq shows in the tracker's measured rate.
TEST(Cli, TheCatchExperimentRunsInRealTimeOverDds) {
  const auto out = tmp("experiment_live");
  fs::remove_all(out);
  fs::create_directories(out);
  const auto r =
      run_cli("experiment catch --realtime --runs 1" + common(153) + " --out " + out + " --json " + out + "/c.json",
              "experiment_live");
  ASSERT_EQ(r.code, 0) << r.out << r.err;
  const auto j = load_json(out + "/c.json");
  EXPECT_EQ(j["clock"], "real time over DDS");
  EXPECT_EQ(j["table_lags"], "measured");
  ASSERT_EQ(j["cells"].size(), 6u);
  for (const auto& c : j["cells"]) {
    const double dq = c["dq_ms"].get<double>();
    ASSERT_EQ(c["runs"].get<int>(), 1);
    EXPECT_EQ(c["caught"].get<int>(), 1) << c.dump();
    EXPECT_NEAR(c["speed_mm_s"].get<double>(), c["nominal_speed_mm_s"].get<double>(),
                0.06 * c["nominal_speed_mm_s"].get<double>());
    // measured from the stamps: capture to tracked state well inside the detection budget,
    // and a measurement waits at most one Δq for the tracking line
    EXPECT_GT(c["lags_ms"]["processing"]["median"].get<double>(), 0.0);
    EXPECT_LT(c["lags_ms"]["processing"]["median"].get<double>(), 30.0);
    EXPECT_LE(c["lags_ms"]["pickup"]["max"].get<double>(), dq + 5.0) << c["lags_ms"].dump();
    const auto& run = c["runs_detail"][0];
    const auto report = load_json(run["report_file"].get<std::string>());
    const auto contracts = manyeyes::dds::ContractSet::load(report["contracts_file"].get<std::string>());
    EXPECT_DOUBLE_EQ(*contracts.role("tracked_object").period_ms, dq);
    EXPECT_DOUBLE_EQ(contracts.role("tracked_object").writer.deadline_ms, 1.5 * dq);
    expect_rate(report, "manyeyes/tracker/object", 1000.0 / dq);
    EXPECT_TRUE(report["caught"].get<bool>());
  }
  EXPECT_LE(j["faster_than_real_time"].get<double>(), 1.0);
}

// A run whose generated contracts cannot hold stops the experiment with the contract's error
// (exit 2, the generated file named), not a crash: here a contract file that holds at Δq 100 ms
// with 30 ms budgets on the tracker's topic, which the table's Δq 40 ms cannot fit.
TEST(Cli, ARealTimeRunWhoseContractsCannotHoldStopsTheExperimentByName) {
  const auto out = tmp("experiment_live_contracts");
  fs::remove_all(out);
  fs::create_directories(out);
  std::string xml = read(kQos);
  const auto start = xml.find("profile_name=\"tracked_object.writer\"");
  const auto end = xml.find("profile_name=\"alter_command.writer\"");
  ASSERT_NE(start, std::string::npos);
  ASSERT_NE(end, std::string::npos);
  std::string part = xml.substr(start, end - start);
  auto replace_all = [&](const std::string& from, const std::string& to) {
    for (auto at = part.find(from); at != std::string::npos; at = part.find(from, at + to.size()))
      part.replace(at, from.size(), to);
  };
  replace_all("<nanosec>5000000</nanosec>", "<nanosec>30000000</nanosec>");    // budgets 5 -> 30 ms
  replace_all("<nanosec>60000000</nanosec>", "<nanosec>150000000</nanosec>");  // deadlines 60 -> 150 ms
  replace_all("<value>40</value>", "<value>100</value>");                      // Δq 40 -> 100 ms
  xml.replace(start, end - start, part);
  const std::string qos = out + "/contracts.xml";
  std::ofstream(qos) << xml;
  ASSERT_TRUE(manyeyes::dds::ContractSet::check(qos).empty()) << "the base file must hold";
  const auto r = run_cli("experiment catch --realtime --runs 1 --config " + kConfig + " --qos " + qos +
                             " --domain 153" + cell_state() + " --out " + out,
                         "experiment_live_contracts");
  EXPECT_EQ(r.code, 2) << r.out << r.err;
  EXPECT_NE(r.err.find(out + "/runs/"), std::string::npos) << r.err;  // the run's generated file
  EXPECT_NE(r.err.find("manyeyes.chain"), std::string::npos) << r.err;
  EXPECT_EQ(r.err.find("terminate"), std::string::npos) << r.err;
}

// The simulated clock's options are refused with --realtime rather than ignored, and so are the
// sweeps' run count without the sweeps.
TEST(Cli, TheRealTimeCatchExperimentRefusesTheSimulatedClocksOptions) {
  for (const std::string option : {"--lags ours", "--sweeps", "--jobs 2"}) {
    const auto r = run_cli(
        "experiment catch --realtime --runs 1 " + option + common(153) + " --out " + tmp("experiment_live_refused"),
        "experiment_live_refused");
    EXPECT_EQ(r.code, 2) << option << "\n" << r.out << r.err;
    EXPECT_NE(r.err.find(option.substr(0, option.find(' '))), std::string::npos) << r.err;
    EXPECT_NE(r.err.find("--realtime"), std::string::npos) << r.err;
  }
  // and the sweeps' run count without the sweeps
  const auto r =
      run_cli("experiment catch --runs 1 --sweep-runs 2" + common(153) + " --out " + tmp("experiment_live_refused"),
              "experiment_sweep_runs_refused");
  EXPECT_EQ(r.code, 2) << r.out << r.err;
  EXPECT_NE(r.err.find("--sweep-runs"), std::string::npos) << r.err;
  EXPECT_NE(r.err.find("--sweeps"), std::string::npos) << r.err;
}

// A bad calibration file stops the experiment before any run, naming the file and field.
TEST(Cli, TheCatchExperimentRefusesABadCalibration) {
  const auto dir = tmp("experiment_bad_calibration");
  fs::remove_all(dir);
  fs::copy(kCalibration, dir, fs::copy_options::recursive);
  const std::string file = dir + "/camera_2.yaml";
  std::string text = read(file);
  const auto at = text.find("camera_matrix");
  ASSERT_NE(at, std::string::npos);
  text.replace(at, 13, "camera_matrx");
  std::ofstream(file) << text;
  const auto r = run_cli("experiment catch --runs 1" + without_cell_state(151) + " --calibration " + dir +
                             " --collage " + kCollage + " --out " + dir + "/out",
                         "experiment_bad");
  EXPECT_EQ(r.code, 2) << r.out << r.err;
  EXPECT_NE(r.err.find(file), std::string::npos) << r.err;
  EXPECT_NE(r.err.find("camera_matrix"), std::string::npos) << r.err;
}

// Frame sets before the first joint state are dropped (the arm cannot be masked); once the
// robot reports, the object is found: the sets dropped at start-up must not cost the builder
// its backgrounds (they did: loaded by a dropped set, never handed over, every later set empty).
TEST(Cli, TheOccupancyBuilderFindsTheObjectOnceTheRobotReports) {
  const auto out = tmp("pose_late");
  fs::remove_all(out);
  fs::create_directories(out);
  const std::string cell = kBin + " run world cameras occupancy --duration 8" + common(152) + " --out " + out +
                           " --json " + out + "/cell.json > " + out + "/cell.txt 2>&1";
  const std::string robot =
      "sleep 3; " + kBin + " run robot --duration 4" + common(152) + " --out " + out + " > /dev/null 2>&1";
  const std::string rec = "sleep 1; " + kBin + " record --topics object_detections,joint_state --duration 6.5" +
                          without_cell_state(152) + " --out " + out + "/d.mcap > /dev/null 2>&1";
  const int status = std::system(("(" + cell + " & " + robot + " & " + rec + "; wait)").c_str());
  ASSERT_TRUE(WIFEXITED(status));
  const auto j = load_json(out + "/cell.json");
  EXPECT_GT(j["occupancy"]["alarms"].value("robot_pose_unknown", 0L), 10) << read(out + "/cell.txt");
  const auto detections = decode_topic<ObjectDetectionsPubSubType>(out + "/d.mcap", "manyeyes/occupancy/detections");
  ASSERT_GT(detections.size(), 40u);
  std::size_t seen = 0;
  for (const auto& d : detections) seen += !d.detections().empty() && d.cameras_used() >= 3;
  EXPECT_GT(seen, detections.size() * 9 / 10) << seen << " of " << detections.size() << " sets found the object";
}

// The camera frames' copies (docs/performance.md, "copies per frame"). Cameras in a process of
// their own on this host: every frame is rendered into a loan in its writer's shared segment and
// the builder reads it there by data-sharing, so the assembler's copy into its set is the only
// one. In one process, intraprocess delivery copies a frame into the reader's pool and a loan's
// payload is the type's full 1.3 MB, so the writer serializes instead: each counted as it was.
namespace {
// `manyeyes bench NAME --seconds S` on the kept cell state in runs of its own (bounded by
// `within_s`): its result, its heading checked, and its JSON (null when it failed).
std::pair<Result, nlohmann::json> run_bench(const std::string& name, int seconds, int domain,
                                            const std::string& heading, int within_s) {
  const auto out = tmp("bench_" + name);
  fs::remove_all(out);
  const auto r = run_cli("bench " + name + " --seconds " + std::to_string(seconds) + recorded_cell_state(domain) +
                             " --out " + out + " --json " + out + "/r.json",
                         "bench_" + name, within_s);
  if (r.code != 0) return {r, nullptr};
  EXPECT_NE(r.out.find(heading), std::string::npos) << r.out;
  return {r, load_json(out + "/r.json")};
}

// the camera_frame endpoints of a component's report, by direction
std::vector<nlohmann::json> frame_endpoints(const nlohmann::json& component, const std::string& direction) {
  std::vector<nlohmann::json> out;
  for (const auto& e : component["endpoints"])
    if (e["role"] == "camera_frame" && e["direction"] == direction) out.push_back(e);
  return out;
}
}  // namespace

TEST(Cli, CameraFramesGoToAnotherProcessOnLoansAndAreCopiedOnlyIntoTheSet) {
  const auto out = tmp("frames_on_loan");
  fs::remove_all(out);
  fs::create_directories(out);
  const std::string cell = recorded_cell_state(158) + " --duration 6";
  Result cameras;
  std::thread camera_process([&] {
    cameras = run_cli("run cameras" + cell + " --out " + out + " --json " + out + "/cameras.json", "loan_cameras", 120);
  });
  const auto builder = run_cli(
      "run world robot occupancy" + cell + " --out " + out + " --json " + out + "/builder.json", "loan_builder", 120);
  camera_process.join();
  ASSERT_EQ(cameras.code, 0) << cameras.out << cameras.err;
  ASSERT_EQ(builder.code, 0) << builder.out << builder.err;
  const auto written = frame_endpoints(load_json(out + "/cameras.json")["cameras"], "out");
  const auto b = load_json(out + "/builder.json")["occupancy"];
  const auto taken = frame_endpoints(b, "in");
  ASSERT_EQ(written.size(), 6u);
  ASSERT_EQ(taken.size(), 6u);
  std::map<std::string, long> sent;
  for (const auto& w : written) {
    EXPECT_GT(w["samples"].get<long>(), 0) << w.dump();
    EXPECT_EQ(w["loaned"], w["samples"]) << "a frame was serialized with only a data-sharing reader: " << w.dump();
    EXPECT_EQ(w["serialized"].get<long>(), 0) << w.dump();
    EXPECT_EQ(w["loans_refused"].get<long>(), 0) << w.dump();
    sent[w["topic"]] = w["samples"].get<long>();
  }
  long delivered = 0;
  for (const auto& r : taken) {
    const auto& paths = r["paths"];
    EXPECT_GT(paths["data_sharing"].get<long>(), 0) << "no frame by data-sharing: " << r.dump();
    EXPECT_EQ(paths["data_sharing"], r["samples"]) << r.dump();
    EXPECT_EQ(paths["intraprocess"].get<long>() + paths["network"].get<long>(), 0) << r.dump();
    EXPECT_DOUBLE_EQ(r["path_copies_per_sample"].get<double>(), 0.0) << r.dump();
    // taken and overwritten, at most what the camera says it sent
    EXPECT_LE(r["samples"].get<long>() + r["overwritten"].get<long>(), sent[r["topic"]]) << r.dump();
    delivered += r["samples"].get<long>();
  }
  // the assembler copies each frame it fuses once, and the sets it carved came of those copies
  const auto& occ = b["component"];
  EXPECT_GT(occ["frames_copied"].get<long>(), 0) << occ.dump();
  EXPECT_LE(occ["frames_copied"].get<long>(), delivered);
  EXPECT_GT(occ["frame_sets_processed"].get<long>(), 0) << occ.dump();
  EXPECT_NE(builder.out.find("by data_sharing (0.0 copies each)"), std::string::npos) << builder.out;

  // the same cell in one process: serialized once, copied once more into the reader's pool
  const auto one = run_cli("run world robot cameras occupancy" + recorded_cell_state(159) + " --duration 4 --out " +
                               out + "/one --json " + out + "/one.json",
                           "loan_one_process", 120);
  ASSERT_EQ(one.code, 0) << one.out << one.err;
  const auto j = load_json(out + "/one.json");
  for (const auto& w : frame_endpoints(j["cameras"], "out")) {
    EXPECT_GT(w["samples"].get<long>(), 0) << w.dump();
    EXPECT_EQ(w["serialized"], w["samples"]) << "a loan with a reader in the writer's process: " << w.dump();
  }
  for (const auto& r : frame_endpoints(j["occupancy"], "in")) {
    EXPECT_EQ(r["paths"]["intraprocess"], r["samples"]) << r.dump();
    EXPECT_GT(r["samples"].get<long>(), 0) << r.dump();
    EXPECT_DOUBLE_EQ(r["path_copies_per_sample"].get<double>(), 1.0) << r.dump();
  }
}

// bench frames' documented fields: both layouts, their copies as the cells counted them, and
// each ratio the quotient of what it says.
TEST(Cli, TheFramesBenchmarkComparesOneProcessWithTwo) {
  const auto [r, j] = run_bench("frames", 5, 160, "== camera frames to the occupancy builder", 200);
  ASSERT_EQ(r.code, 0) << r.out << r.err;
  const auto& one = j["layouts"]["one_process"];
  const auto& two = j["layouts"]["two_processes"];
  EXPECT_EQ(one["copies_per_frame"]["frames_on_loan"].get<long>(), 0) << one.dump();
  EXPECT_EQ(two["copies_per_frame"]["frames_on_loan"], two["copies_per_frame"]["frames_written"]) << two.dump();
  EXPECT_DOUBLE_EQ(one["copies_per_frame"]["writer"].get<double>(), 1.0);
  EXPECT_DOUBLE_EQ(one["copies_per_frame"]["transport"].get<double>(), 1.0);
  EXPECT_DOUBLE_EQ(two["copies_per_frame"]["writer"].get<double>(), 0.0);
  EXPECT_DOUBLE_EQ(two["copies_per_frame"]["transport"].get<double>(), 0.0);
  for (const auto* layout : {&one, &two})
    for (const char* s : {"capture_to_reception", "capture_to_set_released", "capture_to_detections_written"}) {
      const auto& st = (*layout)["stages"][s];
      EXPECT_GT(st["samples"].get<long>(), 0) << s;
      EXPECT_LE(st["median_ms"].get<double>(), st["p99_ms"].get<double>()) << s;
    }
  EXPECT_NEAR(j["two_over_one"]["capture_to_reception_p99"].get<double>(),
              two["stages"]["capture_to_reception"]["p99_ms"].get<double>() /
                  one["stages"]["capture_to_reception"]["p99_ms"].get<double>(),
              1e-9);
  EXPECT_NEAR(j["two_over_one"]["copies"].get<double>(),
              two["copies_per_frame"]["total"].get<double>() / one["copies_per_frame"]["total"].get<double>(), 1e-9);
}

// bench latency's documented fields on a short live cell: every stage from the capture stamp
// with its median, p99 and floor, the floors measured alone, and the commander's Δc task. Its
// ratios are figures for docs/performance.md, not asserted here; what must hold on any machine
// is that the chain was measured end to end and each number is what it says.
TEST(Cli, TheLatencyBenchmarkWritesEveryStageBesideItsFloor) {
  const auto [r, j] = run_bench("latency", 8, 215, "== capture to command", 280);
  ASSERT_EQ(r.code, 0) << r.out << r.err;
  const auto& f = j["floors"];
  for (const char* k : {"render", "transport", "carve"}) {
    EXPECT_GT(f[k]["median_ms"].get<double>(), 0) << k;
    EXPECT_GT(f[k]["samples"].get<long>(), 0) << k;
  }
  // Δq and Δc as the contracts give them
  const auto contracts = manyeyes::dds::ContractSet::load(kQos);
  const double dq = manyeyes::ns_to_ms(contracts.role("tracked_object").period());
  const double dc = manyeyes::ns_to_ms(contracts.role("alter_command").period());
  EXPECT_DOUBLE_EQ(f["tracker_period_ms"].get<double>(), dq);
  EXPECT_DOUBLE_EQ(f["commander_period_ms"].get<double>(), dc);
  double previous_floor = 0;
  for (const char* s : {"capture_to_reception", "capture_to_carve_done", "capture_to_detections", "capture_to_track",
                        "capture_to_first_alter"}) {
    ASSERT_TRUE(j["stages"].contains(s)) << s;
    const auto& st = j["stages"][s];
    EXPECT_GT(st["samples"].get<long>(), 0) << s;
    EXPECT_GT(st["median_ms"].get<double>(), 0) << s;
    EXPECT_LE(st["median_ms"].get<double>(), st["p99_ms"].get<double>()) << s;
    EXPECT_GE(st["floor_ms"].get<double>(), previous_floor) << s << ": a later stage contains the earlier ones";
    previous_floor = st["floor_ms"].get<double>();
    EXPECT_NEAR(st["p99_over_floor"].get<double>(), st["p99_ms"].get<double>() / st["floor_ms"].get<double>(), 1e-9)
        << s;
  }
  // the stages are cumulative from one capture stamp: each at least the one before it
  EXPECT_LE(j["stages"]["capture_to_reception"]["median_ms"].get<double>(),
            j["stages"]["capture_to_carve_done"]["median_ms"].get<double>());
  EXPECT_LE(j["stages"]["capture_to_carve_done"]["median_ms"].get<double>(),
            j["stages"]["capture_to_detections"]["median_ms"].get<double>());
  const auto& c = j["commander"];
  EXPECT_DOUBLE_EQ(c["period_ms"].get<double>(), dc);
  // ticking at Δc for at least half of the 8 s run (the cell starts its tasks after discovery)
  EXPECT_GT(c["ticks"].get<long>(), static_cast<long>(4000 / dc));
  EXPECT_GE(c["period_jitter_max_ms"].get<double>(), c["period_jitter_p99_ms"].get<double>());
  // the frames' copies, as the cell counted them: the demo is one process, so each frame is
  // serialized (writer 1) and copied into the builder's reader pool (intraprocess, 1)
  const auto& cp = j["copies_per_frame"];
  EXPECT_EQ(cp["frames_on_loan"].get<long>(), 0) << cp.dump();
  EXPECT_DOUBLE_EQ(cp["writer"].get<double>(), 1.0) << cp.dump();
  EXPECT_DOUBLE_EQ(cp["transport"].get<double>(), 1.0) << cp.dump();
  EXPECT_EQ(cp["paths"]["intraprocess"], cp["frames_taken"]) << cp.dump();
  EXPECT_GT(cp["assembler"].get<double>(), 0.5) << cp.dump();
  EXPECT_LE(cp["assembler"].get<double>(), 1.0) << cp.dump();
  EXPECT_NEAR(cp["total"].get<double>(),
              cp["writer"].get<double>() + cp["transport"].get<double>() + cp["reader"].get<double>() +
                  cp["assembler"].get<double>(),
              1e-12);
  EXPECT_TRUE(j["caught"].get<bool>()) << r.out;
}
