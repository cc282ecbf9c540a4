#include "manyeyes/capability.hpp"

#include <algorithm>
#include <cmath>
#include <initializer_list>
#include <memory>
#include <stdexcept>

#include <Eigen/Dense>

#include "manyeyes/alter_controller.hpp"
#include "manyeyes/commander_logic.hpp"
#include "manyeyes/flexible_tool.hpp"
#include "manyeyes/kalman.hpp"
#include "manyeyes/rx130.hpp"

namespace manyeyes {

namespace {

double normal_cdf(double z) { return 0.5 * std::erfc(-z / std::sqrt(2.0)); }

// Var of ∫_0^h u for an Ornstein-Uhlenbeck u known at 0: σ² τ² (2h/τ - 3 + 4φ - φ²), φ = e^(-h/τ)
double ou_integral_variance(const OuProcess& o, double h) {
  const double phi = std::exp(-h / o.tau_s);
  return o.sigma_m_s * o.sigma_m_s * o.tau_s * o.tau_s * (2 * h / o.tau_s - 3 + 4 * phi - phi * phi);
}

// The variance of an axis's random velocity: the sum of its processes'.
double random_variance(const AxisMotion& m) {
  double v = 0;
  for (const auto& o : m.random) v += o.sigma_m_s * o.sigma_m_s;
  return v;
}

// The filter's state change per unit innovation on one axis at each update: its gain. `axis`
// lists the state's entries of the first axis (position, velocity[, acceleration]).
template <class Filter>
std::vector<std::vector<double>> gains_of(Filter kf, const TrackerConfig& f, double period_s, int updates,
                                          std::initializer_list<int> axis) {
  std::vector<std::vector<double>> gains;
  kf.initialise(Vec3::Zero(), f.measurement_sigma_m, 0.5);  // as the tracker starts a track
  for (int k = 0; k < updates; ++k) {
    kf.predict(period_s);
    const auto before = kf.state();
    kf.update(Vec3(before[0] + 1.0, before[1], before[2]));
    const auto after = kf.state();
    std::vector<double> g;
    for (int i : axis) g.push_back(after[i] - before[i]);
    gains.push_back(g);
  }
  return gains;
}

}  // namespace

std::vector<std::vector<double>> filter_gains(const TrackerConfig& f, double period_s, int updates) {
  if (f.model == "constant_acceleration")
    return gains_of(ConstantAccelerationKalman(f.measurement_sigma_m, f.accel_sigma_m_s2, f.jerk_sigma_m_s3), f,
                    period_s, updates, {0, 3, 6});
  return gains_of(ConstantVelocityKalman(f.measurement_sigma_m, f.accel_sigma_m_s2), f, period_s, updates, {0, 3});
}

double filter_impact_sigma(const TrackerConfig& f, double period_s, int updates, double ahead_filter_s,
                           double ahead_linear_s) {
  std::unique_ptr<MotionFilter> kf =
      make_motion_filter(f.model, f.measurement_sigma_m, f.accel_sigma_m_s2, f.jerk_sigma_m_s3);
  kf->initialise(Vec3::Zero(), f.measurement_sigma_m, 0.5);
  for (int k = 0; k < updates; ++k) {
    kf->predict(period_s);
    kf->update(Vec3::Zero());
  }
  TrackEstimate track;
  kf->predicted(ahead_filter_s, track.state, track.covariance);
  return CommanderLogic::impact_sigma(track, ahead_linear_s);
}

// The joint state w = [p, v, a, u_1..u_n | estimate (p, v[, a])]: the object's position, mean
// velocity, acceleration and random velocity deviations, and the tracker's estimate, whose mean
// and covariance are propagated exactly through the filter's predictions and updates.
AxisError prediction_error(const AxisMotion& m, const PredictionSetup& s) {
  const auto gains = filter_gains(s.filter, s.measurement_period_s, std::max(s.updates, 1));
  const int nf = static_cast<int>(gains.front().size());
  const int no = static_cast<int>(m.random.size());
  const int ns = 3 + no, n = ns + nf;
  using Vec = Eigen::VectorXd;
  using Mat = Eigen::MatrixXd;
  Vec mu = Vec::Zero(n);
  Mat p = Mat::Zero(n, n);
  mu[1] = m.velocity_m_s;
  mu[2] = m.acceleration_m_s2;
  for (int i = 0; i < no; ++i) p(3 + i, 3 + i) = m.random[i].sigma_m_s * m.random[i].sigma_m_s;
  const double r2 = s.measurement_sigma_m * s.measurement_sigma_m;
  p(ns, ns) = r2;  // the first detection: the object's position (0) plus its error
  const double h = s.measurement_period_s;
  Mat a = Mat::Identity(n, n), q = Mat::Zero(n, n);
  a(0, 1) = h;
  a(0, 2) = 0.5 * h * h;
  a(1, 2) = h;
  for (int i = 0; i < no; ++i) {
    const auto& o = m.random[i];
    const double phi = std::exp(-h / o.tau_s), s2 = o.sigma_m_s * o.sigma_m_s;
    a(0, 3 + i) = o.tau_s * (1 - phi);
    a(3 + i, 3 + i) = phi;
    q(0, 0) += ou_integral_variance(o, h);
    q(3 + i, 3 + i) = s2 * (1 - phi * phi);
    q(0, 3 + i) = q(3 + i, 0) = s2 * o.tau_s * (1 - phi) * (1 - phi);
  }
  a(ns, ns + 1) = h;  // the filter's own prediction
  if (nf == 3) {
    a(ns, ns + 2) = 0.5 * h * h;
    a(ns + 1, ns + 2) = h;
  }
  for (const auto& k : gains) {
    mu = a * mu;
    p = a * p * a.transpose() + q;
    Mat u = Mat::Identity(n, n);  // estimate += K (p + noise - estimate_p)
    Vec kv = Vec::Zero(n);
    for (int j = 0; j < nf; ++j) {
      u(ns + j, 0) += k[j];
      u(ns + j, ns) -= k[j];
      kv[ns + j] = k[j];
    }
    mu = u * mu;
    p = u * p * u.transpose() + r2 * kv * kv.transpose();
  }
  // the goal: the tracker's prediction to the plan (its own model), then the lunge's line (3.2),
  // minus the object `when` after the last measurement
  const double h1 = s.filter_ahead_s, h2 = s.linear_ahead_s;
  auto goal_minus_object = [&](double when) {
    Vec d = Vec::Zero(n);
    d[ns] = 1;
    d[ns + 1] = h1 + h2;
    if (nf == 3) d[ns + 2] = 0.5 * h1 * h1 + h1 * h2;
    d[0] -= 1;
    d[1] -= when;
    d[2] -= 0.5 * when * when;
    for (int i = 0; i < no; ++i) d[3 + i] -= m.random[i].tau_s * (1 - std::exp(-when / m.random[i].tau_s));
    return d;
  };
  const Vec d = goal_minus_object(s.truth_ahead_s);  // at the touchdown
  double future = 0;
  for (const auto& o : m.random) future += ou_integral_variance(o, s.truth_ahead_s);
  AxisError e;
  e.mean_m = d.dot(mu);
  e.variance_m2 = std::max(0.0, d.dot(p * d)) + future;
  e.goal_mean_m = goal_minus_object(h1 + h2).dot(mu);
  return e;
}

double box_probability(const std::array<double, 2>& half, const std::array<double, 2>& mean,
                       const std::array<double, 2>& sigma) {
  double prob = 1;
  for (int i = 0; i < 2; ++i) {
    const double sd = std::max(sigma[i], 1e-9);
    prob *= normal_cdf((half[i] - mean[i]) / sd) - normal_cdf((-half[i] - mean[i]) / sd);
  }
  return prob;
}

double disc_probability(double radius, const std::array<double, 2>& mean, const std::array<double, 2>& sigma) {
  // ∫ over x of the x density times the y mass within the chord at x (Simpson)
  const double sx = std::max(sigma[0], 1e-9), sy = std::max(sigma[1], 1e-9);
  const double lo = std::max(-radius, mean[0] - 9 * sx), hi = std::min(radius, mean[0] + 9 * sx);
  if (hi <= lo) return 0;
  const int steps = 4000;
  const double dx = (hi - lo) / steps;
  double sum = 0;
  for (int k = 0; k <= steps; ++k) {
    const double x = lo + k * dx;
    const double chord = std::sqrt(std::max(0.0, radius * radius - x * x));
    const double zx = (x - mean[0]) / sx;
    const double f = std::exp(-0.5 * zx * zx) / (sx * std::sqrt(2 * 3.14159265358979323846)) *
                     (normal_cdf((chord - mean[1]) / sy) - normal_cdf((-chord - mean[1]) / sy));
    sum += f * (k == 0 || k == steps ? 1 : (k % 2 ? 4 : 2));
  }
  return std::clamp(sum * dx / 3, 0.0, 1.0);
}

NominalLunge replay_nominal_lunge(const NominalLungeSetup& s) {
  NominalLunge out;
  const Rx130Kinematics kin(s.robot.geometry);
  constexpr TimeNs kStart = kNsPerSec;
  AlterController robot(kin, s.robot.home, s.robot.alter_max_step_m, s.controller_cycle, s.motion_lag, kStart, 0, 1);
  CommanderLogic commander(s.commander, s.lunge, s.table_z_m);
  commander.set_start(robot.goal().position);
  std::optional<FlexibleTool> flexible;
  if (s.effector.kind == "flexible") flexible.emplace(s.effector.natural_hz, s.effector.damping_ratio);
  const double speed = s.object.velocity.norm();
  const Vec3 along = speed > 0 ? Vec3(s.object.velocity / speed) : Vec3::UnitY();
  auto position = [&](double t) {
    return s.object.start + s.object.velocity * t + along * (0.5 * s.object.acceleration_m_s2 * t * t);
  };
  auto velocity = [&](double t) { return s.object.velocity + along * (s.object.acceleration_m_s2 * t); };
  const TimeNs step = kNsPerMs, dc = s_to_ns(s.lunge.dc_s);
  const TimeNs follow_from = s_to_ns(s.follow_from_s) / step * step;  // on the replay's 1 ms grid
  std::uint64_t sequence = 0;
  double last_plan_s = 0;
  bool committed = false;
  for (TimeNs t = 0; t <= s_to_ns(s.max_s); t += step) {
    const double ts = ns_to_s(t);
    const TimeNs now = kStart + t;
    if (position(ts).y() - s.object.radius_m > s.leave_y_m) {
      out.failure = "the object left the cell before the touchdown";
      return out;
    }
    if (t >= follow_from && (t - follow_from) % s.tracking_period == 0 && !committed) {
      TrackEstimate track;  // known exactly: where the object is now
      track.stamp = track.capture = track.received = now;
      track.state << position(ts), velocity(ts);
      track.covariance = Mat6::Identity() * 1e-10;
      track.extent = Vec3(2 * s.object.radius_m, 2 * s.object.radius_m, s.object.height_m);
      track.updates = 1000;
      track.valid = track.fresh = true;
      const CommanderEvent ev = commander.on_track(track, now);
      if (ev.constraint_violated) {
        out.failure = "constraint (3.6): the object's " + std::string(ev.axis == 0 ? "x" : "y") + " speed " +
                      std::to_string(ev.speed_m_s) + " m/s is at or above d/Δc = " + std::to_string(ev.limit_m_s);
        return out;
      }
      if (commander.phase() == CommandPhase::kLunging) last_plan_s = ts;
    }
    if (t % dc == 0) {
      AlterStep a;
      a.sequence = ++sequence;
      a.translation = commander.next_step();
      const AlterOutcome o = robot.apply(a, now);
      if (o.status != AlterStatus::kApplied) {
        out.failure = std::string("the controller refused an Alter: ") + to_string(o.status) + " " + o.detail;
        return out;
      }
      if (!committed && commander.phase() == CommandPhase::kHolding) {
        committed = true;
        out.plan_s = last_plan_s;
        out.impact_in_s = commander.last_plan().impact_in_s;
      }
    }
    if (t % s.controller_cycle == 0) {
      const Vec3 flange = kin.forward(robot.joints_at(now)).position;
      const Vec3 tool = flexible ? flexible->tip(flange, ts) : flange;
      if (tool.z() <= s.table_z_m + s.commander.rim_clearance_m + CommanderLogic::kTouchdownMarginM) {
        out.touched_down = true;
        out.touchdown_s = ts;
        out.touchdown_object = position(ts);
        out.object_speed_m_s = velocity(ts).norm();
        const Vec3 goal = commander.last_plan().impact;
        // the flange against its goal: a flexible tip's sway is its own term (deflection)
        out.error = Vec3(flange.x() - goal.x(), flange.y() - goal.y(), 0);
        if (flexible) out.deflection = flexible->deflection();
        if (!committed) {  // came down on a plan that had not reached the table yet
          out.plan_s = last_plan_s;
          out.impact_in_s = commander.last_plan().impact_in_s;
        }
        return out;
      }
    }
  }
  out.failure = "no touchdown within " + std::to_string(s.max_s) + " s";
  return out;
}

CapabilityPrediction predict_capability(const CapabilityInputs& in) {
  if (!(in.dc_s > 0) || !(in.d_max_m > 0))
    throw std::invalid_argument("predict_capability: Δc and d must be > 0 (from the contracts and the cell)");
  CapabilityPrediction out;
  out.speed_limit_m_s = in.d_max_m / in.dc_s;  // (3.6)
  const double across_var = random_variance(in.across), along_var = random_variance(in.along);
  const double v_td = in.nominal.touched_down ? in.nominal.object_speed_m_s : in.along.velocity_m_s;
  out.peak_speed_m_s = v_td + 3 * std::sqrt(across_var + along_var);
  const TaskRegion region = task_region(in.task, in.object_radius_m, in.effector);
  const bool box = region.box;
  out.region_m = {region.half_x_m, region.half_y_m};
  out.horizon_s = in.prediction.truth_ahead_s;
  if (!in.nominal.touched_down) {
    out.dominant = in.nominal.failure;
    return out;
  }
  if (in.nominal.touchdown_object.y() > in.task.exit_y_m) {
    out.dominant = "the object passes the exit before the touchdown";
    return out;
  }
  out.filter_impact_sigma_m =
      filter_impact_sigma(in.prediction.filter, in.prediction.measurement_period_s, in.prediction.updates,
                          in.prediction.filter_ahead_s, in.prediction.linear_ahead_s);
  if (out.filter_impact_sigma_m > in.max_impact_sigma_m) {
    out.dominant = "the tracker's own uncertainty at the impact (" + std::to_string(1e3 * out.filter_impact_sigma_m) +
                   " mm) stays above commander.max_impact_sigma_m (" + std::to_string(1e3 * in.max_impact_sigma_m) +
                   " mm): the commander does not lunge";
    return out;
  }
  const AxisError across = prediction_error(in.across, in.prediction);
  const AxisError along = prediction_error(in.along, in.prediction);
  // The goal is for h1 + h2 after the measurement, the touchdown H after it: the object's mean
  // motion over the difference is the lunge's own (the geometry term, with the tool's offset from
  // the goal); what the estimate adds is the prediction term's mean, its error at the goal's time.
  const double across_bias = across.goal_mean_m, along_bias = along.goal_mean_m;
  out.terms.push_back(
      {"prediction", {across_bias, along_bias}, {std::sqrt(across.variance_m2), std::sqrt(along.variance_m2)}});
  out.terms.push_back(
      {"touchdown geometry",
       {in.nominal.error.x() + across.mean_m - across_bias, in.nominal.error.y() + along.mean_m - along_bias},
       {0, 0}});
  // Δf uniform over S: the object moves v δ while the tool is early or late
  const double s12 = in.df_spread_s / std::sqrt(12.0);
  out.terms.push_back(
      {"motion lag spread", {0, 0}, {std::sqrt(across_var) * s12, std::sqrt(v_td * v_td + along_var) * s12}});
  if (in.effector.kind == "flexible")
    out.terms.push_back({"flexible tip", {in.nominal.deflection.x(), in.nominal.deflection.y()}, {0, 0}});
  out.terms.push_back({"residual", in.residual_mean_m, in.residual_sigma_m});
  auto total = [&](int skip, std::array<double, 2>& mean, std::array<double, 2>& sigma) {
    mean = {0, 0};
    std::array<double, 2> var{{0, 0}};
    for (int k = 0; k < static_cast<int>(out.terms.size()); ++k) {
      if (k == skip) continue;
      for (int i = 0; i < 2; ++i) {
        mean[i] += out.terms[k].mean_m[i];
        var[i] += out.terms[k].sigma_m[i] * out.terms[k].sigma_m[i];
      }
    }
    sigma = {std::sqrt(var[0]), std::sqrt(var[1])};
    return box ? box_probability(out.region_m, mean, sigma) : disc_probability(out.region_m[0], mean, sigma);
  };
  out.probability = total(-1, out.mean_m, out.sigma_m);
  double best_gain = 1e-3;  // below a tenth of a point no term limits the task
  out.dominant = "none (the error budget is well inside the tolerance)";
  for (int k = 0; k < static_cast<int>(out.terms.size()); ++k) {
    std::array<double, 2> m, sd;
    const double without = total(k, m, sd);
    if (without - out.probability > best_gain) {
      best_gain = without - out.probability;
      out.dominant = out.terms[k].name;
    }
  }
  return out;
}

}  // namespace manyeyes
