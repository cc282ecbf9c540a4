#include <gtest/gtest.h>

#include <cmath>
#include <iostream>

#include "manyeyes/alter_controller.hpp"
#include "manyeyes/commander_logic.hpp"
#include "manyeyes/trajectory.hpp"

using namespace manyeyes;

namespace {

struct Scenario {
  double speed_m_s = 0.09;
  std::string strategy = "predicted";
  double velocity_sigma_m_s = 1e-4;                        // the estimates' velocity uncertainty (position: 1 mm)
  TimeNs age = 0;                                          // how old each estimate is when it arrives (Δl + Δk)
  double blend_t_acc_s = CommanderConfig{}.blend_t_acc_s;  // Paul's blends (0: constant steps)
};

struct Outcome {
  std::vector<CommandPhase> phases;
  double error_mm = -1;  // horizontal tool-to-object distance when the bowl reaches the table
  long violations = 0;
  long deferred = 0;
  double hover_trail_mm = 0;    // along the belt: the object's true position less the commanded one, as the lunge began
  double largest_change_m = 0;  // between consecutive Alters, on any axis (and to rest after the last)
  double lowest_goal_z_m = 1e9;
  long lengthened = 0;
};

// The cell these tests run: Δc = 4 ms, Δf = 130 ms, d = 2 mm (the checked-in contracts' figures)
const LungeTiming kLunge{0.004, 0.130, 0.002};

// The commander against the simulated controller, in exact simulated time: a perfect
// tracker reports the object's true state every Δq = 40 ms; Alters go out every Δc = 4 ms.
Outcome run(const Scenario& s) {
  const Joints home = {0, 20 * M_PI / 180, 85 * M_PI / 180, 0, 75 * M_PI / 180, 0};
  const TimeNs dc = s_to_ns(kLunge.dc_s), dq = 40 * kNsPerMs;
  AlterController robot(Rx130Kinematics(), home, kLunge.d_max_m, 16 * kNsPerMs, s_to_ns(kLunge.df_s), 0);
  CommanderConfig cfg;
  cfg.strategy = s.strategy;
  cfg.blend_t_acc_s = s.blend_t_acc_s;
  CommanderLogic commander(cfg, kLunge, 0.0);
  commander.set_start(robot.goal().position);
  const Vec3 start(0.85, -0.30, 0.0), v(0.0, s.speed_m_s, 0.0);
  Rx130Kinematics kin;
  Outcome out;
  std::uint64_t seq = 0;
  Vec3 last_step = Vec3::Zero();
  for (TimeNs t = 0; t < 6 * kNsPerSec; t += dc) {
    if (t % dq == 0) {
      TrackEstimate e;
      e.stamp = t - s.age;  // the measurement's time: the estimate as it stood then
      e.state.head<3>() = start + v * ns_to_s(e.stamp) + Vec3(0, 0, 0.03);
      e.state.tail<3>() = v;
      e.extent = Vec3(0.07, 0.07, 0.06);
      e.covariance = Mat6::Zero();
      e.covariance.topLeftCorner<3, 3>().diagonal().setConstant(1e-6);
      e.covariance.bottomRightCorner<3, 3>().diagonal().setConstant(s.velocity_sigma_m_s * s.velocity_sigma_m_s);
      e.valid = true;
      const CommandPhase before = commander.phase();
      if (commander.on_track(e, t).constraint_violated) ++out.violations;
      if (before == CommandPhase::kFollowing && commander.phase() == CommandPhase::kLunging)
        out.hover_trail_mm = 1e3 * ((start + v * ns_to_s(t)).y() - commander.commanded().y());
    }
    const Vec3 step = commander.next_step();
    out.largest_change_m = std::max(out.largest_change_m, (step - last_step).cwiseAbs().maxCoeff());
    last_step = step;
    out.lowest_goal_z_m = std::min(out.lowest_goal_z_m, commander.commanded().z());
    robot.apply({++seq, step}, t);
    if (out.phases.empty() || out.phases.back() != commander.phase()) out.phases.push_back(commander.phase());
    const Vec3 tool = kin.forward(robot.joints_at(t)).position;
    if (out.error_mm < 0 && tool.z() <= cfg.rim_clearance_m + 1e-6) {
      const Vec3 obj = start + v * ns_to_s(t);
      out.error_mm = 1e3 * std::hypot(tool.x() - obj.x(), tool.y() - obj.y());
    }
  }
  out.deferred = commander.lunges_deferred();
  out.lengthened = commander.plans_lengthened();
  return out;
}

}  // namespace

