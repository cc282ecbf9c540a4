#include "manyeyes/assembly/catch_trial.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <deque>
#include <map>

#include <set>

#include "camera_array_system.hpp"
#include "commander_system.hpp"
#include "controller_system.hpp"
#include "manyeyes/calibration_file.hpp"
#include "manyeyes/collage.hpp"
#include "manyeyes/dds/conversions.hpp"
#include "manyeyes/errors.hpp"
#include "manyeyes/flexible_tool.hpp"
#include "manyeyes/statistics.hpp"
#include "manyeyes/systems/discrete_event_executor.hpp"
#include "manyeyes/timing_model.hpp"
#include "occupancy_systems.hpp"
#include "tracker_system.hpp"
#include "world_system.hpp"

namespace manyeyes {

const char* to_string(LagModel m) {
  switch (m) {
    case LagModel::kSeed:
      return "seed";
    case LagModel::kOurs:
      return "ours";
    case LagModel::kMeasured:
      return "measured";
  }
  return "?";
}

nlohmann::json CatchTrialResult::to_json(bool with_wall) const {
  auto or_null = [](double v) { return v >= 0 ? nlohmann::json(v) : nlohmann::json(nullptr); };
  nlohmann::json j = {{"caught", caught},
                      {"outcome", outcome},
                      {"error_mm", or_null(error_mm)},
                      {"tolerance_mm", tolerance_mm},
                      {"speed_mean_mm_s", speed_mean_mm_s},
                      {"speed_stdev_mm_s", speed_stdev_mm_s},
                      {"touchdown_s", or_null(touchdown_s)},
                      {"impact_in_ms", impact_in_ms},
                      {"plan_age_ms", plan_age_ms},
                      {"error_x_mm", error_x_mm},
                      {"error_y_mm", error_y_mm},
                      {"deflection_mm", deflection_mm},
                      {"task", task},
                      {"impact_sigma_mm", impact_sigma_mm},
                      {"lunges_deferred", lunges_deferred},
                      {"frame_sets", frame_sets},
                      {"frames_skipped", frames_skipped},
                      {"alters", alters},
                      {"alters_rejected", alters_rejected},
                      {"first_rejection", first_rejection},
                      {"replans", replans},
                      {"constraint_violations", constraint_violations},
                      {"phase_at_end", phase_at_end},
                      {"estimate_error_mm", estimate_error_mm},
                      {"velocity_error_mm", velocity_error_mm},
                      {"belt_variation_mm", belt_variation_mm},
                      {"sets_without_object", sets_without_object},
                      {"processing_lag_ms", processing_lag_ms},
                      {"pickup_wait_ms", pickup_wait_ms},
                      {"detection_error_away_mm", detection_error_away_mm},
                      {"detection_error_overhead_mm", detection_error_overhead_mm},
                      {"supervisor_stops", supervisor_stops},
                      {"tracks_lost", tracks_lost},
                      {"supervisor_transitions", supervisor_transitions}};
  if (with_wall) j["wall_s"] = wall_s;
  if (!report_file.empty()) j["report_file"] = report_file;
  return j;
}

CatchScenario catch_scenario(const CellConfig& cell, const CatchTrialSpec& spec) {
  CatchScenario sc;
  sc.object = cell.objects.empty() ? ObjectSpec{} : cell.objects.front();
  sc.commander = cell.commander;
  if (!spec.strategy.empty()) sc.commander.strategy = spec.strategy;
  if (!spec.lunge_steps.empty()) sc.commander.lunge_steps = spec.lunge_steps;
  sc.tracker = cell.tracker;
  if (!spec.tracker_model.empty()) sc.tracker.model = spec.tracker_model;
  sc.tracker.predict_to_present = !spec.plan_without_sensing_lag;
  sc.task = cell.task(spec.task);
  sc.commander.hover_height_m = sc.task.hover_height_m;
  sc.commander.approach_offset = sc.task.approach_offset;
  if (spec.flexible) sc.effector = cell.flexible_effector;
  const double upstream = cell.occupancy.bounds_min.y() + sc.object.radius_m + 0.06;
  // where the tool should come down (the trap's before its exit)
  const double lunge_y = std::min(0.1, sc.task.exit_y_m - 0.15);
  sc.lunge_y_m = lunge_y;
  const double travel = lunge_y - upstream;
  const double approach_s = 0.8 + spec.startup_s;  // start-up of the track plus the lunge itself, roughly
  if (spec.speed_m_s * (sc.commander.follow_s + approach_s) > travel)
    sc.commander.follow_s = std::max(0.3, travel / spec.speed_m_s - approach_s);
  // the object reaches lunge_y after the following and the lunge (an accelerating one over its own path)
  const double before_lunge = sc.commander.follow_s + approach_s;
  const double start_y = std::max(
      upstream, lunge_y - spec.speed_m_s * before_lunge -
                    (spec.motion == "accelerating" ? 0.5 * spec.acceleration_m_s2 * before_lunge * before_lunge : 0.0));
  sc.object.start = Vec3(sc.object.start.x(), start_y, cell.table_height_m);
  sc.object.velocity = Vec3(0, spec.speed_m_s, 0);
  sc.object.speed_stdev_m_s = spec.speed_stdev_m_s;
  sc.object.speed_seed = spec.seed;
  sc.object.motion = spec.motion;
  sc.object.acceleration_m_s2 = spec.acceleration_m_s2;
  sc.object.fan_sigma_m_s = spec.fan_sigma_m_s;
  sc.object.fan_tau_s = spec.fan_tau_s;
  sc.region = task_region(sc.task, sc.object.radius_m, sc.effector);
  sc.tolerance_mm = 1e3 * std::min(sc.region.half_x_m, sc.region.half_y_m);
  return sc;
}

bool task_succeeds(const CatchScenario& sc, const Vec3& e) { return sc.region.contains(e.x(), e.y()); }

CatchCell::CatchCell(const CellConfig& cell, const std::string& calibration_dir, const std::string& collage_dir)
    : cell_(cell), collage_dir_(collage_dir) {
  // The stepped trials measure the catch, alone in the cell: no protective field is carved or
  // watched (the live cell's supervisor watches it; docs/safety.md)
  cell_.field.enabled = false;
  const OccupancyGrid grid(cell.occupancy);
  for (const auto& placement : cell.cameras) {
    if (!placement.placed) continue;  // a real camera: nothing to render in a simulated run
    Camera c;
    c.id = placement.id;
    c.renderer =
        std::make_unique<SceneRenderer>(cell.true_model(c.id), cell.render.noise_sigma, cell.render.gain_flicker,
                                        cell.render.seed * 101 + c.id, cell.table_height_m);
    c.measured = read_calibration_file(calibration_path(calibration_dir, c.id)).model;
    if (!read_collage(collage_dir, c.id))
      throw InputError(collage_background_path(collage_dir, c.id), "(file)", "(missing)",
                       "the catch experiment needs every camera's collage (manyeyes collage)");
    c.table = grid.build_table(c.measured);
    cameras_.push_back(std::move(c));
  }
  if (cameras_.empty())
    throw InputError(cell.source_file, "cameras", "(no simulated camera)", "the experiment renders simulated cameras");
}

namespace {

CameraArraySystem::Options trial_cameras(const CatchCell& cell, int n_cameras, unsigned seed) {
  CameraArraySystem::Options o;
  for (int s = 0; s < n_cameras; ++s) {
    o.camera_ids.push_back(cell.cameras()[s].id);
    o.shared_renderers.push_back(cell.cameras()[s].renderer.get());
  }
  o.noise_seed = static_cast<std::uint64_t>(seed) << 32;
  return o;
}

ControllerTiming trial_controller(const CellConfig& cell, const TrialTiming& tm) {
  ControllerTiming t;
  t.cycle = tm.controller_cycle;
  t.motion_lag = tm.motion_lag;
  t.spread = cell.robot.motion_lag_spread(tm.controller_cycle);
  return t;
}

// The supervisor of a trial: the contracts' figures, the track's deadline and lease in the same
// ratio to the trial's Δq, Δf_max from the trial's Δf.
SupervisorTiming trial_supervisor(const CellConfig& cell, const TrialTiming& tm) {
  if (tm.supervisor.dc <= 0 || tm.supervisor_tracking_period <= 0)
    throw std::logic_error("TrialTiming without the supervisor's timing (nominal_timing sets it)");
  SupervisorTiming s = tm.supervisor;
  const double r = static_cast<double>(tm.tracking_period) / static_cast<double>(tm.supervisor_tracking_period);
  s.track_deadline = static_cast<TimeNs>(static_cast<double>(s.track_deadline) * r);
  s.track_lease = static_cast<TimeNs>(static_cast<double>(s.track_lease) * r);
  s.resume_after = std::max({s.alter_deadline, s.joint_deadline, s.track_lease});
  s.motion_lag_max = tm.motion_lag + cell.robot.motion_lag_spread(tm.controller_cycle) / 2;
  return s;
}

TimeNs trial_supervisor_track_lease(const TrialTiming& tm) {
  return static_cast<TimeNs>(static_cast<double>(tm.supervisor.track_lease) * static_cast<double>(tm.tracking_period) /
                             static_cast<double>(tm.supervisor_tracking_period));
}

}  // namespace

LungeTiming trial_lunge(const CellConfig& cell, const TrialTiming& tm) {
  LungeTiming lunge;
  lunge.dc_s = ns_to_s(tm.control_period);                                                   // Δc
  lunge.df_s = ns_to_s(tm.planned_motion_lag >= 0 ? tm.planned_motion_lag : tm.motion_lag);  // Δf as planned
  lunge.d_max_m = cell.robot.alter_max_step_m;
  lunge.stop_t_acc_s = cell.robot.stop_t_acc_ms / 1e3;
  return lunge;
}

namespace {

TrackerTiming trial_tracker(const TrialTiming& tm) {
  TrackerTiming t;
  t.period = tm.tracking_period;
  t.lease = trial_supervisor_track_lease(tm);
  t.max_future = tm.frame_period;
  return t;
}

// What the trial's commander accepts: the live contracts' figures at the trial's Δq. Alters
// reach the stepped robot at once; one Δc covers them.
TrackAcceptance trial_acceptance(const CellConfig& cell, const TrialTiming& tm) {
  TrackAcceptance a;
  a.bounds_min = cell.occupancy.bounds_min;
  a.bounds_max = cell.occupancy.bounds_max;
  a.max_speed_m_s = 10 * cell.robot.alter_max_step_m / ns_to_s(tm.control_period);
  a.max_extent_m = (a.bounds_max - a.bounds_min).maxCoeff();
  const SupervisorTiming s = trial_supervisor(cell, tm);
  a.lease = s.track_lease;
  a.max_future = s.track_deadline;
  a.robot_lease = tm.joint_state_deadline;
  a.alter_budget = tm.control_period;
  a.max_blind = s_to_ns(cell.robot.max_blind_s);
  a.fence_min = cell.robot.fence_min;
  a.fence_max = cell.robot.fence_max;
  a.status_lease = tm.supervisor_status_deadline;
  a.clock_tolerance = tm.control_period;              // one clock: any stamp is at or before now
  return a;
}

// The seed's lag model: which frames its pipeline processes, and each one's Δl.
std::map<long, TimeNs> seed_lags(const TrialTiming& tm, double max_s) {
  std::map<long, TimeNs> lags;
  PipelineStages stages = seed_prototype::stages();
  stages.frame_ms = ns_to_ms(tm.frame_period);
  const int images = static_cast<int>(max_s * 1e3 / stages.frame_ms) + 4;
  for (const auto& im : simulate_pipeline(stages, Buffering::kConsecutiveDouble, images).images)
    lags[im.frame] = ms_to_ns(im.processing_lag_ms());
  return lags;
}

// One trial's cell: the live cell's systems with the trial's timing on the discrete-event
// executor, and what the trial measures of it as it runs.
class TrialCell {
 public:
  static constexpr TimeNs kStart = kNsPerSec;  // not 0: a zero stamp means "none" in places

