// The capability model's parts (capability.hpp): each checked against an independent
// computation (a Monte Carlo of the same system, a closed form), not against itself.
#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <random>

#include "manyeyes/capability.hpp"
#include "manyeyes/errors.hpp"
#include "manyeyes/flexible_tool.hpp"
#include "manyeyes/kalman.hpp"
#include "manyeyes/world_model.hpp"

using namespace manyeyes;

namespace {

CellConfig shipped() { return load_cell_config(std::string(MANYEYES_SOURCE_DIR) + "/config/cell.yaml"); }

// The same system as prediction_error's recursion, sampled: an OU velocity about a mean, detected
// with white noise every period by the tracker's own filter (the real class), then predicted as
// the commander does; returns the goal's error against the object at the touchdown.
double monte_carlo_error(const AxisMotion& m, const PredictionSetup& s, std::mt19937& rng) {
  std::normal_distribution<double> normal;
  const OuProcess& o = m.random.front();
  double p = 0, v = m.velocity_m_s, u = o.sigma_m_s * normal(rng);
  ConstantVelocityKalman kf(s.filter.measurement_sigma_m, s.filter.accel_sigma_m_s2);
  kf.initialise(Vec3(p + s.measurement_sigma_m * normal(rng), 0, 0), s.filter.measurement_sigma_m, 0.5);
  const double fine = 1e-4;  // the truth integrated finely (Euler-Maruyama)
  auto advance = [&](double h) {
    for (double t = 0; t < h - 1e-12; t += fine) {
      p += (v + u) * fine;
      v += m.acceleration_m_s2 * fine;
      u += -u / o.tau_s * fine + o.sigma_m_s * std::sqrt(2 / o.tau_s * fine) * normal(rng);
    }
  };
  for (int k = 0; k < s.updates; ++k) {
    advance(s.measurement_period_s);
    kf.predict(s.measurement_period_s);
    kf.update(Vec3(p + s.measurement_sigma_m * normal(rng), 0, 0));
  }
  Vec6 x;
  Mat6 cov;
  kf.predicted(s.filter_ahead_s, x, cov);
  const double goal = x[0] + x[3] * s.linear_ahead_s;
  advance(s.truth_ahead_s);
  return goal - p;
}

}  // namespace

// The exact recursion of the object's motion and the tracker's filter gives the mean and
// variance a sampled run of the same system gives (within the sampling error).
TEST(Capability, ThePredictionErrorIsThatOfASampledRunOfTheSameSystem) {
  AxisMotion m;
  m.velocity_m_s = 0.135;
  m.random.push_back({0.03, 0.5});
  PredictionSetup s;
  s.filter = shipped().tracker;
  s.measurement_sigma_m = 0.002;
  s.measurement_period_s = 1.0 / 30;
  s.updates = 40;
  s.filter_ahead_s = 0.2;
  s.linear_ahead_s = 0.25;
  s.truth_ahead_s = 0.46;  // 10 ms later than the goal's time: a mean error of -v 10 ms
  const AxisError model = prediction_error(m, s);
  std::mt19937 rng(7);
  const int n = 1500;
  double sum = 0, sq = 0;
  for (int k = 0; k < n; ++k) {
    const double e = monte_carlo_error(m, s, rng);
    sum += e;
    sq += e * e;
  }
  const double mean = sum / n, var = sq / n - mean * mean;
  const double sd = std::sqrt(model.variance_m2);
  EXPECT_NEAR(model.mean_m, mean, 4 * sd / std::sqrt(n)) << "model " << model.mean_m << ", sampled " << mean;
  EXPECT_NEAR(std::sqrt(var), sd, 0.06 * sd) << "model sigma " << sd << ", sampled " << std::sqrt(var);
  EXPECT_GT(sd, 0.005) << "a fan of 30 mm/s over 0.46 s moves the object by centimetres";
}

