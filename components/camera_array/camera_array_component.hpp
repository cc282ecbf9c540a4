#pragma once
#include <mutex>
#include <optional>

#include "CameraFramePubSubTypes.h"
#include "CameraInfoPubSubTypes.h"
#include "JointStatePubSubTypes.h"
#include "LampCommandPubSubTypes.h"
#include "SimTruthPubSubTypes.h"
#include "manyeyes/dds/component.hpp"
#include "manyeyes/dds/conversions.hpp"
#include "manyeyes/scene_renderer.hpp"
#include "manyeyes/worker_pool.hpp"

namespace manyeyes {

// The simulated camera array: synchronised cameras on the cube frame, each with its lens
// distortion, sensor noise and gain flicker. Every Δs (the camera_frame contract's period)
// each camera renders the cell as it is at the shared capture instant (objects from the
// simulation truth, the robot from its joint state, the lamp from its schedule) and publishes
// the frame stamped with that instant on its own topic.
//   in:  joint_state, sim_truth, lamp
//   out: camera_frame (one topic per camera), camera_info (durable)
// Like a real camera driver it publishes the calibration it finds in the calibration
// directory (camera_<id>.yaml, from `manyeyes calibrate`), again whenever the file changes,
// never the simulator's truth; an uncalibrated camera publishes frames and no camera info.
// The cameras of a set are rendered concurrently (render.threads) and each frame is written
// as soon as it is drawn, so the last camera's capture-to-reception stays within Δs's budget.
class CameraArrayComponent final : public dds::Component {
 public:
  CameraArrayComponent(dds::Node& node, const dds::RunContext& run);
  nlohmann::json report() const override;

 private:
  struct Camera {
    int id;
    std::unique_ptr<SceneRenderer> renderer;
    dds::Writer<CameraFrame>* frames;
    std::unique_ptr<dds::CalibrationPublisher> calibration;
    CameraFrame frame;  // rendered into in place: no copy between the renderer and the writer
  };
  void capture(TimeNs t);
  dds::Node& node_;
  Rx130Kinematics kinematics_;
  std::vector<Camera> cameras_;
  mutable std::mutex mutex_;
  std::optional<JointState> joints_;
  std::optional<SimTruth> truth_;
  LampSchedule lamp_;
  std::vector<ObjectSpec> object_specs_;
  WorkerPool pool_;  // render.threads: the cameras of a set render concurrently
  TimeNs period_;
  long frames_ = 0;
  long lamp_lit_frames_ = 0;
};

// The lamp command as a schedule (mode 0 off, 1 on, 2 blinking); throws std::invalid_argument
// for an unknown mode or a blinking command without a half period.
LampSchedule to_lamp_schedule(const LampCommand& cmd);

}  // namespace manyeyes