  TrialCell(const CatchCell& catch_cell, const CatchTrialSpec& spec, const CatchScenario& scenario)
      : cell_(catch_cell.cell()),
        spec_(spec),
        scenario_(scenario),
        n_cameras_(spec.cameras > 0 ? std::min<int>(spec.cameras, static_cast<int>(catch_cell.cameras().size()))
                                    : static_cast<int>(catch_cell.cameras().size())),
        world_({scenario.object}, kStart, spec.timing.truth_period),
        cameras_(cell_, spec.timing.frame_period, trial_cameras(catch_cell, n_cameras_, spec.seed)),
        robot_(cell_, trial_controller(cell_, spec.timing), trial_supervisor(cell_, spec.timing), true, kStart,
               spec.seed, {}, spec.timing.supervisor_status_period),
        assembler_(cell_, {spec.timing.frame_period, ns_to_ms(spec.timing.joint_state_deadline), 0,  // one clock
                           trial_supervisor(cell_, spec.timing).track_lease}),
        carver_(cell_, {dds::kInfinite, s_to_ns(3600)}, catch_cell.collage_dir()),  // no budget, no map
        tracker_(scenario.tracker, cell_.table_height_m, trial_tracker(spec.timing)),
        commander_(scenario.commander, trial_lunge(cell_, spec.timing), cell_.table_height_m,
                   trial_acceptance(cell_, spec.timing)),
        ex_(kStart),
        first_capture_((kStart / spec.timing.frame_period + 1) * spec.timing.frame_period) {
    if (scenario.effector.kind == "flexible")
      flexible_.emplace(scenario.effector.natural_hz, scenario.effector.damping_ratio);
    for (systems::System* s : std::initializer_list<systems::System*>{&world_, &robot_, &cameras_, &assembler_,
                                                                      &carver_, &tracker_, &commander_})
      ex_.add(*s);
    install_tables(catch_cell);
    for (int s = 0; s < n_cameras_; ++s) frame_topics_.insert(ports::kCameraFrame.topic(catch_cell.cameras()[s].id));
    if (spec.timing.lags == LagModel::kSeed) seed_lag_ = seed_lags(spec.timing, spec.max_s);
    ex_.set_transport(
        [this](const std::string& topic, const void* msg, TimeNs at) { return transport(topic, msg, at); });
    watch();
  }

