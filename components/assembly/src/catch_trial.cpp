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

CatchScenario catch_scenario(const CellConfig& cell, const CatchTrialSpec& spec) {
  CatchScenario sc;
  sc.object = cell.objects.empty() ? ObjectSpec{} : cell.objects.front();
  sc.commander = cell.commander;
  if (!spec.strategy.empty()) sc.commander.strategy = spec.strategy;
  if (!spec.lunge_steps.empty()) sc.commander.lunge_steps = spec.lunge_steps;
  sc.tracker = cell.tracker;
  if (!spec.tracker_model.empty()) sc.tracker.model = spec.tracker_model;
  const double upstream = cell.occupancy.bounds_min.y() + sc.object.radius_m + 0.06;
  const double lunge_y = 0.1;  // where the bowl should come down
  const double travel = lunge_y - upstream;
  const double approach_s = 0.8 + spec.startup_s;  // start-up of the track plus the lunge itself, roughly
  if (spec.speed_m_s * (sc.commander.follow_s + approach_s) > travel)
    sc.commander.follow_s = std::max(0.3, travel / spec.speed_m_s - approach_s);
  const double start_y = std::max(upstream, lunge_y - spec.speed_m_s * (sc.commander.follow_s + approach_s));
  sc.object.start = Vec3(sc.object.start.x(), start_y, cell.table_height_m);
  sc.object.velocity = Vec3(0, spec.speed_m_s, 0);
  sc.object.speed_stdev_m_s = spec.speed_stdev_m_s;
  sc.object.speed_seed = spec.seed;
  sc.tolerance_mm = 1e3 * (cell.robot.geometry.tool_radius_m - sc.object.radius_m);
  return sc;
}

CatchCell::CatchCell(const CellConfig& cell, const std::string& calibration_dir, const std::string& collage_dir)
    : cell_(cell), collage_dir_(collage_dir) {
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

// What a trial watches of the assembly as it runs: the measurements of CatchTrialResult.
struct TrialWatch {
  const WorldModel* world = nullptr;
  const CommanderSystem* commander = nullptr;
  std::optional<TrackEstimate> last_track;  // the latest valid estimate the commander was sent
  long replans_seen = 0;
  CommandPhase phase_seen = CommandPhase::kWaiting;
};

}  // namespace

