#include "occupancy_component.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <filesystem>
#include <iterator>
#include <sstream>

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
      frame_period_(node.contract("camera_frame").period()),
      tree_(std::make_unique<octomap::OcTree>(run.cell.occupancy.voxel_m)),
      budget_ms_(node.contract("object_detections").reader.latency_budget_ms),
      joint_state_deadline_ms_(node.contract("joint_state").writer.deadline_ms) {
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
  worker_ = std::thread([this] {
    dds::name_thread("occupancy/carve");
    work();
  });
  table_builder_ = std::thread([this] {
    dds::name_thread("occupancy/tables");
    build_tables();
  });
}

OccupancyComponent::~OccupancyComponent() {
  {
    std::lock_guard<std::mutex> lock(mutex_);
    stopping_ = true;
  }
  cv_.notify_all();
  {
    std::lock_guard<std::mutex> lock(table_mutex_);
    table_jobs_.clear();
  }
  table_cv_.notify_all();
  if (worker_.joinable()) worker_.join();
  if (table_builder_.joinable()) table_builder_.join();
}

void OccupancyComponent::on_info(std::size_t slot, CameraInfo& info) {
  const CameraModel model = dds::to_camera_model(info);
  {
    std::lock_guard<std::mutex> lock(mutex_);
    slots_[slot].info_source = info.source();
  }
  // the table takes a while (a projection per voxel): built on its own thread, so frame sets
  // keep flowing with the cameras already in the fusion
  {
    std::lock_guard<std::mutex> lock(table_mutex_);
    table_jobs_.push_back({slot, model});
  }
  table_cv_.notify_one();
}

void OccupancyComponent::build_tables() {
  for (;;) {
    TableJob job;
    {
      std::unique_lock<std::mutex> lock(table_mutex_);
      table_cv_.wait(lock, [this] {
        std::lock_guard<std::mutex> l(mutex_);
        return stopping_ || !table_jobs_.empty();
      });
      {
        std::lock_guard<std::mutex> l(mutex_);
        if (stopping_) return;
      }
      job = std::move(table_jobs_.front());
      table_jobs_.pop_front();
    }
    const auto t0 = std::chrono::steady_clock::now();
    CameraTable table = builder_.build_table(job.model);  // const: safe beside process()
    const double ms = std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
    {
      std::lock_guard<std::mutex> lock(grid_mutex_);
      builder_.install_camera(job.slot, job.model, std::move(table));  // a move
    }
    std::lock_guard<std::mutex> lock(mutex_);
    slots_[job.slot].calibrated = true;
    ++tables_built_;
    table_build_ms_max_ = std::max(table_build_ms_max_, ms);
  }
}

