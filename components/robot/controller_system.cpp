#include "controller_system.hpp"

#include <algorithm>
#include <filesystem>
#include <limits>
#include <sstream>

#include "manyeyes/calibration_file.hpp"
#include "manyeyes/dds/conversions.hpp"
#include "manyeyes/errors.hpp"
#include "manyeyes/sample_check.hpp"

namespace manyeyes {

nlohmann::json ControllerReport::to_json() const {
  nlohmann::json tr = nlohmann::json::array();
  for (const auto& t : transitions)
    tr.push_back({{"stamp_ns", t.at},
                  {"from", to_string(t.from)},
                  {"to", to_string(t.to)},
                  {"cause", t.cause},
                  {"interrupted_motion", t.interrupted_motion}});
  return {{"alters_applied", alters_applied},
          {"alters_rejected", alters_rejected},
          {"alters_lost", alters_lost},
          {"pipeline_delay_ms", pipeline_delay_ms},
          {"delay_jitter_ms", delay_jitter_ms},
          {"alters_bunched", alters_bunched},
          {"supervisor",
           {{"state", supervisor_state},
            {"alters_refused", alters_refused},
            {"alters_held", alters_held},
            {"alters_invalid", alters_invalid},
            {"tracks_invalid", tracks_invalid},
            {"stop_steps", stop_steps},
            {"max_stop_step_m", max_stop_step_m},
            {"transitions", tr},
            {"reactions", reactions}}},
          {"protective_field",
           field_watched ? nlohmann::json{{"fields_seen", fields_seen},
                                          {"fields_invalid", fields_invalid},
                                          {"fields_intruded", fields_intruded},
                                          {"fields_uncovered", fields_uncovered},
                                          {"fields_truncated", fields_truncated},
                                          {"min_separation_m", min_separation_m < 0 ? nlohmann::json(nullptr)
                                                                                    : nlohmann::json(min_separation_m)},
                                          {"required_separation_m", required_separation_m}}
                         : nlohmann::json(nullptr)}};
}

FieldWatch field_watch(const dds::ContractSet& contracts, const CellConfig& cell, double ray_error_m) {
  FieldWatch w;
  w.timing = dds::separation_timing(contracts, cell.robot, cell.source_file);
  w.geometry = {cell.field.voxel_m, cell.field.min_region_voxels, ray_error_m, cell.field.human_speed_m_s};
  w.parts = PartGate::of(cell);
  w.bounds_min = cell.field.bounds_min;
  w.bounds_max = cell.field.bounds_max;
  w.coverage = dds::field_coverage(contracts, cell);
  return w;
}

FieldWatch field_watch(const dds::ContractSet& contracts, const CellConfig& cell, const std::string& calibration_dir) {
  // the calibration's ray error at the field's far corner from each camera, the worst camera;
  // a camera without a calibration file is not in the field (the occupancy builder has no
  // voxel table for it), one whose file is unreadable is an error
  double ray_error = 0;
  std::vector<int> calibrated;
  for (const auto& c : cell.cameras) {
    const std::string path = calibration_path(calibration_dir, c.id);
    if (!std::filesystem::exists(path)) continue;
    calibrated.push_back(c.id);
    const CameraCalibration cal = read_calibration_file(path);
    double far = 0;
    for (int corner = 0; corner < 8; ++corner) {
      const Vec3 p((corner & 1) ? cell.field.bounds_max.x() : cell.field.bounds_min.x(),
                   (corner & 2) ? cell.field.bounds_max.y() : cell.field.bounds_min.y(),
                   (corner & 4) ? cell.field.bounds_max.z() : cell.field.bounds_min.z());
      far = std::max(far, (p - cal.model.centre()).norm());
    }
    ray_error = std::max(ray_error, ray_error_m(cal.reprojection_rms_px, cal.model.intrinsics().fx, far));
  }
  FieldWatch w = field_watch(contracts, cell, ray_error);
  // `all`: every camera of the config the builder can have a table for, the calibrated ones
  // (one that is not is not in the field, and its space is not watched: said by the calibration)
  if (w.coverage.declared == "all") {
    w.coverage.required = calibrated;
    w.coverage.min_cameras = calibrated.size();
  }
  return w;
}

// The model's pipeline delay D = Δf - 1.5 T - J/2 must stay >= 0 (alter_controller.hpp).
ControllerTiming controller_timing(const dds::ContractSet& contracts, const CellConfig& cell) {
  ControllerTiming t;
  t.cycle = contracts.role(ports::kJointState.role).period();
  t.motion_lag = dds::motion_lag(contracts, cell.robot);
  if (2 * t.motion_lag < 3 * t.cycle) {
    const bool from_config = cell.robot.motion_lag_ms >= 0;
    throw InputError(from_config ? cell.source_file : contracts.file(),
                     from_config ? "robot.motion_lag_ms" : "alter_command.writer property manyeyes.motion_lag_ms",
                     std::to_string(ns_to_ms(t.motion_lag)) + " ms",
                     "must be at least 1.5 controller cycles (the joint_state period, " +
                         std::to_string(ns_to_ms(t.cycle)) + " ms)");
  }
  t.spread = cell.robot.motion_lag_spread(t.cycle);
  if (t.spread < t.cycle || t.spread > 2 * t.cycle)
    throw InputError(cell.source_file, "robot.motion_lag_spread_ms", std::to_string(ns_to_ms(t.spread)) + " ms",
                     "must be within one and two controller cycles (the joint_state period: " +
                         std::to_string(ns_to_ms(t.cycle)) + " to " + std::to_string(ns_to_ms(2 * t.cycle)) + " ms)");
  if (2 * t.motion_lag < 3 * t.cycle + (t.spread - t.cycle))
    throw InputError(cell.source_file, "robot.motion_lag_spread_ms", std::to_string(ns_to_ms(t.spread)) + " ms",
                     "too wide for a motion lag of " + std::to_string(ns_to_ms(t.motion_lag)) + " ms");
  dds::alter_step(contracts, cell);  // d within what the controller model allows
  return t;
}

MotionEnvelope motion_envelope(const CellConfig& cell, TimeNs alter_period) {
  MotionEnvelope e;
  e.set = true;
  e.fence_min = cell.robot.fence_min;
  e.fence_max = cell.robot.fence_max;
  e.floor_z_m = cell.table_height_m;
  e.joint_speed_rad_s = cell.robot.joint_speed_rad_s;
  e.alter_period = alter_period;
  return e;
}

ControllerSystem::ControllerSystem(const CellConfig& cell, const ControllerTiming& timing,
                                   const SupervisorTiming& supervision, bool watch_track, TimeNs start, unsigned seed,
                                   std::map<std::string, dds::Reaction> reactions, TimeNs status_period,
                                   std::optional<FieldWatch> field)
    : System("robot"),
      controller_(Rx130Kinematics(cell.robot.geometry), cell.robot.home, cell.robot.alter_max_step_m, timing.cycle,
                  timing.motion_lag, (start / timing.cycle) * timing.cycle, timing.spread, seed),
      supervisor_(supervision, cell.robot.alter_max_step_m, watch_track, field.has_value()),
      field_(std::move(field)),
      timing_(supervision),
      d_m_(cell.robot.alter_max_step_m),
      reactions_(std::move(reactions)),
      state_(declare_output(ports::kJointState)),
      status_(declare_output(ports::kSupervisorStatus)) {
  controller_.set_envelope(motion_envelope(cell, supervision.dc));
  declare_input(
      ports::kAlterCommand, 0, [this](const AlterCommand& cmd, const systems::Receipt& r) { on_alter(cmd, r); },
      systems::Delivery::control());
  if (watch_track) {
    const Vec3 lo = cell.robot.fence_min - Vec3::Constant(0.5), hi = cell.robot.fence_max + Vec3::Constant(0.5);
    declare_input(ports::kTrackedObject, 0, [this, lo, hi](const TrackedObject& t, const systems::Receipt& r) {
      SampleCheck c("TrackedObject");
      if (t.valid()) {  // an invalid track's state carries nothing to check
        c.finite("position_m", t.position_m().data(), 3)
            .finite("velocity_m_s", t.velocity_m_s().data(), 3)
            .finite("covariance", t.covariance().data(), 36);
        for (int i = 0; i < 3; ++i)
          c.range("position_m[" + std::to_string(i) + "]", t.position_m()[i], lo[i], hi[i], " m");
      }
      c.stamp("stamp_ns", static_cast<TimeNs>(t.stamp_ns()), r.reception, timing_.track_deadline, timing_.track_lease);
      if (!c.ok()) {
        ++tracks_invalid_;
        raise(dds::alarm_kind::kMalformedSample, ports::kTrackedObject.topic(), 0, 0, "refused: " + c.message());
        return;
      }
      supervisor_.on_track(t.valid(), t.fresh(), r.reception);
    });
  }
  if (field_)
    declare_input(ports::kProtectiveField, 0,
                  [this](const ProtectiveField& f, const systems::Receipt& r) { on_field(f, r.reception); });
  if (!reactions_.empty())
    declare_input(ports::kAlarm, 0, [this](const Alarm& a, const systems::Receipt& r) { on_alarm(a, r.reception); });
  declare_periodic(
      "joint_state", timing.cycle, [this](TimeNs t) { cycle(t); }, systems::EventPriority::kRealtime);
  declare_periodic(
      "supervisor", supervision.dc, [this](TimeNs t) { supervise(t); }, systems::EventPriority::kRealtime);  // Δc
  declare_periodic("supervisor_status", status_period, [this](TimeNs t) { publish_status(t); });
  for (const auto k : {dds::alarm_kind::kAlterLost, dds::alarm_kind::kAlterRejected, dds::alarm_kind::kMalformedSample,
                       dds::alarm_kind::kInputStale, dds::alarm_kind::kProtectiveStop, dds::alarm_kind::kRobotFault,
                       dds::alarm_kind::kResumed, dds::alarm_kind::kIntrusion, dds::alarm_kind::kFieldCoverage})
    declare_alarm(k);
}

std::string ControllerSystem::coverage_shortfall(const ProtectiveField& f) const {
  const dds::FieldCoverage& need = field_->coverage;
  const auto& carved = f.cameras_carved();
  std::string missing;
  for (const int id : need.required)
    if (std::find(carved.begin(), carved.end(), static_cast<std::uint32_t>(id)) == carved.end())
      missing += (missing.empty() ? "" : ", ") + std::to_string(id);
  if (missing.empty() && carved.size() >= need.min_cameras) return {};
  std::string s = "carved by " + std::to_string(carved.size()) + " camera(s)";
  if (!missing.empty()) s += ", not by camera(s) " + missing;
  return s + "; the contract requires " +
         (need.declared == "all" ? "all " + std::to_string(need.required.size()) + " of the cell's"
                                 : "at least " + need.declared) +
         " (manyeyes.field_coverage)";
}

void ControllerSystem::on_field(const ProtectiveField& f, TimeNs reception) {
  const FieldWatch& field = *field_;
  SampleCheck c("ProtectiveField");
  const TimeNs capture = static_cast<TimeNs>(f.capture_ns());
  c.stamp("capture_ns", capture, reception, timing_.dc, timing_.field_deadline);
  c.that(capture > last_field_capture_, "capture_ns", [&] {
    return "capture_ns = " + std::to_string(capture) + " repeats or goes back (the last was " +
           std::to_string(last_field_capture_) + ")";
  });
  c.that(f.regions_found() >= f.regions().size(), "regions_found", [&] {
    return "regions_found = " + std::to_string(f.regions_found()) + " is fewer than the " +
           std::to_string(f.regions().size()) + " regions it holds";
  });
  const Vec3 lo = field.bounds_min - Vec3::Constant(field.geometry.voxel_m),
             hi = field.bounds_max + Vec3::Constant(field.geometry.voxel_m);
  for (std::size_t i = 0; i < f.regions().size() && c.ok(); ++i) {
    const auto& d = f.regions()[i];
    const std::string at = "regions[" + std::to_string(i) + "].";
    c.finite(at + "bbox_min_m", d.bbox_min_m().data(), 3).finite(at + "bbox_max_m", d.bbox_max_m().data(), 3);
    for (int k = 0; k < 3 && c.ok(); ++k) {
      c.range(at + "bbox_min_m[" + std::to_string(k) + "]", d.bbox_min_m()[k], lo[k], hi[k], " m");
      c.range(at + "bbox_max_m[" + std::to_string(k) + "]", d.bbox_max_m()[k], d.bbox_min_m()[k], hi[k], " m");
    }
  }
  if (!c.ok()) {  // not a field the robot may move on: the lease runs on without it
    ++fields_invalid_;
    raise(dds::alarm_kind::kMalformedSample, ports::kProtectiveField.topic(), 0, 0, "refused: " + c.message());
    return;
  }
  const TimeNs gap = last_field_capture_ ? capture - last_field_capture_ : 0;
  last_field_capture_ = capture;
  ++fields_seen_;
  // Coverage: only a field carved by the cameras the contract requires renews the lease (a
  // hold at its end otherwise). Its regions are checked all the same: the builder counted the
  // space only the missing cameras see as occupied, so what of it lies within S_p stops the arm.
  const std::string shortfall = coverage_shortfall(f);
  if (shortfall.empty()) {
    supervisor_.on_field(reception);
  } else {
    ++fields_uncovered_;
    supervisor_.on_uncovered_field(reception);
    raise(dds::alarm_kind::kFieldCoverage, ports::kProtectiveField.topic(), static_cast<double>(f.cameras_carved().size()),
          static_cast<double>(field.coverage.min_cameras),
          "frame set " + std::to_string(f.frame_index()) + ": " + shortfall +
              ": it renews no lease (the robot holds at the field's), and what only the missing cameras see counts "
              "as occupied");
  }
  // v_r: the goal's speed (the arm follows it Δf later) or the arm's own over the cycles the
  // goals already sent fix (now to Δf_max on), whichever is higher: in a stop the goal slows
  // while the arm, Δf behind it, still runs at the speed it had
  const auto& kin = controller_.kinematics();
  const double v_arm = controller_.tool_speed_max(reception, reception + field.timing.motion_lag_max);
  const Joints q = controller_.joints_at(reception);
  const double v_r = std::max(supervisor_.goal_speed(), v_arm);
  const ProtectiveSeparation sp = protective_separation(field.timing, field.geometry, v_r, reception - capture, gap);
  last_separation_ = sp;
  required_ = sp.total_m;
  if (f.regions_found() > f.regions().size()) {
    // what was left out may be anywhere, the nearest body too: a truncated field is an intrusion
    ++fields_truncated_;
    ++fields_intruded_;
    const std::string s = "intrusion: a truncated field (frame set " + std::to_string(f.frame_index()) + ": " +
                          std::to_string(f.regions_found()) + " regions found, " + std::to_string(f.regions().size()) +
                          " sent): what was left out is not known to be clear of the arm";
    supervisor_.protective_stop(s, reception);
    raise(dds::alarm_kind::kIntrusion, ports::kProtectiveField.topic(), 0, sp.total_m, s);
  }
  const LinkCylinders arm = kin.links(q);
  ArmSeparation nearest{std::numeric_limits<double>::infinity(), 0};
  const FieldBox* region = nullptr;
  for (const auto& d : f.regions()) {
    const Vec3 bmin = dds::to_vec3(d.bbox_min_m()), bmax = dds::to_vec3(d.bbox_max_m());
    if (classify_field_region(bmin, bmax, field.parts) == FieldRegion::kPart) continue;
    const ArmSeparation a = arm_separation(arm, bmin, bmax);
    if (a.distance_m < nearest.distance_m) {
      nearest = a;
      region = &d;
    }
  }
  separation_ = region ? nearest.distance_m : -1;
  if (region && (min_separation_ < 0 || nearest.distance_m < min_separation_)) {
    min_separation_ = nearest.distance_m;
    min_required_ = sp.total_m;
  }
  if (!region || nearest.distance_m >= sp.total_m) return;
  ++fields_intruded_;
  std::ostringstream s;
  s.setf(std::ios::fixed);
  s.precision(3);
  const Vec3 centre = 0.5 * (dds::to_vec3(region->bbox_min_m()) + dds::to_vec3(region->bbox_max_m()));
  s << "intrusion: a region of " << region->voxels() << " voxels at (" << centre.x() << ", " << centre.y() << ", "
    << centre.z() << ") m, " << nearest.distance_m << " m from link " << nearest.link + 1
    << " of the arm, within S_p = " << sp.total_m << " m (v_r " << v_r << " m/s, T_r " << sp.reaction_ms << " ms)";
  if (!f.cameras_unseen().empty()) {
    s << "; cameras";
    for (const auto id : f.cameras_unseen()) s << ' ' << id;
    s << " did not carve this field: their view counts as occupied";
  }
  supervisor_.protective_stop(s.str(), reception);
  raise(dds::alarm_kind::kIntrusion, ports::kProtectiveField.topic(), nearest.distance_m, sp.total_m, s.str());
}

void ControllerSystem::on_alter(const AlterCommand& cmd, const systems::Receipt& r) {
  const TimeNs reception = r.reception;
  SampleCheck c("AlterCommand");
  const double d[3] = {cmd.dx_m(), cmd.dy_m(), cmd.dz_m()};
  const double rot[3] = {cmd.rx_rad(), cmd.ry_rad(), cmd.rz_rad()};
  c.finite("d", d, 3).finite("r", rot, 3);
  // sequence numbers count per writer (its GUID, Receipt::writer): a commander that takes over
  // starts its own count and is taken at once; a writer's own count never repeats or goes back
  // (a replay of an old writer's Alters is refused)
  const auto known = last_sequence_.find(r.writer);
  const std::uint64_t last = known == last_sequence_.end() ? 0 : known->second;
  c.that(cmd.sequence_number() > last, "sequence_number", [&] {
    return "sequence_number = " + std::to_string(cmd.sequence_number()) + " repeats or goes back (the last of " +
           describe_writer(r.writer) + " was " + std::to_string(last) + ")";
  });
  c.stamp("stamp_ns", static_cast<TimeNs>(cmd.stamp_ns()), reception, timing_.alter_deadline, timing_.alter_max_age);
  c.that(cmd.basis_ns() <= cmd.stamp_ns(), "basis_ns", [&] {
    return "basis_ns = " + std::to_string(cmd.basis_ns()) + " is after the Alter's own stamp " +
           std::to_string(cmd.stamp_ns());
  });
  c.that(cmd.committed_until_ns() == 0 || cmd.committed_until_ns() >= cmd.stamp_ns(), "committed_until_ns", [&] {
    return "committed_until_ns = " + std::to_string(cmd.committed_until_ns()) + " is before the Alter's own stamp";
  });
  if (!c.ok()) {  // the robot never moves on it; the stream is not refreshed by it either
    ++invalid_;
    raise(dds::alarm_kind::kMalformedSample, ports::kAlterCommand.topic(), 0, 0, "refused: " + c.message());
    return;
  }
  if (known == last_sequence_.end())
    last_sequence_.emplace(r.writer, cmd.sequence_number());  // a new writer: once per commander
  else
    known->second = cmd.sequence_number();
  AlterStep step;
  step.sequence = cmd.sequence_number();
  step.writer = r.writer;
  step.translation = Vec3(d[0], d[1], d[2]);
  step.rx = rot[0];
  step.ry = rot[1];
  step.rz = rot[2];
  const AlterBasis basis{static_cast<TimeNs>(cmd.basis_ns()), static_cast<TimeNs>(cmd.committed_until_ns())};
  const AlterVerdict v =
      supervisor_.on_alter(step.translation, step.rx != 0 || step.ry != 0 || step.rz != 0, basis, reception);
  AlterOutcome out;
  if (v.apply) {
    out = controller_.apply(step, reception);
    if (out.status == AlterStatus::kApplied) ++applied_;
  } else {
    out.lost_before = controller_.account(step.sequence, step.writer);
  }
  if (out.lost_before)
    raise(dds::alarm_kind::kAlterLost, ports::kAlterCommand.topic(), static_cast<double>(out.lost_before), 0,
          "sequence gap before Alter " + std::to_string(step.sequence) + ": every later goal is shifted");
  if (out.status != AlterStatus::kApplied)
    raise(dds::alarm_kind::kAlterRejected, ports::kAlterCommand.topic(), 1, 0, out.detail);
  if (!v.refusal.empty())
    raise(dds::alarm_kind::kAlterRejected, ports::kAlterCommand.topic(), 1, 0,
          "Alter " + std::to_string(step.sequence) + " " + v.refusal);
}

void ControllerSystem::on_alarm(const Alarm& a, TimeNs reception) {
  if (a.source() == name()) return;  // its own alarms: the supervisor has already acted
  const auto it = reactions_.find(a.kind());
  if (it == reactions_.end()) {
    raise(dds::alarm_kind::kMalformedSample, ports::kAlarm.topic(), 0, 0,
          "Alarm.kind: '" + a.kind() + "' from " + a.source() + " is no alarm kind of the registry: logged only");
    return;
  }
  if (it->second == dds::Reaction::kLog || a.episode_ended()) return;
  // an episode announces itself again at least every kReannounce while it lasts
  const TimeNs lease = dds::AlarmBook::kReannounce + dds::AlarmBook::kEpisodeGap;
  if (reception - static_cast<TimeNs>(a.stamp_ns()) > lease) return;  // history of a durable writer
  const std::string cause = a.kind() + " from " + a.source() + (a.topic().empty() ? "" : " on " + a.topic());
  ++reactions_taken_[std::string(to_string(it->second)) + " " + a.kind()];
  if (it->second == dds::Reaction::kHold)
    supervisor_.hold_for(cause, reception + lease);
  else
    supervisor_.protective_stop(cause, reception);
}

void ControllerSystem::enter_safe_state(const std::string& why, TimeNs now) noexcept {
  try {
    supervisor_.fault(why, now);
  } catch (...) {
  }
}

void ControllerSystem::on_clock_step(TimeNs step, TimeNs now) {
  controller_.shift_time(step);
  supervisor_.shift_time(step);
  if (last_field_capture_) last_field_capture_ += step;
  if (stop_started_) stop_started_ += step;
  const auto it = reactions_.find(dds::alarm_kind::kClockStep.name);
  const dds::Reaction r = it == reactions_.end() ? dds::Reaction::kHold : it->second;
  const std::string cause = "clock_step of " + std::to_string(ns_to_ms(step)) + " ms here";
  ++reactions_taken_[std::string(to_string(r)) + " " + dds::alarm_kind::kClockStep.name];
  if (r == dds::Reaction::kProtectiveStop)
    supervisor_.protective_stop(cause, now);
  else if (r == dds::Reaction::kHold)
    supervisor_.hold_for(cause, now + timing_.resume_after);
}

void ControllerSystem::supervise(TimeNs now) {
  if (const auto step = supervisor_.tick(now)) {
    ++stop_steps_;
    const AlterOutcome out = controller_.apply_stop(*step, now);
    if (out.status != AlterStatus::kApplied)
      raise(dds::alarm_kind::kAlterRejected, ports::kAlterCommand.topic(), 1, 0,
            out.detail + ": the goal stops where it is");
  }
  const auto changes = supervisor_.take_transitions();
  for (const auto& tr : changes) {
    if (transitions_.size() < kMaxTransitions) transitions_.push_back(tr);
    const bool from_running = tr.from == SupervisorState::kRunning;
    const bool stops =
        tr.interrupted_motion || tr.to == SupervisorState::kProtectiveStop || tr.to == SupervisorState::kFault;
    if (from_running && tr.to != SupervisorState::kRunning && stops) {
      stop_started_ = tr.at;
      resume_alarm_due_ = true;
    }
    const std::string detail = std::string(to_string(tr.from)) + " -> " + to_string(tr.to) + ": " + tr.cause;
    switch (tr.to) {
      case SupervisorState::kHolding:
        // a hold that stops nothing (the tool at rest) is no alarm: the cell is only waiting
        if (from_running && tr.interrupted_motion)
          raise(dds::alarm_kind::kInputStale, ports::kAlterCommand.topic(), 0, 0,
                detail + ": bringing the tool to rest");
        break;
      case SupervisorState::kProtectiveStop:
        ++protective_stops_;
        raise(dds::alarm_kind::kProtectiveStop, ports::kAlterCommand.topic(), 0, 0, detail);
        break;
      case SupervisorState::kFault:
        raise(dds::alarm_kind::kRobotFault, ports::kAlterCommand.topic(), 0, 0, detail + ": stopped until restarted");
        break;
      case SupervisorState::kRunning:
        if (resume_alarm_due_) raise(dds::alarm_kind::kResumed, ports::kAlterCommand.topic(), 0, 0, detail);
        resume_alarm_due_ = false;
        break;
    }
  }
  if (!changes.empty()) publish_status(now);
}

void ControllerSystem::publish_status(TimeNs now) {
  SupervisorStatus s;
  s.stamp_ns(static_cast<unsigned long long>(now));
  s.state(to_string(supervisor_.state()));
  s.cause(supervisor_.cause());
  s.since_ns(static_cast<unsigned long long>(supervisor_.since()));
  s.transitions(static_cast<std::uint32_t>(supervisor_.transition_count()));
  s.stopping(supervisor_.stopping());
  s.stop_started_ns(static_cast<unsigned long long>(stop_started_));
  s.stop_max_step_m(supervisor_.max_stop_step_m());
  s.alters_refused(static_cast<unsigned long long>(supervisor_.alters_refused()));
  s.alters_invalid(static_cast<unsigned long long>(invalid_));
  s.protective_stops(static_cast<std::uint32_t>(protective_stops_));
  s.separation_m(separation_);
  s.required_separation_m(required_);
  status_.publish(s, now);
}

void ControllerSystem::cycle(TimeNs now) {
  supervisor_.on_joint_state(now);  // the controller's own feedback: this cycle ran
  JointState js;
  const Joints q = controller_.joints_at(now);
  js.position_rad(q);
  js.tool_position_m(dds::to_array(controller_.kinematics().forward(q).position));
  js.goal_position_m(dds::to_array(controller_.goal().position));
  js.last_alter_sequence(controller_.last_goal_sequence());
  js.last_alter_ns(static_cast<unsigned long long>(controller_.last_alter_time()));
  // every refusal, the controller's, the supervisor's and validation's: the commander replans
  // from the robot's goal when this grows
  js.alters_rejected(controller_.rejected() + static_cast<std::uint64_t>(supervisor_.alters_refused() + invalid_));
  js.stamp_ns(static_cast<unsigned long long>(now));
  state_.publish(js, now);
}

ControllerReport ControllerSystem::typed_report() const {
  ControllerReport r;
  r.alters_applied = applied_;
  r.alters_rejected = controller_.rejected();
  r.alters_lost = controller_.lost();
  r.alters_bunched = controller_.bunched();
  r.pipeline_delay_ms = ns_to_ms(controller_.pipeline_delay());
  r.delay_jitter_ms = ns_to_ms(controller_.delay_jitter());
  r.supervisor_state = to_string(supervisor_.state());
  r.alters_refused = supervisor_.alters_refused();
  r.alters_held = supervisor_.alters_held();
  r.alters_invalid = invalid_;
  r.tracks_invalid = tracks_invalid_;
  r.stop_steps = stop_steps_;
  r.max_stop_step_m = supervisor_.max_stop_step_m();
  r.transitions = transitions_;
  r.reactions = reactions_taken_;
  r.field_watched = field_.has_value();
  r.fields_seen = fields_seen_;
  r.fields_invalid = fields_invalid_;
  r.fields_intruded = fields_intruded_;
  r.fields_uncovered = fields_uncovered_;
  r.fields_truncated = fields_truncated_;
  r.min_separation_m = min_separation_;
  r.required_separation_m = min_required_;
  return r;
}

}  // namespace manyeyes