// A constant velocity and a filter at its steady state: no bias, and the variance falls with
// more updates; a constant acceleration gives the constant-velocity filter a lag the
// constant-acceleration filter does not have.
TEST(Capability, FilterBiasesFollowTheTrackersModel) {
  PredictionSetup s;
  s.filter = shipped().tracker;
  s.measurement_sigma_m = 0.001;
  s.measurement_period_s = 1.0 / 30;
  s.updates = 80;
  s.filter_ahead_s = 0.2;
  s.linear_ahead_s = 0.25;
  s.truth_ahead_s = 0.45;
  AxisMotion belt;
  belt.velocity_m_s = 0.185;
  EXPECT_NEAR(prediction_error(belt, s).mean_m, 0, 1e-4);
  AxisMotion speeding = belt;
  speeding.acceleration_m_s2 = 0.1;
  const double cv_bias = prediction_error(speeding, s).mean_m;
  EXPECT_LT(cv_bias, -0.5 * 0.1 * 0.45 * 0.45) << "behind by at least the straight prediction's a H²/2";
  s.filter.model = "constant_acceleration";
  EXPECT_LT(std::abs(prediction_error(speeding, s).mean_m), 0.25 * std::abs(cv_bias));
}

TEST(Capability, TheFiltersGainsAreTheFiltersOwn) {
  const TrackerConfig f = shipped().tracker;
  const auto gains = filter_gains(f, 1.0 / 30, 60);
  ASSERT_EQ(gains.size(), 60u);
  ASSERT_EQ(gains.back().size(), 2u);
  // replaying the gains on a measurement sequence gives the filter's own estimates
  ConstantVelocityKalman kf(f.measurement_sigma_m, f.accel_sigma_m_s2);
  kf.initialise(Vec3::Zero(), f.measurement_sigma_m, 0.5);
  double p = 0, v = 0;
  std::mt19937 rng(3);
  std::normal_distribution<double> z(0, 0.01);
  for (const auto& k : gains) {
    const double dt = 1.0 / 30, m = 0.1 + z(rng);
    kf.predict(dt);
    kf.update(Vec3(m, 0, 0));
    p += v * dt;
    const double innovation = m - p;
    p += k[0] * innovation;
    v += k[1] * innovation;
  }
  EXPECT_NEAR(kf.state()[0], p, 1e-9);
  EXPECT_NEAR(kf.state()[3], v, 1e-9);
}

TEST(Capability, RegionProbabilitiesMatchTheirClosedForms) {
  // centred isotropic disc: Rayleigh
  for (double r : {0.005, 0.01, 0.02})
    EXPECT_NEAR(disc_probability(r, {0, 0}, {0.008, 0.008}), 1 - std::exp(-r * r / (2 * 0.008 * 0.008)), 1e-6);
  // a box: the product of the axes' normal masses
  const double p = box_probability({0.02, 0.015}, {0.003, -0.004}, {0.01, 0.006});
  auto mass = [](double h, double m, double s) {
    return 0.5 * (std::erf((h - m) / (s * std::sqrt(2))) - std::erf((-h - m) / (s * std::sqrt(2))));
  };
  EXPECT_NEAR(p, mass(0.02, 0.003, 0.01) * mass(0.015, -0.004, 0.006), 1e-12);
  // an offset, anisotropic disc against a sampled one
  std::mt19937 rng(11);
  std::normal_distribution<double> nx(0.004, 0.006), ny(-0.002, 0.009);
  int in = 0;
  const int n = 200000;
  for (int k = 0; k < n; ++k) in += std::hypot(nx(rng), ny(rng)) <= 0.01;
  EXPECT_NEAR(disc_probability(0.01, {0.004, -0.002}, {0.006, 0.009}), static_cast<double>(in) / n, 0.005);
}

// The fan's drift is an OU process: stationary sigma, and its displacement over h has the
// variance 2 σ² τ² (h/τ - 1 + e^(-h/τ)).
TEST(WorldModel, AFansDriftHasTheOrnsteinUhlenbeckStatistics) {
  const double sigma = 0.04, tau = 0.5, h = 0.4;
  double v2 = 0, d2 = 0;
  const int n = 600;
  for (int seed = 1; seed <= n; ++seed) {
    const FanDrift f(sigma, tau, static_cast<unsigned>(seed), 3.0);
    v2 += f.velocity(1.0).squaredNorm() / 2;
    const Vec3 d = f.offset(1.0 + h) - f.offset(1.0);
    d2 += d.squaredNorm() / 2;
  }
  EXPECT_NEAR(std::sqrt(v2 / n), sigma, 0.08 * sigma);
  const double expected = 2 * sigma * sigma * tau * tau * (h / tau - 1 + std::exp(-h / tau));
  EXPECT_NEAR(d2 / n, expected, 0.15 * expected);
}