TEST(CommanderLogic, FollowsThenLungesThenHolds) {
  const Outcome o = run({});
  const std::vector<CommandPhase> expected = {CommandPhase::kFollowing, CommandPhase::kLunging, CommandPhase::kHolding};
  EXPECT_EQ(o.phases, expected);
  ASSERT_GE(o.error_mm, 0) << "the bowl never reached the table";
  EXPECT_LT(o.error_mm, 3.0);  // the 90 mm bowl over a 70 mm object allows 10 mm
}

TEST(CommanderLogic, CatchesAtTheSeedsFastestSpeed) {
  Scenario s;
  s.speed_m_s = 0.195;
  const Outcome o = run(s);
  ASSERT_GE(o.error_mm, 0);
  EXPECT_LT(o.error_mm, 5.0);
}

// Paul's transitions in the Alter stream: case 2 at every replan (each Δq) and case 3 into
// every goal at rest, so from the start through the following, the lunge and the touchdown
// no two consecutive Alters differ by more than the blend's 0.75 |Δstep| Δc / t_acc (Δstep at
// most 2d, a reversal), the bowl never dips below its rim height, and the catch is as good as
// with the seed's constant steps, which jump by up to d.
TEST(CommanderLogic, EveryReplanAndEveryGoalIsSmooth) {
  for (const double speed : {0.0, 0.09, 0.195}) {
    SCOPED_TRACE("belt at " + std::to_string(speed) + " m/s");
    Scenario s;
    s.speed_m_s = speed;
    const Outcome blended = run(s);
    s.blend_t_acc_s = 0;
    const Outcome seed = run(s);
    const double d = kLunge.d_max_m, dc = kLunge.dc_s, t_acc = CommanderConfig{}.blend_t_acc_s;
    ASSERT_GE(blended.error_mm, 0) << "the bowl never reached the table";
    EXPECT_LE(blended.largest_change_m, 0.75 * 2 * d * dc / t_acc + 1e-12);
    EXPECT_GT(seed.largest_change_m, 0.75 * d) << "the constant steps should jump";
    EXPECT_LT(blended.largest_change_m, 0.5 * seed.largest_change_m);
    EXPECT_GE(blended.lowest_goal_z_m, CommanderConfig{}.rim_clearance_m - 1e-9);
    EXPECT_LT(blended.error_mm, seed.error_mm + 0.5);
    std::cout << "belt " << speed << " m/s: largest Alter change " << 1e3 * blended.largest_change_m << " mm blended ("
              << blended.lengthened << " Alters added to plans), " << 1e3 * seed.largest_change_m
              << " mm constant; touchdown error " << blended.error_mm << " / " << seed.error_mm << " mm\n";
  }
}

// The seed's two strategies (section 3.3): "measured" holds over the last measured position
// x(t−Δl−Δk), so while following it trails the object by what it moved since (v (Δl + Δk) and
// the hover's own lag), "predicted" over the prediction; both lunge to the predicted
// x(t+Δi), so both catch, the measured one with the longer lunge.
TEST(CommanderLogic, MeasuredStrategyHoldsWhereTheObjectWasAndLungesToThePrediction) {
  Scenario s;
  s.speed_m_s = 0.15;
  s.age = 60 * kNsPerMs;  // Δl + Δk
  s.strategy = "measured";
  const Outcome measured = run(s);
  s.strategy = "predicted";
  const Outcome predicted = run(s);
  ASSERT_GE(measured.error_mm, 0) << "the measured strategy never reached the table";
  ASSERT_GE(predicted.error_mm, 0);
  EXPECT_LT(measured.error_mm, 10.0) << "its lunge goes to the prediction";
  EXPECT_LT(predicted.error_mm, 10.0);
  // hovering over where the object was: behind it by at least v (Δl + Δk) = 9 mm
  EXPECT_GE(measured.hover_trail_mm, 1e3 * s.speed_m_s * ns_to_s(s.age) - 0.5) << measured.hover_trail_mm;
  EXPECT_GT(measured.hover_trail_mm, predicted.hover_trail_mm + 5.0)
      << "measured " << measured.hover_trail_mm << " mm, predicted " << predicted.hover_trail_mm << " mm";
}

