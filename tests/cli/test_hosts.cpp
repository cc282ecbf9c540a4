// The cell on several hosts: network namespaces joined by a bridge, UDP only (demo --hosts),
// with the network faults a cell of PCs meets. Root only, as CI runs; each test its own domain.
#include <gtest/gtest.h>
#include <unistd.h>

#include <cstdio>
#include <iostream>

#include "hosts_fixture.hpp"
#include "support/camera_hosts.hpp"

using namespace manyeyes_test;

// docs/deployment.md's five hosts: the demo catches over UDP and gives every hop's latency,
// the camera hop crossing from both camera hosts to vision.
TEST_F(Hosts, FiveHostsOverUdpCatchAndReportEveryHop) {
  Result r;
  const auto j = demo("five", 170, "--hosts 5", &r);
  ASSERT_FALSE(j.empty());
  print_hops("five hosts", j);
  EXPECT_EQ(j["hosts"], 5);
  EXPECT_EQ(j["transport"], "udp");
  EXPECT_EQ(j["discovery"], "multicast");
  ASSERT_EQ(j["host_layout"].size(), 6u);  // and the monitor
  const auto& cam = j["hops"]["camera_frame@occupancy"];
  EXPECT_EQ(cam["writer_hosts"], "cameras-a,cameras-b");
  EXPECT_EQ(cam["reader_hosts"], "vision");
  EXPECT_EQ(cam["topics"], 6);
  ASSERT_TRUE(cam["latency_median_ms"].is_number()) << cam.dump(1);
  EXPECT_GT(cam["latency_median_ms"].get<double>(), 0);
  const auto& track = j["hops"]["tracked_object@robot"];
  EXPECT_EQ(track["writer_hosts"], "vision");
  EXPECT_EQ(track["reader_hosts"], "control");
  EXPECT_GT(track["samples_received"].get<long>(), 0);
  EXPECT_TRUE(j["caught"].get<bool>()) << r.out;
  EXPECT_EQ(r.code, 0) << r.out << r.err;
}

// A discovery server instead of multicast, and every host behind nftables that pass only the
// ports docs/deployment.md lists (with a server, its port and no multicast): the cell still
// finds itself and catches, so the list is complete.
TEST_F(Hosts, ADiscoveryServerBehindTheDocumentedFirewallCatches) {
  Result r;
  const auto j = demo("server_firewall", 171, "--hosts 5 --discovery-server --firewall", &r);
  ASSERT_FALSE(j.empty());
  print_hops("discovery server, firewall", j);
  EXPECT_EQ(j["discovery"], "server");
  EXPECT_TRUE(j["firewall"].get<bool>());
  const std::string rules = read(tmp("hosts_server_firewall") + "/firewall_vision.nft");
  EXPECT_NE(rules.find("policy drop"), std::string::npos) << rules;
  EXPECT_NE(rules.find("udp dport 11811"), std::string::npos) << rules;
  EXPECT_EQ(rules.find("# discovery, multicast"), std::string::npos) << "multicast is not needed with a server\n"
                                                                     << rules;
  EXPECT_TRUE(j["caught"].get<bool>()) << r.out;
  EXPECT_GT(j["hops"]["camera_frame@occupancy"]["samples_received"].get<long>(), 0);
}

// Random loss on the camera hosts' links: every lost frame is counted against what the camera
// drivers sent and alarmed; at 1 % the catch holds.
TEST_F(Hosts, OnePercentLossIsCountedAndAlarmedAndTheCatchHolds) {
  Result r;
  const auto j = demo("loss1", 172, "--hosts 5 --loss 1", &r);
  ASSERT_FALSE(j.empty());
  const auto& l = j["network_faults"]["loss"];
  std::cout << "1 % loss: " << l.dump() << "\n";
  EXPECT_GT(l["datagrams_dropped"].get<long>(), 0) << l.dump(1);
  EXPECT_GT(l["frames_lost"].get<long>(), 0) << l.dump(1);
  EXPECT_GT(l["sample_lost_alarms"].get<long>(), 0) << "lost frames were not alarmed\n" << l.dump(1);
  EXPECT_EQ(l["frames_sent"].get<long>(), j["hops"]["camera_frame@occupancy"]["samples_sent"].get<long>());
  EXPECT_TRUE(j["caught"].get<bool>()) << r.out;
}

