#include "camera_array_system.hpp"

#include "manyeyes/sample_check.hpp"

#include <algorithm>
#include <iostream>
#include <stdexcept>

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

CameraArraySystem::CameraArraySystem(const CellConfig& cell, TimeNs frame_period, const Options& options)
    : System("cameras"),
      kinematics_(cell.robot.geometry),
      object_specs_(cell.objects),
      period_(frame_period),
      noise_seed_(options.noise_seed) {
  const auto& ids = options.camera_ids;
  for (const auto& placement : cell.cameras) {
    const int id = placement.id;
    if (!ids.empty() && std::find(ids.begin(), ids.end(), id) == ids.end()) continue;
    if (!placement.placed) continue;  // a real camera: nothing to render
    Camera c;
    c.id = id;
    if (options.shared_renderers.empty()) {
      // the simulator renders with the truth
      c.own = std::make_unique<SceneRenderer>(cell.true_model(id), cell.render.noise_sigma, cell.render.gain_flicker,
                                              cell.render.seed * 101 + id, cell.table_height_m);
      c.renderer = c.own.get();
    } else {
      const std::size_t k = cameras_.size();
      if (k >= options.shared_renderers.size())
        throw std::invalid_argument("camera array: " + std::to_string(options.shared_renderers.size()) +
                                    " shared renderers for more simulated cameras");
      c.renderer = options.shared_renderers[k];
    }
    c.frames.emplace(declare_output(ports::kCameraFrame, id));
    c.size = c.renderer->background().size();
    if (static_cast<std::size_t>(c.size.area()) > PlainCameraFrame::kMaxPixels)
      throw std::invalid_argument("camera " + std::to_string(id) + ": " + std::to_string(c.size.width) + "x" +
                                  std::to_string(c.size.height) + " pixels, more than the CameraFrame type's " +
                                  std::to_string(PlainCameraFrame::kMaxPixels));
    c.frame.reset(new PlainCameraFrame);  // not value-initialised: 1.3 MB
    cameras_.push_back(std::move(c));
    if (!options.calibration_dir.empty()) attach_calibration(cameras_.size() - 1, options.calibration_dir, placement);
  }
  if (cameras_.empty()) throw std::runtime_error("camera array: none of the requested cameras is in the cell config");
  pool_ = std::make_unique<WorkerPool>(options.shared_renderers.empty() ? cell.render.threads : 1);
  // the newest joint state and truth at each capture: latest, so the robot's SCHED_FIFO
  // joint-state tick, which delivers to this reader in its own thread, never waits for a capture
  // (the simulated scene: what is not finite is not drawn, the last good state stays)
  declare_input(
      ports::kJointState, 0,
      [this](const JointState& js, const systems::Receipt&) {
        SampleCheck c("JointState");
        c.finite("position_rad", js.position_rad().data(), 6);
        if (!c.ok()) {
          raise(dds::alarm_kind::kMalformedSample, ports::kJointState.topic(), 0, 0, "not rendered: " + c.message());
          return;
        }
        joints_ = js;
      },
      systems::Delivery::latest());
  declare_input(
      ports::kSimTruth, 0,
      [this](const SimTruth& t, const systems::Receipt&) {
        SampleCheck c("SimTruth");
        for (std::size_t i = 0; i < t.objects().size() && c.ok(); ++i) {
          const auto& o = t.objects()[i];
          const std::string at = "objects[" + std::to_string(i) + "].";
          c.finite(at + "position_m", o.position_m().data(), 3).range(at + "radius_m", o.radius_m(), 0, 10, " m")
              .range(at + "height_m", o.height_m(), 0, 10, " m");
        }
        if (!c.ok()) {
          raise(dds::alarm_kind::kMalformedSample, ports::kSimTruth.topic(), 0, 0, "not rendered: " + c.message());
          return;
        }
        truth_ = t;
      },
      systems::Delivery::latest());
  declare_input(ports::kLamp, 0, [this](const LampCommand& cmd, const systems::Receipt&) {
    try {
      lamp_ = to_lamp_schedule(cmd);
    } catch (const std::invalid_argument& e) {
      raise(dds::alarm_kind::kMalformedSample, ports::kLamp.topic(), static_cast<double>(cmd.mode()), 2, e.what());
    }
  });
  declare_periodic("capture", period_, [this](TimeNs t) { capture(t); });  // Δs
  if (!options.calibration_dir.empty())
    declare_periodic("calibration", dds::CalibrationPublisher::kPollPeriod, [this](TimeNs t) {
      for (auto& c : cameras_) c.calibration->poll(t);
    });
  declare_alarm(dds::alarm_kind::kCalibrationUnreadable);
  declare_alarm(dds::alarm_kind::kMalformedSample);
}