  // Runs until the touchdown, the object leaves the cell, or max_s.
  void run(CatchTrialResult& out) {
    out_ = &out;
    const TimeNs end = kStart + s_to_ns(spec_.max_s);
    for (TimeNs t = first_capture_; !done_ && t <= end; t += spec_.timing.frame_period) {
      ex_.run_until(t);
      const ObjectState o = truth_at(t);
      if (!done_ && o.position.y() - o.radius_m > cell_.occupancy.bounds_max.y()) {
        out.outcome = "object left the cell";
        break;
      }
    }
    collect(out);
  }

 private:
  ObjectState truth_at(TimeNs t) const {
    const auto objects = world_.world().at(t);
    if (objects.empty())
      throw std::logic_error("catch trial: no object at " + std::to_string(t) + " ns (before t = 0)");
    return objects.front();
  }

  // the measured calibration's tables, built once per experiment (CatchCell), as the table
  // builder would hand them over
  void install_tables(const CatchCell& catch_cell) {
    for (int s = 0; s < n_cameras_; ++s) {
      const auto& c = catch_cell.cameras()[s];
      const auto slot = static_cast<std::size_t>(
          std::find_if(cell_.cameras.begin(), cell_.cameras.end(), [&](const auto& p) { return p.id == c.id; }) -
          cell_.cameras.begin());
      ex_.inject(
          ports::kCameraTable, 0,
          CameraTableBuilt{slot, c.id, c.measured, std::make_shared<CameraTable>(c.table), nullptr, "calibration", 0},
          kStart, kStart);
    }
  }

