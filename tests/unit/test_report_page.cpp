// The report pages as text: what each shows and that nothing is fetched from elsewhere (the
// browser test, tests/viewer-check/page-check.mjs, renders them in chromium).
#include <gtest/gtest.h>

#include "report_page.hpp"

using manyeyes::report::run_page;

namespace {
nlohmann::json small_report() {
  return nlohmann::json::parse(R"({
    "caught": true, "lunge_error_mm": 3.25, "catch_tolerance_mm": 10.0, "touchdown_s": 4.5,
    "measured_s": 7.0, "run_start_ns": 1000000000000,
    "lags_ms": {"processing": {"measured": 60.5, "model": 151.0,
                               "distribution": {"samples": 9, "median": 60.5, "p95": 70.0, "min": 50.0, "max": 80.0}},
                "detection": {"measured": 18.0, "model_max": 30.0,
                              "distribution": {"samples": 9, "median": 18.0, "p95": 21.0, "min": 15.0, "max": 25.0}},
                "pickup_wait": {"measured": 10.0, "model_max": 40.0,
                                "distribution": {"samples": 9, "median": 10.0, "p95": 20.0, "min": 1.0, "max": 39.0}},
                "command": {"measured": 4.0, "model_max": 4.0,
                            "distribution": {"samples": 9, "median": 4.0, "p95": 4.0, "min": 4.0, "max": 4.0}},
                "motion": {"measured": 130.0, "model": 130.0,
                           "distribution": {"samples": 1, "median": 130.0, "p95": 130.0, "min": 130.0, "max": 130.0}}},
    "topics": {"manyeyes/camera/0/frame": {"rate_hz": 29.9, "samples": 200, "contract_period_ms": 33.333,
                                           "latency_ms": {"median": 1.5}}},
    "alarm_episodes": [{"source": "tracker", "topic": "manyeyes/track", "kind": "deadline_missed", "start_s": 2.0,
                        "duration_ms": 0.0, "events": 1, "worst": 45.0, "steady_state": true}],
    "trajectory": {"tool": [[0.0, 0.5, 0.0, 0.4], [0.05, 0.5, 0.01, 0.39]],
                   "object": [[0.0, 0.3, 0.0, 0.0], [0.05, 0.31, 0.0, 0.0]], "track": [[0.05, 0.31, 0.0, 0.0]]},
    "calibration_summary": {"cameras_calibrated": 6, "cameras": [{"camera": 0, "rms_px": 0.21}]}
  })");
}
}  // namespace

TEST(ReportPage, ARunPageHasEveryPlotAndCarriesTheReportsFigures) {
  const std::string html = run_page(small_report());
  for (const char* plot : {"trajectory_top", "trajectory_time", "lags", "timing", "alarms", "rates"})
    EXPECT_NE(html.find(std::string("data-plot=\"") + plot + "\""), std::string::npos) << plot;
  EXPECT_NE(html.find("data-field=\"/lunge_error_mm\" data-value=\"3.25\" data-digits=\"1\">3.2"), std::string::npos);
  EXPECT_NE(html.find("data-field=\"/calibration_summary/cameras/0/rms_px\""), std::string::npos);
  EXPECT_NE(html.find("data-field=\"/topics/manyeyes~1camera~10~1frame/rate_hz\""), std::string::npos);
  // self-contained: nothing to fetch, no script
  for (const char* outside : {"src=", "href=", "<script", "@import", "url("})
    EXPECT_EQ(html.find(outside), std::string::npos) << outside;
}

TEST(ReportPage, APlotWithoutDataSaysWhy) {
  auto r = small_report();
  r.erase("alarm_episodes");
  r.erase("trajectory");
  const std::string html = run_page(r);
  EXPECT_NE(html.find("data-plot=\"alarms\" data-empty=\"no alarms\""), std::string::npos);
  EXPECT_NE(html.find("data-plot=\"trajectory_top\" data-empty="), std::string::npos);
}

TEST(ReportPage, AnExperimentPageNamesAPlotItCannotRead) {
  EXPECT_THROW(manyeyes::report::experiment_page("x", nlohmann::json::object(), {}, {{"table", "/nonexistent.svg"}}),
               std::runtime_error);
  const std::string html = manyeyes::report::experiment_page(
      "x", nlohmann::json::parse(R"({"runs": 4, "cells": [{"catch_rate_pct": 100.0}]})"),
      {{"Table", "/cells", {{"rate", "/catch_rate_pct"}}}}, {});
  EXPECT_NE(html.find("data-field=\"/cells/0/catch_rate_pct\""), std::string::npos);
  EXPECT_NE(html.find("data-field=\"/runs\""), std::string::npos);
}