// The camera's calibration file as its camera info (a driver's): found now, published at the
// first capture; a later change, when it is noticed. Callbacks look the camera up by index,
// as cameras_ may move while it is filled.
void CameraArraySystem::attach_calibration(std::size_t k, const std::string& dir, const CameraPlacement& placement) {
  Camera& c = cameras_[k];
  c.info.emplace(declare_output(ports::kCameraInfo, c.id));
  const std::string topic = ports::kCameraInfo.topic(c.id);
  c.calibration = std::make_unique<dds::CalibrationPublisher>(
      dir, c.id, placement.intrinsics.width, placement.intrinsics.height,
      [this, k](CameraInfo& ci) {
        if (attached())
          cameras_[k].info->publish(ci);
        else
          cameras_[k].initial = ci;  // the start-up poll: published at the first capture
      },
      [this, topic](const std::string& why) { raise(dds::alarm_kind::kCalibrationUnreadable, topic, 0, 0, why); });
  // the start-up poll: a corrupt calibration file fails the start, as a driver's would
  c.calibration->poll(0);
  if (c.calibration->source().empty())
    std::cerr << "camera " << c.id << ": no calibration in " << dir
              << " (run `manyeyes calibrate`): frames without camera info\n";
}

void CameraArraySystem::capture(TimeNs t) {
  for (auto& c : cameras_)
    if (c.initial) {
      c.initial->stamp_ns(static_cast<unsigned long long>(t));
      c.info->publish(*c.initial);
      c.initial.reset();
    }
  std::optional<LinkCylinders> robot;
  std::vector<ObjectState> objects;
  // the lamp's stalk is out whenever the lamp is not switched off
  if (joints_) robot = kinematics_.links(joints_->position_rad(), lamp_.mode != LampSchedule::Mode::kOff);
  const bool lit = lamp_.lit(t);
  if (truth_) {
    const double dt = ns_to_s(t - static_cast<TimeNs>(truth_->stamp_ns()));
    for (const auto& o : truth_->objects()) {
      // extrapolate the truth to the capture instant
      ObjectState s;
      s.id = static_cast<int>(o.id());
      s.position = dds::to_vec3(o.position_m()) + dt * dds::to_vec3(o.velocity_m_s());
      s.velocity = dds::to_vec3(o.velocity_m_s());
      s.radius_m = o.radius_m();
      s.height_m = o.height_m();
      s.brightness = o.id() < object_specs_.size() ? object_specs_[o.id()].brightness : 30.0;
      objects.push_back(s);
    }
  }
  const Scene scene = workcell_scene(robot ? &*robot : nullptr, lit, objects);
  const auto index = static_cast<std::uint64_t>(t / period_);
  pool_->run(cameras_.size(), [&](std::size_t k) {
    Camera& c = cameras_[k];
    // rendered straight into the writer's loan when it lends one (every reader on this host,
    // by data-sharing): no copy of the pixels between the renderer and the occupancy builder
    auto frame = c.frames->lend(*c.frame);
    frame->camera_id(static_cast<std::uint32_t>(c.id));
    frame->width(static_cast<std::uint32_t>(c.size.width));
    frame->height(static_cast<std::uint32_t>(c.size.height));
    frame->step(static_cast<std::uint32_t>(c.size.width));
    frame->pixel_count(static_cast<std::size_t>(c.size.area()));
    cv::Mat image(c.size, CV_8UC1, frame->pixels());
    const std::uint64_t noise = noise_seed_ + index * 64 + static_cast<std::uint64_t>(c.id);
    if (c.own)
      c.own->render(scene, noise, image);
    else
      c.renderer->render_full(scene, noise, image);
    frame->frame_index(index);
    frame->capture_ns(static_cast<std::uint64_t>(t));
    c.frames->publish(frame, t);  // source timestamp = capture stamp
  });
  ++frames_;
  lamp_lit_frames_ += lit;
}

nlohmann::json CameraArraySystem::report() const {
  nlohmann::json cams = nlohmann::json::array();
  for (const auto& c : cameras_)
    cams.push_back(
        {{"id", c.id},
         {"camera_info", !c.calibration || c.calibration->source().empty() ? nlohmann::json(nullptr)
                                                                           : nlohmann::json(c.calibration->source())}});
  return {{"cameras", cams}, {"frame_sets", frames_}, {"lamp_lit_frame_sets", lamp_lit_frames_}};
}

}  // namespace manyeyes
