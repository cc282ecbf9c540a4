// Seeing the cell: a live demo served to Foxglove's own ws-protocol client, its run page and
// an experiment's page in Debian's chromium, and a recording exported for Foxglove checked
// with Foxglove's reader and schema definitions (tests/viewer-check, tests/mcap-check: none
// of them our code).
#include <gtest/gtest.h>

#include "support/cli.hpp"

using namespace manyeyes_test;

namespace {
const std::string kViewerCheck = kSrc + "/tests/viewer-check";
const std::string kMcapCheck = kSrc + "/tests/mcap-check/check.mjs";

}  // namespace

// With `demo --bridge` running, Foxglove's client sees a compressed image per camera at 5 Hz
// or more, the occupancy map as cubes, the frames and every raw topic with its IDL; what
// arrives is what the bridge says it sent, and the cell's steady state stays quiet.
TEST(Viewer, ALiveBridgeServesTheCellToFoxglovesClient) {
  constexpr int kDomain = 190;
  const int port = 20000 + kDomain;
  const auto out = tmp("bridge");
  fs::remove_all(out);
  fs::create_directories(out);
  const std::string demo = kBin + " demo" + common(kDomain) + " --bridge " + std::to_string(port) + " --out " + out +
                           "/run --json " + out + "/r.json > " + out + "/demo.txt 2>&1";
  // The client connects once the bridge listens (it retries until then, at most 120 s, and
  // says so), subscribes to everything but the raw camera frames (a viewer watches the
  // images), and ends when the demo's end closes the connection. It runs at nice 10: a viewer
  // belongs on another PC, and here it shares the cell's two cores.
  const std::string client = "nice -n 10 node " + kViewerCheck +
                             "/ws-client.mjs ws://127.0.0.1:" + std::to_string(port) +
                             " --connect-within 120 --skip-raw '^manyeyes/camera/[0-9]+/frame$' --json " + out +
                             "/client.json > " + out + "/client.txt 2>&1";
  const int status = std::system(("bash -c \"" + demo + " & d=\\$!; " + client + "; c=\\$?; wait \\$d; e=\\$?; " +
                                  "echo \\$e > " + out + "/demo_rc; exit \\$c\"")
                                     .c_str());
  ASSERT_TRUE(WIFEXITED(status) && WEXITSTATUS(status) == 0) << "the client failed:\n"
                                                             << read(out + "/client.txt") << read(out + "/demo.txt");
  EXPECT_EQ(read(out + "/demo_rc"), "0\n") << read(out + "/demo.txt");
  const auto c = load_json(out + "/client.json");
  const auto r = load_json(out + "/r.json");
  EXPECT_EQ(c["subprotocol"], "foxglove.websocket.v1");
  EXPECT_TRUE(c["errors"].empty()) << c["errors"].dump(1);
  EXPECT_TRUE(c["status"].empty()) << c["status"].dump(1);
  const auto& ch = c["channels"];
  ASSERT_TRUE(r.contains("bridge")) << "the demo's report has no bridge section";
  // what the bridge says it sent this client, channel by channel
  ASSERT_EQ(r["bridge"]["clients"].size(), 1u) << r["bridge"].dump(1);
  const auto& sent = r["bridge"]["clients"][0]["channels"];
  for (const auto& [topic, s] : sent.items()) {
    ASSERT_TRUE(ch.contains(topic)) << topic;
    EXPECT_EQ(ch[topic]["messages"].get<long>(), s["sent"].get<long>()) << topic;
    EXPECT_EQ(s["dropped"].get<long>(), 0) << topic;
    EXPECT_EQ(s["unsent"].get<long>(), 0) << topic << ": still queued when the client went";
  }
  const auto cell = load_json(out + "/run/report.json");
  long cameras = 0;
  for (const auto& cam : cell["components"]["cameras"]["component"]["cameras"]) {
    const std::string image = "/camera_" + std::to_string(cam["id"].get<int>()) + "/image";
    ASSERT_TRUE(ch.contains(image)) << image;
    EXPECT_EQ(ch[image]["schemaName"], "foxglove.CompressedImage");
    EXPECT_EQ(ch[image]["invalid"], 0) << ch[image].dump();
    EXPECT_GE(ch[image]["rate_hz"].get<double>(), 5.0) << image << ": " << ch[image].dump();
    const std::string cal = "/camera_" + std::to_string(cam["id"].get<int>()) + "/calibration";
    EXPECT_GE(ch[cal]["messages"].get<long>(), 1) << cal;
    ++cameras;
  }
  EXPECT_EQ(cameras, 6);
  EXPECT_GT(ch["/scene/occupancy"]["messages"].get<long>(), 0);
  EXPECT_GT(ch["/scene/occupancy"]["max_cubes"].get<long>(), 0) << "no occupied voxel was ever drawn";
  EXPECT_EQ(ch["/scene/robot"]["max_cylinders"], 6);
  // one scene per detections sample (the protective field, of the same type, has its own)
  EXPECT_NEAR(ch["/scene/detections"]["messages"].get<double>(),
              ch["manyeyes/occupancy/detections"]["messages"].get<double>(), 3.0);
  EXPECT_GT(ch["/scene/field"]["messages"].get<long>(), 0);
  EXPECT_GT(ch["/scene/track"]["messages"].get<long>(), 0);
  const auto frames = ch["/tf"]["frames"];
  for (const char* f : {"camera_0", "camera_5", "tool"})
    EXPECT_NE(std::find(frames.begin(), frames.end(), f), frames.end()) << f << " not in " << frames.dump();
  for (const auto& [topic, x] : ch.items()) {
    EXPECT_EQ(x["invalid"], 0) << topic << ": " << x["first_invalid"];
    if (x["encoding"] == "cdr") {
      EXPECT_EQ(x["schemaEncoding"], "omgidl") << topic;
      if (x["subscribed"].get<bool>() && x["messages"].get<long>() > 0) {
        EXPECT_FALSE(x["sample"].is_null()) << topic;
      }
    }
  }
  // every raw topic of the cell is advertised with its IDL
  for (const auto& [topic, t] : cell["topics"].items()) {
    ASSERT_TRUE(ch.contains(topic)) << topic << " is not advertised";
    EXPECT_EQ(ch[topic]["encoding"], "cdr") << topic;
  }
  // Nothing was lost for the viewer, and the bridge never fell behind.
  EXPECT_EQ(r["alarms"].value("viewer_dropped", 0L), 0);
  EXPECT_EQ(r["bridge"]["queue_dropped"], 0);
  EXPECT_EQ(r["bridge"]["handler_failures"], 0);
  for (const auto& [topic, x] : r["bridge"]["channels"].items()) EXPECT_EQ(x["malformed"], 0) << topic;
  // The cell's steady state holds its contracts with a viewer connected, by the standard the
  // in-process demo is held to (Cli.InProcessDemoWritesTheDocumentedReport): no sustained
  // deadline misses. This VM's demo has stray sub-millisecond excursions of timing that no
  // measured pause explains, with or without a viewer (docs/viewing.md gives the counts): they
  // are printed here, not hidden.
  const auto& episodes = r["deadline_miss_episodes"];
  const double steady_ms = 1e3 * (r["measured_s"].get<double>() - r["warmup_s"].get<double>());
  EXPECT_LE(episodes["total_ms"].get<double>(), 0.05 * steady_ms) << episodes.dump() << r["alarm_log"].dump(1);
  EXPECT_LE(episodes["longest_ms"].get<double>(), 400.0) << episodes.dump();
  std::cout << "steady-state alarms no pause explains, with a viewer connected: "
            << r["alarms_steady_state_unexplained"].dump() << "\n";
  for (const char* kind : {"viewer_dropped", "malformed_sample", "handler_failed", "input_dropped"})
    EXPECT_EQ(r["alarms"].value(kind, 0L), 0) << kind;

  // and its page renders, every plot and every figure as the JSON has it
  const auto p = check_page(out + "/run/report.html", out + "/run/report.json",
                            "trajectory_top,trajectory_time,lags,timing,alarms,rates", "bridge");
  EXPECT_GT(p.value("fields_checked", 0), 30);
}