// At 20 % a 300 KB frame of five datagrams is mostly lost: counted and alarmed, whatever the
// catch does (docs/deployment.md states what happens).
TEST_F(Hosts, TwentyPercentLossLosesMostFramesAndSaysSo) {
  const auto j = demo("loss20", 173, "--hosts 5 --loss 20 --duration 6");
  ASSERT_FALSE(j.empty());
  const auto& l = j["network_faults"]["loss"];
  std::cout << "20 % loss: " << l.dump() << "; caught " << j["caught"] << "\n";
  EXPECT_GT(l["frames_lost_percent"].get<double>(), 20) << l.dump(1);
  EXPECT_GT(l["sample_lost_alarms"].get<long>(), 0) << l.dump(1);
}

// Control cut from vision for 1 s once the robot follows: the supervisor holds on the stale
// track and the arm is at rest within the contracts' bound; when the link returns discovery
// recovers, the supervisor resumes and the object is still caught.
TEST_F(Hosts, APartitionBringsTheRobotToRestAndTheCellResumes) {
  Result r;
  const auto j = demo("partition", 174, "--hosts 5 --partition 1@2", &r);
  ASSERT_FALSE(j.empty());
  const auto& p = j["network_faults"]["partition"];
  std::cout << "partition: " << p.dump() << "\n";
  ASSERT_TRUE(p["injected"].get<bool>()) << "the robot never followed, so no partition was cut\n" << r.out;
  ASSERT_TRUE(p["moving_at_cut"].get<bool>()) << p.dump(1);
  ASSERT_TRUE(p["supervisor_stopped"].get<bool>()) << p.dump(1);
  EXPECT_LE(p["at_rest_after_ms"].get<double>(), p["bound_ms"].get<double>()) << p.dump(1);
  ASSERT_FALSE(p["resumed_after_restore_s"].is_null()) << "the supervisor never resumed\n" << p.dump(1);
  EXPECT_TRUE(j["caught"].get<bool>()) << r.out;
}

// One host's stamps 50 ms ahead: the readers on the other hosts raise clock_offset naming
// that host's address, and the supervisor holds (the declared reaction).
TEST_F(Hosts, AClockOffsetIsAlarmedNamingTheHost) {
  const auto j = demo("clock", 175, "--hosts 5 --clock-offset cameras-a=50 --duration 5");
  ASSERT_FALSE(j.empty());
  const auto& k = j["network_faults"]["clock_offset"];
  std::cout << "clock offset: " << k.dump() << "\n";
  EXPECT_EQ(k["address"], "10.77.0.10");
  EXPECT_TRUE(k["detected"].get<bool>()) << k.dump(1);
  EXPECT_GT(k["alarms_naming_the_host"].get<long>(), 0) << k.dump(1);
  EXPECT_NE(k["example"].get<std::string>().find("at 10.77.0.10"), std::string::npos) << k.dump(1);
  EXPECT_GE(k["supervisor_holds"].get<long>(), 1) << k.dump(1);
}

