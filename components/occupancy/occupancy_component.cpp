#include "occupancy_component.hpp"

#include <chrono>
#include <filesystem>
#include <sstream>

#include <octomap/OcTree.h>
#include <opencv2/imgcodecs.hpp>

#include "manyeyes/dds/conversions.hpp"
#include "manyeyes/dds/topics.hpp"
#include "manyeyes/errors.hpp"

namespace manyeyes {

OccupancyComponent::OccupancyComponent(dds::Node& node, const dds::RunContext& run)
    : node_(node),
      run_(run),
      kinematics_(run.cell.robot.geometry),
      builder_(run.cell.occupancy),
      detections_(node.writer<ObjectDetectionsPubSubType>(dds::topics::object_detections(), "object_detections")),
      map_(node.writer<OccupancyMapPubSubType>(dds::topics::occupancy_map(), "occupancy_map")),
      frame_period_(node.contract("camera_frame").period()) {
  slots_.resize(run.cell.cameras.size());
  for (std::size_t s = 0; s < slots_.size(); ++s) {
    slots_[s].camera_id = run.cell.cameras[s].id;
    const int id = slots_[s].camera_id;
    node.reader<CameraInfoPubSubType>(dds::topics::camera_info(id), "camera_info",
                                      [this, s](CameraInfo& ci, const dds::SampleMeta&) { on_info(s, ci); });
    node.reader<CameraFramePubSubType>(dds::topics::camera_frame(id), "camera_frame",
                                       [this, s](CameraFrame& f, const dds::SampleMeta& m) { on_frame(s, f, m); });
  }
  node.reader<JointStatePubSubType>(dds::topics::joint_state(), "joint_state",
                                    [this](JointState& js, const dds::SampleMeta&) {
                                      std::lock_guard<std::mutex> lock(mutex_);
                                      joints_.push_back(js);
                                      while (joints_.size() > 32) joints_.pop_front();
                                    });
  node.every("map", node.contract("occupancy_map").period(), [this](TimeNs now) { publish_map(now); });
  worker_ = std::thread([this] { work(); });
}

OccupancyComponent::~OccupancyComponent() {
  {
    std::lock_guard<std::mutex> lock(mutex_);
    stopping_ = true;
  }
  cv_.notify_all();
  if (worker_.joinable()) worker_.join();
}

void OccupancyComponent::on_info(std::size_t slot, CameraInfo& info) {
  const CameraModel model = dds::to_camera_model(info);
  {
    std::lock_guard<std::mutex> lock(mutex_);
    slots_[slot].info_source = info.source();
  }
  {
    std::lock_guard<std::mutex> lock(grid_mutex_);
    builder_.set_camera(slot, model);  // once per calibration: the voxel -> pixel table
  }
  std::lock_guard<std::mutex> lock(mutex_);
  slots_[slot].calibrated = true;
}

std::optional<CollageImages> OccupancyComponent::load_background(Slot& s) {
  try {
    auto c = read_collage(run_.collage_dir, s.camera_id);
    if (!c) {
      if (!s.background_missing_raised)
        node_.raise("background_missing", dds::topics::camera_frame(s.camera_id), 0, 0,
                    "no collage for camera " + std::to_string(s.camera_id) + " in " + run_.collage_dir +
                        " (run `manyeyes collage`): the camera abstains");
      s.background_missing_raised = true;
      return std::nullopt;
    }
    s.background_loaded = true;
    s.background_file = c->background_file;
    return c;
  } catch (const InputError& e) {
    if (!s.background_missing_raised)
      node_.raise("background_unreadable", dds::topics::camera_frame(s.camera_id), 0, 0, e.what());
    s.background_missing_raised = true;
    return std::nullopt;
  }
}

void OccupancyComponent::on_frame(std::size_t slot, CameraFrame& f, const dds::SampleMeta&) {
  const auto w = static_cast<int>(f.width()), h = static_cast<int>(f.height());
  if (w <= 0 || h <= 0 || f.step() != f.width() || f.pixels().size() != static_cast<std::size_t>(w) * h) {
    node_.raise("malformed_sample", dds::topics::camera_frame(slots_[slot].camera_id),
                static_cast<double>(f.pixels().size()), static_cast<double>(w) * h,
                "frame size does not match width x height (8-bit, unpadded)");
    std::lock_guard<std::mutex> lock(mutex_);
    ++frames_bad_;
    return;
  }
  std::lock_guard<std::mutex> lock(mutex_);
  Slot& s = slots_[slot];
  s.last_frame = static_cast<TimeNs>(f.capture_ns());
  auto& set = pending_[f.frame_index()];
  if (set.frames.empty()) {
    set.frames.resize(slots_.size());
    set.capture = static_cast<TimeNs>(f.capture_ns());
    set.index = f.frame_index();
  }
  if (!set.frames[slot].empty()) return;  // duplicate
  set.frames[slot] = cv::Mat(h, w, CV_8UC1, f.pixels().data()).clone();
  ++set.count;
  release_ready(f.frame_index());
}

void OccupancyComponent::release_ready(std::uint64_t newest) {
  // live cameras: calibrated and delivered within the last three frame periods
  int live = 0;
  const TimeNs now_capture = pending_.rbegin()->second.capture;
  for (const auto& s : slots_)
    if (s.calibrated && s.last_frame >= now_capture - 3 * frame_period_) ++live;
  for (auto it = pending_.begin(); it != pending_.end();) {
    FrameSet& set = it->second;
    const bool complete = set.count >= live;
    const bool superseded = it->first + 1 < newest;  // two newer sets have begun
    if (!complete && !superseded) {
      ++it;
      continue;
    }
    if (set.count >= run_.cell.occupancy.min_cameras) {
      if (!complete) ++sets_incomplete_;
      ready_.push_back(std::move(set));
      cv_.notify_one();
    } else {
      ++sets_dropped_;
      node_.raise("frame_set_dropped", dds::topics::object_detections(), set.count, run_.cell.occupancy.min_cameras,
                  "frame set " + std::to_string(it->first) + " had too few cameras");
    }
    it = pending_.erase(it);
  }
  // a worker that falls behind must not let sets pile up unseen
  while (ready_.size() > 2) {
    ++sets_dropped_;
    node_.raise("frame_set_dropped", dds::topics::object_detections(), static_cast<double>(ready_.size()), 2,
                "occupancy builder is behind: oldest frame set dropped");
    ready_.pop_front();
  }
}

void OccupancyComponent::work() {
  for (;;) {
    FrameSet set;
    {
      std::unique_lock<std::mutex> lock(mutex_);
      cv_.wait(lock, [this] { return stopping_ || !ready_.empty(); });
      if (stopping_) return;
      set = std::move(ready_.front());
      ready_.pop_front();
    }
    process(set);
  }
}

void OccupancyComponent::process(FrameSet& set) {
  const auto t0 = std::chrono::steady_clock::now();
  std::optional<LinkCylinders> robot;
  std::vector<std::pair<std::size_t, CollageImages>> new_backgrounds;
  {
    std::lock_guard<std::mutex> lock(mutex_);
    for (std::size_t s = 0; s < slots_.size(); ++s)
      if (!set.frames[s].empty() && !slots_[s].background_loaded)
        if (auto bg = load_background(slots_[s])) new_backgrounds.emplace_back(s, std::move(*bg));
    // the robot as it stood at capture
    const JointState* best = dds::nearest_joint_state(joints_, set.capture);
    if (best) robot = kinematics_.links(best->position_rad());
  }
  std::vector<const cv::Mat*> frames(slots_.size(), nullptr);
  for (std::size_t s = 0; s < slots_.size(); ++s)
    if (!set.frames[s].empty()) frames[s] = &set.frames[s];
  CarveResult result;
  std::vector<std::size_t> mismatched;
  {
    std::lock_guard<std::mutex> lock(grid_mutex_);
    for (auto& [s, bg] : new_backgrounds) builder_.set_background(s, std::move(bg.background), std::move(bg.revealed));
    mismatched = builder_.process(frames, robot ? &*robot : nullptr, result);
  }
  for (const auto s : mismatched)
    node_.raise("background_mismatch", dds::topics::camera_frame(slots_[s].camera_id), set.frames[s].cols, 0,
                "background and frame sizes differ");
  ObjectDetections out;
  out.frame_index(set.index);
  out.capture_ns(static_cast<unsigned long long>(set.capture));
  out.cameras_used(static_cast<uint32_t>(result.cameras_used));
  out.occupied_voxels(static_cast<uint32_t>(result.occupied.size()));
  for (const auto& r : result.regions) {
    if (out.detections().size() >= 64) break;
    Detection d;
    d.centroid_m(dds::to_array(r.centroid));
    d.bbox_min_m(dds::to_array(r.bbox_min));
    d.bbox_max_m(dds::to_array(r.bbox_max));
    d.volume_m3(r.volume_m3);
    d.voxels(static_cast<uint32_t>(r.voxels));
    out.detections().push_back(d);
  }
  out.processed_ns(static_cast<unsigned long long>(node_.clock().now()));
  detections_.write(out, set.capture);  // capture-stamped: the budget runs from capture
  const double ms = std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
  std::vector<Vec3> occupied;
  occupied.reserve(result.occupied.size());
  for (auto v : result.occupied) occupied.push_back(builder_.grid().centre_of(v));
  std::lock_guard<std::mutex> lock(result_mutex_);
  last_occupied_ = std::move(occupied);
  last_capture_ = set.capture;
  ++sets_processed_;
  carve_ms_sum_ += ms;
  carve_ms_max_ = std::max(carve_ms_max_, ms);
}

void OccupancyComponent::publish_map(TimeNs) {
  std::vector<Vec3> occupied;
  TimeNs capture;
  {
    std::lock_guard<std::mutex> lock(result_mutex_);
    if (last_capture_ == 0) return;
    occupied = last_occupied_;
    capture = last_capture_;
  }
  octomap::OcTree tree(builder_.grid().voxel_size());
  for (const auto& p : occupied)
    tree.updateNode(octomap::point3d(static_cast<float>(p.x()), static_cast<float>(p.y()), static_cast<float>(p.z())),
                    true, true);
  tree.updateInnerOccupancy();
  // the .bt format: OcTree::writeBinaryConst's header (written here, as that call also
  // prints progress to stdout) followed by the tree's binary data
  std::ostringstream bin;
  bin << "# Octomap OcTree binary file\nid " << tree.getTreeType() << "\nsize " << tree.size() << "\nres "
      << tree.getResolution() << "\ndata\n";
  tree.writeBinaryData(bin);
  const std::string s = bin.str();
  OccupancyMap m;
  m.capture_ns(static_cast<unsigned long long>(capture));
  m.resolution_m(builder_.grid().voxel_size());
  m.occupied_voxels(static_cast<uint32_t>(occupied.size()));
  m.octomap_binary().assign(s.begin(), s.end());
  map_.write(m, capture);
}

nlohmann::json OccupancyComponent::report() const {
  nlohmann::json cams = nlohmann::json::array();
  {
    std::lock_guard<std::mutex> lock(mutex_);
    for (const auto& s : slots_)
      cams.push_back(
          {{"id", s.camera_id},
           {"camera_info", s.info_source.empty() ? nlohmann::json(nullptr) : nlohmann::json(s.info_source)},
           {"background", s.background_file.empty() ? nlohmann::json(nullptr) : nlohmann::json(s.background_file)}});
  }
  std::lock_guard<std::mutex> lock(result_mutex_);
  return {{"cameras", cams},
          {"grid", {builder_.grid().size_x(), builder_.grid().size_y(), builder_.grid().size_z()}},
          {"voxel_m", builder_.grid().voxel_size()},
          {"frame_sets_processed", sets_processed_},
          {"frame_sets_incomplete", sets_incomplete_},
          {"frame_sets_dropped", sets_dropped_},
          {"frames_malformed", frames_bad_},
          {"carve_ms_mean", sets_processed_ ? carve_ms_sum_ / sets_processed_ : 0.0},
          {"carve_ms_max", carve_ms_max_}};
}

}  // namespace manyeyes