  // The lag model is the transport of the frames: the seed's pipeline processes only some
  // frames (the others are lost), each after its own Δl; ours processes every one after Δl.
  // The cell's own links take no time (under 1 ms in the seed).
  std::optional<TimeNs> transport(const std::string& topic, const void* msg, TimeNs at) const {
    if (!frame_topics_.count(topic)) return at;
    const auto& f = *static_cast<const PlainCameraFrame*>(msg);
    if (spec_.timing.lags == LagModel::kOurs) return at + spec_.timing.our_processing_lag;
    const long frame =
        static_cast<long>((static_cast<TimeNs>(f.capture_ns()) - first_capture_) / spec_.timing.frame_period);
    const auto it = seed_lag_.find(frame);
    if (it == seed_lag_.end()) return std::nullopt;  // the seed's pipeline was busy: never processed
    return at + it->second;
  }

  void watch() {
    ex_.tap(*frame_topics_.begin(), [this](const void* msg, TimeNs) {
      const auto capture = static_cast<TimeNs>(static_cast<const PlainCameraFrame*>(msg)->capture_ns());
      speeds_.push_back(truth_at(capture).velocity.norm());
    });
    ex_.tap(ports::kJointState.topic(),
            [this](const void* msg, TimeNs t) { on_joint_state(*static_cast<const JointState*>(msg), t); });
    ex_.tap(ports::kObjectDetections.topic(),
            [this](const void* msg, TimeNs) { on_detections(*static_cast<const ObjectDetections*>(msg)); });
    ex_.tap(ports::kTrackedObject.topic(), [this](const void* msg, TimeNs) {
      const auto& t = *static_cast<const TrackedObject*>(msg);
      if (!t.valid()) return;
      last_track_ = dds::to_track_estimate(t);
      if (last_track_->fresh) {
        out_->processing_lag_ms.push_back(last_track_->processing_lag_ms());  // Δl
        out_->pickup_wait_ms.push_back(last_track_->pickup_wait_ms());        // Δk
      }
    });
    ex_.tap(ports::kAlterCommand.topic(), [this](const void*, TimeNs t) { on_alter(t); });
  }

