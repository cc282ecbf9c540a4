#include "manyeyes/supervisor.hpp"

#include <algorithm>
#include <cmath>
#include <sstream>
#include <stdexcept>

#include "manyeyes/trajectory.hpp"

namespace manyeyes {

const char* to_string(SupervisorState s) {
  switch (s) {
    case SupervisorState::kRunning:
      return "running";
    case SupervisorState::kHolding:
      return "holding";
    case SupervisorState::kProtectiveStop:
      return "protective_stop";
    case SupervisorState::kFault:
      return "fault";
  }
  return "?";
}

const char* to_string(WatchedInput w) {
  switch (w) {
    case WatchedInput::kAlterStream:
      return "alter_command";
    case WatchedInput::kJointState:
      return "joint_state";
    case WatchedInput::kTrack:
      return "tracked_object";
    case WatchedInput::kField:
      return "protective_field";
  }
  return "?";
}

TimeNs lease_of(const SupervisorTiming& t, WatchedInput input) {
  switch (input) {
    case WatchedInput::kAlterStream:
      return t.alter_deadline;
    case WatchedInput::kJointState:
      return t.joint_deadline;
    case WatchedInput::kTrack:
      return t.track_lease;
    case WatchedInput::kField:
      return t.field_deadline;
  }
  return 0;
}

StopBound stop_bound(const SupervisorTiming& t, double d_m, WatchedInput input, TimeNs upstream) {
  StopBound b;
  b.input = to_string(input);
  const TimeNs lease = lease_of(t, input);
  b.upstream_ms = ns_to_ms(upstream);
  b.lease_ms = ns_to_ms(lease);
  b.tick_ms = ns_to_ms(t.dc);
  b.blend_ms = ns_to_ms(2 * t.stop_t_acc);
  b.motion_lag_ms = ns_to_ms(t.motion_lag_max);
  b.time_ms = b.upstream_ms + b.lease_ms + b.tick_ms + b.blend_ms + b.motion_lag_ms;
  const double v_max = std::sqrt(3.0) * d_m / ns_to_s(t.dc);  // d per axis per Δc
  b.distance_m = v_max * ns_to_s(t.motion_lag_max + upstream + lease + t.dc + t.stop_t_acc);
  b.max_step_m = d_m;
  return b;
}

Supervisor::Supervisor(const SupervisorTiming& timing, double d_m, bool watch_track, bool watch_field)
    : timing_(timing), d_m_(d_m), watch_track_(watch_track), watch_field_(watch_field) {
  if (timing.dc <= 0 || timing.alter_deadline <= 0 || timing.joint_deadline <= 0 || timing.stop_t_acc <= 0 ||
      (watch_track && (timing.track_deadline <= 0 || timing.track_lease <= 0)) ||
      (watch_field && timing.field_deadline <= 0))
    throw std::invalid_argument("Supervisor: Δc, the deadlines, the leases and t_acc must be > 0");
  if (!(d_m > 0)) throw std::invalid_argument("Supervisor: d must be > 0");
}

AlterVerdict Supervisor::on_alter(const Vec3& translation, bool rotates, const AlterBasis& basis, TimeNs now) {
  last_alter_ = now;
  AlterVerdict v;
  v.moves = rotates || !translation.isZero(0);
  if (basis.committed_until > 0 && basis.measured <= 0) {
    ++refused_;
    v.refusal = "refused: committed with no measurement it rests on";
    return v;
  }
  if (state_ == SupervisorState::kRunning && !stopping()) {
    v.apply = true;
    last_step_ = translation;
    last_step_at_ = now;
    committed_until_ = basis.committed_until;
    return v;
  }
  if (!v.moves) {
    ++held_;  // a zero Alter moves nothing: there is nothing to refuse
    return v;
  }
  ++refused_;
  v.refusal = std::string("refused: the supervisor is ") + to_string(state_) + " (" + cause_ + ")";
  return v;
}

void Supervisor::on_joint_state(TimeNs now) { last_joint_ = now; }

void Supervisor::on_track(bool valid, bool fresh, TimeNs now) {
  last_track_ = now;
  track_valid_ = valid;
  if (valid && fresh) last_fresh_track_ = now;
}

void Supervisor::protective_stop(const std::string& cause, TimeNs now) {
  protective_last_ = std::max(protective_last_, now);
  if (state_ != SupervisorState::kProtectiveStop && state_ != SupervisorState::kFault)
    enter(SupervisorState::kProtectiveStop, cause, now);
}

void Supervisor::hold_for(const std::string& cause, TimeNs until) {
  if (until > hold_until_) {
    hold_until_ = until;
    hold_cause_ = cause;
  }
}

void Supervisor::shift_time(TimeNs step) {
  for (auto* t : {&last_alter_, &last_joint_, &last_track_, &last_fresh_track_, &last_field_, &last_uncovered_field_,
                  &fresh_since_})
    if (*t) **t += step;
  for (auto* t : {&protective_last_, &hold_until_, &committed_until_, &last_step_at_, &since_})
    if (*t) *t += step;
  for (auto& tr : pending_) tr.at += step;
}

void Supervisor::fault(const std::string& cause, TimeNs now) {
  if (state_ != SupervisorState::kFault) enter(SupervisorState::kFault, cause, now);
}

std::optional<Supervisor::Stale> Supervisor::stale_input(TimeNs now) const {
  auto age = [now](const std::optional<TimeNs>& t) { return t ? now - *t : now; };
  if (!last_joint_ || age(last_joint_) > timing_.joint_deadline)
    return Stale{WatchedInput::kJointState, age(last_joint_), timing_.joint_deadline};
  if (!last_alter_ || age(last_alter_) > timing_.alter_deadline)
    return Stale{WatchedInput::kAlterStream, age(last_alter_), timing_.alter_deadline};
  if (watch_field_ && (!last_field_ || age(last_field_) > timing_.field_deadline)) {
    Stale s{WatchedInput::kField, age(last_field_), timing_.field_deadline};
    s.uncovered = last_uncovered_field_ && age(last_uncovered_field_) <= timing_.field_deadline;
    return s;
  }
  // a committed lunge may run its last stretch, at most max_blind, without the track: the bowl
  // hides the object (the commitment must end within max_blind of the last fresh measurement)
  const bool blind_ok =
      committed_until_ >= now && last_fresh_track_ && committed_until_ - *last_fresh_track_ <= timing_.max_blind;
  if (watch_track_ && !blind_ok) {
    if (!last_track_ || age(last_track_) > timing_.track_deadline)
      return Stale{WatchedInput::kTrack, age(last_track_), timing_.track_deadline};
    if (!track_valid_ || !last_fresh_track_ || age(last_fresh_track_) > timing_.track_lease)
      return Stale{WatchedInput::kTrack, age(last_fresh_track_), timing_.track_lease, true};
  }
  return std::nullopt;
}

void Supervisor::start_stop() {
  // from the goal's last velocity: the velocity does not step, it falls smoothly to zero
  stop_ = stopping_alters(last_step_, ns_to_s(timing_.dc), ns_to_s(timing_.stop_t_acc));
  next_stop_ = 0;
}

void Supervisor::enter(SupervisorState s, const std::string& cause, TimeNs now) {
  SupervisorTransition tr;
  tr.at = now;
  tr.from = state_;
  tr.to = s;
  tr.cause = cause;
  // the goal moved within the last two periods: this stop interrupts a motion
  tr.interrupted_motion = !last_step_.isZero(0) && now - last_step_at_ <= timing_.alter_deadline + 2 * timing_.dc;
  const bool was_running = state_ == SupervisorState::kRunning;
  state_ = s;
  cause_ = cause;
  if (was_running && s != SupervisorState::kRunning) start_stop();
  since_ = now;
  ++transitions_;
  if (pending_.size() < 64) pending_.push_back(tr);  // taken every Δc; bounded all the same
}

std::optional<Vec3> Supervisor::tick(TimeNs now) {
  const auto stale = stale_input(now);
  if (stale)
    fresh_since_.reset();
  else if (!fresh_since_)
    fresh_since_ = now;
  switch (state_) {
    case SupervisorState::kFault:
      break;
    case SupervisorState::kRunning:
      if (stale) {
        std::ostringstream s;
        s << to_string(stale->input)
          << " stale: "
          << (stale->uncovered     ? "no field carved by the cameras its contract requires for "
              : stale->fresh_check ? "no fresh measurement for "
                                   : "no sample for ")
          << ns_to_ms(stale->age) << " ms (lease " << ns_to_ms(stale->limit) << " ms)";
        enter(SupervisorState::kHolding, s.str(), now);
      } else if (hold_until_ > now) {
        enter(SupervisorState::kHolding, hold_cause_, now);
      }
      break;
    case SupervisorState::kHolding:
    case SupervisorState::kProtectiveStop: {
      const bool clear = state_ == SupervisorState::kHolding || now - protective_last_ >= timing_.protective_clear;
      // resume: every input fresh for resume_after, no hold asked for, the stop ended, and a
      // protective stop's cause clear for protective_clear
      if (clear && fresh_since_ && now - *fresh_since_ >= timing_.resume_after && hold_until_ <= now && !stopping())
        enter(SupervisorState::kRunning,
              "every input fresh for " + std::to_string(ns_to_ms(now - *fresh_since_)) + " ms" +
                  (state_ == SupervisorState::kProtectiveStop ? ", the cause clear" : ""),
              now);
      break;
    }
  }
  if (!stopping()) return std::nullopt;
  const Vec3 step = stop_[next_stop_++];
  last_step_ = step;
  last_step_at_ = now;
  max_stop_step_m_ = std::max(max_stop_step_m_, step.cwiseAbs().maxCoeff());
  return step;
}

std::vector<SupervisorTransition> Supervisor::take_transitions() {
  std::vector<SupervisorTransition> out;
  out.swap(pending_);
  return out;
}

}  // namespace manyeyes
