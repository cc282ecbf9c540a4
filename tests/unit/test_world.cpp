#include <gtest/gtest.h>

#include <cmath>

#include "manyeyes/statistics.hpp"
#include "manyeyes/world_model.hpp"

using namespace manyeyes;

namespace {
ObjectSpec belt(double stdev, unsigned seed) {
  ObjectSpec o;
  o.start = Vec3(0.85, -0.3, 0);
  o.velocity = Vec3(0, 0.135, 0);
  o.speed_stdev_m_s = stdev;
  o.speed_seed = seed;
  return o;
}
}  // namespace

TEST(WorldModel, ConstantSpeedWithoutVariation) {
  const WorldModel w({belt(0, 1)}, s_to_ns(1));
  EXPECT_TRUE(w.at(s_to_ns(1) - 1).empty()) << "the belt brings its objects at t = 0";
  ASSERT_EQ(w.at(s_to_ns(1)).size(), 1u);
  const auto o = w.at(s_to_ns(3));
  EXPECT_NEAR(o[0].position.y(), -0.3 + 0.135 * 2, 1e-12);
  EXPECT_NEAR(o[0].velocity.y(), 0.135, 1e-15);
}

// The belt's speed varies about its mean with the configured standard deviation, along the
// belt only, and the position is the speed's integral.
TEST(WorldModel, SpeedVariesAboutTheMeanWithTheGivenStdev) {
  const WorldModel w({belt(0.003, 5)}, 0);
  double sum = 0, sq = 0;
  const int n = 60000;  // 600 s at 10 ms
  for (int k = 0; k < n; ++k) {
    const double v = w.at(ms_to_ns(10.0 * k))[0].velocity.y();
    sum += v;
    sq += v * v;
  }
  const double mean = sum / n, stdev = std::sqrt(sq / n - mean * mean);
  EXPECT_NEAR(mean, 0.135, 0.0005);
  EXPECT_NEAR(stdev, 0.003, 0.0006);
  // position = integral of speed (trapezoid over 1 ms steps), and nothing moves across the belt
  double y = -0.3;
  for (int k = 0; k < 2000; ++k) {
    const double a = w.at(ms_to_ns(k))[0].velocity.y(), b = w.at(ms_to_ns(k + 1))[0].velocity.y();
    y += 0.5 * (a + b) * 1e-3;
  }
  const auto o = w.at(s_to_ns(2));
  EXPECT_NEAR(o[0].position.y(), y, 1e-8);
  EXPECT_DOUBLE_EQ(o[0].position.x(), 0.85);
  EXPECT_DOUBLE_EQ(o[0].velocity.x(), 0);
}

TEST(WorldModel, TheVariationIsSeeded) {
  const WorldModel a({belt(0.003, 5)}, 0), b({belt(0.003, 5)}, 0), c({belt(0.003, 6)}, 0);
  const TimeNs t = ms_to_ns(1234);
  EXPECT_EQ(a.at(t)[0].position, b.at(t)[0].position);
  EXPECT_NE(a.at(t)[0].position, c.at(t)[0].position);
}

TEST(Statistics, MeanAndPopulationStdev) {
  const auto s = mean_stdev({2, 4, 4, 4, 5, 5, 7, 9});
  EXPECT_DOUBLE_EQ(s.mean, 5.0);
  EXPECT_DOUBLE_EQ(s.stdev, 2.0);
  const auto none = mean_stdev({});
  EXPECT_EQ(none.mean, 0.0);
  EXPECT_EQ(none.stdev, 0.0);
}

// The intruder walks in at its speed, stays, walks back out and is gone; before it enters it
// is nowhere (it is not rendered).
TEST(WorldModel, TheIntruderComesInStaysAndLeavesTheWayItCame) {
  IntruderSpec i;
  i.set = true;
  i.enter_s = 1.0;
  i.speed_m_s = 1.6;
  i.from = Vec3(0.9, -1.7, 0);
  i.to = Vec3(0.9, -0.9, 0);
  i.dwell_s = 0.5;
  i.bottom_z_m = 0.25;
  const WorldModel w({belt(0, 0)}, 0, i);
  ASSERT_TRUE(w.intruder().has_value());
  EXPECT_EQ(w.at(s_to_ns(0.9)).size(), 1u);
  const auto in = w.at(s_to_ns(1.25));
  ASSERT_EQ(in.size(), 2u);
  EXPECT_EQ(in[1].id, kIntruderId);
  EXPECT_NEAR(in[1].position.y(), -1.7 + 1.6 * 0.25, 1e-9);
  EXPECT_DOUBLE_EQ(in[1].position.z(), 0.25);
  EXPECT_NEAR(in[1].velocity.y(), 1.6, 1e-12);
  const double walk = 0.8 / 1.6;
  EXPECT_NEAR(w.at(s_to_ns(1.0 + walk + 0.2))[1].position.y(), -0.9, 1e-9);  // staying
  EXPECT_DOUBLE_EQ(w.at(s_to_ns(1.0 + walk + 0.2))[1].velocity.norm(), 0);
  EXPECT_NEAR(w.at(s_to_ns(1.0 + walk + 0.5 + 0.25))[1].velocity.y(), -1.6, 1e-12);  // going back
  EXPECT_NEAR(w.intruder()->leaves_s(), 1.0 + 2 * walk + 0.5, 1e-12);
  EXPECT_EQ(w.at(s_to_ns(w.intruder()->leaves_s() + 0.01)).size(), 1u);
}
