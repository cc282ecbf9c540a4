#pragma once
// The simulated world: objects moving on the table: in straight lines (the seed's belt-dragged
// cylinder) at a constant speed or one varying smoothly about its mean, speeding up or slowing
// down, or blown about by a fan. Pure: state is a function of time since the run started.
#include <array>
#include <optional>
#include <vector>

#include "manyeyes/cell_config.hpp"
#include "manyeyes/time.hpp"

namespace manyeyes {

struct ObjectState {
  int id = 0;
  Vec3 position = Vec3::Zero();  // base centre
  Vec3 velocity = Vec3::Zero();
  double radius_m = 0;
  double height_m = 0;
  double brightness = 0;
};

// The calibration lamp on the end effector: off, on, or blinking with a fixed half period
// from an origin. Its state is a function of time, so the cameras (which render it) and the
// calibration (which classifies frames as lit or dark) agree without exchanging frames.
struct LampSchedule {
  enum class Mode { kOff, kOn, kBlink };
  Mode mode = Mode::kOff;
  TimeNs origin = 0;       // blinking: lit during [origin, origin + half), dark the next half, ...
  TimeNs half_period = 0;  // blinking only

  bool lit(TimeNs t) const;
  // True when t is at least `guard` away from every switch (blinking) or the lamp is steady.
  bool steady(TimeNs t, TimeNs guard) const;
};

// A belt's smooth speed variation about its mean (ObjectSpec::speed_stdev_m_s), seeded.
class SpeedVariation {
 public:
  SpeedVariation(double stdev_m_s, unsigned seed);
  double speed(double t) const;     // added to the mean speed at t seconds
  double distance(double t) const;  // its integral from 0: added to the distance travelled

 private:
  static constexpr int kTerms = 3;
  struct Term {
    double omega = 1, phase = 0, amplitude = 0;
  };
  std::array<Term, kTerms> terms_{};
};

// A fan's drift (ObjectSpec motion "fan"): the object's velocity deviation u(t) in x and y is an
// Ornstein-Uhlenbeck process, du = -u/τ dt + σ sqrt(2/τ) dW, stationary with standard deviation
// σ; its integral is the position's deviation. Sampled exactly (the joint Gaussian of u and its
// integral over each step, docs/capability.md) every kStep over `horizon_s`, seeded; linear in
// between, and held at the last sample beyond the horizon.
class FanDrift {
 public:
  FanDrift(double sigma_m_s, double tau_s, unsigned seed, double horizon_s = 40.0);
  Vec3 offset(double t) const;    // the position's deviation (z = 0)
  Vec3 velocity(double t) const;  // u(t)
  static constexpr double kStep = 0.001;

 private:
  std::vector<Vec3> offset_, velocity_;
};

// The intruder's id in SimTruth (after the cell's objects, which count from 0).
constexpr int kIntruderId = 900;

// Where an intruder (IntruderSpec) is: it appears at `from` at enter_s, walks to `to`, stays
// dwell_s, walks back and is gone once it is at `from` again. An upright cylinder, as the
// objects are (position: its lowest point's centre).
struct IntruderPath {
  IntruderSpec spec;
  double walk_s() const;                                                          // from -> to at its speed
  double leaves_s() const { return spec.enter_s + 2 * walk_s() + spec.dwell_s; }  // gone at `from`
  std::optional<ObjectState> at(double t_s) const;  // nothing before it enters or after it left
};

class WorldModel {
 public:
  WorldModel(std::vector<ObjectSpec> objects, TimeNs start, IntruderSpec intruder = {});
  std::vector<ObjectState> at(TimeNs t) const;
  TimeNs start() const { return start_; }
  const std::optional<IntruderPath>& intruder() const { return intruder_; }

 private:
  std::vector<ObjectSpec> objects_;
  std::optional<IntruderPath> intruder_;
  std::vector<SpeedVariation> variation_;
  std::vector<std::optional<FanDrift>> fan_;
  std::vector<double> acceleration_;  // m/s^2 along the belt, per object (0 but for `accelerating`)
  TimeNs start_;
};

}  // namespace manyeyes
