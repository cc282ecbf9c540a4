#include "capability_experiment.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <filesystem>
#include <iomanip>
#include <map>
#include <random>
#include <sstream>

#include "manyeyes/capability.hpp"
#include "manyeyes/errors.hpp"
#include "manyeyes/statistics.hpp"
#include "plot.hpp"

namespace manyeyes {

namespace {

// One experiment set: the conditions its runs share.
struct SetSpec {
  std::string name, task;
  std::string motion = "belt";
  double speed_mm_s = 135;
  double acceleration_m_s2 = 0;
  double fan_sigma_mm_s = 0, fan_tau_s = 0.5;
  bool flexible = false;
  double df_ms = -1;                            // the controller's Δf (< 0: the contract's)
  double plan_df_ms = -1;                       // the commander's (< 0: the controller's)
  double dq_ms = -1;                            // Δq (< 0: the contract's)
  std::string tracker_model;                    // empty: the config's
  bool plan_without_sensing_lag = false;        // ablation: no (3.1) over Δl + Δk
  double speed_lo_mm_s = 0, speed_hi_mm_s = 0;  // > 0: each run's mean speed drawn from this range
  double stdev_lo_mm_s = 1, stdev_hi_mm_s = 4;  // each run's belt speed variation drawn from this range
};

// The validation sets: each task over the motion kinds, both end effectors, and Δq and Δf choices;
// several where the budget is of the tolerance's size, so that the prediction is tested where it
// is neither 0 nor 100 %.
const std::vector<SetSpec>& validation_sets() {
  static const std::vector<SetSpec> sets = [] {
    std::vector<SetSpec> v;
    // name, task, motion, speed; then what differs from the nominal cell
    auto add = [&](const char* name, const char* task, const char* motion, double speed_mm_s) -> SetSpec& {
      SetSpec s;
      s.name = name;
      s.task = task;
      s.motion = motion;
      s.speed_mm_s = speed_mm_s;
      v.push_back(s);
      return v.back();
    };
    add("catch_belt_90", "catch", "belt", 90);
    add("catch_belt_185_dq80", "catch", "belt", 185).dq_ms = 80;
    add("catch_fan_20", "catch", "fan", 135).fan_sigma_mm_s = 20;
    {
      SetSpec& s = add("catch_fan_35_flexible", "catch", "fan", 135);
      s.fan_sigma_mm_s = 35;
      s.flexible = true;
    }
    add("catch_accelerating_cv", "catch", "accelerating", 60).acceleration_m_s2 = 0.02;
    add("scoop_belt_185", "scoop", "belt", 185);
    add("scoop_belt_135_dq20", "scoop", "belt", 135).dq_ms = 20;
    add("scoop_fan_25", "scoop", "fan", 135).fan_sigma_mm_s = 25;
    add("scoop_fan_40", "scoop", "fan", 135).fan_sigma_mm_s = 40;
    {
      SetSpec& s = add("scoop_fan_25_flexible", "scoop", "fan", 135);
      s.fan_sigma_mm_s = 25;
      s.flexible = true;
    }
    {
      // 40 ms late: at 60 ms the bowl comes down 12.8 mm back of ±15 by the model, at the edge
      // where its 1-2 mm along the belt decides the rate (docs/capability.md, where it fails)
      SetSpec& s = add("scoop_belt_185_df_late_40", "scoop", "belt", 185);
      s.df_ms = 170;
      s.plan_df_ms = 130;
    }
    add("scoop_accelerating_cv", "scoop", "accelerating", 60).acceleration_m_s2 = 0.05;
    add("trap_belt_185", "trap", "belt", 185);
    add("trap_fan_40", "trap", "fan", 135).fan_sigma_mm_s = 40;
    {
      SetSpec& s = add("trap_fan_60_flexible", "trap", "fan", 135);
      s.fan_sigma_mm_s = 60;
      s.flexible = true;
    }
    {
      SetSpec& s = add("catch_fan_20_df_160", "catch", "fan", 135);
      s.fan_sigma_mm_s = 20;
      s.df_ms = 160;
    }
    add("trap_slowing_cv", "trap", "accelerating", 185).acceleration_m_s2 = -0.08;
    return v;
  }();
  return sets;
}

// The calibration sets: each task on the nominal belt at two speeds (the residual is taken as
// linear in the belt's speed between them).
constexpr double kCalibrationSpeeds[] = {135, 185};

SetSpec calibration_set(const std::string& task, double speed_mm_s) {
  SetSpec s;
  s.name = task + "_calibration_" + std::to_string(std::lround(speed_mm_s));
  s.task = task;
  s.speed_mm_s = speed_mm_s;
  return s;
}

TrialTiming set_timing(const SetSpec& s, const TrialTiming& nominal) {
  TrialTiming t = nominal;
  if (s.df_ms >= 0) t.motion_lag = ms_to_ns(s.df_ms);
  if (s.plan_df_ms >= 0) t.planned_motion_lag = ms_to_ns(s.plan_df_ms);
  if (s.dq_ms > 0) t.tracking_period = ms_to_ns(s.dq_ms);
  return t;
}

CatchTrialSpec trial_spec(const SetSpec& s, const TrialTiming& nominal, const CellConfig& cell, unsigned seed,
                          std::size_t set_index) {
  CatchTrialSpec t;
  t.timing = set_timing(s, nominal);
  t.speed_m_s = s.speed_mm_s / 1e3;
  t.plan_without_sensing_lag = s.plan_without_sensing_lag;
  t.seed = seed;
  t.task = s.task;
  t.motion = s.motion;
  t.acceleration_m_s2 = s.acceleration_m_s2;
  t.fan_sigma_m_s = s.fan_sigma_mm_s / 1e3;
  t.fan_tau_s = s.fan_tau_s;
  t.flexible = s.flexible;
  t.tracker_model = s.tracker_model.empty() ? cell.tracker.model : s.tracker_model;
  // the seed's belt: its speed varies by 1-4 mm/s (standard deviation) from run to run
  std::mt19937 belt(seed * 7919u + static_cast<unsigned>(set_index) * 104729u + 3u);
  t.speed_stdev_m_s = std::uniform_real_distribution<double>(s.stdev_lo_mm_s / 1e3, s.stdev_hi_mm_s / 1e3)(belt);
  if (s.speed_lo_mm_s > 0)
    t.speed_m_s = std::uniform_real_distribution<double>(s.speed_lo_mm_s / 1e3, s.speed_hi_mm_s / 1e3)(belt);
  return t;
}

// The belt's speed variation (SpeedVariation: sinusoids of 0.7-3 s periods) taken as an
// Ornstein-Uhlenbeck process of the same standard deviation and a correlation time of the
// periods' mean over 2π; its RMS over the set's runs, each drawn uniform in the set's range
// (1-4 mm/s but for the seed-like belts): sqrt((lo² + lo hi + hi²) / 3).
constexpr double kBeltTauS = 0.3;
double belt_sigma_m_s(const SetSpec& s) {
  const double lo = s.stdev_lo_mm_s, hi = s.stdev_hi_mm_s;
  return 1e-3 * std::sqrt((lo * lo + lo * hi + hi * hi) / 3.0);
}

// What the calibration sets measured, per task (and pooled for the cameras' error).
struct Calibration {
  double measurement_sigma_m = 0.001;  // pooled over the tasks
  double pickup_wait_s = 0;            // Δk, pooled
  std::map<std::string, double> blind_s;
  struct Residual {
    double speed_mm_s = 0;
    std::array<double, 2> mean_m{{0, 0}}, sigma_m{{0, 0}};
  };
  std::map<std::string, std::vector<Residual>> residual;  // per task, in speed order
  // The task's residual at a belt speed: linear between the calibration speeds, the nearest's outside.
  Residual residual_at(const std::string& task, double speed_mm_s) const {
    const auto it = residual.find(task);
    if (it == residual.end() || it->second.empty()) return {};
    const auto& r = it->second;
    if (r.size() == 1 || speed_mm_s <= r.front().speed_mm_s) return r.front();
    if (speed_mm_s >= r.back().speed_mm_s) return r.back();
    std::size_t k = 0;
    while (k + 2 < r.size() && speed_mm_s > r[k + 1].speed_mm_s) ++k;
    const double f = (speed_mm_s - r[k].speed_mm_s) / (r[k + 1].speed_mm_s - r[k].speed_mm_s);
    Residual out;
    out.speed_mm_s = speed_mm_s;
    for (int i = 0; i < 2; ++i) {
      out.mean_m[i] = (1 - f) * r[k].mean_m[i] + f * r[k + 1].mean_m[i];
      out.sigma_m[i] = (1 - f) * r[k].sigma_m[i] + f * r[k + 1].sigma_m[i];
    }
    return out;
  }
};

struct Model {
  CapabilityInputs inputs;
  CapabilityPrediction prediction;
};

Model model_for(const SetSpec& s, const CellConfig& cell, const TrialTiming& nominal, const Calibration& cal,
                bool with_residual) {
  CatchTrialSpec spec = trial_spec(s, nominal, cell, 1, 0);
  spec.speed_m_s = s.speed_mm_s / 1e3;  // the set's mean belt, not one run's draw
  const CatchScenario sc = catch_scenario(cell, spec);
  const TrialTiming tm = spec.timing;
  NominalLungeSetup n;
  n.robot = cell.robot;
  n.commander = sc.commander;
  n.lunge = trial_lunge(cell, tm);
  n.controller_cycle = tm.controller_cycle;
  n.motion_lag = tm.motion_lag;
  n.tracking_period = tm.tracking_period;
  n.table_z_m = cell.table_height_m;
  n.object = sc.object;
  n.effector = sc.effector;
  n.leave_y_m = cell.occupancy.bounds_max.y();
  n.follow_from_s = ns_to_s(tm.frame_period * cell.tracker.min_updates + tm.our_processing_lag);
  Model m;
  CapabilityInputs& in = m.inputs;
  in.nominal = replay_nominal_lunge(n);
  in.task = sc.task;
  in.object_radius_m = sc.object.radius_m;
  in.effector = sc.effector;
  in.along.velocity_m_s = s.speed_mm_s / 1e3;
  in.along.acceleration_m_s2 = s.motion == "accelerating" ? s.acceleration_m_s2 : 0;
  in.along.random.push_back({belt_sigma_m_s(s), kBeltTauS});
  if (s.motion == "fan") {
    in.along.random.push_back({s.fan_sigma_mm_s / 1e3, s.fan_tau_s});
    in.across.random.push_back({s.fan_sigma_mm_s / 1e3, s.fan_tau_s});
  }
  PredictionSetup& p = in.prediction;
  p.filter = sc.tracker;
  p.measurement_sigma_m = cal.measurement_sigma_m;
  p.measurement_period_s = ns_to_s(tm.frame_period);
  p.updates =
      std::max(1, static_cast<int>(std::lround((in.nominal.plan_s - n.follow_from_s) / p.measurement_period_s)) +
                      cell.tracker.min_updates);
  const auto blind = cal.blind_s.find(s.task);
  p.filter_ahead_s =
      ns_to_s(tm.our_processing_lag) + cal.pickup_wait_s + (blind != cal.blind_s.end() ? blind->second : 0);
  p.linear_ahead_s = in.nominal.impact_in_s;
  p.truth_ahead_s = p.filter_ahead_s + (in.nominal.touchdown_s - in.nominal.plan_s);
  if (s.plan_without_sensing_lag) p.filter_ahead_s = 0;  // the estimate taken as the present
  in.df_spread_s = ns_to_s(cell.robot.motion_lag_spread(tm.controller_cycle));
  in.dc_s = ns_to_s(tm.control_period);
  in.d_max_m = cell.robot.alter_max_step_m;
  in.max_impact_sigma_m = sc.commander.max_impact_sigma_m;
  if (with_residual) {
    const Calibration::Residual r = cal.residual_at(s.task, s.speed_mm_s);
    in.residual_mean_m = r.mean_m;
    in.residual_sigma_m = r.sigma_m;
  }
  m.prediction = predict_capability(in);
  return m;
}

struct SetRun {
  SetSpec set;
  bool calibration = false;
  std::vector<CatchTrialResult> results;
};

nlohmann::json terms_json(const CapabilityPrediction& p) {
  nlohmann::json t = nlohmann::json::array();
  for (const auto& term : p.terms)
    t.push_back({{"name", term.name},
                 {"mean_mm", {1e3 * term.mean_m[0], 1e3 * term.mean_m[1]}},
                 {"sigma_mm", {1e3 * term.sigma_m[0], 1e3 * term.sigma_m[1]}}});
  return t;
}

nlohmann::json set_json(const SetRun& r, const Model& m, const TrialTiming& nominal) {
  int ok = 0;
  std::vector<double> ex, ey, td;
  std::map<std::string, int> outcomes;
  for (const auto& res : r.results) {
    ok += res.caught;
    ++outcomes[res.outcome];
    if (res.touchdown_s >= 0) {
      ex.push_back(res.error_x_mm);
      ey.push_back(res.error_y_mm);
    }
  }
  const int n = static_cast<int>(r.results.size());
  const auto [lo, hi] = wilson_interval_pct(ok, n);
  const double observed = n ? 100.0 * ok / n : 0;
  const double predicted = 100.0 * m.prediction.probability;
  const MeanStdev mx = mean_stdev(ex), my = mean_stdev(ey);
  const auto& s = r.set;
  nlohmann::json detail = nlohmann::json::array();
  for (const auto& res : r.results) {
    auto or_null = [&](double v) { return res.touchdown_s >= 0 ? nlohmann::json(v) : nlohmann::json(nullptr); };
    detail.push_back({{"outcome", res.outcome},
                      {"error_x_mm", or_null(res.error_x_mm)},
                      {"error_y_mm", or_null(res.error_y_mm)},
                      {"deflection_mm", res.deflection_mm},
                      {"plan_age_ms", res.plan_age_ms},
                      {"impact_in_ms", res.impact_in_ms},
                      {"touchdown_s", or_null(res.touchdown_s)},
                      {"speed_stdev_mm_s", res.speed_stdev_mm_s},
                      {"lunges_deferred", res.lunges_deferred},
                      {"tracks_lost", res.tracks_lost},
                      {"supervisor_stops", res.supervisor_stops},
                      {"phase_at_end", res.phase_at_end}});
  }
  nlohmann::json j = {{"name", s.name},
                      {"task", s.task},
                      {"motion", s.motion},
                      {"speed_mm_s", s.speed_mm_s},
                      {"acceleration_m_s2", s.acceleration_m_s2},
                      {"fan_sigma_mm_s", s.fan_sigma_mm_s},
                      {"fan_tau_s", s.fan_tau_s},
                      {"effector", s.flexible ? "flexible" : "rigid"},
                      {"df_ms", s.df_ms >= 0 ? s.df_ms : ns_to_ms(nominal.motion_lag)},
                      {"plan_df_ms", s.plan_df_ms >= 0 ? s.plan_df_ms
                                     : s.df_ms >= 0    ? s.df_ms
                                                       : ns_to_ms(nominal.motion_lag)},
                      {"dq_ms", s.dq_ms > 0 ? s.dq_ms : ns_to_ms(nominal.tracking_period)},
                      {"tracker_model", s.tracker_model.empty() ? m.inputs.prediction.filter.model : s.tracker_model},
                      {"runs", n},
                      {"successes", ok},
                      {"outcomes", outcomes},
                      {"observed_pct", observed},
                      {"observed_ci95_pct", {lo, hi}},
                      {"predicted_pct", predicted},
                      {"agrees", (predicted >= lo && predicted <= hi) || std::abs(predicted - observed) <= 5},
                      {"dominant", m.prediction.dominant},
                      {"terms", terms_json(m.prediction)},
                      {"predicted_error_mm",
                       {{"mean", {1e3 * m.prediction.mean_m[0], 1e3 * m.prediction.mean_m[1]}},
                        {"sigma", {1e3 * m.prediction.sigma_m[0], 1e3 * m.prediction.sigma_m[1]}}}},
                      {"observed_error_mm", {{"mean", {mx.mean, my.mean}}, {"sigma", {mx.stdev, my.stdev}}}},
                      {"region_mm", {1e3 * m.prediction.region_m[0], 1e3 * m.prediction.region_m[1]}},
                      {"horizon_ms", 1e3 * m.prediction.horizon_s},
                      {"impact_in_ms", 1e3 * m.inputs.nominal.impact_in_s},
                      {"speed_limit_mm_s", 1e3 * m.prediction.speed_limit_m_s},
                      {"peak_speed_mm_s", 1e3 * m.prediction.peak_speed_m_s},
                      {"runs_detail", detail}};
  return j;
}

// Measures what the model takes from the cell, per task, from its calibration set.
void calibrate(const std::vector<SetRun>& runs, const CellConfig& cell, const TrialTiming& nominal, Calibration& cal,
               nlohmann::json& out) {
  std::vector<double> away2, dk;
  for (const auto& r : runs) {
    if (!r.calibration) continue;
    for (const auto& res : r.results) {
      for (double e : res.detection_error_away_mm) away2.push_back(e * e);
      dk.insert(dk.end(), res.pickup_wait_ms.begin(), res.pickup_wait_ms.end());
    }
  }
  // The detections' error with the arm away (RMS per axis) is mostly a slowly varying offset (the
  // calibration's ray error and the voxel grid), not white noise: the filter does not average it
  // away. The white noise the model's filter recursion takes is the one that reproduces the
  // calibration sets' spread across the belt (where no other term acts on the nominal belt).
  const double away_rms_m = away2.empty() ? 0 : 1e-3 * std::sqrt(mean_stdev(away2).mean / 2);
  cal.pickup_wait_s = dk.empty() ? 0 : 1e-3 * mean_stdev(dk).mean;
  // the stretch the tool hides the object before the last plan, per task over both speeds
  std::map<std::string, std::vector<double>> ages;
  for (const auto& r : runs)
    if (r.calibration)
      for (const auto& res : r.results)
        if (res.touchdown_s >= 0) ages[r.set.task].push_back(res.plan_age_ms);
  for (auto& [task, age] : ages) {
    std::sort(age.begin(), age.end());
    cal.blind_s[task] =
        std::max(0.0, 1e-3 * age[age.size() / 2] - ns_to_s(nominal.our_processing_lag) - cal.pickup_wait_s);
  }
  std::vector<double> across_dev2;
  for (const auto& r : runs) {
    if (!r.calibration) continue;
    std::vector<double> ex;
    for (const auto& res : r.results)
      if (res.touchdown_s >= 0) ex.push_back(1e-3 * res.error_x_mm);
    const double m = mean_stdev(ex).mean;
    for (double e : ex) across_dev2.push_back((e - m) * (e - m));
  }
  const double across_sigma = across_dev2.size() > 1 ? std::sqrt(mean_stdev(across_dev2).mean) : 0;
  double lo = 0, hi = std::max(away_rms_m, 1e-4) * 4;
  for (int k = 0; k < 40; ++k) {  // bisection: the across spread grows with the noise
    cal.measurement_sigma_m = 0.5 * (lo + hi);
    const Model m = model_for(calibration_set("catch", kCalibrationSpeeds[0]), cell, nominal, cal, false);
    (m.prediction.sigma_m[0] > across_sigma ? hi : lo) = cal.measurement_sigma_m;
  }
  out["measurement_sigma_mm"] = 1e3 * cal.measurement_sigma_m;
  out["detection_error_away_rms_mm"] = 1e3 * away_rms_m;
  out["across_sigma_mm"] = 1e3 * across_sigma;
  out["pickup_wait_ms"] = 1e3 * cal.pickup_wait_s;
  out["sets"] = nlohmann::json::array();
  for (const auto& r : runs) {
    if (!r.calibration) continue;
    std::vector<double> ex, ey;
    for (const auto& res : r.results) {
      if (res.touchdown_s < 0) continue;
      ex.push_back(1e-3 * res.error_x_mm);
      ey.push_back(1e-3 * res.error_y_mm);
    }
    if (ex.size() < 5)
      throw std::runtime_error("capability calibration: the " + r.set.task + " task came down in only " +
                               std::to_string(ex.size()) + " of " + std::to_string(r.results.size()) +
                               " nominal runs at " + std::to_string(r.set.speed_mm_s) +
                               " mm/s; the cell cannot be calibrated");
    const Model m = model_for(r.set, cell, nominal, cal, false);  // the derived terms alone
    const MeanStdev mx = mean_stdev(ex), my = mean_stdev(ey);
    const std::array<double, 2> obs_mean{{mx.mean, my.mean}}, obs_sigma{{mx.stdev, my.stdev}};
    Calibration::Residual res;
    res.speed_mm_s = r.set.speed_mm_s;
    for (int i = 0; i < 2; ++i) {
      res.mean_m[i] = obs_mean[i] - m.prediction.mean_m[i];
      res.sigma_m[i] =
          std::sqrt(std::max(0.0, obs_sigma[i] * obs_sigma[i] - m.prediction.sigma_m[i] * m.prediction.sigma_m[i]));
    }
    cal.residual[r.set.task].push_back(res);
    int ok = 0;
    for (const auto& t : r.results) ok += t.caught;
    out["sets"].push_back(
        {{"task", r.set.task},
         {"speed_mm_s", r.set.speed_mm_s},
         {"runs", r.results.size()},
         {"successes", ok},
         {"blind_ms", 1e3 * cal.blind_s[r.set.task]},
         {"observed_error_mm", {{"mean", {1e3 * mx.mean, 1e3 * my.mean}}, {"sigma", {1e3 * mx.stdev, 1e3 * my.stdev}}}},
         {"derived_error_mm",
          {{"mean", {1e3 * m.prediction.mean_m[0], 1e3 * m.prediction.mean_m[1]}},
           {"sigma", {1e3 * m.prediction.sigma_m[0], 1e3 * m.prediction.sigma_m[1]}}}},
         {"residual_mm",
          {{"mean", {1e3 * res.mean_m[0], 1e3 * res.mean_m[1]}},
           {"sigma", {1e3 * res.sigma_m[0], 1e3 * res.sigma_m[1]}}}}});
  }
}

// The capability map of a task: the predicted success over the mean speed and the controller's
// Δf (the commander planning with the same Δf) for a fan-blown object of the task's map
// strength, rigid tool, nominal Δq, with the sets of those conditions on it (a belt alone is
// predicted at 100 % wherever the lunge comes down at all: the map would show only its edge).
double map_fan_sigma_mm_s(const std::string& task) { return task == "catch" ? 20 : 40; }

void write_map(const std::string& path, const std::string& task, const CellConfig& cell, const TrialTiming& nominal,
               const Calibration& cal, const nlohmann::json& sets) {
  const double fan = map_fan_sigma_mm_s(task);
  HeatMap map;
  std::ostringstream title;
  title << task << ": predicted success, fan-blown object (σ " << fan << " mm/s, τ 0.5 s), rigid tool";
  map.title = title.str();
  map.x_label = "mean speed along the belt (mm/s)";
  map.y_label = "motion lag Δf (ms)";
  map.xs = {60, 100, 140, 180, 220, 260, 300};
  map.ys = {80, 130, 180, 230, 280, 330};
  for (double df : map.ys) {
    std::vector<double> row;
    for (double v : map.xs) {
      SetSpec s;
      s.task = task;
      s.motion = "fan";
      s.fan_sigma_mm_s = fan;
      s.speed_mm_s = v;
      s.df_ms = df;
      row.push_back(100.0 * model_for(s, cell, nominal, cal, true).prediction.probability);
    }
    map.value.push_back(row);
  }
  for (const auto& s : sets) {
    if (s["task"] != task || s["motion"] != "fan" || s["fan_sigma_mm_s"].get<double>() != fan ||
        s["fan_tau_s"].get<double>() != 0.5 || s["effector"] != "rigid" || s["plan_df_ms"] != s["df_ms"] ||
        s["dq_ms"].get<double>() != ns_to_ms(nominal.tracking_period))
      continue;
    std::ostringstream label;
    label << s["name"].get<std::string>() << ": observed " << std::fixed << std::setprecision(0)
          << s["observed_pct"].get<double>() << " %, predicted " << s["predicted_pct"].get<double>() << " %";
    map.observed.push_back(
        {s["speed_mm_s"].get<double>(), s["df_ms"].get<double>(), s["observed_pct"].get<double>(), label.str()});
  }
  write_heat_map(path, map);
}

// Runs every set's runs (`calibration_runs` for a calibration set, `runs` for the others; run k
// of set i seeded seed + k + 1000 i), `jobs` at a time, into the sets; the number of runs.
std::size_t run_sets(std::vector<SetRun>& sets, int runs, int calibration_runs, unsigned seed, int jobs,
                     const TrialTiming& nominal, const CellConfig& cell, const CatchTrialRunner& trial,
                     const std::string& label, std::ostream& progress) {
  std::vector<CatchTrialSpec> specs;
  std::vector<std::string> names;
  std::vector<std::size_t> owner;
  for (std::size_t i = 0; i < sets.size(); ++i) {
    const int n = sets[i].calibration ? calibration_runs : runs;
    for (int k = 0; k < n; ++k) {
      specs.push_back(trial_spec(sets[i].set, nominal, cell, seed + static_cast<unsigned>(k) + 1000u * i, i));
      names.push_back(label + sets[i].set.name + "_run" + std::to_string(k + 1));
      owner.push_back(i);
    }
  }
  std::vector<CatchTrialResult> results =
      run_trials(specs, names, jobs, trial, [&](std::size_t j, const CatchTrialResult& r, std::size_t finished) {
        if (finished % 20 == 0 || finished == specs.size())
          progress << "[" << label << finished << "/" << specs.size() << "] " << names[j] << ": " << r.outcome << "\n"
                   << std::flush;
      });
  for (std::size_t j = 0; j < results.size(); ++j) sets[owner[j]].results.push_back(std::move(results[j]));
  return specs.size();
}

}  // namespace

nlohmann::json run_catch_ablations(const CellConfig& cell, const dds::ContractSet& contracts, int runs, unsigned seed,
                                   int jobs, const CatchTrialRunner& trial, std::ostream& progress) {
  const TrialTiming nominal = nominal_timing(contracts, cell, LagModel::kOurs);
  const double df = ns_to_ms(nominal.motion_lag);
  std::vector<SetRun> sets;
  for (double speed : kCalibrationSpeeds) sets.push_back({calibration_set("catch", speed), true, {}});
  auto ablation = [&](const char* name) -> SetSpec& {
    SetSpec s;
    s.name = name;
    s.task = "catch";
    sets.push_back({s, false, {}});
    return sets.back().set;
  };
  ablation("nominal");
  ablation("plan_df_0").plan_df_ms = 0;
  ablation("plan_dl_0").plan_without_sensing_lag = true;
  ablation("plan_df_30_long").plan_df_ms = df + 30;
  ablation("plan_df_30_short").plan_df_ms = df - 30;
  {
    // the seed's Table 3.2 row at 135 mm/s: run means 129.8-146.7 mm/s, stdevs 1.7-3.2 mm/s
    SetSpec& s = ablation("seed_belt");
    s.speed_mm_s = 0.5 * (129.8 + 146.7);
    s.speed_lo_mm_s = 129.8;
    s.speed_hi_mm_s = 146.7;
    s.stdev_lo_mm_s = 1.7;
    s.stdev_hi_mm_s = 3.2;
  }
  run_sets(sets, runs, 30, seed, jobs, nominal, cell, trial, "ablation_", progress);
  nlohmann::json out;
  Calibration cal;
  calibrate(sets, cell, nominal, cal, out["calibration"]);
  out["points"] = nlohmann::json::array();
  for (const auto& r : sets) {
    if (r.calibration) continue;
    nlohmann::json j = set_json(r, model_for(r.set, cell, nominal, cal, true), nominal);
    j["plan_without_sensing_lag"] = r.set.plan_without_sensing_lag;
    out["points"].push_back(j);
  }
  return out;
}

void print_catch_ablations(const nlohmann::json& a, std::ostream& out) {
  out << std::fixed << std::setprecision(1)
      << "\nAblations (catch, our lags, 135 mm/s; the capability model's prediction beside each, docs/capability.md)\n"
      << "  point              runs  predicted  observed (95 % interval)   error along, predicted / observed (mm)\n";
  for (const auto& p : a["points"])
    out << "  " << std::left << std::setw(18) << p["name"].get<std::string>() << std::right << std::setw(5)
        << p["runs"].get<int>() << std::setw(9) << p["predicted_pct"].get<double>() << " %" << std::setw(8)
        << p["observed_pct"].get<double>() << " % (" << std::setw(5) << p["observed_ci95_pct"][0].get<double>() << "-"
        << std::setw(5) << p["observed_ci95_pct"][1].get<double>() << ")     " << std::setw(6)
        << p["predicted_error_mm"]["mean"][1].get<double>() << " / " << p["observed_error_mm"]["mean"][1].get<double>()
        << "  (" << p["dominant"].get<std::string>() << ")\n";
  out << std::defaultfloat;
}

std::pair<double, double> wilson_interval_pct(int k, int n) {
  if (n <= 0) return {0, 100};
  const double z = 1.959963984540054, p = static_cast<double>(k) / n, z2n = z * z / n;
  const double centre = (p + z2n / 2) / (1 + z2n);
  const double half = z * std::sqrt(p * (1 - p) / n + z2n / (4.0 * n)) / (1 + z2n);
  // exact at the ends (the formula's rounding would put the bound a hair inside the observed rate)
  return {k == 0 ? 0.0 : 100.0 * std::max(0.0, centre - half), k == n ? 100.0 : 100.0 * std::min(1.0, centre + half)};
}

std::vector<std::string> capability_set_names() {
  std::vector<std::string> names;
  for (const auto& s : validation_sets()) names.push_back(s.name);
  return names;
}

nlohmann::json run_capability_experiment(const CellConfig& cell, const dds::ContractSet& contracts,
                                         const CapabilityExperimentOptions& o, const CatchTrialRunner& trial,
                                         std::ostream& progress) {
  const auto wall0 = std::chrono::steady_clock::now();
  const TrialTiming nominal = nominal_timing(contracts, cell, LagModel::kOurs);
  std::vector<SetRun> runs;
  for (const char* task : {"catch", "scoop", "trap"})
    for (double speed : kCalibrationSpeeds) runs.push_back({calibration_set(task, speed), true, {}});
  for (const auto& s : validation_sets()) {
    if (!o.only.empty() && std::find(o.only.begin(), o.only.end(), s.name) == o.only.end()) continue;
    runs.push_back({s, false, {}});
  }
  const std::size_t all_runs =
      run_sets(runs, o.runs, o.calibration_runs, o.seed, o.jobs, nominal, cell, trial, "", progress);

  nlohmann::json out;
  Calibration cal;
  calibrate(runs, cell, nominal, cal, out["calibration"]);
  out["sets"] = nlohmann::json::array();
  int total = 0, agreeing = 0, mid = 0;
  for (const auto& r : runs) {
    if (r.calibration) continue;
    const Model m = model_for(r.set, cell, nominal, cal, true);
    nlohmann::json j = set_json(r, m, nominal);
    total += j["runs"].get<int>();
    agreeing += j["agrees"].get<bool>();
    const double p = j["predicted_pct"].get<double>();
    mid += p >= 20 && p <= 80;
    out["sets"].push_back(j);
  }
  out["total_runs"] = total;
  out["calibration_runs"] = static_cast<int>(all_runs) - total;
  out["sets_agreeing"] = agreeing;
  out["sets_predicted_20_80"] = mid;
  out["timing"] = {{"frame_period_ms", ns_to_ms(nominal.frame_period)},
                   {"tracking_period_ms", ns_to_ms(nominal.tracking_period)},
                   {"control_period_ms", ns_to_ms(nominal.control_period)},
                   {"motion_lag_ms", ns_to_ms(nominal.motion_lag)},
                   {"processing_lag_ms", ns_to_ms(nominal.our_processing_lag)}};
  if (!o.plot_dir.empty()) {
    std::filesystem::create_directories(o.plot_dir);
    for (const char* task : {"catch", "scoop", "trap"}) {
      const std::string path = o.plot_dir + "/capability_" + task + ".svg";
      write_map(path, task, cell, nominal, cal, out["sets"]);
      out["maps"][task] = path;
    }
  }
  out["wall_s"] = std::chrono::duration<double>(std::chrono::steady_clock::now() - wall0).count();
  return out;
}

void print_capability_experiment(const nlohmann::json& r, std::ostream& out) {
  const auto& c = r["calibration"];
  out << std::fixed << std::setprecision(1) << "\ncalibration (nominal belt, per task): detections "
      << c["measurement_sigma_mm"].get<double>() << " mm per axis with the arm away, pickup wait Δk "
      << c["pickup_wait_ms"].get<double>() << " ms\n";
  for (const auto& t : c["sets"])
    out << "  " << std::setw(5) << t["task"].get<std::string>() << " at " << std::setprecision(0)
        << t["speed_mm_s"].get<double>() << std::setprecision(1) << " mm/s: " << t["successes"].get<int>() << "/"
        << t["runs"].get<int>() << ", the tool hides the object " << t["blind_ms"].get<double>()
        << " ms before the last plan, residual " << t["residual_mm"]["mean"][0].get<double>() << "/"
        << t["residual_mm"]["mean"][1].get<double>() << " mm mean, " << t["residual_mm"]["sigma"][0].get<double>()
        << "/" << t["residual_mm"]["sigma"][1].get<double>() << " mm sigma (across/along)\n";
  out << "\n  set                            runs  predicted  observed (95 % interval)   agrees  dominant term\n";
  for (const auto& s : r["sets"]) {
    out << "  " << std::left << std::setw(30) << s["name"].get<std::string>() << std::right << std::setw(5)
        << s["runs"].get<int>() << std::setw(9) << s["predicted_pct"].get<double>() << " %" << std::setw(8)
        << s["observed_pct"].get<double>() << " % (" << std::setw(5) << s["observed_ci95_pct"][0].get<double>() << "-"
        << std::setw(5) << s["observed_ci95_pct"][1].get<double>() << ")     "
        << (s["agrees"].get<bool>() ? "yes" : "NO ") << "     " << s["dominant"].get<std::string>() << "\n";
  }
  out << "\n"
      << r["total_runs"].get<int>() << " runs in " << r["sets"].size() << " sets (and "
      << r["calibration_runs"].get<int>() << " calibration runs); " << r["sets_agreeing"].get<int>()
      << " sets agree with the model, " << r["sets_predicted_20_80"].get<int>()
      << " are predicted between 20 and 80 %; " << r["wall_s"].get<double>() << " s\n"
      << std::defaultfloat;
  if (r.contains("maps"))
    for (const auto& [k, v] : r["maps"].items()) out << "map: " << v.get<std::string>() << "\n";
}

}  // namespace manyeyes