std::optional<CollageImages> OccupancyComponent::load_background(Slot& s) {
  try {
    auto c = read_collage(run_.collage_dir, s.camera_id);
    if (!c) {
      if (!s.background_missing_raised)
        node_.raise(dds::alarm_kind::kBackgroundMissing, dds::topics::camera_frame(s.camera_id), 0, 0,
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
      node_.raise(dds::alarm_kind::kBackgroundUnreadable, dds::topics::camera_frame(s.camera_id), 0, 0, e.what());
    s.background_missing_raised = true;
    return std::nullopt;
  }
}

void OccupancyComponent::on_frame(std::size_t slot, CameraFrame& f, const dds::SampleMeta&) {
  const auto w = static_cast<int>(f.width()), h = static_cast<int>(f.height());
  if (w <= 0 || h <= 0 || f.step() != f.width() || f.pixels().size() != static_cast<std::size_t>(w) * h) {
    node_.raise(dds::alarm_kind::kMalformedSample, dds::topics::camera_frame(slots_[slot].camera_id),
                static_cast<double>(f.pixels().size()), static_cast<double>(w) * h,
                "frame size does not match width x height (8-bit, unpadded)");
    std::lock_guard<std::mutex> lock(mutex_);
    ++frames_bad_;
    return;
  }
  std::lock_guard<std::mutex> lock(mutex_);
  Slot& s = slots_[slot];
  if (!s.calibrated) {
    if (s.frames_uncalibrated++ == 0)
      node_.raise(
          dds::alarm_kind::kCameraUncalibrated, dds::topics::camera_frame(s.camera_id), 0, 0,
          "frames from camera " + std::to_string(s.camera_id) +
              (s.info_source.empty() ? " before its camera info arrived" : " while its voxel table is being built") +
              ": not fused until the camera is calibrated");
    return;
  }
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
  for (auto& s : slots_) {
    const bool now_live = s.calibrated && s.last_frame >= now_capture - 3 * frame_period_;
    if (now_live && !s.live) ++cameras_joined_;
    if (!now_live && s.live) {
      ++cameras_dropped_;
      node_.raise(dds::alarm_kind::kCameraDropped, dds::topics::camera_frame(s.camera_id), ns_to_ms(now_capture - s.last_frame),
                  ns_to_ms(3 * frame_period_),
                  "camera " + std::to_string(s.camera_id) +
                      " delivered nothing for three frame periods: fusion goes on without it");
    }
    s.live = now_live;
    live += now_live;
  }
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
      node_.raise(dds::alarm_kind::kFrameSetDropped, dds::topics::object_detections(), set.count, run_.cell.occupancy.min_cameras,
                  "frame set " + std::to_string(it->first) + " had too few cameras");
    }
    it = pending_.erase(it);
  }
  // a worker that falls behind must not let sets pile up unseen
  while (ready_.size() > 2) {
    ++sets_dropped_;
    node_.raise(dds::alarm_kind::kFrameSetDropped, dds::topics::object_detections(), static_cast<double>(ready_.size()), 2,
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
    // the robot as it stood at capture: without a joint state that close (none yet, or the
    // controller stalled) the arm cannot be masked, and an unmasked arm is a phantom object
    const JointState* best = dds::nearest_joint_state(joints_, set.capture);
    const double gap_ms = best ? std::abs(ns_to_ms(static_cast<TimeNs>(best->stamp_ns()) - set.capture)) : -1.0;
    if (!best || gap_ms > joint_state_deadline_ms_) {
      ++sets_dropped_;
      node_.raise(dds::alarm_kind::kRobotPoseUnknown, dds::topics::joint_state(), gap_ms, joint_state_deadline_ms_,
                  "frame set " + std::to_string(set.index) +
                      (best ? ": the nearest joint state is too far from its capture" : ": no joint state yet") +
                      ": dropped, the arm cannot be masked");
      return;
    }
    robot = kinematics_.links(best->position_rad());
    // backgrounds are read here and handed to the builder below, in the same call (a set
    // dropped before that point must not mark them loaded)
    for (std::size_t s = 0; s < slots_.size(); ++s)
      if (!set.frames[s].empty() && !slots_[s].background_loaded)
        if (auto bg = load_background(slots_[s])) new_backgrounds.emplace_back(s, std::move(*bg));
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
    node_.raise(dds::alarm_kind::kBackgroundMismatch, dds::topics::camera_frame(slots_[s].camera_id), set.frames[s].cols, 0,
                "background and frame sizes differ");
  const TimeNs done = node_.clock().now();
  std::size_t truncated = 0;
  ObjectDetections out = dds::to_object_detections(
      {set.index, set.capture, done, static_cast<std::size_t>(result.cameras_used), result.occupied.size()},
      result.regions, truncated);
  if (truncated) {
    node_.raise(dds::alarm_kind::kDetectionsTruncated, dds::topics::object_detections(), static_cast<double>(result.regions.size()),
                static_cast<double>(dds::kDetectionsBound),
                "frame set " + std::to_string(set.index) + ": " + std::to_string(truncated) +
                    " of its smallest regions left out (the IDL holds " + std::to_string(dds::kDetectionsBound) + ")");
    std::lock_guard<std::mutex> lock(result_mutex_);
    regions_truncated_ += static_cast<long>(truncated);
  }
  detections_.write(out, set.capture);  // capture-stamped: the budget runs from capture
  // the builder's own side of the contract: capture to detections written, every frame set
  if (ns_to_ms(done - set.capture) > budget_ms_) {
    node_.raise(dds::alarm_kind::kProcessingOverBudget, dds::topics::object_detections(), ns_to_ms(done - set.capture), budget_ms_,
                "frame set " + std::to_string(set.index) + " took longer from capture to detections than the budget");
    std::lock_guard<std::mutex> lock(result_mutex_);
    ++over_budget_;
  }
  const double ms = std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
  std::lock_guard<std::mutex> lock(result_mutex_);
  last_occupied_ = std::move(result.occupied);
  last_capture_ = set.capture;
  ++sets_processed_;
  carve_ms_sum_ += ms;
  carve_ms_max_ = std::max(carve_ms_max_, ms);
}

void OccupancyComponent::publish_map(TimeNs) {
  std::vector<std::int32_t> occupied;
  TimeNs capture;
  {
    std::lock_guard<std::mutex> lock(result_mutex_);
    if (last_capture_ == 0) return;
    occupied = last_occupied_;
    capture = last_capture_;
  }
  // OctoMap updates run at well under a million nodes a second: feed it only the change
  std::vector<std::int32_t> added, removed;
  std::set_difference(occupied.begin(), occupied.end(), in_tree_.begin(), in_tree_.end(), std::back_inserter(added));
  std::set_difference(in_tree_.begin(), in_tree_.end(), occupied.begin(), occupied.end(), std::back_inserter(removed));
  auto point = [this](std::int32_t v) {
    const Vec3 p = builder_.grid().centre_of(v);
    return octomap::point3d(static_cast<float>(p.x()), static_cast<float>(p.y()), static_cast<float>(p.z()));
  };
  // seen empty now: free (a visual hull knows it), occupied: at the clamping maximum
  for (const auto v : removed) tree_->setNodeValue(point(v), tree_->getClampingThresMinLog(), true);
  for (const auto v : added) tree_->setNodeValue(point(v), tree_->getClampingThresMaxLog(), true);
  if (!added.empty() || !removed.empty()) tree_->updateInnerOccupancy();
  in_tree_ = std::move(occupied);
  // the .bt format: OcTree::writeBinaryConst's header (written here, as that call also
  // prints progress to stdout) followed by the tree's binary data
  std::ostringstream bin;
  bin << "# Octomap OcTree binary file\nid " << tree_->getTreeType() << "\nsize " << tree_->size() << "\nres "
      << tree_->getResolution() << "\ndata\n";
  tree_->writeBinaryData(bin);
  const std::string s = bin.str();
  OccupancyMap m;
  m.capture_ns(static_cast<unsigned long long>(capture));
  m.resolution_m(builder_.grid().voxel_size());
  m.occupied_voxels(static_cast<uint32_t>(in_tree_.size()));
  m.octomap_binary().assign(s.begin(), s.end());
  map_.write(m, capture);
  std::lock_guard<std::mutex> lock(result_mutex_);
  map_nodes_updated_ += static_cast<long>(added.size() + removed.size());
  ++maps_published_;
}

nlohmann::json OccupancyComponent::report() const {
  nlohmann::json cams = nlohmann::json::array();
  long joined, dropped, tables;
  double table_ms;
  {
    std::lock_guard<std::mutex> lock(mutex_);
    joined = cameras_joined_;
    dropped = cameras_dropped_;
    tables = tables_built_;
    table_ms = table_build_ms_max_;
    for (const auto& s : slots_)
      cams.push_back(
          {{"id", s.camera_id},
           {"camera_info", s.info_source.empty() ? nlohmann::json(nullptr) : nlohmann::json(s.info_source)},
           {"background", s.background_file.empty() ? nlohmann::json(nullptr) : nlohmann::json(s.background_file)},
           {"frames_uncalibrated", s.frames_uncalibrated}});
  }
  std::lock_guard<std::mutex> lock(result_mutex_);
  return {{"cameras", cams},
          {"grid", {builder_.grid().size_x(), builder_.grid().size_y(), builder_.grid().size_z()}},
          {"voxel_m", builder_.grid().voxel_size()},
          {"frame_sets_processed", sets_processed_},
          {"frame_sets_incomplete", sets_incomplete_},
          {"frame_sets_dropped", sets_dropped_},
          {"frames_malformed", frames_bad_},
          {"frame_sets_over_budget", over_budget_},
          {"regions_truncated", regions_truncated_},
          {"cameras_joined", joined},
          {"cameras_dropped", dropped},
          {"tables_built", tables},
          {"table_build_ms_max", table_ms},
          {"threads", builder_.threads()},
          {"maps_published", maps_published_},
          {"map_nodes_updated", map_nodes_updated_},
          {"carve_ms_mean", sets_processed_ ? carve_ms_sum_ / sets_processed_ : 0.0},
          {"carve_ms_max", carve_ms_max_}};
}

}  // namespace manyeyes
