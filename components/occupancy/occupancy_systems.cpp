#include "occupancy_systems.hpp"

#include "manyeyes/sample_check.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <iterator>
#include <sstream>

#include "manyeyes/dds/conversions.hpp"
#include "manyeyes/errors.hpp"
#include "manyeyes/json_out.hpp"

namespace manyeyes {

namespace {
double ms_since(std::chrono::steady_clock::time_point t0) {
  return std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
}
}  // namespace

nlohmann::json AssemblerReport::to_json() const {
  nlohmann::json cams = nlohmann::json::array();
  for (const auto& c : cameras)
    cams.push_back({{"id", c.id},
                    {"configured", c.configured},
                    {"camera_info", c.camera_info.empty() ? nlohmann::json(nullptr) : nlohmann::json(c.camera_info)},
                    {"frames_uncalibrated", c.frames_uncalibrated},
                    {"frames_refused_duplicate", c.frames_refused_duplicate},
                    {"owner_changes", c.owner_changes},
                    {"join_ms", c.first_fused ? nlohmann::json(c.join_ms()) : nlohmann::json(nullptr)}});
  return {{"cameras", cams},
          {"max_cameras", max_cameras},
          {"frame_sets_released", frame_sets_released},
          {"frame_sets_incomplete", frame_sets_incomplete},
          {"frame_sets_dropped", frame_sets_dropped},
          {"frames_malformed", frames_malformed},
          {"joint_states_malformed", joint_states_malformed},
          {"frames_copied", frames_copied},
          {"cameras_joined", cameras_joined},
          {"cameras_dropped", cameras_dropped},
          {"cameras_refused", cameras_refused},
          {"robot_pose_unknown", robot_pose_unknown},
          {"capture_to_reception", duration_summary(capture_to_reception)},
          {"capture_to_set_released", duration_summary(capture_to_set_released)}};
}

// ---- the frame-set assembler ---------------------------------------------------------------

AssemblerTiming AssemblerTiming::from(const dds::ContractSet& contracts) {
  return {contracts.role(manyeyes::ports::kCameraFrame.role).period(),
          contracts.role(manyeyes::ports::kJointState.role).writer.deadline_ms,
          ms_to_ns(contracts.clock_tolerance_ms()),
          ms_to_ns(contracts.role(manyeyes::ports::kTrackedObject.role).reader.lease_ms)};
}

CarverTiming CarverTiming::from(const dds::ContractSet& contracts) {
  return {contracts.role(manyeyes::ports::kObjectDetections.role).reader.latency_budget_ms,
          contracts.role(manyeyes::ports::kOccupancyMap.role).period()};
}

FrameSetAssembler::FrameSetAssembler(const CellConfig& cell, const AssemblerTiming& timing)
    : System("occupancy"),
      max_cameras_(cell.occupancy.max_cameras),
      min_cameras_(cell.occupancy.min_cameras),
      frame_period_(timing.frame_period),
      clock_tolerance_(timing.clock_tolerance),
      frame_max_age_(timing.frame_max_age),
      joint_state_deadline_ms_(timing.joint_state_deadline_ms),
      out_(declare_output(ports::kFrameSet)) {
  report_.max_cameras = max_cameras_;
  std::vector<int> known;
  for (const auto& c : cell.cameras) {
    known.push_back(c.id);
    camera(c.id, true);
  }
  declare_input_family(
      manyeyes::ports::kCameraFrame, known, [this](int id) { return admit(id); },
      [this](int id, const PlainCameraFrame& f, const systems::Receipt& r) { on_frame(id, f, r); });
  // latest: the robot's SCHED_FIFO joint-state write runs this reader on its own thread in one
  // process, and must never wait for the assembler's lock while it copies a frame into a set; a
  // joint state superseded meanwhile is counted (inputs_superseded), the next one kept
  declare_input(
      manyeyes::ports::kJointState, 0,
      [this](const JointState& js, const systems::Receipt& r) { on_joint_state(js, r.reception); },
      systems::Delivery::latest());
  declare_input(ports::kCameraReady, 0, [this](const CameraReady& r, const systems::Receipt&) {
    Camera& c = camera(r.camera_id);
    if (c.slot && *c.slot != r.slot) slot_camera_[*c.slot] = -1;
    c.slot = r.slot;
    if (slot_camera_.size() <= r.slot) slot_camera_.resize(r.slot + 1, -1);
    slot_camera_[r.slot] = r.camera_id;
    c.calibrated = true;
    report_.cameras[c.report].camera_info = r.source;
  });
  for (auto k : {dds::alarm_kind::kMalformedSample, dds::alarm_kind::kCameraUncalibrated,
                 dds::alarm_kind::kCameraDropped, dds::alarm_kind::kFrameSetDropped, dds::alarm_kind::kRobotPoseUnknown,
                 dds::alarm_kind::kCameraRefused, dds::alarm_kind::kDuplicateCamera})
    declare_alarm(k);
}

void FrameSetAssembler::on_clock_step(TimeNs step, TimeNs) {
  // the captures move with the step; a frame_index may be the capture's place on the frame
  // grid (the simulated cameras'), so a camera's next index is not compared with its last
  for (auto& [id, c] : cameras_) {
    if (c.last_frame) c.last_frame += step;
    if (c.owner_last) c.owner_last += step;
    c.index_known = false;
  }
  // the sets still open were begun on the other side of the step: their indices are not the
  // new frames' (dropped, counted and alarmed)
  if (!pending_.empty()) {
    report_.frame_sets_dropped += static_cast<long>(pending_.size());
    raise(dds::alarm_kind::kFrameSetDropped, manyeyes::ports::kObjectDetections.topic(),
          static_cast<double>(pending_.size()), 0,
          std::to_string(pending_.size()) + " frame set(s) still open when the clock stepped " +
              std::to_string(ns_to_ms(step)) + " ms: dropped");
    pending_.clear();
  }
  for (auto& js : joints_) js.stamp_ns(static_cast<unsigned long long>(static_cast<TimeNs>(js.stamp_ns()) + step));
}

void FrameSetAssembler::on_joint_state(const JointState& js, TimeNs reception) {
  // the arm is masked out of the map and the field at the joints of the state nearest each
  // capture: one not finite, ahead of the clock or out of order would mask the wrong place
  SampleCheck c("JointState");
  c.stamp("stamp_ns", static_cast<TimeNs>(js.stamp_ns()), reception, clock_tolerance_,
          frame_max_age_ + ms_to_ns(joint_state_deadline_ms_))  // as old as a capture it may mask
      .finite("position_rad", js.position_rad().data(), 6);
  c.that(joints_.empty() || js.stamp_ns() > joints_.back().stamp_ns(), "stamp_ns", [&] {
    return "stamp_ns = " + std::to_string(js.stamp_ns()) + " repeats or goes back (the last was " +
           std::to_string(joints_.back().stamp_ns()) + ")";
  });
  if (!c.ok()) {
    ++report_.joint_states_malformed;
    raise(dds::alarm_kind::kMalformedSample, manyeyes::ports::kJointState.topic(), 0, 0, "refused: " + c.message());
    return;
  }
  joints_.push_back(js);
  while (joints_.size() > 32) joints_.pop_front();
}

FrameSetAssembler::Camera& FrameSetAssembler::camera(int camera_id, bool configured) {
  auto [it, added] = cameras_.try_emplace(camera_id);
  if (added) {
    it->second.id = camera_id;
    it->second.report = report_.cameras.size();
    AssemblerReport::Camera rc;
    rc.id = camera_id;
    rc.configured = configured;
    report_.cameras.push_back(rc);
  }
  return it->second;
}

bool FrameSetAssembler::admit(int camera_id) {
  if (cameras_.count(camera_id)) return true;
  if (static_cast<int>(cameras_.size()) >= max_cameras_) {
    ++report_.cameras_refused;
    raise(dds::alarm_kind::kCameraRefused, manyeyes::ports::kCameraFrame.topic(camera_id),
          static_cast<double>(cameras_.size()) + 1, max_cameras_,
          "camera " + std::to_string(camera_id) +
              " refused: the fusion already has occupancy.max_cameras = " + std::to_string(max_cameras_) + " cameras");
    return false;
  }
  camera(camera_id);
  return true;
}

void FrameSetAssembler::on_frame(int camera_id, const PlainCameraFrame& f, const systems::Receipt& r) {
  const auto w = static_cast<int>(f.width()), h = static_cast<int>(f.height());
  const std::string topic = manyeyes::ports::kCameraFrame.topic(camera_id);
  Camera& c = camera(camera_id);
  auto& rc = report_.cameras[c.report];
  if (static_cast<int>(f.camera_id()) != camera_id) {
    raise(dds::alarm_kind::kMalformedSample, topic, f.camera_id(), camera_id,
          "refused: CameraFrame.camera_id = " + std::to_string(f.camera_id()) + " on the topic of camera " +
              std::to_string(camera_id));
    ++report_.frames_malformed;
    return;
  }
  if (!f.well_formed()) {
    raise(dds::alarm_kind::kMalformedSample, topic, static_cast<double>(f.pixel_count()), static_cast<double>(w) * h,
          "frame size does not match width x height (8-bit, unpadded)");
    ++report_.frames_malformed;
    return;
  }
  // the stamps a set is made by: a capture ahead of the clock would keep the camera live for
  // ever, one older than the track's lease makes a set the tracker refuses, and a camera's
  // frames come in order, each with the capture of the set its index names
  {
    const TimeNs capture = static_cast<TimeNs>(f.capture_ns());
    SampleCheck sc("CameraFrame");
    sc.stamp("capture_ns", capture, r.reception, clock_tolerance_, frame_max_age_);
    if (c.owner == 0 || r.writer == c.owner) {  // a second writer's order is its own: refused below
      sc.that(!c.index_known || f.frame_index() > c.last_index, "frame_index", [&] {
        return "frame_index = " + std::to_string(f.frame_index()) + " repeats or goes back (the last was " +
               std::to_string(c.last_index) + ")";
      });
      sc.that(capture > c.last_frame, "capture_ns", [&] {
        return "capture_ns = " + std::to_string(capture) + " repeats or goes back (the last was " +
               std::to_string(c.last_frame) + ")";
      });
    }
    const auto open = pending_.find(f.frame_index());
    if (open != pending_.end() && open->second.count > 0)
      sc.that(std::abs(open->second.capture - capture) <= frame_period_ / 2, "capture_ns", [&] {
        return "capture_ns = " + std::to_string(capture) + " is " + std::to_string(ns_to_ms(capture - open->second.capture)) +
               " ms from the capture of frame set " + std::to_string(f.frame_index()) + " (at most half a frame period)";
      });
    if (!sc.ok()) {
      raise(dds::alarm_kind::kMalformedSample, topic, 0, 0, "refused: " + sc.message());
      ++report_.frames_malformed;
      return;
    }
  }
  // one owner per camera id: a second writer while the owner still delivers is another camera
  // publishing under this id (refused, both named); after three silent periods it took over
  if (c.owner == 0) c.owner = r.writer;
  if (r.writer != c.owner) {
    if (r.reception - c.owner_last <= kLivePeriods * frame_period_) {
      ++rc.frames_refused_duplicate;
      if (c.duplicates_alarmed.insert(r.writer).second)
        raise(dds::alarm_kind::kDuplicateCamera, topic, static_cast<double>(c.duplicates_alarmed.size()) + 1, 1,
              "two publishers of camera " + std::to_string(camera_id) + ": " + describe_writer(c.owner) +
                  " (in use) and " + describe_writer(r.writer) + " (refused while the first delivers)");
      return;
    }
    c.owner = r.writer;
    ++rc.owner_changes;
  }
  c.owner_last = r.reception;
  if (rc.first_frame == 0) rc.first_frame = r.reception;
  // delivering, calibrated or not: a camera is live from the moment its table is ready if it
  // has been delivering all along, and a set then waits for its frame
  c.last_frame = static_cast<TimeNs>(f.capture_ns());
  c.last_index = f.frame_index();
  c.index_known = true;
  if (!c.calibrated) {
    if (rc.frames_uncalibrated++ == 0)
      raise(dds::alarm_kind::kCameraUncalibrated, topic, 0, 0,
            "frames from camera " + std::to_string(camera_id) +
                " before its voxel table was ready (camera info not received, or its table still being built)"
                ": not fused until the camera is calibrated");
    return;
  }
  const std::size_t slot = *c.slot;
  auto& set = pending_[f.frame_index()];
  if (set.frames.empty()) set.capture = static_cast<TimeNs>(f.capture_ns());
  if (set.frames.size() < slot_camera_.size()) set.frames.resize(slot_camera_.size());
  if (!set.frames[slot].empty()) return;  // duplicate
  // the one copy the builder makes: the frame may be a loan in its writer's segment, which the
  // writer reuses two frames on (keep last 2), and a set waits for its slowest camera
  set.frames[slot] = cv::Mat(h, w, CV_8UC1, const_cast<unsigned char*>(f.pixels())).clone();
  ++report_.frames_copied;
  ++set.count;
  report_.capture_to_reception.add(r.reception - static_cast<TimeNs>(f.capture_ns()));
  release_ready(f.frame_index());
}

void FrameSetAssembler::release_ready(std::uint64_t newest) {
  // live cameras: calibrated and delivered within the last three frame periods
  int live = 0;
  const TimeNs now_capture = pending_.rbegin()->second.capture;
  for (auto& [id, c] : cameras_) {
    const bool now_live = c.calibrated && c.last_frame >= now_capture - kLivePeriods * frame_period_;
    if (now_live && !c.live) ++report_.cameras_joined;
    if (!now_live && c.live) {
      ++report_.cameras_dropped;
      raise(dds::alarm_kind::kCameraDropped, manyeyes::ports::kCameraFrame.topic(id),
            ns_to_ms(now_capture - c.last_frame), ns_to_ms(kLivePeriods * frame_period_),
            "camera " + std::to_string(id) + " delivered nothing for three frame periods: fusion goes on without it");
    }
    c.live = now_live;
    live += now_live;
  }
  for (auto it = pending_.begin(); it != pending_.end();) {
    Pending& set = it->second;
    const bool complete = set.count >= live;
    const bool superseded = it->first + 1 < newest;  // two newer sets have begun
    if (!complete && !superseded) {
      ++it;
      continue;
    }
    if (set.count >= min_cameras_) {
      release(it->first, set, complete);
    } else {
      ++report_.frame_sets_dropped;
      raise(dds::alarm_kind::kFrameSetDropped, manyeyes::ports::kObjectDetections.topic(), set.count, min_cameras_,
            "frame set " + std::to_string(it->first) + " had too few cameras");
    }
    it = pending_.erase(it);
  }
}

void FrameSetAssembler::release(std::uint64_t index, Pending& set, bool complete) {
  // the robot as it stood at capture: without a joint state that close (none yet, or the
  // controller stalled) the arm cannot be masked, and an unmasked arm is a phantom object
  const JointState* best = dds::nearest_joint_state(joints_, set.capture);
  const double gap_ms = best ? std::abs(ns_to_ms(static_cast<TimeNs>(best->stamp_ns()) - set.capture)) : -1.0;
  if (!best || gap_ms > joint_state_deadline_ms_) {
    ++report_.frame_sets_dropped;
    ++report_.robot_pose_unknown;
    raise(dds::alarm_kind::kRobotPoseUnknown, manyeyes::ports::kJointState.topic(), gap_ms, joint_state_deadline_ms_,
          "frame set " + std::to_string(index) +
              (best ? ": the nearest joint state is too far from its capture" : ": no joint state yet") +
              ": dropped, the arm cannot be masked");
    return;
  }
  if (!complete) ++report_.frame_sets_incomplete;
  ++report_.frame_sets_released;
  for (std::size_t slot = 0; slot < set.frames.size(); ++slot)
    if (!set.frames[slot].empty() && slot < slot_camera_.size() && slot_camera_[slot] >= 0) {
      auto& rc = report_.cameras[cameras_.at(slot_camera_[slot]).report];
      if (rc.first_fused == 0) rc.first_fused = now();
    }
  AssembledFrameSet out;
  out.index = index;
  out.capture = set.capture;
  out.frames = std::move(set.frames);
  out.count = set.count;
  out.complete = complete;
  out.joints = best->position_rad();
  out.joints_stamp = static_cast<TimeNs>(best->stamp_ns());
  report_.capture_to_set_released.add(now() - set.capture);
  out_.publish(out, set.capture);
}

// ---- the table builder ---------------------------------------------------------------------

TableBuilder::TableBuilder(const CellConfig& cell, TimeNs recheck)
    : System("occupancy_tables"),
      grid_(cell.occupancy),
      field_(cell.field.enabled ? std::optional<OccupancyGrid>(OccupancyGrid(cell.field_grid())) : std::nullopt),
      out_(declare_output(ports::kCameraTable)),
      max_cameras_(cell.occupancy.max_cameras) {
  std::vector<int> known;
  for (std::size_t s = 0; s < cell.cameras.size(); ++s) {
    known.push_back(cell.cameras[s].id);
    cameras_[cell.cameras[s].id].slot = s;  // the config's cameras: slots in config order
  }
  // the table takes a while (a projection per voxel): queued, so no listener waits for it;
  // a newer calibration of the same camera replaces one still waiting
  declare_input_family(
      manyeyes::ports::kCameraInfo, known, [this](int id) { return admit(id); },
      [this](int id, const CameraInfo& ci, const systems::Receipt& r) { on_info(id, ci, r); },
      systems::Delivery::queued(1, dds::alarm_kind::kInputDropped));
  declare_periodic("held_camera_infos", recheck, [this](TimeNs) { recheck_held(); });
  for (auto k : {dds::alarm_kind::kInputDropped, dds::alarm_kind::kMalformedSample, dds::alarm_kind::kCameraRefused,
                 dds::alarm_kind::kDuplicateCamera})
    declare_alarm(k);
}

nlohmann::json TableBuilder::report() const {
  return {{"tables_built", built_},           {"table_build_ms_max", build_ms_max_},
          {"camera_infos_refused", refused_}, {"camera_infos_unchanged", unchanged_},
          {"camera_infos_held", held_},       {"cameras_refused", cameras_refused_}};
}

bool TableBuilder::admit(int camera_id) {
  if (cameras_.count(camera_id)) return true;
  if (static_cast<int>(cameras_.size()) >= max_cameras_) {
    ++cameras_refused_;
    raise(dds::alarm_kind::kCameraRefused, manyeyes::ports::kCameraInfo.topic(camera_id),
          static_cast<double>(cameras_.size()) + 1, max_cameras_,
          "camera " + std::to_string(camera_id) +
              " refused: already occupancy.max_cameras = " + std::to_string(max_cameras_) + " cameras");
    return false;
  }
  const std::size_t slot = cameras_.size();  // slots are never given back: a camera that returns keeps its own
  cameras_[camera_id].slot = slot;
  return true;
}

namespace {
bool same_calibration(const CameraInfo& a, const CameraInfo& b) {
  return a.width() == b.width() && a.height() == b.height() && a.fx() == b.fx() && a.fy() == b.fy() &&
         a.cx() == b.cx() && a.cy() == b.cy() && a.distortion() == b.distortion() &&
         a.rotation_world_to_camera() == b.rotation_world_to_camera() &&
         a.translation_world_to_camera() == b.translation_world_to_camera();
}
}  // namespace

void TableBuilder::on_info(int camera_id, const CameraInfo& ci, const systems::Receipt& r) {
  const std::string topic = manyeyes::ports::kCameraInfo.topic(camera_id);
  if (const auto why = camera_info_refusal(ci, camera_id)) {
    ++refused_;
    raise(dds::alarm_kind::kMalformedSample, topic, 0, 0, "refused: " + *why);
    return;
  }
  Camera& cam = cameras_.at(camera_id);
  if (cam.owner != 0 && r.writer != cam.owner && writer_matched(topic, cam.owner)) {
    // the owner is still there: the same calibration is a restart or a twin (its frames tell),
    // another one is a second camera under this id; held until the owner goes
    cam.held.emplace(ci, r.writer);
    ++held_;
    if (!same_calibration(ci, *cam.in_use))
      raise(dds::alarm_kind::kDuplicateCamera, topic, 2, 1,
            "two publishers of camera " + std::to_string(camera_id) +
                " with different calibrations: " + describe_writer(cam.owner) + " (in use) and " +
                describe_writer(r.writer) + " (held back while the first is matched)");
    return;
  }
  cam.owner = r.writer;
  cam.held.reset();
  build(camera_id, cam, ci);
}

void TableBuilder::build(int camera_id, Camera& cam, const CameraInfo& ci) {
  if (cam.in_use && same_calibration(ci, *cam.in_use)) {
    ++unchanged_;
    return;  // a restarted camera with its calibration: the table stands
  }
  const auto t0 = std::chrono::steady_clock::now();
  CameraTableBuilt t;
  t.slot = cam.slot;
  t.camera_id = camera_id;
  t.model = dds::to_camera_model(ci);
  t.table = std::make_shared<CameraTable>(grid_.build_table(t.model));
  if (field_) t.field_table = std::make_shared<CameraTable>(field_->build_table(t.model));
  t.source = ci.source();
  t.build_ms = ms_since(t0);
  ++built_;
  build_ms_max_ = std::max(build_ms_max_, t.build_ms);
  cam.in_use = ci;
  out_.publish(t);
}

void TableBuilder::recheck_held() {
  for (auto& [id, cam] : cameras_) {
    if (!cam.held || writer_matched(manyeyes::ports::kCameraInfo.topic(id), cam.owner)) continue;
    const auto [ci, writer] = *cam.held;  // the owner has gone: the held one is the camera now
    cam.held.reset();
    cam.owner = writer;
    build(id, cam, ci);
  }
}

std::optional<std::string> camera_info_refusal(const CameraInfo& ci, int camera_id) {
  SampleCheck c("CameraInfo");
  c.that(static_cast<int>(ci.camera_id()) == camera_id, "camera_id",
         "camera_id = " + std::to_string(ci.camera_id()) + " on the topic of camera " + std::to_string(camera_id));
  c.range("width", ci.width(), 16, 8192, " px").range("height", ci.height(), 16, 8192, " px");
  c.range("fx", ci.fx(), 1, 1e5, " px").range("fy", ci.fy(), 1, 1e5, " px");
  c.range("cx", ci.cx(), 0, ci.width(), " px").range("cy", ci.cy(), 0, ci.height(), " px");
  c.finite("distortion", ci.distortion().data(), 5)
      .finite("rotation_world_to_camera", ci.rotation_world_to_camera().data(), 9)
      .finite("translation_world_to_camera", ci.translation_world_to_camera().data(), 3);
  for (int i = 0; i < 3; ++i)
    c.range("translation_world_to_camera", ci.translation_world_to_camera()[i], -100, 100, " m");
  if (c.ok()) {
    Mat3 r;
    for (int i = 0; i < 9; ++i) r(i / 3, i % 3) = ci.rotation_world_to_camera()[i];
    const double off = (r * r.transpose() - Mat3::Identity()).cwiseAbs().maxCoeff();
    c.that(off < 1e-6 && r.determinant() > 0, "rotation_world_to_camera",
           "not a rotation (|R R^T - I| = " + std::to_string(off) + ", det " + std::to_string(r.determinant()) + ")");
  }
  if (c.ok()) return std::nullopt;
  return c.message();
}

// ---- the carver ----------------------------------------------------------------------------

nlohmann::json CarverReport::to_json() const {
  nlohmann::json cams = nlohmann::json::array();
  for (const auto& c : cameras)
    cams.push_back(
        {{"id", c.id}, {"background", c.background.empty() ? nlohmann::json(nullptr) : nlohmann::json(c.background)}});
  return {{"cameras", cams},
          {"grid", grid},
          {"voxel_m", voxel_m},
          {"frame_sets_processed", frame_sets_processed},
          {"frame_sets_over_budget", frame_sets_over_budget},
          {"regions_truncated", regions_truncated},
          {"threads", threads},
          {"maps_published", maps_published},
          {"map_nodes_updated", map_nodes_updated},
          {"carve_ms_mean", carve_ms_mean},
          {"carve_ms_max", carve_ms_max},
          {"capture_to_carve_start", duration_summary(capture_to_carve_start)},
          {"capture_to_carve_done", duration_summary(capture_to_carve_done)},
          {"capture_to_detections_written", duration_summary(capture_to_detections_written)},
          {"protective_field",
           field_voxel_m > 0
               ? nlohmann::json{{"grid", field_grid}, {"voxel_m", field_voxel_m}, {"carve_ms_max", field_ms_max}}
               : nlohmann::json(nullptr)}};
}

Carver::Carver(const CellConfig& cell, const CarverTiming& timing, std::string collage_dir)
    : System("occupancy_carve"),
      collage_dir_(std::move(collage_dir)),
      kinematics_(cell.robot.geometry),
      builder_(cell.occupancy, cell.field.enabled ? std::optional<OccupancyConfig>(cell.field_grid()) : std::nullopt),
      budget_ms_(timing.budget_ms),
      detections_(declare_output(manyeyes::ports::kObjectDetections)),
      map_(declare_output(manyeyes::ports::kOccupancyMap)),
      ready_(declare_output(ports::kCameraReady)),
      tree_(std::make_unique<octomap::OcTree>(cell.occupancy.voxel_m)) {
  for (const auto& c : cell.cameras) camera_ids_.push_back(c.id);
  grow(camera_ids_.size());
  declare_input(ports::kCameraTable, 0, [this](const CameraTableBuilt& t, const systems::Receipt&) { install(t); });
  // a carver that falls behind drops the oldest set rather than let them pile up unseen
  declare_input(
      ports::kFrameSet, 0, [this](const AssembledFrameSet& s, const systems::Receipt&) { carve(s); },
      systems::Delivery::queued(2, dds::alarm_kind::kFrameSetDropped));
  declare_periodic("map", timing.map_period, [this](TimeNs t) { publish_map(t); });
  for (auto k : {dds::alarm_kind::kFrameSetDropped, dds::alarm_kind::kBackgroundMissing,
                 dds::alarm_kind::kBackgroundUnreadable, dds::alarm_kind::kBackgroundMismatch,
                 dds::alarm_kind::kDetectionsTruncated, dds::alarm_kind::kProcessingOverBudget})
    declare_alarm(k);
  report_.grid = {builder_.grid().size_x(), builder_.grid().size_y(), builder_.grid().size_z()};
  report_.voxel_m = builder_.grid().voxel_size();
  report_.threads = builder_.threads();
  if (const auto* f = builder_.field()) {
    field_.emplace(declare_output(manyeyes::ports::kProtectiveField));
    report_.field_grid = {f->size_x(), f->size_y(), f->size_z()};
    report_.field_voxel_m = f->voxel_size();
  }
}

void Carver::grow(std::size_t slots) {
  if (camera_ids_.size() < slots) camera_ids_.resize(slots, -1);
  background_file_.resize(std::max(background_file_.size(), slots));
  background_alarmed_.resize(std::max(background_alarmed_.size(), slots), false);
  image_size_.resize(std::max(image_size_.size(), slots));
}

void Carver::install(const CameraTableBuilt& t) {
  grow(t.slot + 1);
  const cv::Size size(t.model.intrinsics().width, t.model.intrinsics().height);
  if (camera_ids_[t.slot] != t.camera_id || image_size_[t.slot] != size) {
    // a new camera, or a new resolution: its collage is looked for again (one of that size)
    camera_ids_[t.slot] = t.camera_id;
    image_size_[t.slot] = size;
    background_file_[t.slot].clear();
    background_alarmed_[t.slot] = false;
  }
  builder_.install_camera(t.slot, t.model, std::move(*t.table),
                          t.field_table ? std::move(*t.field_table) : CameraTable{});  // moves
  CameraReady r{t.slot, t.camera_id, t.source};
  ready_.publish(r);
}

void Carver::load_backgrounds(const AssembledFrameSet& set) {
  for (std::size_t s = 0; s < camera_ids_.size() && s < set.frames.size(); ++s) {
    if (set.frames[s].empty() || !background_file_[s].empty()) continue;
    // looked for at every set until found (a collage made while the cell runs is taken up),
    // alarmed once
    const std::string topic = manyeyes::ports::kCameraFrame.topic(camera_ids_[s]);
    try {
      auto c = read_collage(collage_dir_, camera_ids_[s]);
      if (!c) {
        if (!background_alarmed_[s])
          raise(dds::alarm_kind::kBackgroundMissing, topic, 0, 0,
                "no collage for camera " + std::to_string(camera_ids_[s]) + " in " + collage_dir_ +
                    " (run `manyeyes collage`): the camera abstains");
        background_alarmed_[s] = true;
        continue;
      }
      background_file_[s] = c->background_file;
      builder_.set_background(s, std::move(c->background), std::move(c->revealed));
    } catch (const InputError& e) {
      if (!background_alarmed_[s]) raise(dds::alarm_kind::kBackgroundUnreadable, topic, 0, 0, e.what());
      background_alarmed_[s] = true;
    }
  }
}

void Carver::carve(const AssembledFrameSet& set) {
  const auto t0 = std::chrono::steady_clock::now();
  report_.capture_to_carve_start.add(now() - set.capture);
  load_backgrounds(set);
  const LinkCylinders robot = kinematics_.links(set.joints);
  std::vector<const cv::Mat*> frames(set.frames.size(), nullptr);
  for (std::size_t s = 0; s < set.frames.size(); ++s)
    if (!set.frames[s].empty()) frames[s] = &set.frames[s];
  CarveResult& result = result_;  // kept between sets with its scratch: nothing allocated once warm
  for (const auto s : builder_.process(frames, &robot, result))
    raise(dds::alarm_kind::kBackgroundMismatch, manyeyes::ports::kCameraFrame.topic(camera_ids_[s]), set.frames[s].cols,
          0,
          "frame " + std::to_string(set.frames[s].cols) + "x" + std::to_string(set.frames[s].rows) +
              " differs from the camera's background or its calibration's image size: the camera abstains");
  const TimeNs done = now();
  report_.capture_to_carve_done.add(done - set.capture);
  std::size_t truncated = 0;
  ObjectDetections out = dds::to_object_detections(
      {set.index, set.capture, done, static_cast<std::size_t>(result.cameras_used), result.occupied.size()},
      result.regions, truncated);
  if (truncated) {
    raise(dds::alarm_kind::kDetectionsTruncated, detections_.topic(), static_cast<double>(result.regions.size()),
          static_cast<double>(dds::kDetectionsBound),
          "frame set " + std::to_string(set.index) + ": " + std::to_string(truncated) +
              " of its smallest regions left out (the IDL holds " + std::to_string(dds::kDetectionsBound) + ")");
    report_.regions_truncated += static_cast<long>(truncated);
  }
  detections_.publish(out, set.capture);  // capture-stamped: the budget runs from capture
  report_.capture_to_detections_written.add(now() - set.capture);
  // the builder's own side of the contract: capture to detections written, every frame set
  if (ns_to_ms(done - set.capture) > budget_ms_) {
    raise(dds::alarm_kind::kProcessingOverBudget, detections_.topic(), ns_to_ms(done - set.capture), budget_ms_,
          "frame set " + std::to_string(set.index) + " took longer from capture to detections than the budget");
    ++report_.frame_sets_over_budget;
  }
  if (field_) {  // after the detections: the field never delays them
    const auto f0 = std::chrono::steady_clock::now();
    CarveResult& field = field_result_;
    const auto& unseen = builder_.carve_field(&robot, field);
    field_carved_.clear();
    field_unseen_.clear();
    const auto& masks = builder_.last_masks();  // a mask: the camera carved this set
    for (std::size_t s = 0; s < camera_ids_.size() && s < masks.size(); ++s)
      if (camera_ids_[s] >= 0 && masks[s]) field_carved_.push_back(camera_ids_[s]);
    for (const auto s : unseen) field_unseen_.push_back(camera_ids_[s]);
    ProtectiveField f = dds::to_protective_field(
        {set.index, set.capture, now(), static_cast<std::size_t>(field.cameras_used), field.occupied.size()},
        field.regions, field_carved_, field_unseen_);
    // the largest are kept and the field says how many it found: the robot takes a truncated
    // field as an intrusion
    if (field.regions.size() > dds::kDetectionsBound)
      raise(dds::alarm_kind::kDetectionsTruncated, field_->topic(), static_cast<double>(field.regions.size()),
            static_cast<double>(dds::kDetectionsBound),
            "protective field, frame set " + std::to_string(set.index) + ": " +
                std::to_string(field.regions.size() - dds::kDetectionsBound) +
                " of its smallest regions left out (the robot stops on a truncated field)");
    field_->publish(f, set.capture);
    report_.field_ms_max = std::max(report_.field_ms_max, ms_since(f0));
  }
  last_occupied_ = std::move(result.occupied);
  last_capture_ = set.capture;
  ++report_.frame_sets_processed;
  const double ms = ms_since(t0);
  carve_ms_sum_ += ms;
  report_.carve_ms_max = std::max(report_.carve_ms_max, ms);
}

void Carver::publish_map(TimeNs) {
  if (last_capture_ == 0) return;
  // OctoMap updates run at well under a million nodes a second: feed it only the change
  std::vector<std::int32_t> added, removed;
  std::set_difference(last_occupied_.begin(), last_occupied_.end(), in_tree_.begin(), in_tree_.end(),
                      std::back_inserter(added));
  std::set_difference(in_tree_.begin(), in_tree_.end(), last_occupied_.begin(), last_occupied_.end(),
                      std::back_inserter(removed));
  auto point = [this](std::int32_t v) {
    const Vec3 p = builder_.grid().centre_of(v);
    return octomap::point3d(static_cast<float>(p.x()), static_cast<float>(p.y()), static_cast<float>(p.z()));
  };
  // seen empty now: free (a visual hull knows it), occupied: at the clamping maximum
  for (const auto v : removed) tree_->setNodeValue(point(v), tree_->getClampingThresMinLog(), true);
  for (const auto v : added) tree_->setNodeValue(point(v), tree_->getClampingThresMaxLog(), true);
  if (!added.empty() || !removed.empty()) tree_->updateInnerOccupancy();
  in_tree_ = last_occupied_;
  // the .bt format: OcTree::writeBinaryConst's header (written here, as that call also
  // prints progress to stdout) followed by the tree's binary data
  std::ostringstream bin;
  bin << "# Octomap OcTree binary file\nid " << tree_->getTreeType() << "\nsize " << tree_->size() << "\nres "
      << tree_->getResolution() << "\ndata\n";
  tree_->writeBinaryData(bin);
  const std::string s = bin.str();
  OccupancyMap m;
  m.capture_ns(static_cast<unsigned long long>(last_capture_));
  m.resolution_m(builder_.grid().voxel_size());
  m.occupied_voxels(static_cast<uint32_t>(in_tree_.size()));
  m.octomap_binary().assign(s.begin(), s.end());
  map_.publish(m, last_capture_);
  report_.map_nodes_updated += static_cast<long>(added.size() + removed.size());
  ++report_.maps_published;
}

CarverReport Carver::typed_report() const {
  CarverReport r = report_;
  r.cameras.clear();
  for (std::size_t s = 0; s < camera_ids_.size(); ++s)
    if (camera_ids_[s] >= 0) r.cameras.push_back({camera_ids_[s], background_file_[s]});
  r.carve_ms_mean = r.frame_sets_processed ? carve_ms_sum_ / r.frame_sets_processed : 0.0;
  return r;
}

}  // namespace manyeyes