CatchTrialResult run_catch_trial(const CatchCell& catch_cell, const CatchTrialSpec& spec) {
  const auto wall0 = std::chrono::steady_clock::now();
  const CellConfig& cell = catch_cell.cell();
  const TrialTiming& tm = spec.timing;
  CatchTrialResult out;
  if (tm.lags == LagModel::kMeasured)
    throw std::logic_error("run_catch_trial: measured lags are a live run's (run_live_catch_trial)");
  const CatchScenario scenario = catch_scenario(cell, spec);
  out.tolerance_mm = scenario.tolerance_mm;

  // The live cell's systems, with the trial's timing, on the discrete-event executor.
  const TimeNs t0 = s_to_ns(1.0);  // not 0: a zero stamp means "none" in places
  const int n_cameras = spec.cameras > 0 ? std::min<int>(spec.cameras, static_cast<int>(catch_cell.cameras().size()))
                                         : static_cast<int>(catch_cell.cameras().size());
  WorldSystem world({scenario.object}, t0, tm.controller_cycle);  // truth as often as the sim_truth contract (16 ms)
  CameraArraySystem::Options camera_options;
  for (int s = 0; s < n_cameras; ++s) {
    camera_options.camera_ids.push_back(catch_cell.cameras()[s].id);
    camera_options.shared_renderers.push_back(catch_cell.cameras()[s].renderer.get());
  }
  camera_options.noise_seed = static_cast<std::uint64_t>(spec.seed) << 32;
  CameraArraySystem cameras(cell, tm.frame_period, camera_options);
  ControllerTiming controller_timing;
  controller_timing.cycle = tm.controller_cycle;
  controller_timing.motion_lag = tm.motion_lag;
  controller_timing.spread = cell.robot.motion_lag_spread_ms < 0 ? tm.controller_cycle
                                                                 : ms_to_ns(cell.robot.motion_lag_spread_ms);
  ControllerSystem robot(cell, controller_timing, t0, spec.seed);
  FrameSetAssembler assembler(cell, {tm.frame_period, ns_to_ms(tm.joint_state_deadline)});
  Carver carver(cell, {dds::kInfinite, s_to_ns(3600)}, catch_cell.collage_dir());  // no budget, no map in a trial
  TrackerSystem tracker(scenario.tracker, cell.table_height_m, tm.tracking_period);
  LungeTiming lunge;
  lunge.dc_s = ns_to_s(tm.control_period);  // Δc
  lunge.df_s = ns_to_s(tm.motion_lag);      // Δf
  lunge.d_max_m = cell.robot.alter_max_step_m;
  CommanderSystem commander(scenario.commander, lunge, cell.table_height_m);
  systems::DiscreteEventExecutor ex(t0);
  for (systems::System* s : std::initializer_list<systems::System*>{&world, &robot, &cameras, &assembler, &carver,
                                                                    &tracker, &commander})
    ex.add(*s);
  // the measured calibration's tables, built once per experiment (CatchCell), as the table
  // builder would hand them over
  for (int s = 0; s < n_cameras; ++s) {
    const auto& c = catch_cell.cameras()[s];
    const auto slot = static_cast<std::size_t>(
        std::find_if(cell.cameras.begin(), cell.cameras.end(), [&](const auto& p) { return p.id == c.id; }) -
        cell.cameras.begin());
    ex.inject(ports::kCameraTable, 0,
              CameraTableBuilt{slot, c.measured, std::make_shared<CameraTable>(c.table), "calibration", 0}, t0, t0);
  }

  // The lag model is the transport of the frames: the seed's pipeline processes only some
  // frames (the others are lost), each after its own Δl; ours processes every one after Δl.
  std::map<long, TimeNs> seed_lag;
  if (tm.lags == LagModel::kSeed) {
    PipelineStages stages = seed_prototype::stages();
    stages.frame_ms = ns_to_ms(tm.frame_period);
    const int images = static_cast<int>(spec.max_s * 1e3 / stages.frame_ms) + 4;
    for (const auto& im : simulate_pipeline(stages, Buffering::kConsecutiveDouble, images).images)
      seed_lag[im.frame] = ms_to_ns(im.processing_lag_ms());
  }
  const TimeNs first_capture = (t0 / tm.frame_period + 1) * tm.frame_period;
  std::set<std::string> frame_topics;
  for (int id : camera_options.camera_ids) frame_topics.insert(ports::kCameraFrame.topic(id));
  ex.set_transport([&](const std::string& topic, const void* msg, TimeNs at) -> std::optional<TimeNs> {
    if (!frame_topics.count(topic)) return at;  // the cell's own links: under 1 ms in the seed
    const auto& f = *static_cast<const CameraFrame*>(msg);
    const long frame = static_cast<long>((static_cast<TimeNs>(f.capture_ns()) - first_capture) / tm.frame_period);
    if (tm.lags == LagModel::kOurs) return at + tm.our_processing_lag;
    const auto it = seed_lag.find(frame);
    if (it == seed_lag.end()) return std::nullopt;  // the seed's pipeline was busy: never processed
    return at + it->second;
  });

  TrialWatch watch;
  watch.world = &world.world();
  watch.commander = &commander;
  auto truth_at = [&](TimeNs t) { return world.world().at(t).front(); };
  std::vector<double> speeds;
  bool done = false;
  ex.tap(ports::kCameraFrame.topic(camera_options.camera_ids.front()), [&](const void* msg, TimeNs) {
    speeds.push_back(truth_at(static_cast<TimeNs>(static_cast<const CameraFrame*>(msg)->capture_ns())).velocity.norm());
  });
  ex.tap(ports::kJointState.topic(), [&](const void* msg, TimeNs t) {  // the touchdown
    const auto& js = *static_cast<const JointState*>(msg);
    if (done || js.tool_position_m()[2] > cell.table_height_m + scenario.commander.rim_clearance_m + 0.002) return;
    const Vec3 p = truth_at(t).position;
    out.error_mm = 1e3 * std::hypot(js.tool_position_m()[0] - p.x(), js.tool_position_m()[1] - p.y());
    out.touchdown_s = ns_to_s(t - t0);
    out.caught = out.error_mm <= out.tolerance_mm;
    out.outcome = out.caught ? "caught" : "missed";
    done = true;
  });
  ex.tap(ports::kObjectDetections.topic(), [&](const void* msg, TimeNs) {
    const DetectionSet d = dds::to_detection_set(*static_cast<const ObjectDetections*>(msg), 0);
    if (d.regions.empty()) {
      ++out.sets_without_object;
      return;
    }
    const auto largest = std::max_element(d.regions.begin(), d.regions.end(),
                                          [](const auto& a, const auto& b) { return a.voxels < b.voxels; });
    const double e = 1e3 * horizontal(largest->centroid - truth_at(d.capture).position).norm();
    (commander.logic().phase() == CommandPhase::kWaiting ? out.detection_error_away_mm
                                                         : out.detection_error_overhead_mm)
        .push_back(e);
  });
  ex.tap(ports::kTrackedObject.topic(), [&](const void* msg, TimeNs) {
    const auto& t = *static_cast<const TrackedObject*>(msg);
    if (!t.valid()) return;
    const TrackEstimate e = dds::to_track_estimate(t);
    if (e.fresh) {
      out.processing_lag_ms.push_back(e.processing_lag_ms());  // Δl
      out.pickup_wait_ms.push_back(e.pickup_wait_ms());        // Δk
    }
    watch.last_track = e;
  });
  // the parts of the lunge error the plan that commits the lunge makes (the last plan before
  // the commitment is the one that counts), at the Δc tick it was made
  ex.tap(ports::kAlterCommand.topic(), [&](const void*, TimeNs t) {
    const CommanderReport c = commander.typed_report();
    const bool replanned = c.replans > watch.replans_seen;
    if (replanned && c.phase == CommandPhase::kLunging && watch.phase_seen != CommandPhase::kHolding &&
        watch.last_track) {
      const TrackEstimate& e = *watch.last_track;
      const ObjectState now = truth_at(t);
      const Vec3 v_est(e.state[3], e.state[4], 0);
      const Vec3 x_est = e.state.head<3>() + v_est * ns_to_s(t - e.stamp);
      const double di = commander.logic().last_plan().impact_in_s;
      const Vec3 straight = now.position + now.velocity * di;
      const Vec3 actual = truth_at(t + s_to_ns(di)).position;
      out.estimate_error_mm = 1e3 * horizontal(x_est - now.position).norm();
      out.velocity_error_mm = 1e3 * horizontal((v_est - now.velocity) * di).norm();
      out.belt_variation_mm = 1e3 * horizontal(actual - straight).norm();
      out.impact_in_ms = 1e3 * di;
      out.impact_sigma_mm = c.impact_sigma_mm;
    }
    watch.replans_seen = c.replans;
    watch.phase_seen = c.phase;
  });

  const TimeNs end = t0 + s_to_ns(spec.max_s);
  for (TimeNs t = first_capture; !done && t <= end; t += tm.frame_period) {
    ex.run_until(t);
    const ObjectState o = truth_at(t);
    if (!done && o.position.y() - o.radius_m > cell.occupancy.bounds_max.y()) {
      out.outcome = "object left the cell";
      break;
    }
  }
  const CommanderReport c = commander.typed_report();
  const ControllerReport r = robot.typed_report();
  out.frame_sets = carver.typed_report().frame_sets_processed;
  long frames_lost = 0;
  for (const auto& [topic, n] : ex.lost()) frames_lost += frame_topics.count(topic) ? n : 0;
  out.frames_skipped = frames_lost / n_cameras;
  out.alters = static_cast<long>(c.alters_sent);
  out.alters_rejected = static_cast<long>(r.alters_rejected);
  for (const auto& a : ex.alarm_log())
    if (a.kind == dds::alarm_kind::kAlterRejected.name) {
      out.first_rejection = a.detail;
      break;
    }
  out.replans = c.replans;
  out.constraint_violations = c.constraint_violations;
  out.phase_at_end = to_string(c.phase);
  out.lunges_deferred = c.lunges_deferred;
  // a run the commander had to refuse (3.6) ends that way, whatever else happened after
  if (!done && (out.outcome.empty() || out.constraint_violations > 0))
    out.outcome = out.constraint_violations > 0 ? "constraint (3.6)" : "no touchdown";
  const MeanStdev speed = mean_stdev(speeds);
  out.speed_mean_mm_s = 1e3 * speed.mean;
  out.speed_stdev_mm_s = 1e3 * speed.stdev;
  out.wall_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - wall0).count();
  return out;
}

}  // namespace manyeyes
