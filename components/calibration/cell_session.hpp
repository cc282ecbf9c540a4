#pragma once
// What `manyeyes calibrate` and `manyeyes collage` share: a session on the cell's topics that
// drives the robot through Alter (relative steps every Δc, zero Alters while holding), waits
// until it stands still, and takes the frames captured after that.
//   in:  joint_state, camera_frame of every camera of the cell config
//   out: alter_command, lamp
#include <condition_variable>
#include <deque>
#include <map>
#include <mutex>
#include <optional>

#include <opencv2/core.hpp>

#include "manyeyes/cell_config.hpp"
#include "manyeyes/dds/contracts.hpp"
#include "manyeyes/systems/ports.hpp"
#include "manyeyes/systems/system.hpp"
#include "manyeyes/trajectory.hpp"
#include "manyeyes/world_model.hpp"

namespace manyeyes {

struct StampedFrame {
  TimeNs capture = 0;
  cv::Mat image;
};

// A system (run by the DDS executor) with a blocking API for the procedure's own thread: its
// handlers and the API share the session's lock.
class CellSession final : public systems::System {
 public:
  // `name`: the system's (and participant's) name, the procedure's.
  CellSession(const CellConfig& cell, const dds::ContractSet& contracts, const std::string& name);

  // Waits for the robot's first joint state (the goal Alters are relative to) and a frame of
  // every camera; throws std::runtime_error naming what did not arrive.
  void wait_ready(double timeout_s);
  std::vector<int> cameras_delivering() const;

  // Moves the tool point to `target` (orientation kept) on a joint-space trajectory with
  // Paul's transition polynomials (smooth start and stop), streamed as one Alter per Δc (the
  // Cartesian difference of consecutive points, rotation in the Alter order), with the joint
  // speed chosen so the tool moves at most `speed_m_s` and no Alter exceeds d; then waits
  // until the arm has stopped there. Throws std::runtime_error when the target is out of
  // reach, the controller refuses a step or the arm does not arrive within timeout_s.
  void move_to(const Vec3& target, double speed_m_s, double timeout_s = 30);
  Vec3 goal() const;

  void set_lamp(const LampSchedule& lamp);

  // Frames of `camera` captured at or after `since`, oldest first (taken out of the buffer).
  std::vector<StampedFrame> take_frames(int camera, TimeNs since);
  // The mean measured joints over the states stamped at or after `since`.
  Joints mean_joints(TimeNs since) const;
  using System::now;

  // When the arm was last seen standing still at the goal (move_to's return).
  TimeNs settled_at() const { return settled_at_; }

 private:
  void tick(TimeNs now);
  std::vector<AlterDelta> plan_move(const Joints& from, const Vec3& target, double speed_m_s) const;
  const CellConfig& cell_;
  TimeNs control_period_;  // Δc
  TimeNs joint_lease_, status_lease_, clock_tolerance_;  // the joint_state and supervisor_status deadlines
  systems::Output<AlterCommand> alter_;
  systems::Output<LampCommand> lamp_;
  mutable std::mutex mutex_;
  std::condition_variable changed_;
  std::deque<JointState> states_;
  std::string robot_state_;  // the robot's supervisor (supervisor_status), "" before it is heard
  std::map<int, std::deque<StampedFrame>> frames_;
  std::deque<AlterDelta> steps_;
  std::optional<Vec3> goal_;  // the controller's goal as we commanded it
  std::uint64_t sequence_ = 0;
  TimeNs settled_at_ = 0;
};

}  // namespace manyeyes