// The experiments' pages: the Table 3.2 grid with its plots.
TEST(Viewer, TheCatchExperimentsPageRendersItsGridAndPlots) {
  const auto out = tmp("experiment_page");
  fs::remove_all(out);
  const auto r = run_cli("experiment catch --runs 2 --jobs 2" + common(191) + " --out " + out, "experiment_page");
  ASSERT_EQ(r.code, 0) << r.out << r.err;
  ASSERT_TRUE(fs::exists(out + "/report.html")) << r.out;
  const auto p = check_page(out + "/report.html", out + "/catch_experiment.json", "table", "experiment");
  EXPECT_GE(p.value("fields_checked", 0), 6 * 9) << "the Table 3.2 grid: 6 cells of 9 figures";
}

// A recording exported for Foxglove: the raw channels as they were, and beside them the
// foxglove.* channels, every message valid by @foxglove/schemas (tests/mcap-check).
TEST(Viewer, AnExportedRecordingHoldsFoxgloveChannelsValidByItsSchemas) {
  const auto out = tmp("export");
  fs::remove_all(out);
  fs::create_directories(out);
  const std::string in = kSrc + "/tests/data/catch_small.mcap";
  const auto r = run_cli("export --foxglove " + in + " " + out + "/fox.mcap --config " + kSrc +
                             "/tests/data/small_cell.yaml --json " + out + "/export.json",
                         "export");
  ASSERT_EQ(r.code, 0) << r.out << r.err;
  const int check = std::system(
      ("node " + kMcapCheck + " " + out + "/fox.mcap --json " + out + "/check.json > " + out + "/check.txt 2>&1")
          .c_str());
  ASSERT_TRUE(WIFEXITED(check) && WEXITSTATUS(check) == 0) << read(out + "/check.txt");
  const int source = std::system(
      ("node " + kMcapCheck + " " + in + " --json " + out + "/source.json > " + out + "/source.txt 2>&1").c_str());
  ASSERT_TRUE(WIFEXITED(source) && WEXITSTATUS(source) == 0) << read(out + "/source.txt");
  const auto e = load_json(out + "/export.json"), c = load_json(out + "/check.json"),
             s = load_json(out + "/source.json");
  // the raw channels unchanged, the Foxglove ones added
  for (const auto& [topic, t] : s["topics"].items()) EXPECT_EQ(c["topics"][topic]["messages"], t["messages"]) << topic;
  long foxglove = 0;
  const auto& topics = c["topics"];
  for (const auto& [topic, t] : topics.items())
    if (t.contains("encoding") && t["encoding"] == "json") foxglove += t["messages"].get<long>();
  EXPECT_EQ(foxglove, e["foxglove_messages"].get<long>());
  EXPECT_EQ(e["malformed"], 0);
  // the recording holds six cameras, the robot, the tracker and the detections (no map)
  for (int cam = 0; cam < 6; ++cam)
    for (const char* what : {"/image", "/calibration"}) {
      const std::string topic = "/camera_" + std::to_string(cam) + what;
      ASSERT_TRUE(topics.contains(topic)) << topic << " not in " << topics.dump(1);
      EXPECT_GT(topics[topic]["messages"].get<long>(), 0) << topic;
    }
  for (const char* topic : {"/scene/robot", "/scene/track", "/scene/detections", "/tf"}) {
    ASSERT_TRUE(topics.contains(topic)) << topic;
    EXPECT_GT(topics[topic]["messages"].get<long>(), 0) << topic;
  }
  EXPECT_EQ(topics["/camera_0/image"]["type"], "foxglove.CompressedImage");
  // images at the export's 10 Hz of the recording's 30 Hz frames
  EXPECT_NEAR(static_cast<double>(topics["/camera_0/image"]["messages"].get<long>()),
              topics["manyeyes/camera/0/frame"]["messages"].get<long>() / 3.0, 2.0);
  EXPECT_GT(topics["/scene/detections"]["max_cubes"].get<long>(), 0);
}

TEST(Viewer, TheBridgeRefusesBadOptionsNamingThem) {
  auto r = run_cli("bridge --downscale 3" + without_cell_state(192), "bridge_bad");
  EXPECT_NE(r.code, 0);
  EXPECT_NE((r.out + r.err).find("--downscale"), std::string::npos) << r.out << r.err;
  r = run_cli("export --foxglove /nonexistent.mcap " + tmp("x.mcap"), "export_missing");
  EXPECT_NE(r.code, 0);
  EXPECT_NE((r.out + r.err).find("/nonexistent.mcap"), std::string::npos) << r.out << r.err;
}
