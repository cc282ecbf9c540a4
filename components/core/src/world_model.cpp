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

// Over a step h, with φ = e^(-h/τ): u' = φ u + w_u, and the integral of u over the step is
// τ (1 - φ) u + w_p, where (w_p, w_u) is Gaussian with
//   Var w_u = σ² (1 - φ²),  Var w_p = σ² τ² (2h/τ - 3 + 4φ - φ²),  Cov = σ² τ (1 - φ)².
FanDrift::FanDrift(double sigma, double tau, unsigned seed, double horizon_s) {
  const auto n = static_cast<std::size_t>(horizon_s / kStep) + 1;
  offset_.assign(n, Vec3::Zero());
  velocity_.assign(n, Vec3::Zero());
  if (sigma <= 0) return;
  std::mt19937 rng(seed * 2246822519u + 7u);
  std::normal_distribution<double> normal;
  const double h = kStep, phi = std::exp(-h / tau);
  const double vu = sigma * sigma * (1 - phi * phi);
  const double vp = sigma * sigma * tau * tau * (2 * h / tau - 3 + 4 * phi - phi * phi);
  const double cpu = sigma * sigma * tau * (1 - phi) * (1 - phi);
  // Cholesky of [[vu, cpu], [cpu, vp]]
  const double l11 = std::sqrt(vu), l21 = cpu / l11, l22 = std::sqrt(std::max(vp - l21 * l21, 0.0));
  for (int axis = 0; axis < 2; ++axis) {
    double u = sigma * normal(rng), p = 0;  // stationary from the start
    velocity_[0][axis] = u;
    for (std::size_t k = 1; k < n; ++k) {
      const double z1 = normal(rng), z2 = normal(rng);
      p += tau * (1 - phi) * u + l21 * z1 + l22 * z2;
      u = phi * u + l11 * z1;
      offset_[k][axis] = p;
      velocity_[k][axis] = u;
    }
  }
}

namespace {
Vec3 sample(const std::vector<Vec3>& v, double t) {
  if (t <= 0) return v.front();
  const double k = t / FanDrift::kStep;
  const auto i = static_cast<std::size_t>(k);
  if (i + 1 >= v.size()) return v.back();
  const double f = k - static_cast<double>(i);
  return v[i] * (1 - f) + v[i + 1] * f;
}
}  // namespace

Vec3 FanDrift::offset(double t) const { return sample(offset_, t); }
Vec3 FanDrift::velocity(double t) const { return sample(velocity_, t); }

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
  for (const auto& o : objects_) {
    variation_.emplace_back(o.speed_stdev_m_s, o.speed_seed);
    fan_.push_back(o.motion == "fan" ? std::optional<FanDrift>(FanDrift(o.fan_sigma_m_s, o.fan_tau_s, o.speed_seed))
                                     : std::nullopt);
    acceleration_.push_back(o.motion == "accelerating" ? o.acceleration_m_s2 : 0.0);
  }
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
    Vec3 position = o.start + o.velocity * dt + along * variation_[i].distance(dt);
    Vec3 velocity = o.velocity + along * variation_[i].speed(dt);
    if (acceleration_[i] != 0) {
      position += along * (0.5 * acceleration_[i] * dt * dt);
      velocity += along * (acceleration_[i] * dt);
    } else if (fan_[i]) {
      position += fan_[i]->offset(dt);
      velocity += fan_[i]->velocity(dt);
    }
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
