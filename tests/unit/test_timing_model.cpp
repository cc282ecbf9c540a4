// The seed's timing model: fed the prototype's stage durations, the discrete-event pipeline
// reproduces its published rate, waits and processing lag.
#include <gtest/gtest.h>

#include "manyeyes/timing_model.hpp"

using namespace manyeyes;

TEST(TimingModel, ConsecutiveDoubleBufferingReproducesThePrototype) {
  const auto run = simulate_pipeline(seed_prototype::stages(), Buffering::kConsecutiveDouble, 40);
  // the first image has the minimum lag Δs + Δu
  EXPECT_DOUBLE_EQ(run.images[0].processing_lag_ms(), seed_prototype::kSensingMs + seed_prototype::kProcessingMs);
  // Δwm constant (39 ms) after four iterations
  EXPECT_EQ(run.steady_from, 4);
  for (int i = 4; i < 40; ++i) EXPECT_DOUBLE_EQ(run.images[i].host_wait_ms(), 39.0) << i;
  // Δwf repeats 5, 16, 27 ms
  EXPECT_EQ(run.repeat_period, 3);
  for (int i = 4; i < 40; ++i) EXPECT_NEAR(run.images[i].grabber_wait_ms(), 5.0 + 11.0 * ((i - 4) % 3), 1e-9) << i;
  // 23 Hz (one image per 30 + 14 ms) and Δl = 151 ms on average
  EXPECT_NEAR(run.rate_hz, 1000.0 / 44.0, 1e-9);
  EXPECT_NEAR(run.rate_hz, seed_prototype::kRateHz, 0.5);
  EXPECT_NEAR(run.processing_lag_mean_ms, seed_prototype::processing_lag_ms(), 1e-9);
  EXPECT_DOUBLE_EQ(seed_prototype::processing_lag_ms(), 151.0);
}

TEST(TimingModel, SingleBufferingIsSlowerAndDoubleBufferingAddsWaitButNotRate) {
  const auto st = seed_prototype::stages();
  const auto single = simulate_pipeline(st, Buffering::kSingle, 40);
  const auto dbl = simulate_pipeline(st, Buffering::kDouble, 40);
  const auto cons = simulate_pipeline(st, Buffering::kConsecutiveDouble, 40);
  // one grabber and one host buffer: grab, transfer, process and display one after another
  EXPECT_LT(single.rate_hz, dbl.rate_hz + 1e-9);
  EXPECT_LT(dbl.rate_hz, cons.rate_hz + 1e-9);
  EXPECT_NEAR(cons.rate_hz, 1000.0 / 44.0, 1e-9);
  // the minimum lag is always Δs + Δu
  for (const auto* r : {&single, &dbl, &cons})
    for (const auto& im : r->images) EXPECT_GE(im.processing_lag_ms(), 33.0 + 63.0 - 1e-9);
  // more throughput costs lag: the consecutive double buffer waits longest
  EXPECT_GT(cons.processing_lag_mean_ms, dbl.processing_lag_mean_ms);
  // every image is a later frame than the one before, and no stage overlaps itself
  for (const auto* r : {&single, &dbl, &cons})
    for (std::size_t i = 1; i < r->images.size(); ++i) {
      EXPECT_GT(r->images[i].frame, r->images[i - 1].frame);
      EXPECT_GE(r->images[i].processing_start_ms, r->images[i - 1].display_end_ms - 1e-9);
    }
}

TEST(TimingModel, RefusesImpossibleStages) {
  EXPECT_THROW(simulate_pipeline({0, 19, 30, 14}, Buffering::kSingle, 5), std::invalid_argument);
  EXPECT_THROW(simulate_pipeline({33, -1, 30, 14}, Buffering::kSingle, 5), std::invalid_argument);
}
