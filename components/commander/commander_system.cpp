#include "commander_system.hpp"

#include <algorithm>
#include <sstream>

#include "manyeyes/dds/conversions.hpp"
#include "manyeyes/dds/robot_limits.hpp"
#include "manyeyes/sample_check.hpp"
#include "manyeyes/supervisor.hpp"

namespace manyeyes {

LungeTiming lunge_timing(const dds::ContractSet& contracts, const CellConfig& cell) {
  LungeTiming t;
  t.dc_s = ns_to_s(contracts.role(ports::kAlterCommand.role).period());                  // Δc
  t.df_s = contracts.number(ports::kAlterCommand.role, "manyeyes.motion_lag_ms") / 1e3;  // Δf the robot promises
  t.d_max_m = dds::alter_step(contracts, cell);                                          // d
  t.stop_t_acc_s = cell.robot.stop_t_acc_ms / 1e3;
  return t;
}

TrackAcceptance track_acceptance(const dds::ContractSet& contracts, const CellConfig& cell) {
  TrackAcceptance a;
  a.bounds_min = cell.occupancy.bounds_min;
  a.bounds_max = cell.occupancy.bounds_max;
  const double dc_s = ns_to_s(contracts.role(ports::kAlterCommand.role).period());
  a.max_speed_m_s = 10 * cell.robot.alter_max_step_m / dc_s;
  a.max_extent_m = (a.bounds_max - a.bounds_min).maxCoeff();
  const auto& track = contracts.role(ports::kTrackedObject.role);
  a.lease = ms_to_ns(track.reader.lease_ms);
  a.max_future = ms_to_ns(track.reader.deadline_ms);
  a.robot_lease = ms_to_ns(contracts.role(ports::kJointState.role).reader.deadline_ms);
  a.alter_budget = ms_to_ns(contracts.role(ports::kAlterCommand.role).reader.latency_budget_ms);
  a.max_blind = s_to_ns(cell.robot.max_blind_s);
  a.fence_min = cell.robot.fence_min;
  a.fence_max = cell.robot.fence_max;
  a.status_lease = ms_to_ns(contracts.role(ports::kSupervisorStatus.role).reader.deadline_ms);
  a.clock_tolerance = ms_to_ns(contracts.clock_tolerance_ms());
  if (!(contracts.role(ports::kSupervisorStatus.role).reader.deadline_ms < dds::kInfinite) ||
      !(contracts.role(ports::kJointState.role).reader.deadline_ms < dds::kInfinite))
    throw InputError(contracts.file(), contracts.role(ports::kSupervisorStatus.role).reader.profile,
                     "joint_state or supervisor_status deadline infinite",
                     "the commander moves the robot only while both are heard within their deadlines: both must be finite");
  if (!(track.reader.lease_ms < dds::kInfinite) || !(track.reader.deadline_ms < dds::kInfinite))
    throw InputError(contracts.file(), track.reader.profile, "lease or deadline infinite",
                     "the commander follows a track only within its lease: both must be finite");
  return a;
}

nlohmann::json CommanderReport::to_json() const {
  nlohmann::json changes = nlohmann::json::array();
  for (const auto& [t, p] : phase_changes) changes.push_back({{"stamp_ns", t}, {"phase", to_string(p)}});
  return {{"alters_sent", alters_sent},
          {"replans", replans},
          {"phase", to_string(phase)},
          {"phase_changes", changes},
          {"constraint_violations", constraint_violations},
          {"lunge_start_ns", lunge_start},
          {"hold_start_ns", hold_start},
          {"lunges_deferred", lunges_deferred},
          {"tracks_refused", tracks_refused},
          {"joint_states_refused", joint_states_refused},
          {"statuses_refused", statuses_refused},
          {"failed", failed.empty() ? nlohmann::json(nullptr) : nlohmann::json(failed)},
          {"tracks_lost", tracks_lost},
          {"resyncs", resyncs},
          {"plans_refused", plans_refused},
          {"robot_holds", robot_holds},
          {"impact_sigma_mm", impact_sigma_mm},
          {"commanded_m", {commanded.x(), commanded.y(), commanded.z()}}};
}

CommanderSystem::CommanderSystem(const CommanderConfig& config, const LungeTiming& timing, double table_height_m,
                                 const TrackAcceptance& acceptance)
    : System("commander"),
      logic_(config, timing, table_height_m),
      accept_(acceptance),
      out_(declare_output(ports::kAlterCommand)) {
  declare_input(ports::kTrackedObject, 0,
                [this](const TrackedObject& t, const systems::Receipt& r) { on_track(t, r.reception); });
  declare_input(ports::kJointState, 0,
                [this](const JointState& js, const systems::Receipt& r) { on_joint_state(js, r.reception); });
  declare_input(ports::kSupervisorStatus, 0,
                [this](const SupervisorStatus& st, const systems::Receipt& r) { on_status(st, r.reception); });
  declare_periodic(
      "alter", s_to_ns(timing.dc_s), [this](TimeNs t) { tick(t); },
      systems::EventPriority::kRealtime);  // Δc
  for (const auto k : {dds::alarm_kind::kInterceptConstraint, dds::alarm_kind::kMalformedSample,
                       dds::alarm_kind::kTrackLost, dds::alarm_kind::kPlanRefused, dds::alarm_kind::kGoalResync})
    declare_alarm(k);
}

void CommanderSystem::on_track(const TrackedObject& t, TimeNs reception) {
  SampleCheck c("TrackedObject");
  c.stamp("stamp_ns", static_cast<TimeNs>(t.stamp_ns()), reception, accept_.max_future, accept_.lease);
  if (t.valid()) {  // an invalid track's state carries nothing to check
    c.finite("position_m", t.position_m().data(), 3)
        .finite("velocity_m_s", t.velocity_m_s().data(), 3)
        .finite("covariance", t.covariance().data(), 36)
        .finite("extent_m", t.extent_m().data(), 3);
    const double margin = 0.1;  // a track may run a little past the grid's edge as the object leaves
    for (int i = 0; i < 3; ++i) {
      const std::string k = "[" + std::to_string(i) + "]";
      c.range("position_m" + k, t.position_m()[i], accept_.bounds_min[i] - margin, accept_.bounds_max[i] + margin, " m")
          .range("velocity_m_s" + k, t.velocity_m_s()[i], -accept_.max_speed_m_s, accept_.max_speed_m_s, " m/s")
          .range("extent_m" + k, t.extent_m()[i], 0, accept_.max_extent_m, " m");
    }
    for (int i = 0; i < 6; ++i) c.range("covariance[" + std::to_string(7 * i) + "]", t.covariance()[7 * i], 0, 1e6);
    c.that(t.capture_ns() > 0 && t.capture_ns() <= t.stamp_ns(), "capture_ns", [&] {
      return "capture_ns = " + std::to_string(t.capture_ns()) +
             " is not before stamp_ns = " + std::to_string(t.stamp_ns());
    });
  }
  if (!c.ok()) {
    ++tracks_refused_;
    raise(dds::alarm_kind::kMalformedSample, ports::kTrackedObject.topic(), 0, 0, "refused: " + c.message());
    return;
  }
  if (!t.valid()) {
    // a committed lunge (holding) runs out without the track: the bowl hides the object
    if (following_track_ && !blind_ok(reception)) lose_track(reception, "the tracker reports no valid track");
    return;
  }
  // a track not (or no longer) followed is taken up only on an estimate with a new measurement:
  // a lost track's coasting is never followed again
  if (!following_track_ && !t.fresh()) return;
  if (t.fresh()) last_fresh_ = reception;
  arrived_.push_back({reception, dds::to_track_estimate(t)});
  while (arrived_.size() > 64) arrived_.pop_front();  // a tick takes the newest; never more than a few wait
}

void CommanderSystem::on_joint_state(const JointState& js, TimeNs reception) {
  SampleCheck c("JointState");
  c.stamp("stamp_ns", static_cast<TimeNs>(js.stamp_ns()), reception, accept_.clock_tolerance, accept_.robot_lease)
      .finite("position_rad", js.position_rad().data(), 6)
      .finite("tool_position_m", js.tool_position_m().data(), 3)
      .finite("goal_position_m", js.goal_position_m().data(), 3);
  for (int i = 0; i < 3; ++i)  // the robot refuses goals outside its fence: one outside is no robot's
    c.range("goal_position_m[" + std::to_string(i) + "]", js.goal_position_m()[i], accept_.fence_min[i] - 1e-6,
            accept_.fence_max[i] + 1e-6, " m");
  c.that(!last_js_ || js.stamp_ns() > last_js_->stamp_ns(), "stamp_ns", [&] {
    return "stamp_ns = " + std::to_string(js.stamp_ns()) + " repeats or goes back (the last was " +
           std::to_string(last_js_->stamp_ns()) + ")";
  });
  if (!c.ok()) {  // not the robot's goal: the commander neither starts nor replans from it
    ++joint_states_refused_;
    raise(dds::alarm_kind::kMalformedSample, ports::kJointState.topic(), 0, 0, "refused: " + c.message());
    return;
  }
  last_js_at_ = reception;
  // until the plan starts, it starts from the newest goal heard (not the first for good)
  if (!logic_.started()) start_goal_ = dds::to_vec3(js.goal_position_m());
  if (js.alters_rejected() > robot_rejected_) {
    robot_rejected_ = js.alters_rejected();
    if (logic_.started()) {
      // the robot did not do all that was commanded: drop the plan, replan from its goal
      logic_.resync(dds::to_vec3(js.goal_position_m()));
      resync_pending_ = true;
      halted_at_ = static_cast<TimeNs>(js.stamp_ns());
      following_track_ = false;
    }
  }
  last_js_ = js;
}

void CommanderSystem::on_status(const SupervisorStatus& st, TimeNs reception) {
  SampleCheck c("SupervisorStatus");
  c.stamp("stamp_ns", static_cast<TimeNs>(st.stamp_ns()), reception, accept_.clock_tolerance, accept_.status_lease);
  c.that(st.state() == to_string(SupervisorState::kRunning) || st.state() == to_string(SupervisorState::kHolding) ||
             st.state() == to_string(SupervisorState::kProtectiveStop) ||
             st.state() == to_string(SupervisorState::kFault),
         "state", [&] { return "state = '" + st.state() + "' is none of running, holding, protective_stop, fault"; });
  if (!c.ok()) {  // an unknown state is not `running`: the lease runs on without it
    ++statuses_refused_;
    raise(dds::alarm_kind::kMalformedSample, ports::kSupervisorStatus.topic(), 0, 0, "refused: " + c.message());
    return;
  }
  robot_state_ = st.state();
  robot_state_at_ = reception;
}

void CommanderSystem::on_clock_step(TimeNs step, TimeNs) {
  auto shift = [step](TimeNs& t) {
    if (t) t += step;
  };
  auto shift_estimate = [&](TrackEstimate& e) {
    shift(e.stamp);
    shift(e.capture);
    shift(e.received);
  };
  for (TimeNs* t : {&last_fresh_, &basis_, &committed_until_, &halted_at_, &robot_state_at_, &last_js_at_, &hold_start_})
    shift(*t);
  for (auto& [at, e] : arrived_) {
    shift(at);
    shift_estimate(e);
  }
  if (pending_track_) shift_estimate(*pending_track_);
  if (last_js_) last_js_->stamp_ns(static_cast<unsigned long long>(static_cast<TimeNs>(last_js_->stamp_ns()) + step));
  logic_.shift_time(step);
}

std::string CommanderSystem::robot_not_ready(TimeNs now) const {
  if (!last_js_at_ || now - last_js_at_ > accept_.robot_lease)
    return last_js_at_ ? "no joint state for " + std::to_string(ns_to_ms(now - last_js_at_)) + " ms" : "no joint state yet";
  if (!robot_state_at_ || now - robot_state_at_ > accept_.status_lease)
    return robot_state_at_ ? "no supervisor status for " + std::to_string(ns_to_ms(now - robot_state_at_)) + " ms"
                           : "no supervisor status yet";
  if (robot_state_ != to_string(SupervisorState::kRunning)) return "the robot's supervisor is " + robot_state_;
  return {};
}

bool CommanderSystem::blind_ok(TimeNs now) const {
  // a lunge that has come down (holding) has nothing left that rests on the track: the rest of
  // its plan runs out, and the object in the bowl is not seen; the robot's supervisor still
  // watches the lease for whatever moves
  if (logic_.phase() == CommandPhase::kHolding) return true;
  return logic_.phase() == CommandPhase::kLunging && committed_until_ >= now &&
         committed_until_ - last_fresh_ <= accept_.max_blind;
}

void CommanderSystem::lose_track(TimeNs now, const std::string& why) {
  ++tracks_lost_;
  following_track_ = false;
  arrived_.clear();
  pending_track_.reset();
  logic_.lose_track();
  raise(dds::alarm_kind::kTrackLost, ports::kTrackedObject.topic(), ns_to_ms(now - last_fresh_),
        ns_to_ms(accept_.lease), why + ": the following ends, the tool comes to rest");
}

void CommanderSystem::enter_safe_state(const std::string& why, TimeNs) noexcept {
  try {
    if (failed_.empty()) failed_ = why;
  } catch (...) {
    failed_ = "failed";
  }
}

void CommanderSystem::tick(TimeNs now) {
  if (!failed_.empty()) return;  // its safe state: silent until restarted
  if (!logic_.started()) {
    // Alters are relative: nothing to send before the robot's goal is known, and known now
    if (!start_goal_ || !last_js_at_ || now - last_js_at_ > accept_.robot_lease) return;
    logic_.set_start(*start_goal_);
  }
  // the robot, heard within its leases, and its supervisor running: otherwise nothing moving
  // is sent, and the plan starts again from the robot's goal once it runs
  const bool robot_running = robot_not_ready(now).empty();
  if (!robot_running && (following_track_ || !resync_pending_)) {
    if (following_track_) ++robot_holds_;
    logic_.resync(last_js_ ? dds::to_vec3(last_js_->goal_position_m()) : logic_.commanded());
    resync_pending_ = true;
    halted_at_ = now;
    following_track_ = false;
  }
  if (resync_pending_) {
    arrived_.clear();
    // every moving Alter sent before the halt has reached the robot: its goal is final
    if (robot_running && last_js_ && static_cast<TimeNs>(last_js_->stamp_ns()) >= halted_at_ + accept_.alter_budget) {
      const Vec3 goal = dds::to_vec3(last_js_->goal_position_m());
      const double off_mm = 1e3 * (goal - logic_.commanded()).norm();
      logic_.resync(goal);
      resync_pending_ = false;
      ++resyncs_;
      // alarmed only when the commander's idea of the goal was off (a refusal, the supervisor's
      // stop); a hold of a tool at rest changes nothing
      if (off_mm > 1e-3)
        raise(dds::alarm_kind::kGoalResync, ports::kAlterCommand.topic(), off_mm, 0,
              "replanning from the robot's goal after it refused Alters or stopped the tool");
    }
  }
  // the tick at `now` acts on the estimates received by `now`: one that came while a late tick
  // was waking waits for the next tick, so what the commander does depends on the stamps, not
  // on how late its thread ran (and a stepped replay does the same)
  while (!arrived_.empty() && arrived_.front().first <= now) {
    pending_track_ = arrived_.front().second;
    arrived_.pop_front();
  }
  // a followed track with no measurement for its lease is lost (the tracker's coasting is not
  // followed for ever)
  if (following_track_ && !blind_ok(now) && now - last_fresh_ > accept_.lease) {
    std::ostringstream why;
    why << "no measurement for " << ns_to_ms(now - last_fresh_) << " ms (lease " << ns_to_ms(accept_.lease) << " ms)";
    lose_track(now, why.str());
  }
  CommanderEvent ev;
  if (pending_track_) {
    following_track_ = true;
    if (logic_.phase() != CommandPhase::kHolding) basis_ = pending_track_->capture;
    ev = logic_.on_track(*pending_track_, now);
    pending_track_.reset();
    // a lunge commits to its impact Δi from now (the robot is told: AlterCommand)
    if (logic_.phase() == CommandPhase::kLunging && logic_.last_plan().feasible)
      committed_until_ = now + s_to_ns(logic_.last_plan().impact_in_s);
    ++replans_;
    if (ev.constraint_violated) ++constraint_violations_;
  }
  const CommandPhase before = logic_.phase();
  const Vec3 step = logic_.next_step();
  if (before != CommandPhase::kHolding && logic_.phase() == CommandPhase::kHolding) {
    hold_start_ = now;
    // committed: the rest of the plan runs out without new measurements (the bowl comes down
    // over the object and hides it); the robot is told until when (AlterCommand)
    committed_until_ =
        std::max(committed_until_, now + static_cast<TimeNs>(logic_.queued() + 1) * s_to_ns(logic_.timing().dc_s));
  }
  if ((phase_changes_.empty() ? logic_.phase() != CommandPhase::kWaiting
                              : phase_changes_.back().second != logic_.phase()) &&
      phase_changes_.size() < 256)
    phase_changes_.emplace_back(now, logic_.phase());
  if (ev.constraint_violated) {
    static const char* axis = "xyz";
    std::ostringstream s;
    s << "object speed " << ev.speed_m_s * 1e3 << " mm/s on " << axis[ev.axis]
      << " breaks |v| < d/Δc = " << ev.limit_m_s * 1e3 << " mm/s (eq. 3.6): holding instead of chasing";
    raise(dds::alarm_kind::kInterceptConstraint, ports::kTrackedObject.topic(), ev.speed_m_s * 1e3, ev.limit_m_s * 1e3,
          s.str());
  }
  if (ev.plan_too_long)
    raise(dds::alarm_kind::kPlanRefused, ports::kTrackedObject.topic(), ev.plan_steps, CommanderLogic::kMaxPlanSteps,
          "a plan of " + std::to_string(ev.plan_steps) + " Alters is refused: holding");
  AlterCommand cmd;
  cmd.sequence_number(++sequence_);
  cmd.stamp_ns(static_cast<unsigned long long>(now));
  cmd.dx_m(step.x());
  cmd.dy_m(step.y());
  cmd.dz_m(step.z());
  const bool on_track = following_track_ || logic_.phase() == CommandPhase::kHolding;
  cmd.basis_ns(static_cast<unsigned long long>(on_track ? basis_ : 0));
  cmd.committed_until_ns(static_cast<unsigned long long>(committed_until_ >= now ? committed_until_ : 0));
  out_.publish(cmd, now);
}

CommanderReport CommanderSystem::typed_report() const {
  CommanderReport r;
  r.alters_sent = sequence_;
  r.replans = replans_;
  r.constraint_violations = constraint_violations_;
  r.lunges_deferred = logic_.lunges_deferred();
  r.phase = logic_.phase();
  r.phase_changes = phase_changes_;
  r.lunge_start = logic_.lunge_started();
  r.hold_start = hold_start_;
  r.impact_sigma_mm = 1e3 * logic_.impact_sigma_m();
  r.commanded = logic_.commanded();
  r.tracks_refused = tracks_refused_;
  r.joint_states_refused = joint_states_refused_;
  r.failed = failed_;
  r.statuses_refused = statuses_refused_;
  r.tracks_lost = tracks_lost_;
  r.resyncs = resyncs_;
  r.plans_refused = logic_.plans_refused();
  r.robot_holds = robot_holds_;
  return r;
}

}  // namespace manyeyes
