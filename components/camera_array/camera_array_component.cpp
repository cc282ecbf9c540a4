#include "camera_array_component.hpp"

#include <filesystem>

#include <opencv2/imgcodecs.hpp>

#include "manyeyes/dds/conversions.hpp"
#include "manyeyes/dds/topics.hpp"

namespace manyeyes {

CameraArrayComponent::CameraArrayComponent(dds::Node& node, const dds::RunContext& run)
    : node_(node),
      kinematics_(run.cell.robot.geometry),
      object_specs_(run.cell.objects),
      period_(node.contract("camera_frame").period()) {
  const auto models = run.cell.camera_models();
  std::filesystem::create_directories(run.run_dir);
  for (std::size_t i = 0; i < run.cell.cameras.size(); ++i) {
    const int id = run.cell.cameras[i].id;
    if (!run.camera_ids.empty() && std::find(run.camera_ids.begin(), run.camera_ids.end(), id) == run.camera_ids.end())
      continue;
    Camera c{id, models[i],
             std::make_unique<SceneRenderer>(models[i], run.cell.render.noise_sigma, run.cell.render.seed * 101 + id,
                                             run.cell.table_height_m),
             &node.writer<CameraFramePubSubType>(dds::topics::camera_frame(id), "camera_frame"),
             &node.writer<CameraInfoPubSubType>(dds::topics::camera_info(id), "camera_info")};
    // written atomically: a reader in another process never sees half a file
    const std::string path = run.run_dir + "/background_" + std::to_string(id) + ".png";
    cv::imwrite(path + ".tmp.png", c.renderer->background());
    std::filesystem::rename(path + ".tmp.png", path);
    CameraInfo info = dds::to_camera_info(id, c.model, "simulation-truth", node.clock().now());
    c.info->write(info);
    cameras_.push_back(std::move(c));
  }
  if (cameras_.empty()) throw std::runtime_error("camera array: none of the requested cameras is in the cell config");
  node.reader<JointStatePubSubType>(dds::topics::joint_state(), "joint_state",
                                    [this](JointState& js, const dds::SampleMeta&) {
                                      std::lock_guard<std::mutex> lock(mutex_);
                                      joints_ = js;
                                    });
  node.reader<SimTruthPubSubType>(dds::topics::sim_truth(), "sim_truth", [this](SimTruth& t, const dds::SampleMeta&) {
    std::lock_guard<std::mutex> lock(mutex_);
    truth_ = t;
  });
  node.every("capture", period_, [this](TimeNs t) { capture(t); });
}

void CameraArrayComponent::capture(TimeNs t) {
  std::vector<ShadedCylinder> shapes;
  {
    std::lock_guard<std::mutex> lock(mutex_);
    if (joints_) {
      const auto links = kinematics_.links(joints_->position_rad());
      for (std::size_t i = 0; i < links.links.size(); ++i)
        shapes.push_back({links.links[i], static_cast<std::uint8_t>(i == 5 ? 200 : 230)});
    }
    if (truth_) {
      const double dt = ns_to_s(t - static_cast<TimeNs>(truth_->stamp_ns()));
      for (const auto& o : truth_->objects()) {
        // extrapolate the truth to the capture instant
        const Vec3 p = dds::to_vec3(o.position_m()) + dt * dds::to_vec3(o.velocity_m_s());
        const double grey = o.id() < object_specs_.size() ? object_specs_[o.id()].brightness : 30.0;
        shapes.push_back({{p, p + Vec3(0, 0, o.height_m()), o.radius_m()}, static_cast<std::uint8_t>(grey)});
      }
    }
  }
  const auto index = static_cast<std::uint64_t>(t / period_);
  for (auto& c : cameras_) {
    c.renderer->render(shapes, index * 64 + static_cast<std::uint64_t>(c.id), image_);
    frame_.camera_id(static_cast<uint32_t>(c.id));
    frame_.frame_index(index);
    frame_.capture_ns(static_cast<unsigned long long>(t));
    frame_.width(static_cast<uint32_t>(image_.cols));
    frame_.height(static_cast<uint32_t>(image_.rows));
    frame_.step(static_cast<uint32_t>(image_.cols));
    frame_.pixels().assign(image_.datastart, image_.dataend);
    c.frames->write(frame_, t);  // source timestamp = capture stamp
  }
  ++frames_;
}

nlohmann::json CameraArrayComponent::report() const {
  nlohmann::json ids = nlohmann::json::array();
  for (const auto& c : cameras_) ids.push_back(c.id);
  return {{"cameras", ids}, {"frame_sets", frames_}};
}

}  // namespace manyeyes
