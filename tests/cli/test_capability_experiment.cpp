// `manyeyes experiment capability`: the capability model (docs/capability.md) held to its
// validation sets on the simulated clock, the whole experiment as its acceptance states it.
#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <set>

#include "support/cli.hpp"

namespace fs = std::filesystem;
using namespace manyeyes_test;

TEST(Cli, TheCapabilityExperimentHoldsTheModelToItsSets) {
  const auto out = tmp("experiment_capability");
  fs::remove_all(out);
  fs::create_directories(out);
  const auto r = run_cli("experiment capability" + common(151) + " --out " + out + " --json " + out + "/r.json",
                         "experiment_capability");
  ASSERT_EQ(r.code, 0) << r.out << r.err;
  const auto j = load_json(out + "/r.json");
  ASSERT_GE(j["sets"].size(), 15u);
  EXPECT_GE(j["total_runs"].get<int>(), 1000);
  std::set<std::string> tasks, motions, effectors;
  int mid = 0, total = 0;
  for (const auto& s : j["sets"]) {
    SCOPED_TRACE(s["name"].get<std::string>());
    tasks.insert(s["task"].get<std::string>());
    motions.insert(s["motion"].get<std::string>());
    effectors.insert(s["effector"].get<std::string>());
    EXPECT_GE(s["runs"].get<int>(), 60);
    total += s["runs"].get<int>();
    const double predicted = s["predicted_pct"].get<double>(), observed = s["observed_pct"].get<double>();
    const double lo = s["observed_ci95_pct"][0].get<double>(), hi = s["observed_ci95_pct"][1].get<double>();
    EXPECT_LE(lo, observed);
    EXPECT_GE(hi, observed);
    EXPECT_TRUE((predicted >= lo && predicted <= hi) || std::abs(predicted - observed) <= 5)
        << "predicted " << predicted << " %, observed " << observed << " % (" << lo << "-" << hi << ")";
    EXPECT_EQ(s["agrees"].get<bool>(), (predicted >= lo && predicted <= hi) || std::abs(predicted - observed) <= 5);
    EXPECT_EQ(s["runs_detail"].size(), s["runs"].get<std::size_t>());
    mid += predicted >= 20 && predicted <= 80;
  }
  EXPECT_EQ(total, j["total_runs"].get<int>());
  EXPECT_GE(mid, 4) << "sets predicted between 20 and 80 %";
  EXPECT_EQ(tasks, (std::set<std::string>{"catch", "scoop", "trap"}));
  EXPECT_EQ(motions, (std::set<std::string>{"belt", "accelerating", "fan"}));
  EXPECT_EQ(effectors, (std::set<std::string>{"rigid", "flexible"}));
  for (const char* task : {"catch", "scoop", "trap"})
    EXPECT_EQ(read(j["maps"][task].get<std::string>()).rfind("<svg", 0), 0u) << task;
  EXPECT_NE(r.out.find("sets agree with the model"), std::string::npos) << r.out;
}