  // the touchdown: the tool's rim at the table; a flexible tool's tip sways about the flange
  void on_joint_state(const JointState& js, TimeNs t) {
    if (done_) return;
    Vec3 tool(js.tool_position_m()[0], js.tool_position_m()[1], js.tool_position_m()[2]);
    if (flexible_) tool = flexible_->tip(tool, ns_to_s(t));
    if (tool.z() > cell_.table_height_m + scenario_.commander.rim_clearance_m + CommanderLogic::kTouchdownMarginM)
      return;
    const Vec3 p = truth_at(t).position;
    const Vec3 e(tool.x() - p.x(), tool.y() - p.y(), 0);
    out_->error_mm = 1e3 * e.norm();
    out_->error_x_mm = 1e3 * e.x();
    out_->error_y_mm = 1e3 * e.y();
    if (flexible_) out_->deflection_mm = 1e3 * flexible_->deflection().norm();
    out_->touchdown_s = ns_to_s(t - kStart);
    const bool before_exit = p.y() <= scenario_.task.exit_y_m;
    out_->caught = before_exit && task_succeeds(scenario_, e);
    out_->outcome = out_->caught ? "caught" : before_exit ? "missed" : "escaped";
    done_ = true;
  }

  // the largest region against the object at capture, away from the arm or under it
  void on_detections(const ObjectDetections& msg) {
    const DetectionSet d = dds::to_detection_set(msg, 0);
    if (d.regions.empty()) {
      ++out_->sets_without_object;
      return;
    }
    const auto largest = std::max_element(d.regions.begin(), d.regions.end(),
                                          [](const auto& a, const auto& b) { return a.voxels < b.voxels; });
    const double e = 1e3 * horizontal(largest->centroid - truth_at(d.capture).position).norm();
    (commander_.logic().phase() == CommandPhase::kWaiting ? out_->detection_error_away_mm
                                                          : out_->detection_error_overhead_mm)
        .push_back(e);
  }