TEST(CommanderLogic, ReportsTheInterceptConstraint) {
  Scenario s;
  s.speed_m_s = 0.6;  // above d / Δc = 0.5 m/s
  const Outcome o = run(s);
  EXPECT_GT(o.violations, 0);
  EXPECT_LT(o.error_mm, 0);  // it never lunges blindly
}

// The track's covariance carried to the impact: 1 mm and 100 mm/s (a track coasting without
// measurements) over Δi of about 0.7 s is about 70 mm, more than the 50 mm allowed, so the
// commander keeps following instead of lunging.
TEST(CommanderLogic, TheLungeWaitsForAnEstimateThatFitsTheBowl) {
  Scenario s;
  s.velocity_sigma_m_s = 0.1;
  const Outcome o = run(s);
  EXPECT_EQ(o.phases, std::vector<CommandPhase>{CommandPhase::kFollowing});
  EXPECT_GT(o.deferred, 0);
  EXPECT_LT(o.error_mm, 0);
  s.velocity_sigma_m_s = 0.03;  // five updates: about 21 mm at the impact, it lunges
  const Outcome converged = run(s);
  EXPECT_EQ(converged.deferred, 0);
  EXPECT_GE(converged.error_mm, 0);
  // by hand: sigma^2 = P_pp + 2 t P_pv + t^2 P_vv
  TrackEstimate e;
  e.covariance = Mat6::Zero();
  e.covariance(0, 0) = 4e-6;  // 2 mm
  e.covariance(3, 3) = 1e-4;  // 10 mm/s
  e.covariance(0, 3) = e.covariance(3, 0) = 1e-6;
  e.covariance(1, 1) = 1e-6;
  EXPECT_NEAR(CommanderLogic::impact_sigma(e, 0.5), std::sqrt(4e-6 + 2 * 0.5 * 1e-6 + 0.25 * 1e-4), 1e-15);
}

// A plan the blends would push past d takes the fewest extra Alters that fit: near (3.6)'s
// limit that is many, found by a doubling search and bisection. Every queued Alter is within
// d, and with one Alter fewer the plan's own blends would pass d (or be shorter than them).
TEST(CommanderLogic, ALengthenedPlanTakesTheFewestAltersThatFit) {
  CommanderConfig cfg;
  const double top = 0.06, dc = kLunge.dc_s;
  const int min_steps = static_cast<int>(std::ceil(4 * cfg.blend_t_acc_s / dc - 1e-9));
  for (const double speed : {0.2, 0.45, 0.49}) {
    SCOPED_TRACE("object at " + std::to_string(speed) + " m/s");
    CommanderLogic commander(cfg, kLunge, 0.0);
    const Vec3 start(0.8, -0.3, 0.4);
    commander.set_start(start);
    TrackEstimate e;
    e.stamp = 0;
    e.state.head<3>() = Vec3(0.85, -0.2, top / 2);
    e.state.tail<3>() = Vec3(0, speed, 0);
    e.extent = Vec3(0.07, 0.07, top);
    e.covariance = Mat6::Identity() * 1e-8;
    e.valid = true;
    ASSERT_FALSE(commander.on_track(e, 0).constraint_violated);
    const int n = commander.last_plan().steps;
    ASSERT_GT(commander.queued(), 0u);
    double longest = 0;
    for (std::size_t k = commander.queued(); k > 0; --k)
      longest = std::max(longest, commander.next_step().cwiseAbs().maxCoeff());
    EXPECT_LE(longest, kLunge.d_max_m * (1 + 1e-9));
    if (n - 1 < min_steps) continue;
    Vec3 aim = e.state.head<3>();
    aim.z() = top + cfg.hover_height_m;
    const Vec3 v(0, speed, 0);
    const auto fewer = blended_steps(Vec3::Zero(), impact_point(aim, v, n - 1, kLunge) - start, n - 1, dc,
                                     cfg.blend_t_acc_s, {true, false, true});
    double fewer_longest = 0;
    for (const Vec3& a : fewer) fewer_longest = std::max(fewer_longest, a.cwiseAbs().maxCoeff());
    EXPECT_GT(fewer_longest, kLunge.d_max_m * (1 + 1e-9)) << n << " Alters, one fewer would fit";
    std::cout << "object at " << speed << " m/s: " << n << " Alters (" << commander.plans_lengthened()
              << " added to the plan)\n";
  }
}
