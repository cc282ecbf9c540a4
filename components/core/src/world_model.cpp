#include "manyeyes/world_model.hpp"

#include <cmath>
#include <random>

namespace manyeyes {

namespace {
constexpr double kTwoPi = 6.283185307179586;
}

// speed(t) = |v| + σ sqrt(2/K) Σ_k sin(ω_k t + φ_k): K sinusoids of seeded periods
// (0.7-3 s) and phases; each contributes σ²/K to the variance, so the speed's standard
// deviation over a long run is σ. Its integral gives the position along the belt, so the
// state stays a pure function of time.
SpeedVariation::SpeedVariation(double stdev_m_s, unsigned seed) {
  if (stdev_m_s <= 0) return;
  std::mt19937 rng(seed * 2654435761u + 17u);
  std::uniform_real_distribution<double> period(0.7, 3.0), phase(0.0, kTwoPi);
  const double amplitude = stdev_m_s * std::sqrt(2.0 / kTerms);
  for (auto& c : terms_) {
    c.omega = kTwoPi / period(rng);
    c.phase = phase(rng);
    c.amplitude = amplitude;
  }
}

double SpeedVariation::speed(double t) const {
  double v = 0;
  for (const auto& c : terms_)
    if (c.amplitude > 0) v += c.amplitude * std::sin(c.omega * t + c.phase);
  return v;
}

double SpeedVariation::distance(double t) const {
  double s = 0;
  for (const auto& c : terms_)
    if (c.amplitude > 0) s += c.amplitude * (std::cos(c.phase) - std::cos(c.omega * t + c.phase)) / c.omega;
  return s;
}

double IntruderPath::walk_s() const { return (spec.to - spec.from).head<2>().norm() / spec.speed_m_s; }

std::optional<ObjectState> IntruderPath::at(double t) const {
  const double walk = walk_s();
  const double in = t - spec.enter_s;
  if (in < 0 || t > leaves_s()) return std::nullopt;
  Vec3 from = spec.from, to = spec.to;
  from.z() = to.z() = spec.bottom_z_m;
  const Vec3 dir = (to - from) / (to - from).norm();
  ObjectState s;
  s.id = kIntruderId;
  s.radius_m = spec.radius_m;
  s.height_m = spec.length_m;
  s.brightness = 185;  // a sleeve, lighter than the floor
  if (in < walk) {
    s.position = from + dir * (spec.speed_m_s * in);
    s.velocity = dir * spec.speed_m_s;
  } else if (in < walk + spec.dwell_s) {
    s.position = to;
  } else {
    const double back = in - walk - spec.dwell_s;
    s.position = to - dir * (spec.speed_m_s * back);
    s.velocity = -dir * spec.speed_m_s;
  }
  return s;
}

WorldModel::WorldModel(std::vector<ObjectSpec> objects, TimeNs start, IntruderSpec intruder)
    : objects_(std::move(objects)), start_(start) {
  for (const auto& o : objects_) variation_.emplace_back(o.speed_stdev_m_s, o.speed_seed);
  if (intruder.set) intruder_ = IntruderPath{intruder};
}

std::vector<ObjectState> WorldModel::at(TimeNs t) const {
  std::vector<ObjectState> out;
  // the belt brings its objects at t = 0 (a secured cell of processes gets its t = 0 after its
  // handshakes and is already watching: before it there is nothing to track or catch, so every
  // cell does the same work from t = 0)
  const double dt = std::max(0.0, ns_to_s(t - start_));
  for (std::size_t i = 0; i < objects_.size() && t >= start_; ++i) {
    const auto& o = objects_[i];
    const double mean_speed = o.velocity.norm();
    const Vec3 along = mean_speed > 0 ? Vec3(o.velocity / mean_speed) : Vec3::Zero();
    const Vec3 position = o.start + o.velocity * dt + along * variation_[i].distance(dt);
    const Vec3 velocity = o.velocity + along * variation_[i].speed(dt);
    out.push_back({static_cast<int>(i), position, velocity, o.radius_m, o.height_m, o.brightness});
  }
  if (intruder_)
    if (auto s = intruder_->at(dt)) out.push_back(*s);
  return out;
}

bool LampSchedule::lit(TimeNs t) const {
  if (mode != Mode::kBlink) return mode == Mode::kOn;
  if (half_period <= 0 || t < origin) return false;
  return ((t - origin) / half_period) % 2 == 0;
}

bool LampSchedule::steady(TimeNs t, TimeNs guard) const {
  if (mode != Mode::kBlink) return true;
  if (half_period <= 0) return false;
  if (t < origin) return origin - t >= guard;
  const TimeNs phase = (t - origin) % half_period;
  return phase >= guard && half_period - phase >= guard;
}

}  // namespace manyeyes
