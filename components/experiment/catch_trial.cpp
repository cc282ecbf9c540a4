#include "catch_trial.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <deque>
#include <map>

#include "manyeyes/alter_controller.hpp"
#include "manyeyes/calibration_file.hpp"
#include "manyeyes/collage.hpp"
#include "manyeyes/commander_logic.hpp"
#include "manyeyes/errors.hpp"
#include "manyeyes/occupancy_builder.hpp"
#include "manyeyes/rx130.hpp"
#include "manyeyes/statistics.hpp"
#include "manyeyes/timing_model.hpp"
#include "manyeyes/tracker_logic.hpp"
#include "manyeyes/world_model.hpp"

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
    : cell_(cell) {
  const OccupancyGrid grid(cell.occupancy);
  for (const auto& placement : cell.cameras) {
    if (!placement.placed) continue;  // a real camera: nothing to render in a simulated run
    Camera c;
    c.id = placement.id;
    c.renderer =
        std::make_unique<SceneRenderer>(cell.true_model(c.id), cell.render.noise_sigma, cell.render.gain_flicker,
                                        cell.render.seed * 101 + c.id, cell.table_height_m);
    c.measured = read_calibration_file(calibration_path(calibration_dir, c.id)).model;
    auto collage = read_collage(collage_dir, c.id);
    if (!collage)
      throw InputError(collage_background_path(collage_dir, c.id), "(file)", "(missing)",
                       "the catch experiment needs every camera's collage (manyeyes collage)");
    c.background = std::move(collage->background);
    c.revealed = std::move(collage->revealed);
    c.table = grid.build_table(c.measured);
    cameras_.push_back(std::move(c));
  }
  if (cameras_.empty())
    throw InputError(cell.source_file, "cameras", "(no simulated camera)", "the experiment renders simulated cameras");
}

namespace {

struct PendingSet {
  TimeNs capture = 0, arrival = 0;
  std::vector<cv::Mat> frames;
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
  const ObjectSpec& object = scenario.object;
  const CommanderConfig& commander_config = scenario.commander;
  out.tolerance_mm = scenario.tolerance_mm;

  const TimeNs t0 = s_to_ns(1.0);  // not 0: a zero stamp means "none" in places
  const WorldModel world({object}, t0);
  const Rx130Kinematics kinematics(cell.robot.geometry);
  const TimeNs spread = cell.robot.motion_lag_spread_ms < 0 ? 0 : ms_to_ns(cell.robot.motion_lag_spread_ms);
  AlterController controller(kinematics, cell.robot.home, cell.robot.alter_max_step_m, tm.controller_cycle,
                             tm.motion_lag, t0, spread, spec.seed);
  LungeTiming lunge;
  lunge.dc_s = ns_to_s(tm.control_period);
  lunge.df_s = ns_to_s(tm.motion_lag);
  lunge.d_max_m = cell.robot.alter_max_step_m;
  CommanderLogic commander(commander_config, lunge, cell.table_height_m);
  TrackerLogic tracker(scenario.tracker, cell.table_height_m);

  // the pipeline on the measured calibration and collage
  const int n_cameras = spec.cameras > 0 ? std::min<int>(spec.cameras, static_cast<int>(catch_cell.cameras().size()))
                                         : static_cast<int>(catch_cell.cameras().size());
  OccupancyBuilder builder(cell.occupancy);
  for (int s = 0; s < n_cameras; ++s) {
    const auto& c = catch_cell.cameras()[s];
    builder.install_camera(s, c.measured, c.table);
    builder.set_background(s, c.background, c.revealed);
  }

  // the seed's lag model: which frames its pipeline processes, and each one's Δl
  std::map<long, TimeNs> seed_lag;
  if (tm.lags == LagModel::kSeed) {
    PipelineStages stages = seed_prototype::stages();
    stages.frame_ms = ns_to_ms(tm.frame_period);
    const int images = static_cast<int>(spec.max_s * 1e3 / stages.frame_ms) + 4;
    for (const auto& im : simulate_pipeline(stages, Buffering::kConsecutiveDouble, images).images)
      seed_lag[im.frame] = ms_to_ns(im.processing_lag_ms());
  }

  std::deque<std::pair<TimeNs, Joints>> joint_states;  // published, one per controller cycle
  std::deque<PendingSet> in_flight;                    // captured, not yet through the pipeline
  std::optional<TrackEstimate> pending_track;
  std::vector<double> speeds;
  std::uint64_t sequence = 0;
  long frame = 0;
  TimeNs next_frame = t0, next_cycle = t0, next_q = t0 + tm.tracking_period, next_c = t0 + tm.control_period;
  const TimeNs end = t0 + s_to_ns(spec.max_s);
  cv::Mat image;
  bool done = false;

  auto truth_at = [&](TimeNs t) { return world.at(t).front(); };