// What --hosts refuses, before it builds anything.
// Cameras that plug in across hosts: twelve cameras, the config's six from the start on cameras-a
// and six no pipeline config lists joining one by one on cameras-b while the cell runs. Each is
// fused within the participant lease of its first frame (the builder's join_ms), and the catch
// holds. The demo starts each camera once the one before is counted in the detections, and ends
// once the last is (the condition, not a guessed time). The deadlines of the other topics are reported, not asserted:
// on a 2-core machine the simulator rendering twelve cameras takes most of a core (docs/deployment.md gives the
// figures).
TEST_F(Hosts, TwelveCamerasOverTwoCameraHostsJoinOneByOne) {
  const std::string twelve = camera_host_config("twelve_cameras.yaml", {0, 1, 2, 3, 4, 5, 6, 7, 8, 9, 10, 11});
  const std::string collage = merged_collage("twelve_collage");
  const std::string calibration = tmp("twelve_calibration");
  fs::remove_all(calibration);
  fs::create_directories(calibration);
  for (const auto& from : {kCalibration, kPlugInCalibration})
    for (const auto& e : fs::directory_iterator(from))
      if (e.path().extension() == ".yaml") fs::create_symlink(e.path(), fs::path(calibration) / e.path().filename());
  fs::copy_file(kCalibration + "/calibration_report.json", calibration + "/calibration_report.json");
  fs::copy_file(kCollage + "/collage_report.json", collage + "/collage_report.json");
  const std::string cell = " --config " + twelve + " --pipeline-config " + kConfig + " --qos " + kQos +
                           " --domain 179 --calibration " + calibration + " --collage " + collage;
  Result r;
  const auto j = demo("twelve", 179, "--hosts 5 --join-cameras 1 --duration 14", &r, cell);
  ASSERT_FALSE(j.empty());
  ASSERT_TRUE(j["participant_lease_ms"].is_number());
  const double lease_ms = j["participant_lease_ms"].get<double>();
  ASSERT_EQ(j["camera_joins"].size(), 6u) << r.out;
  for (const auto& c : j["camera_joins"]) {
    SCOPED_TRACE(c.dump());
    EXPECT_EQ(c["host"], "cameras-b");
    ASSERT_TRUE(c["join_ms"].is_number())
        << "never fused" << (c["seen_by_builder"].get<bool>() ? "" : " (the builder never saw its writer)")
        << "; component process failures " << j["component_process_failures"].dump() << "\n"
        << r.out;
    EXPECT_LE(c["join_ms"].get<double>(), lease_ms);
  }
  const auto& cam = j["hops"]["camera_frame@occupancy"];
  EXPECT_EQ(cam["topics"], 12);
  EXPECT_EQ(cam["writer_hosts"], "cameras-a,cameras-b");
  EXPECT_TRUE(j["caught"].get<bool>()) << r.out;
  long misses = 0;
  for (const auto& [topic, kinds] : j["alarms_by_topic"].items())
    if (topic.find("/camera/") == std::string::npos)
      for (const auto& [kind, n] : kinds.items())
        if (kind.rfind("deadline_missed", 0) == 0) misses += n.get<long>();
  std::cout << "twelve cameras on two hosts: joins";
  for (const auto& c : j["camera_joins"])
    std::cout << " " << c["id"] << "@" << c["started_s"] << "s:" << c["join_ms"] << "ms (seen fused at "
              << c["seen_fused_s"] << " s)";
  std::cout << "; deadline misses on the other topics over the run " << misses << "; camera processes' CPU "
            << j["process_cpu_per_s"].value("cameras", 0.0) << " cores\n";
}

TEST(HostsOptions, AreCheckedWithClearErrors) {
  const std::string base = " --config " + kConfig + " --qos " + kQos + " --domain 176";
  auto r = run_cli("demo --loss 5" + base, "hosts_loss_alone");
  EXPECT_EQ(r.code, 2);
  EXPECT_NE(r.err.find("--loss"), std::string::npos) << r.err;
  EXPECT_NE(r.err.find("needs --hosts N"), std::string::npos) << r.err;
  r = run_cli("demo --hosts 2 --partition 1@2" + base, "hosts_partition_two");
  EXPECT_EQ(r.code, 2);
  EXPECT_NE(r.err.find("3 or more"), std::string::npos) << r.err;
  r = run_cli("demo --hosts 5 --clock-offset nowhere=5" + base, "hosts_clock_bad");
  EXPECT_EQ(r.code, 2);
  EXPECT_NE(r.err.find("cameras-a, cameras-b, vision, control, sim"), std::string::npos) << r.err;
  if (geteuid() == 0 && std::system("command -v runuser >/dev/null") == 0) {
    // anyone but root gets a clear refusal
    const auto out = tmp("hosts_nobody.err");
    const int status =
        std::system(("runuser -u nobody -- " + kBin + " demo --hosts 5" + base + " >/dev/null 2>" + out).c_str());
    EXPECT_EQ(WEXITSTATUS(status), 2);
    EXPECT_NE(read(out).find("root"), std::string::npos) << read(out);
  }
  EXPECT_EQ(manyeyes_namespaces(), "");
}
