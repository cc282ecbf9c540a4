#include "cell_session.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <iostream>
#include <sstream>
#include <stdexcept>

#include "manyeyes/alter_controller.hpp"
#include "manyeyes/dds/conversions.hpp"
#include "manyeyes/sample_check.hpp"

namespace manyeyes {
namespace {

constexpr std::size_t kFramesKept = 90;  // per camera: three seconds at 30 Hz
constexpr std::size_t kStatesKept = 256;
constexpr double kArrivedM = 5e-5;    // the arm is at the goal within 0.05 mm...
constexpr double kStillM = 1e-5;      // ...and moved less than 0.01 mm in one cycle
constexpr double kTransitionS = 0.1;  // t_acc: half of Paul's blend at the start and the stop

}  // namespace

CellSession::CellSession(const CellConfig& cell, const dds::ContractSet& contracts, const std::string& name)
    : System(name),
      cell_(cell),
      control_period_(contracts.role(ports::kAlterCommand.role).period()),
      joint_lease_(ms_to_ns(contracts.role(ports::kJointState.role).reader.deadline_ms)),
      status_lease_(ms_to_ns(contracts.role(ports::kSupervisorStatus.role).reader.deadline_ms)),
      clock_tolerance_(ms_to_ns(contracts.clock_tolerance_ms())),
      alter_(declare_output(ports::kAlterCommand)),
      lamp_(declare_output(ports::kLamp)) {
  // the procedure plans its moves from the joint state: one not finite, stale, out of order or
  // with a goal outside the fence is refused, never planned from
  declare_input(ports::kJointState, 0, [this](const JointState& js, const systems::Receipt& r) {
    SampleCheck c("JointState");
    c.stamp("stamp_ns", static_cast<TimeNs>(js.stamp_ns()), r.reception, clock_tolerance_, joint_lease_)
        .finite("position_rad", js.position_rad().data(), 6)
        .finite("goal_position_m", js.goal_position_m().data(), 3);
    for (int i = 0; i < 3; ++i)
      c.range("goal_position_m[" + std::to_string(i) + "]", js.goal_position_m()[i], cell_.robot.fence_min[i] - 1e-6,
              cell_.robot.fence_max[i] + 1e-6, " m");
    std::lock_guard<std::mutex> lock(mutex_);
    c.that(states_.empty() || js.stamp_ns() > states_.back().stamp_ns(), "stamp_ns",
           [&] { return "stamp_ns = " + std::to_string(js.stamp_ns()) + " repeats or goes back"; });
    if (!c.ok()) {
      raise(dds::alarm_kind::kMalformedSample, ports::kJointState.topic(), 0, 0, "refused: " + c.message());
      return;
    }
    states_.push_back(js);
    while (states_.size() > kStatesKept) states_.pop_front();
    changed_.notify_all();
  });
  declare_input(ports::kSupervisorStatus, 0, [this](const SupervisorStatus& st, const systems::Receipt& r) {
    SampleCheck c("SupervisorStatus");
    c.stamp("stamp_ns", static_cast<TimeNs>(st.stamp_ns()), r.reception, clock_tolerance_, status_lease_);
    c.that(st.state() == "running" || st.state() == "holding" || st.state() == "protective_stop" ||
               st.state() == "fault",
           "state", [&] { return "state = '" + st.state() + "' is none of running, holding, protective_stop, fault"; });
    if (!c.ok()) {
      raise(dds::alarm_kind::kMalformedSample, ports::kSupervisorStatus.topic(), 0, 0, "refused: " + c.message());
      return;
    }
    std::lock_guard<std::mutex> lock(mutex_);
    robot_state_ = st.state();
    changed_.notify_all();
  });
  for (const auto& cam : cell.cameras) {
    const int id = cam.id;
    declare_input(ports::kCameraFrame, id, [this, id](const PlainCameraFrame& f, const systems::Receipt&) {
      const auto w = static_cast<int>(f.width()), h = static_cast<int>(f.height());
      if (!f.well_formed()) {
        raise(dds::alarm_kind::kMalformedSample, ports::kCameraFrame.topic(id), static_cast<double>(f.pixel_count()),
              static_cast<double>(w) * h, "frame size does not match width x height (8-bit, unpadded)");
        return;
      }
      StampedFrame sf{static_cast<TimeNs>(f.capture_ns()),
                      cv::Mat(h, w, CV_8UC1, const_cast<unsigned char*>(f.pixels())).clone()};
      std::lock_guard<std::mutex> lock(mutex_);
      auto& q = frames_[id];
      q.push_back(std::move(sf));
      while (q.size() > kFramesKept) q.pop_front();
      changed_.notify_all();
    });
  }
  // Δc: one Alter per control period, a zero Alter when there is nothing to move (the
  // controller's liveliness lease on alter_command expects the stream)
  declare_periodic(
      "alter", control_period_, [this](TimeNs now) { tick(now); }, systems::EventPriority::kRealtime);
  declare_alarm(dds::alarm_kind::kMalformedSample);
}

void CellSession::tick(TimeNs now) {
  AlterCommand cmd;
  {
    std::lock_guard<std::mutex> lock(mutex_);
    if (!goal_) return;  // relative commands need the controller's goal first
    AlterDelta step;
    if (!steps_.empty()) {
      step = steps_.front();
      steps_.pop_front();
    }
    cmd.sequence_number(++sequence_);
    cmd.dx_m(step.translation.x());
    cmd.dy_m(step.translation.y());
    cmd.dz_m(step.translation.z());
    cmd.rx_rad(step.rx);
    cmd.ry_rad(step.ry);
    cmd.rz_rad(step.rz);
  }
  cmd.stamp_ns(static_cast<unsigned long long>(now));
  alter_.publish(cmd, now);
}

void CellSession::wait_ready(double timeout_s) {
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::duration<double>(timeout_s);
  std::unique_lock<std::mutex> lock(mutex_);
  const bool ok = changed_.wait_until(lock, deadline, [this] {
    if (states_.empty()) return false;
    for (const auto& cam : cell_.cameras)
      if (frames_[cam.id].empty()) return false;
    return true;
  });
  if (states_.empty())
    throw std::runtime_error("no joint state on " + ports::kJointState.topic() + " within " +
                             std::to_string(timeout_s) + " s: is the robot (controller) running on this domain?");
  if (!ok) {
    std::string missing;
    for (const auto& cam : cell_.cameras)
      if (frames_[cam.id].empty()) missing += " " + std::to_string(cam.id);
    std::cerr << "no frames within " << timeout_s << " s from camera(s)" << missing
              << ": they are left out (check that they run on this domain)\n";
  }
  goal_ = dds::to_vec3(states_.back().goal_position_m());
  // continue the controller's sequence so it counts no gap
  sequence_ = std::max<std::uint64_t>(sequence_, states_.back().last_alter_sequence());
  // the Alter stream starts now; the robot's supervisor runs once it has been fresh for a lease
  if (!changed_.wait_until(lock, deadline, [this] { return robot_state_ == "running"; }))
    throw std::runtime_error("the robot's supervisor is not running within " + std::to_string(timeout_s) +
                             " s (state '" + (robot_state_.empty() ? "unheard" : robot_state_) + "' on " +
                             ports::kSupervisorStatus.topic() + ")");
}

std::vector<int> CellSession::cameras_delivering() const {
  std::lock_guard<std::mutex> lock(mutex_);
  std::vector<int> ids;
  for (const auto& [id, q] : frames_)
    if (!q.empty()) ids.push_back(id);
  return ids;
}

Vec3 CellSession::goal() const {
  std::lock_guard<std::mutex> lock(mutex_);
  return goal_ ? *goal_ : Vec3::Zero();
}

std::vector<AlterDelta> CellSession::plan_move(const Joints& from, const Vec3& target, double speed_m_s) const {
  const double dc = ns_to_s(control_period_);
  // d: no axis may move more than the controller's largest step in one Alter
  const double per_step = std::min(speed_m_s * dc, cell_.robot.alter_max_step_m);
  const Rx130Kinematics kin(cell_.robot.geometry);
  const Pose goal{target, kin.forward(from).rotation};  // the orientation is kept
  // the tool's speed scales with the joint speed along the same path: plan, measure the
  // largest Alter, rescale (and once more, the blends do not scale exactly)
  double joint_speed = 0.5;  // rad/s, a first guess
  for (int attempt = 0; attempt < 6; ++attempt) {
    JointTrajectory trajectory(kin, from, kTransitionS, joint_speed);
    if (auto refused = trajectory.go_to(goal, 0.0))
      throw std::runtime_error("cannot move the tool to (" + std::to_string(target.x()) + ", " +
                               std::to_string(target.y()) + ", " + std::to_string(target.z()) + ") m: " + *refused);
    double end = 0;
    while (!trajectory.done(end)) end += dc;
    std::vector<AlterDelta> steps = alters_for(trajectory, 0.0, end, dc);
    double largest = 0, turn = 0;
    for (const auto& a : steps) {
      largest = std::max(largest, a.translation.cwiseAbs().maxCoeff());
      turn = std::max({turn, std::abs(a.rx), std::abs(a.ry), std::abs(a.rz)});
    }
    if (largest <= per_step * (1 + 1e-9) && turn <= AlterController::kMaxRotationStepRad) return steps;
    joint_speed *= 0.97 * std::min(per_step / std::max(largest, 1e-12),
                                   AlterController::kMaxRotationStepRad / std::max(turn, 1e-12));
  }
  throw std::runtime_error("no trajectory to (" + std::to_string(target.x()) + ", " + std::to_string(target.y()) +
                           ", " + std::to_string(target.z()) + ") m keeps every Alter within d");
}

void CellSession::move_to(const Vec3& target, double speed_m_s, double timeout_s) {
  std::uint64_t rejected_before = 0;
  Joints from;
  {
    std::lock_guard<std::mutex> lock(mutex_);
    if (!goal_) throw std::logic_error("CellSession::move_to before wait_ready");
    rejected_before = states_.empty() ? 0 : states_.back().alters_rejected();
    from = states_.back().position_rad();  // the arm stands still at its goal between moves
  }
  std::vector<AlterDelta> steps = plan_move(from, target, speed_m_s);
  {
    std::lock_guard<std::mutex> lock(mutex_);
    // the plan starts where the arm measured itself (within 0.05 mm of the commanded goal);
    // the last step takes up that difference, so the commanded goal lands on the target
    Vec3 sum = Vec3::Zero();
    for (const auto& a : steps) sum += a.translation;
    if (!steps.empty()) steps.back().translation += (target - *goal_) - sum;
    steps_.insert(steps_.end(), steps.begin(), steps.end());
    goal_ = target;
  }
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::duration<double>(timeout_s);
  std::unique_lock<std::mutex> lock(mutex_);
  const bool ok = changed_.wait_until(lock, deadline, [&] {
    if (!steps_.empty() || states_.size() < 2) return false;
    const auto& a = states_[states_.size() - 2];
    const auto& b = states_.back();
    if (b.alters_rejected() > rejected_before) return true;  // reported below
    const Vec3 pa = dds::to_vec3(a.tool_position_m()), pb = dds::to_vec3(b.tool_position_m());
    return (pb - target).norm() < kArrivedM && (pb - pa).norm() < kStillM &&
           (dds::to_vec3(b.goal_position_m()) - target).norm() < kArrivedM;
  });
  if (!states_.empty() && states_.back().alters_rejected() > rejected_before) {
    std::ostringstream s;
    s << "the controller refused " << states_.back().alters_rejected() - rejected_before << " Alter(s) on the way to ("
      << target.x() << ", " << target.y() << ", " << target.z()
      << ") m: out of reach or beyond a joint limit (its alter_rejected alarm says which)";
    steps_.clear();
    goal_ = dds::to_vec3(states_.back().goal_position_m());
    throw std::runtime_error(s.str());
  }
  if (!ok) {
    std::ostringstream s;
    s << "the arm did not arrive at (" << target.x() << ", " << target.y() << ", " << target.z() << ") m within "
      << timeout_s << " s";
    throw std::runtime_error(s.str());
  }
  settled_at_ = static_cast<TimeNs>(states_.back().stamp_ns());
}

void CellSession::set_lamp(const LampSchedule& lamp) {
  LampCommand cmd;
  cmd.stamp_ns(static_cast<unsigned long long>(now()));
  cmd.mode(lamp.mode == LampSchedule::Mode::kOff ? 0 : lamp.mode == LampSchedule::Mode::kOn ? 1 : 2);
  cmd.origin_ns(static_cast<unsigned long long>(lamp.origin));
  cmd.half_period_ns(static_cast<unsigned long long>(lamp.half_period));
  lamp_.publish(cmd);
}

std::vector<StampedFrame> CellSession::take_frames(int camera, TimeNs since) {
  std::lock_guard<std::mutex> lock(mutex_);
  std::vector<StampedFrame> out;
  auto& q = frames_[camera];
  while (!q.empty()) {
    if (q.front().capture >= since) out.push_back(std::move(q.front()));
    q.pop_front();
  }
  return out;
}

Joints CellSession::mean_joints(TimeNs since) const {
  std::lock_guard<std::mutex> lock(mutex_);
  Joints sum{};
  int n = 0;
  for (const auto& js : states_) {
    if (static_cast<TimeNs>(js.stamp_ns()) < since) continue;
    for (int i = 0; i < 6; ++i) sum[i] += js.position_rad()[i];
    ++n;
  }
  if (n == 0) {
    if (states_.empty()) throw std::runtime_error("no joint state received");
    return states_.back().position_rad();
  }
  for (auto& v : sum) v /= n;
  return sum;
}

}  // namespace manyeyes