  while (!done) {
    const TimeNs next_arrival = in_flight.empty() ? end + 1 : in_flight.front().arrival;
    const TimeNs t = std::min({next_cycle, next_frame, next_arrival, next_q, next_c});
    if (t > end) break;
    if (t == next_cycle) {  // the controller's trajectory cycle: it reports its joints
      const Joints q = controller.joints_at(t);
      joint_states.emplace_back(t, q);
      while (joint_states.size() > 64) joint_states.pop_front();
      const Vec3 tool = kinematics.forward(q).position;
      if (tool.z() <= cell.table_height_m + commander_config.rim_clearance_m + 0.002) {
        const Vec3 p = truth_at(t).position;
        out.error_mm = 1e3 * std::hypot(tool.x() - p.x(), tool.y() - p.y());
        out.touchdown_s = ns_to_s(t - t0);
        out.caught = out.error_mm <= out.tolerance_mm;
        out.outcome = out.caught ? "caught" : "missed";
        done = true;
      }
      next_cycle += tm.controller_cycle;
      continue;
    }
    if (t == next_frame) {  // the cameras capture
      const ObjectState o = truth_at(t);
      speeds.push_back(o.velocity.norm());
      if (o.position.y() - o.radius_m > cell.occupancy.bounds_max.y()) {
        out.outcome = "object left the cell";
        break;
      }
      std::optional<TimeNs> lag;
      if (tm.lags == LagModel::kOurs) {
        lag = tm.our_processing_lag;
      } else if (const auto it = seed_lag.find(frame); it != seed_lag.end()) {
        lag = it->second;
      }
      if (lag) {
        const LinkCylinders arm = kinematics.links(controller.joints_at(t));
        const Scene scene = workcell_scene(&arm, false, {o});
        PendingSet set;
        set.capture = t;
        set.arrival = t + *lag;
        set.frames.resize(n_cameras);
        for (int s = 0; s < n_cameras; ++s) {
          const auto& c = catch_cell.cameras()[s];
          c.renderer->render_full(scene, (static_cast<std::uint64_t>(spec.seed) << 32) + frame * 64 + c.id, image);
          set.frames[s] = image.clone();
        }
        in_flight.push_back(std::move(set));  // the pipeline is first in, first out
      } else {
        ++out.frames_skipped;  // the seed's pipeline was busy: this frame is never processed
      }
      ++frame;
      next_frame = t0 + static_cast<TimeNs>(frame) * tm.frame_period;
      continue;
    }
    if (t == next_arrival) {  // a frame set comes out of the occupancy builder
      PendingSet set = std::move(in_flight.front());
      in_flight.pop_front();
      // the robot as it stood at capture, from the joint states published by now
      const std::pair<TimeNs, Joints>* best = nullptr;
      for (const auto& js : joint_states)
        if (!best || std::llabs(js.first - set.capture) < std::llabs(best->first - set.capture)) best = &js;
      if (!best || std::llabs(best->first - set.capture) > tm.joint_state_deadline) continue;  // robot_pose_unknown
      const LinkCylinders arm = kinematics.links(best->second);
      std::vector<const cv::Mat*> frames;
      for (const auto& f : set.frames) frames.push_back(&f);
      CarveResult r;
      builder.process(frames, &arm, r);
      if (r.regions.empty()) {
        ++out.sets_without_object;
      } else {
        const auto largest = std::max_element(r.regions.begin(), r.regions.end(),
                                              [](const auto& a, const auto& b) { return a.voxels < b.voxels; });
        const double e = 1e3 * horizontal(largest->centroid - truth_at(set.capture).position).norm();
        (commander.phase() == CommandPhase::kWaiting ? out.detection_error_away_mm : out.detection_error_overhead_mm)
            .push_back(e);
      }
      tracker.on_detections({set.capture, t, r.regions});
      ++out.frame_sets;
      continue;
    }
    if (t == next_q) {  // the synchronous tracking line
      if (auto e = tracker.tick(t); e && e->valid) {
        if (e->fresh) {
          out.processing_lag_ms.push_back(e->processing_lag_ms());
          out.pickup_wait_ms.push_back(e->pickup_wait_ms());
        }
        pending_track = *e;
      }
      next_q += tm.tracking_period;
      continue;
    }
    // t == next_c: the robot-command writer, one Alter every Δc
    if (!commander.started()) commander.set_start(controller.goal().position);
    if (pending_track) {
      const CommandPhase before = commander.phase();
      const CommanderEvent ev = commander.on_track(*pending_track, t);
      ++out.replans;
      if (ev.constraint_violated) ++out.constraint_violations;
      if (commander.phase() == CommandPhase::kLunging && before != CommandPhase::kHolding) {
        // the parts of the lunge error this plan commits to (the last one before the lunge
        // is committed is the one that counts)
        const TrackEstimate& e = *pending_track;
        const ObjectState now = truth_at(t);
        const Vec3 v_est(e.state[3], e.state[4], 0);
        const Vec3 x_est = e.state.head<3>() + v_est * ns_to_s(t - e.stamp);
        const double di = commander.last_plan().impact_in_s;
        const Vec3 straight = now.position + now.velocity * di;
        const Vec3 actual = truth_at(t + s_to_ns(di)).position;
        out.estimate_error_mm = 1e3 * horizontal(x_est - now.position).norm();
        out.velocity_error_mm = 1e3 * horizontal((v_est - now.velocity) * di).norm();
        out.belt_variation_mm = 1e3 * horizontal(actual - straight).norm();
        out.impact_in_ms = 1e3 * di;
        out.impact_sigma_mm = 1e3 * commander.impact_sigma_m();
      }
      pending_track.reset();
    }
    AlterStep step;
    step.sequence = ++sequence;
    step.translation = commander.next_step();
    const AlterOutcome applied = controller.apply(step, t);  // the network: under 1 ms in the seed
    if (applied.status != AlterStatus::kApplied && out.alters_rejected++ == 0) out.first_rejection = applied.detail;
    ++out.alters;
    next_c += tm.control_period;
  }
  out.phase_at_end = to_string(commander.phase());
  out.lunges_deferred = commander.lunges_deferred();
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