TEST(WorldModel, AnAcceleratingObjectSpeedsUpAlongItsLine) {
  ObjectSpec o;
  o.start = Vec3(0.85, -0.3, 0);
  o.velocity = Vec3(0, 0.06, 0);
  o.motion = "accelerating";
  o.acceleration_m_s2 = 0.05;
  const WorldModel w({o}, 0);
  const auto s = w.at(s_to_ns(2))[0];
  EXPECT_NEAR(s.position.y(), -0.3 + 0.06 * 2 + 0.5 * 0.05 * 4, 1e-12);
  EXPECT_NEAR(s.velocity.y(), 0.06 + 0.05 * 2, 1e-12);
  EXPECT_NEAR(s.position.x(), 0.85, 1e-12);
}

// A velocity step of the flange: the tip sways as the damped oscillator's impulse response,
// r(t) = -Δv e^(-ζωt) sin(ω_d t) / ω_d, and settles back onto the flange.
TEST(FlexibleTool, ATipSwaysAfterAVelocityStepAndSettles) {
  const double hz = 5, zeta = 0.2, w = 2 * M_PI * hz, wd = w * std::sqrt(1 - zeta * zeta), dv = 0.1, cycle = 0.016;
  FlexibleTool tool(hz, zeta);
  tool.tip(Vec3::Zero(), 0);  // at rest at 0, then moving at dv from t = 0
  for (int k = 1; k <= 40; ++k) {
    const double t = k * cycle;
    const Vec3 tip = tool.tip(Vec3(dv * t, 0, 0), t);
    const double r = -dv * std::exp(-zeta * w * t) * std::sin(wd * t) / wd;
    ASSERT_NEAR(tip.x() - dv * t, r, 1e-12) << "at " << t << " s";
  }
  for (int k = 41; k <= 200; ++k) tool.tip(Vec3(dv * k * cycle, 0, 0), k * cycle);
  EXPECT_LT(tool.deflection().norm(), 1e-6);
}

// The nominal lunge: the commander's own logic through the controller model comes down on a
// known belt object inside the cell; a belt faster than d/Δc is refused by (3.6).
TEST(Capability, TheNominalLungeComesDownAndTheInterceptConstraintRefuses) {
  const CellConfig cell = shipped();
  NominalLungeSetup n;
  n.robot = cell.robot;
  n.commander = cell.commander;
  n.lunge.dc_s = 0.004;
  n.lunge.df_s = 0.130;
  n.lunge.d_max_m = cell.robot.alter_max_step_m;
  n.controller_cycle = ms_to_ns(16);
  n.motion_lag = ms_to_ns(130);
  n.tracking_period = ms_to_ns(40);
  n.object = cell.objects.front();
  n.object.start = Vec3(0.85, -0.35, 0);
  n.object.velocity = Vec3(0, 0.135, 0);
  n.leave_y_m = cell.occupancy.bounds_max.y();
  const NominalLunge lunge = replay_nominal_lunge(n);
  ASSERT_TRUE(lunge.touched_down) << lunge.failure;
  EXPECT_GT(lunge.impact_in_s, 0.130) << "Δi = Δc (N - 1) + Δf";
  EXPECT_LT(lunge.plan_s, lunge.touchdown_s);
  EXPECT_LT(lunge.touchdown_object.y(), cell.occupancy.bounds_max.y());
  n.object.velocity = Vec3(0, 0.6, 0);
  n.object.start = Vec3(0.85, -0.6, 0);
  const NominalLunge fast = replay_nominal_lunge(n);
  EXPECT_FALSE(fast.touched_down);
  EXPECT_NE(fast.failure.find("(3.6)"), std::string::npos) << fast.failure;
}