  // the parts of the lunge error the plan that commits the lunge makes (the last plan before
  // the commitment is the one that counts), at the Δc tick it was made
  void on_alter(TimeNs t) {
    const CommanderReport c = commander_.typed_report();
    if (c.replans > replans_seen_ && c.phase == CommandPhase::kLunging && phase_seen_ != CommandPhase::kHolding &&
        last_track_) {
      const TrackEstimate& e = *last_track_;
      const ObjectState now = truth_at(t);
      const Vec3 v_est(e.state[3], e.state[4], 0);
      const Vec3 x_est = e.state.head<3>() + v_est * ns_to_s(t - e.stamp);
      const double di = commander_.logic().last_plan().impact_in_s;
      const Vec3 straight = now.position + now.velocity * di;
      const Vec3 actual = truth_at(t + s_to_ns(di)).position;
      out_->estimate_error_mm = 1e3 * horizontal(x_est - now.position).norm();
      out_->velocity_error_mm = 1e3 * horizontal((v_est - now.velocity) * di).norm();
      out_->belt_variation_mm = 1e3 * horizontal(actual - straight).norm();
      out_->impact_in_ms = 1e3 * di;
      out_->plan_age_ms = ns_to_ms(t - e.capture);
      out_->impact_sigma_mm = c.impact_sigma_mm;
    }
    replans_seen_ = c.replans;
    phase_seen_ = c.phase;
  }

  void collect(CatchTrialResult& out) const {
    const CommanderReport c = commander_.typed_report();
    const ControllerReport r = robot_.typed_report();
    out.frame_sets = carver_.typed_report().frame_sets_processed;
    long frames_lost = 0;
    for (const auto& [topic, n] : ex_.lost()) frames_lost += frame_topics_.count(topic) ? n : 0;
    out.frames_skipped = frames_lost / n_cameras_;
    out.alters = static_cast<long>(c.alters_sent);
    out.alters_rejected = static_cast<long>(r.alters_rejected);
    for (const auto& a : ex_.alarm_log())
      if (a.kind == dds::alarm_kind::kAlterRejected.name) {
        out.first_rejection = a.detail;
        break;
      }
    out.replans = c.replans;
    out.constraint_violations = c.constraint_violations;
    out.phase_at_end = to_string(c.phase);
    out.lunges_deferred = c.lunges_deferred;
    for (const auto& tr : r.transitions) {
      out.supervisor_stops += tr.interrupted_motion;
      out.supervisor_transitions.push_back({{"at_s", ns_to_s(tr.at - kStart)},
                                            {"to", to_string(tr.to)},
                                            {"cause", tr.cause},
                                            {"interrupted_motion", tr.interrupted_motion}});
    }
    out.tracks_lost = c.tracks_lost;
    // a run the commander had to refuse (3.6) ends that way, whatever else happened after
    if (!done_ && (out.outcome.empty() || out.constraint_violations > 0))
      out.outcome = out.constraint_violations > 0 ? "constraint (3.6)" : "no touchdown";
    const MeanStdev speed = mean_stdev(speeds_);
    out.speed_mean_mm_s = 1e3 * speed.mean;
    out.speed_stdev_mm_s = 1e3 * speed.stdev;
  }

  const CellConfig& cell_;
  const CatchTrialSpec& spec_;
  const CatchScenario& scenario_;
  int n_cameras_;
  WorldSystem world_;
  CameraArraySystem cameras_;
  ControllerSystem robot_;
  FrameSetAssembler assembler_;
  Carver carver_;
  TrackerSystem tracker_;
  CommanderSystem commander_;
  systems::DiscreteEventExecutor ex_;
  TimeNs first_capture_;
  std::set<std::string> frame_topics_;
  std::map<long, TimeNs> seed_lag_;
  CatchTrialResult* out_ = nullptr;
  std::vector<double> speeds_;
  std::optional<TrackEstimate> last_track_;  // the latest valid estimate the commander was sent
  long replans_seen_ = 0;
  CommandPhase phase_seen_ = CommandPhase::kWaiting;
  bool done_ = false;
  std::optional<FlexibleTool> flexible_;
};

}  // namespace

CatchTrialResult run_catch_trial(const CatchCell& catch_cell, const CatchTrialSpec& spec) {
  const auto wall0 = std::chrono::steady_clock::now();
  if (spec.timing.lags == LagModel::kMeasured)
    throw std::logic_error("run_catch_trial: measured lags are a live run's (run_live_catch_trial)");
  const CatchScenario scenario = catch_scenario(catch_cell.cell(), spec);
  CatchTrialResult out;
  out.tolerance_mm = scenario.tolerance_mm;
  out.task = spec.task;
  TrialCell(catch_cell, spec, scenario).run(out);
  out.wall_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - wall0).count();
  return out;
}

}  // namespace manyeyes
