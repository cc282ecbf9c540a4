// `manyeyes experiment capability`: the capability model (docs/capability.md) held to its
// validation sets on the simulated clock, the whole experiment as its acceptance states it.
// Both tests run on the kept cell state (tests/data/cell_state): the sets' figures depend on
// the calibration and collage in use (a cell calibrated again moves a set by a run or two,
// docs/capability.md), and over a fixed state the simulated clock gives them exactly, on any
// machine.
#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <map>
#include <set>

#include "support/cli.hpp"

namespace fs = std::filesystem;
using namespace manyeyes_test;

TEST(Cli, TheCapabilityExperimentHoldsTheModelToItsSets) {
  const auto out = tmp("experiment_capability");
  fs::remove_all(out);
  fs::create_directories(out);
  const auto r =
      run_cli("experiment capability" + recorded_cell_state(151) + " --out " + out + " --json " + out + "/r.json",
              "experiment_capability", 1500);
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
  // its page: the sets' table and the three maps, in the browser
  const auto page = check_page(out + "/report.html", out + "/r.json", "catch,scoop,trap", "capability");
  EXPECT_GE(page.value("fields_checked", 0), 17 * 8) << "the 17 sets of 8 figures";
}

// The ablations of the catch: planning with Δf = 0 or Δl = 0 loses every catch, a Δf 30 ms off
// costs a few millimetres, and the model predicts each beside the observation.
TEST(Cli, TheCatchAblationsStandBesideTheirPredictions) {
  const auto out = tmp("experiment_ablations");
  fs::remove_all(out);
  fs::create_directories(out);
  const auto r = run_cli("experiment catch --runs 1 --ablations --ablation-runs 20" + recorded_cell_state(151) +
                             " --out " + out + " --json " + out + "/c.json",
                         "experiment_ablations", 900);
  ASSERT_EQ(r.code, 0) << r.out << r.err;
  EXPECT_NE(r.out.find("Ablations"), std::string::npos) << r.out;
  const auto j = load_json(out + "/c.json");
  // the page has the ablations' table beside the Table 3.2 grid
  const auto page = check_page(out + "/report.html", out + "/c.json", "table", "ablations");
  EXPECT_GE(page.value("fields_checked", 0), 6 * 9 + 6 * 5);
  ASSERT_TRUE(j.contains("ablations")) << j.dump().substr(0, 500);
  std::map<std::string, nlohmann::json> points;
  for (const auto& p : j["ablations"]["points"]) points[p["name"].get<std::string>()] = p;
  for (const char* name : {"nominal", "plan_df_0", "plan_dl_0", "plan_df_30_long", "plan_df_30_short", "seed_belt"}) {
    SCOPED_TRACE(name);
    ASSERT_TRUE(points.count(name));
    const auto& p = points[name];
    EXPECT_EQ(p["runs"].get<int>(), 20);
    EXPECT_TRUE(p["agrees"].get<bool>()) << "predicted " << p["predicted_pct"] << ", observed " << p["observed_pct"];
  }
  EXPECT_DOUBLE_EQ(points["nominal"]["observed_pct"].get<double>(), 100.0);
  EXPECT_DOUBLE_EQ(points["plan_df_0"]["observed_pct"].get<double>(), 0.0) << "the bowl lands v Δf behind";
  EXPECT_DOUBLE_EQ(points["plan_dl_0"]["observed_pct"].get<double>(), 0.0) << "the bowl lands v (Δl + Δk) behind";
  // the bias along the belt is v times the timing error, in sign and size
  EXPECT_LT(points["plan_df_0"]["observed_error_mm"]["mean"][1].get<double>(), -10.0);
  EXPECT_GT(points["plan_df_30_long"]["observed_error_mm"]["mean"][1].get<double>(),
            points["nominal"]["observed_error_mm"]["mean"][1].get<double>() + 2.0);
  for (const auto& d : points["seed_belt"]["runs_detail"]) {
    EXPECT_LE(d["speed_stdev_mm_s"].get<double>(), 5.0) << "the seed's belts vary by 1.7-3.2 mm/s";
  }
}