// The prediction falls as the fan strengthens and rises with a flexible rim's deflection; the
// trap's exit and (3.6) end it.
TEST(Capability, SuccessFallsWithTheFanAndRisesWithAFlexibleRim) {
  const CellConfig cell = shipped();
  CapabilityInputs in;
  in.dc_s = 0.004;
  in.d_max_m = cell.robot.alter_max_step_m;
  in.task = cell.task("catch");
  in.nominal.touched_down = true;
  in.nominal.object_speed_m_s = 0.135;
  in.along.velocity_m_s = 0.135;
  in.prediction.filter = cell.tracker;
  in.prediction.measurement_sigma_m = 0.0005;
  in.prediction.measurement_period_s = 1.0 / 30;
  in.prediction.updates = 60;
  in.prediction.filter_ahead_s = 0.21;
  in.prediction.linear_ahead_s = 0.22;
  in.prediction.truth_ahead_s = 0.43;
  double previous = 1.0;
  for (double fan : {0.0, 0.01, 0.02, 0.04}) {
    in.across.random = {{fan, 0.5}};
    in.along.random = {{fan, 0.5}};
    const double p = predict_capability(in).probability;
    EXPECT_LE(p, previous + 1e-12) << "fan " << fan;
    previous = p;
  }
  EXPECT_LT(previous, 0.8) << "a 40 mm/s fan over 0.43 s against a 10 mm tolerance";
  const double rigid = predict_capability(in).probability;
  in.effector = cell.flexible_effector;
  EXPECT_GT(predict_capability(in).probability, rigid + 0.05);
  in.nominal.touchdown_object = Vec3(0.85, 0.5, 0);
  in.task = cell.task("trap");
  const CapabilityPrediction escaped = predict_capability(in);
  EXPECT_EQ(escaped.probability, 0);
  EXPECT_NE(escaped.dominant.find("exit"), std::string::npos) << escaped.dominant;
}

TEST(CellConfig, TasksAndMotionsAreCheckedAndNamed) {
  const CellConfig c = shipped();
  ASSERT_EQ(c.tasks.size(), 3u);
  EXPECT_EQ(c.task("catch").radius_m, c.robot.geometry.tool_radius_m);
  EXPECT_EQ(c.task("scoop").shape, "box");
  EXPECT_THROW(c.task("juggle"), InputError);
  auto write = [](const std::string& name, const std::string& text) {
    const auto path = std::filesystem::temp_directory_path() / ("manyeyes_test_" + name + ".yaml");
    std::ofstream(path) << text;
    return path.string();
  };
  const std::string camera = "cameras:\n  - {id: 0, position_m: [2, 0, 2.5], look_at_m: [0.8, 0, 0.1]}\n";
  const std::string object = "objects:\n  - {start_m: [0.85, -0.3, 0], motion: fan, fan_sigma_m_s: 0.03}\n";
  EXPECT_EQ(load_cell_config(write("fan_ok", camera + object)).objects[0].motion, "fan");
  try {
    load_cell_config(write("motion_bad", camera + "objects:\n  - {start_m: [0.85, -0.3, 0], motion: spin}\n"));
    FAIL() << "accepted motion: spin";
  } catch (const InputError& e) {
    EXPECT_EQ(e.field(), "objects[0].motion");
  }
  try {
    load_cell_config(write("scoop_narrow", camera + object + "tasks: {scoop: {width_m: 0.05}}\n"));
    FAIL() << "accepted a scoop narrower than the object";
  } catch (const InputError& e) {
    EXPECT_EQ(e.field(), "tasks.scoop.width_m");
    EXPECT_NE(std::string(e.what()).find("room for the object"), std::string::npos) << e.what();
  }
  try {
    load_cell_config(write("trap_key", camera + "tasks: {trap: {width_m: 0.1}}\n"));
    FAIL() << "accepted a box key on the trap's disc";
  } catch (const InputError& e) {
    EXPECT_EQ(e.field(), "tasks.trap.width_m");
  }
}
