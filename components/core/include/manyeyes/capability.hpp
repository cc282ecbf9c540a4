#pragma once
// The capability model of dynamic intercept and manipulation (docs/capability.md). The seed's
// chapters 4 and 5 are not in its text: this model is the project's own, stated, derived and
// validated in the open (`manyeyes experiment capability`).
//
// A task succeeds when the tool's centre at touchdown lies in the task's region about the
// object's centre (a disc for the catch and the trap, a box for the scoop). The error at
// touchdown, per horizontal axis (across the belt x, along it y), is the sum of
//   prediction   the tracker's estimate at its last measurement, carried by the tracker to the
//                plan and by the lunge (3.2) over Δi, against where the object really is at the
//                touchdown: the joint recursion of the object's true motion and the tracker's own
//                filter (its gains, not an ideal filter's), in mean and variance;
//   Δf spread    the controller's motion lag varies over a range S about its mean: v S/√12;
//   flexible tip the sway of a spring-mounted tool at the touchdown (its mean, from the nominal
//                lunge replayed through the controller model and the tool's oscillator);
//   residual     what the derivation leaves out, measured once per task on the nominal belt (the
//                occlusion of the object by the tool over it, the Alters' quantisation);
// each Gaussian and independent of the others, so the success probability is the Gaussian's
// mass over the task's region. Pure computation: no DDS, no cameras.
#include <array>
#include <string>
#include <vector>

#include "manyeyes/cell_config.hpp"
#include "manyeyes/geometry.hpp"
#include "manyeyes/lunge.hpp"
#include "manyeyes/time.hpp"

namespace manyeyes {

// A random velocity deviation: Ornstein-Uhlenbeck, stationary standard deviation σ, correlation
// time τ (a fan; a belt's speed variation is taken as one, too).
struct OuProcess {
  double sigma_m_s = 0;
  double tau_s = 1;
};

// The object's motion on one horizontal axis.
struct AxisMotion {
  double velocity_m_s = 0;  // mean at the start of the following
  double acceleration_m_s2 = 0;
  std::vector<OuProcess> random;
};

// How the tracker's estimate becomes the lunge's goal.
struct PredictionSetup {
  TrackerConfig filter;             // the tracker's model and its own noise settings
  double measurement_sigma_m = 0;   // the detections' true error on one axis
  double measurement_period_s = 0;  // between fused detections (Δs, or the seed pipeline's 1/23 Hz)
  int updates = 50;                 // detections fused before the last plan
  double filter_ahead_s = 0;        // the tracker's prediction from the last capture to the plan
                                    // (Δl + Δk and any stretch the tool hid the object)
  double linear_ahead_s = 0;        // the lunge's straight prediction from the plan, Δi (3.2)
  double truth_ahead_s = 0;         // from the last capture to the touchdown
};

struct AxisError {
  double mean_m = 0;       // at the touchdown (truth_ahead_s)
  double variance_m2 = 0;  // at the touchdown
  double goal_mean_m = 0;  // against the object's mean at the goal's own time (filter_ahead_s + linear_ahead_s)
};

// The error of the lunge's goal against the object at the touchdown (goal minus object) on one
// axis: exact for the linear Gaussian system of the object's motion and the tracker's filter.
AxisError prediction_error(const AxisMotion& motion, const PredictionSetup& setup);

// The gains of the tracker's own filter at this period over `updates` measurements, per axis:
// position, velocity (and acceleration): the state's change per unit innovation. Taken from the
// filter classes themselves (their covariance does not depend on the measurements).
std::vector<std::vector<double>> filter_gains(const TrackerConfig& filter, double period_s, int updates);

// The horizontal standard deviation the tracker's own filter claims for the impact after
// `updates` measurements, carried over ahead_filter_s by the filter and ahead_linear_s by the
// lunge: what the commander compares with commander.max_impact_sigma_m before it lunges.
double filter_impact_sigma(const TrackerConfig& filter, double period_s, int updates, double ahead_filter_s,
                           double ahead_linear_s);

// The Gaussian's mass over the region: a disc of `radius` about the origin, or a box of
// half-sides `half` (index 0 across, 1 along); mean and sigma per axis, independent axes.
double disc_probability(double radius_m, const std::array<double, 2>& mean, const std::array<double, 2>& sigma);
double box_probability(const std::array<double, 2>& half, const std::array<double, 2>& mean,
                       const std::array<double, 2>& sigma);

// The nominal lunge: the commander's own logic against a perfectly known object on its mean
// path, through the controller model (alter_controller.hpp) at its mean Δf, with no noise.
struct NominalLungeSetup {
  RobotConfig robot;
  CommanderConfig commander;  // the task's approach (hover height, offset, follow time)
  LungeTiming lunge;          // as the commander plans (its Δf)
  TimeNs controller_cycle = 0, motion_lag = 0, tracking_period = 0;
  double table_z_m = 0;
  ObjectSpec object;           // start, velocity, acceleration (its random parts are left out)
  double follow_from_s = 0.3;  // when the track becomes valid after the belt starts
  EffectorConfig effector;     // flexible: the tip's sway is replayed too
  double max_s = 12;
  double leave_y_m = 1e9;  // the object has left the cell once its far side passes this y
};
struct NominalLunge {
  bool touched_down = false;
  std::string failure;     // why not: (3.6) broken, no touchdown within max_s
  double plan_s = 0;       // the committing plan's time (from the belt's start)
  double impact_in_s = 0;  // its Δi
  double touchdown_s = 0;
  Vec3 touchdown_object = Vec3::Zero();  // where the object is at the touchdown
  Vec3 error = Vec3::Zero();             // the flange's centre minus the plan's goal, horizontal
  Vec3 deflection = Vec3::Zero();        // a flexible tip's sway at the touchdown
  double object_speed_m_s = 0;           // at the touchdown
};
NominalLunge replay_nominal_lunge(const NominalLungeSetup& setup);

struct CapabilityInputs {
  TaskConfig task;
  double object_radius_m = 0.035;
  EffectorConfig effector;  // rigid or flexible
  AxisMotion across, along;
  PredictionSetup prediction;  // filter_ahead / linear_ahead / truth_ahead from the nominal lunge
  double df_spread_s = 0;      // S: the controller's Δf range
  NominalLunge nominal;
  std::array<double, 2> residual_mean_m{{0, 0}}, residual_sigma_m{{0, 0}};
  double dc_s = 0, d_max_m = 0;  // (3.6): Δc from the contracts, d from the cell; required
  double max_impact_sigma_m = CommanderConfig{}.max_impact_sigma_m;  // the commander's
};

struct CapabilityTerm {
  std::string name;
  std::array<double, 2> mean_m{{0, 0}}, sigma_m{{0, 0}};
};

struct CapabilityPrediction {
  double probability = 0;
  std::array<double, 2> mean_m{{0, 0}}, sigma_m{{0, 0}};  // the total, per axis
  std::vector<CapabilityTerm> terms;
  std::string dominant;                    // the term that costs the most probability (or why none)
  double speed_limit_m_s = 0;              // (3.6): d / Δc
  double peak_speed_m_s = 0;               // the object's speed the lunge must match (mean + 3σ)
  std::array<double, 2> region_m{{0, 0}};  // disc: radius, radius; box: half-sides (flexible rim included)
  double horizon_s = 0;                    // last capture to touchdown
  double filter_impact_sigma_m = 0;  // what the tracker claims for the impact (the lunge waits while above the limit)
};

CapabilityPrediction predict_capability(const CapabilityInputs& in);

}  // namespace manyeyes
