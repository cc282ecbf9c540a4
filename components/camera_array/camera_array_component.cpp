#include "camera_array_component.hpp"

#include <iostream>
#include <stdexcept>

#include "manyeyes/dds/conversions.hpp"
#include "manyeyes/dds/topics.hpp"

namespace manyeyes {

LampSchedule to_lamp_schedule(const LampCommand& cmd) {
  LampSchedule s;
  switch (cmd.mode()) {
    case 0:
      s.mode = LampSchedule::Mode::kOff;
      break;
    case 1:
      s.mode = LampSchedule::Mode::kOn;
      break;
    case 2:
      s.mode = LampSchedule::Mode::kBlink;
      if (cmd.half_period_ns() == 0) throw std::invalid_argument("blinking lamp command with half_period_ns = 0");
      break;
    default:
      throw std::invalid_argument("lamp command mode " + std::to_string(cmd.mode()) + " (0 off, 1 on, 2 blink)");
  }
  s.origin = static_cast<TimeNs>(cmd.origin_ns());
  s.half_period = static_cast<TimeNs>(cmd.half_period_ns());
  return s;
}

CameraArrayComponent::CameraArrayComponent(dds::Node& node, const dds::RunContext& run)
    : node_(node),
      kinematics_(run.cell.robot.geometry),
      object_specs_(run.cell.objects),
      pool_(run.cell.render.threads),
      period_(node.contract("camera_frame").period()) {
  for (const auto& placement : run.cell.cameras) {
    const int id = placement.id;
    if (!run.camera_ids.empty() && std::find(run.camera_ids.begin(), run.camera_ids.end(), id) == run.camera_ids.end())
      continue;
    const CameraModel truth = run.cell.true_model(id);  // the simulator renders with the truth
    Camera c{id,
             std::make_unique<SceneRenderer>(truth, run.cell.render.noise_sigma, run.cell.render.gain_flicker,
                                             run.cell.render.seed * 101 + id, run.cell.table_height_m),
             &node.writer<CameraFramePubSubType>(dds::topics::camera_frame(id), "camera_frame"),
             nullptr,
             {}};
    c.frame.camera_id(static_cast<uint32_t>(id));
    const cv::Size size = c.renderer->background().size();
    c.frame.width(static_cast<uint32_t>(size.width));
    c.frame.height(static_cast<uint32_t>(size.height));
    c.frame.step(static_cast<uint32_t>(size.width));
    c.frame.pixels().resize(static_cast<std::size_t>(size.area()));
    auto* info_writer = &node.writer<CameraInfoPubSubType>(dds::topics::camera_info(id), "camera_info");
    c.calibration = std::make_unique<dds::CalibrationPublisher>(
        run.calibration_dir, id, placement.intrinsics.width, placement.intrinsics.height,
        [info_writer](CameraInfo& info) { info_writer->write(info); },
        [this, id](const std::string& why) {
          node_.raise(dds::alarm_kind::kCalibrationUnreadable, dds::topics::camera_info(id), 0, 0, why);
        });
    c.calibration->poll(node.clock().now());
    if (c.calibration->source().empty())
      std::cerr << "camera " << id << ": no calibration in " << run.calibration_dir
                << " (run `manyeyes calibrate`): frames without camera info\n";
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
  node.reader<LampCommandPubSubType>(dds::topics::lamp(), "lamp", [this](LampCommand& cmd, const dds::SampleMeta&) {
    try {
      const LampSchedule s = to_lamp_schedule(cmd);
      std::lock_guard<std::mutex> lock(mutex_);
      lamp_ = s;
    } catch (const std::invalid_argument& e) {
      node_.raise(dds::alarm_kind::kMalformedSample, dds::topics::lamp(), static_cast<double>(cmd.mode()), 2, e.what());
    }
  });
  node.every("capture", period_, [this](TimeNs t) { capture(t); });
  node.every("calibration", dds::CalibrationPublisher::kPollPeriod, [this](TimeNs t) {
    for (auto& c : cameras_) c.calibration->poll(t);
  });
}

void CameraArrayComponent::capture(TimeNs t) {
  std::optional<LinkCylinders> robot;
  std::vector<ObjectState> objects;
  bool lit = false;
  {
    std::lock_guard<std::mutex> lock(mutex_);
    // the lamp's stalk is out whenever the lamp is not switched off
    if (joints_) robot = kinematics_.links(joints_->position_rad(), lamp_.mode != LampSchedule::Mode::kOff);
    lit = lamp_.lit(t);
    if (truth_) {
      const double dt = ns_to_s(t - static_cast<TimeNs>(truth_->stamp_ns()));
      for (const auto& o : truth_->objects()) {
        // extrapolate the truth to the capture instant
        ObjectState s;
        s.id = static_cast<int>(o.id());
        s.position = dds::to_vec3(o.position_m()) + dt * dds::to_vec3(o.velocity_m_s());
        s.radius_m = o.radius_m();
        s.height_m = o.height_m();
        s.brightness = o.id() < object_specs_.size() ? object_specs_[o.id()].brightness : 30.0;
        objects.push_back(s);
      }
    }
  }
  const Scene scene = workcell_scene(robot ? &*robot : nullptr, lit, objects);
  const auto index = static_cast<std::uint64_t>(t / period_);
  pool_.run(cameras_.size(), [&](std::size_t k) {
    Camera& c = cameras_[k];
    cv::Mat image(static_cast<int>(c.frame.height()), static_cast<int>(c.frame.width()), CV_8UC1,
                  c.frame.pixels().data());
    c.renderer->render(scene, index * 64 + static_cast<std::uint64_t>(c.id), image);
    c.frame.frame_index(index);
    c.frame.capture_ns(static_cast<unsigned long long>(t));
    c.frames->write(c.frame, t);  // source timestamp = capture stamp
  });
  ++frames_;
  lamp_lit_frames_ += lit;
}

nlohmann::json CameraArrayComponent::report() const {
  nlohmann::json cams = nlohmann::json::array();
  for (const auto& c : cameras_)
    cams.push_back({{"id", c.id},
                    {"camera_info", c.calibration->source().empty() ? nlohmann::json(nullptr)
                                                                    : nlohmann::json(c.calibration->source())}});
  return {{"cameras", cams}, {"frame_sets", frames_}, {"lamp_lit_frame_sets", lamp_lit_frames_}};
}

}  // namespace manyeyes
