#pragma once
#include <mutex>
#include <optional>

#include "CameraFramePubSubTypes.h"
#include "CameraInfoPubSubTypes.h"
#include "JointStatePubSubTypes.h"
#include "SimTruthPubSubTypes.h"
#include "manyeyes/dds/component.hpp"
#include "manyeyes/scene_renderer.hpp"

namespace manyeyes {

// The simulated camera array: synchronised pinhole cameras on the cube frame. Every Δs (the
// camera_frame contract's period) each camera renders the cell as it is at the shared capture
// instant (objects from the simulation truth, the robot from its joint state) and publishes
// the frame stamped with that instant on its own topic.
//   in:  joint_state, sim_truth
//   out: camera_frame (one topic per camera), camera_info (durable)
// It also writes each camera's empty-cell background (background_<id>.png) to the run
// directory, the stand-in for the background collage.
class CameraArrayComponent final : public dds::Component {
 public:
  CameraArrayComponent(dds::Node& node, const dds::RunContext& run);
  nlohmann::json report() const override;

 private:
  struct Camera {
    int id;
    CameraModel model;
    std::unique_ptr<SceneRenderer> renderer;
    dds::Writer<CameraFrame>* frames;
    dds::Writer<CameraInfo>* info;
  };
  void capture(TimeNs t);
  dds::Node& node_;
  Rx130Kinematics kinematics_;
  std::vector<Camera> cameras_;
  mutable std::mutex mutex_;
  std::optional<JointState> joints_;
  std::optional<SimTruth> truth_;
  std::vector<ObjectSpec> object_specs_;
  CameraFrame frame_;
  cv::Mat image_;
  TimeNs period_;
  long frames_ = 0;
};

}  // namespace manyeyes
