#pragma once
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "manyeyes/cell_config.hpp"
#include "manyeyes/dds/contracts.hpp"
#include "manyeyes/dds/conversions.hpp"
#include "manyeyes/scene_renderer.hpp"
#include "manyeyes/systems/ports.hpp"
#include "manyeyes/systems/system.hpp"
#include "manyeyes/worker_pool.hpp"

namespace manyeyes {

// The simulated camera array: synchronised cameras on the cube frame, each with its lens
// distortion, sensor noise and gain flicker. Every Δs (the camera_frame contract's period)
// each camera renders the cell as it is at the shared capture instant (objects from the
// simulation truth extrapolated to it, the robot from its latest joint state, the lamp from
// its schedule) and publishes the frame stamped with that instant on its own topic.
//   in:  joint_state, sim_truth, lamp
//   out: camera_frame (one topic per camera), camera_info (durable)
// Like a real camera driver it publishes the calibration it finds in the calibration
// directory (camera_<id>.yaml, from `manyeyes calibrate`), again whenever the file changes,
// never the simulator's truth; an uncalibrated camera publishes frames and no camera info.
// The cameras of a set are rendered concurrently (render.threads) and each frame is published
// as soon as it is drawn, so the last camera's capture-to-reception stays within Δs's budget.
class CameraArraySystem final : public systems::System {
 public:
  struct Options {
    std::vector<int> camera_ids;  // the cameras to simulate (empty: all of the config)
    std::string calibration_dir;  // empty: publish no camera info (an experiment's cameras)
    // Renderers shared with other runs (an experiment's): drawn with the const, thread-safe
    // render_full. Empty: the system builds its own and renders incrementally.
    std::vector<const SceneRenderer*> shared_renderers;
    std::uint64_t noise_seed = 0;  // added to each frame's noise index (an experiment's run seed)
  };
  // frame_period: Δs, the camera_frame contract's period.
  CameraArraySystem(const CellConfig& cell, TimeNs frame_period, const Options& options);
  nlohmann::json report() const override;

 private:
  struct Camera {
    int id = 0;
    std::unique_ptr<SceneRenderer> own;
    const SceneRenderer* renderer = nullptr;
    std::optional<systems::Output<PlainCameraFrame>> frames;
    std::optional<systems::Output<CameraInfo>> info;
    std::unique_ptr<dds::CalibrationPublisher> calibration;
    std::optional<CameraInfo> initial;  // found at construction, published at the first capture
    // rendered into when the writer lends no loan (a reader in this process or across the
    // network): the writer serializes it, its one copy
    std::unique_ptr<PlainCameraFrame> frame;
    cv::Size size;
  };
  void capture(TimeNs t);
  void attach_calibration(std::size_t k, const std::string& dir, const CameraPlacement& placement);
  Rx130Kinematics kinematics_;
  std::vector<Camera> cameras_;
  std::optional<JointState> joints_;
  std::optional<SimTruth> truth_;
  LampSchedule lamp_;
  std::vector<ObjectSpec> object_specs_;
  std::unique_ptr<WorkerPool> pool_;  // render.threads: the cameras of a set render concurrently
  TimeNs period_;
  std::uint64_t noise_seed_;
  long frames_ = 0, lamp_lit_frames_ = 0;
};

// The lamp command as a schedule (mode 0 off, 1 on, 2 blinking); throws std::invalid_argument
// for an unknown mode or a blinking command without a half period.
LampSchedule to_lamp_schedule(const LampCommand& cmd);

}  // namespace manyeyes
