#include "stepped.hpp"

#include <filesystem>

#include "manyeyes/collage.hpp"

#include <cstring>
#include <map>

#include <opencv2/imgcodecs.hpp>

#include "CameraFramePubSubTypes.h"
#include "CameraInfoPubSubTypes.h"
#include "JointStatePubSubTypes.h"
#include "commander/commander_component.hpp"
#include "manyeyes/dds/conversions.hpp"
#include "manyeyes/dds/raw_type.hpp"
#include "manyeyes/errors.hpp"
#include "manyeyes/occupancy_builder.hpp"
#include "manyeyes/storage/mcap.hpp"
#include "robot/robot_component.hpp"

namespace manyeyes {
nlohmann::json SteppedResult::to_json() const {
  nlohmann::json j;
  j["frame_sets"] = frame_sets;
  j["start_ns"] = start;
  j["alters"] = alters;
  for (const auto& d : detections) {
    nlohmann::json r = nlohmann::json::array();
    for (const auto& g : d.regions)
      r.push_back({{"centroid_m", {g.centroid.x(), g.centroid.y(), g.centroid.z()}}, {"voxels", g.voxels}});
    j["detections"].push_back({{"frame_index", d.frame_index}, {"capture_ns", d.capture}, {"regions", r}});
  }
  for (const auto& t : tracks)
    j["tracks"].push_back({{"stamp_ns", t.stamp},
                           {"position_m", {t.state[0], t.state[1], t.state[2]}},
                           {"velocity_m_s", {t.state[3], t.state[4], t.state[5]}}});
  for (const auto& [t, p] : phases) j["phases"].push_back({{"stamp_ns", t}, {"phase", to_string(p)}});
  j["lunge_target_m"] = lunge_target ? nlohmann::json({lunge_target->x(), lunge_target->y(), lunge_target->z()})
                                     : nlohmann::json(nullptr);
  j["final_commanded_m"] = {final_commanded.x(), final_commanded.y(), final_commanded.z()};
  j["last_step_ns"] = last_step;
  return j;
}

SteppedResult replay_stepped(const std::string& mcap, const CellConfig& cell, const dds::ContractSet& contracts,
                             const std::string& backgrounds) {
  SteppedResult out;
  SimulatedClock clock;
  OccupancyBuilder builder(cell.occupancy);
  std::map<int, std::size_t> slot_of;
  for (std::size_t s = 0; s < cell.cameras.size(); ++s) {
    slot_of[cell.cameras[s].id] = s;
    const int id = cell.cameras[s].id;
    const std::string path = collage_background_path(backgrounds, id);
    if (std::filesystem::exists(collage_revealed_path(backgrounds, id))) {  // a collage: pixels it never saw abstain
      auto c = read_collage(backgrounds, id);
      builder.set_background(s, std::move(c->background), std::move(c->revealed));
      continue;
    }
    cv::Mat bg = cv::imread(path, cv::IMREAD_GRAYSCALE);
    if (bg.empty())
      throw InputError(path, "(file)", "(unreadable)", "the stepped replay needs each camera's background");
    builder.set_background(s, bg);
  }
  Rx130Kinematics kinematics(cell.robot.geometry);
  TrackerLogic tracker(cell.tracker, cell.table_height_m);
  CommanderLogic commander(cell.commander, lunge_timing(contracts, cell.robot), cell.table_height_m);
  const TimeNs dq = contracts.role("tracked_object").period();  // Δq
  const TimeNs dc = contracts.role("alter_command").period();   // Δc
  std::vector<bool> calibrated(cell.cameras.size(), false);
  struct Set {
    TimeNs capture = 0;
    std::vector<cv::Mat> frames;
    std::size_t count = 0;
  };
  std::map<std::uint64_t, Set> sets;
  std::vector<JointState> joints;
  TimeNs next_q = 0, next_c = 0;
  CommandPhase phase = CommandPhase::kWaiting;

  auto advance = [&](TimeNs t) {
    if (t <= clock.now()) return;
    // every tick of the tracking line and the control period up to t, in time order
    while (true) {
      const TimeNs due = std::min(next_q, next_c);
      if (due > t) break;
      clock.set(std::max(clock.now(), due));
      if (due == next_q) {
        if (auto e = tracker.tick(due); e && e->valid) {
          out.tracks.push_back(*e);
          commander.on_track(*e, due);
        }
        next_q += dq;
      }
      if (due == next_c) {
        if (commander.started()) {
          if (commander.next_step().norm() > 0) out.last_step = due;
          ++out.alters;
        }
        if (commander.phase() != phase) {
          phase = commander.phase();
          out.phases.emplace_back(due, phase);
        }
        next_c += dc;
      }
    }
    clock.set(t);
  };

  storage::McapReader reader(mcap);
  reader.read([&](const storage::Message& m, const storage::Channel& ch, const storage::Schema* schema) {
    const TimeNs t = static_cast<TimeNs>(m.log_time);
    if (next_q == 0) {
      clock.set(t);
      out.start = t;
      next_q = (t / dq + 1) * dq;  // the tracking line's epoch grid, as live
      next_c = (t / dc + 1) * dc;
    }
    advance(t);
    const std::string type = schema ? schema->name : "";
    if (type == "CameraInfo") {
      CameraInfo ci;
      if (!dds::decode_payload<CameraInfoPubSubType>(m.data, ci))
        throw storage::McapError(mcap, 0, ch.topic + ": a sample does not decode");
      const auto it = slot_of.find(static_cast<int>(ci.camera_id()));
      if (it == slot_of.end()) return;
      builder.set_camera(it->second, dds::to_camera_model(ci));
      calibrated[it->second] = true;
    } else if (type == "JointState") {
      JointState js;
      if (!dds::decode_payload<JointStatePubSubType>(m.data, js))
        throw storage::McapError(mcap, 0, ch.topic + ": a sample does not decode");
      if (!commander.started()) commander.set_start(dds::to_vec3(js.goal_position_m()));
      joints.push_back(js);
      if (joints.size() > 32) joints.erase(joints.begin());
    } else if (type == "CameraFrame") {
      CameraFrame f;
      if (!dds::decode_payload<CameraFramePubSubType>(m.data, f))
        throw storage::McapError(mcap, 0, ch.topic + ": a sample does not decode");
      const auto it = slot_of.find(static_cast<int>(f.camera_id()));
      if (it == slot_of.end() || !calibrated[it->second]) return;
      Set& set = sets[f.frame_index()];
      if (set.frames.empty()) set.frames.resize(cell.cameras.size());
      set.capture = static_cast<TimeNs>(f.capture_ns());
      set.frames[it->second] =
          cv::Mat(static_cast<int>(f.height()), static_cast<int>(f.width()), CV_8UC1, f.pixels().data()).clone();
      ++set.count;
      std::size_t live = 0;
      for (bool c : calibrated) live += c;
      if (set.count < live) return;
      // a complete frame set: the robot as it stood at capture, then the builder
      const JointState* best = dds::nearest_joint_state(joints, set.capture);
      std::optional<LinkCylinders> robot;
      if (best) robot = kinematics.links(best->position_rad());
      std::vector<const cv::Mat*> frames;
      for (const auto& fr : set.frames) frames.push_back(fr.empty() ? nullptr : &fr);
      CarveResult r;
      builder.process(frames, robot ? &*robot : nullptr, r);
      out.detections.push_back({f.frame_index(), set.capture, r.regions});
      tracker.on_detections({set.capture, clock.now(), r.regions});
      ++out.frame_sets;
      sets.erase(sets.begin(), std::next(sets.find(f.frame_index())));  // older incomplete sets are gone
    }
  });
  out.final_commanded = commander.commanded();
  // the lunge's end: where the committed plan left the bowl once its last steps ran out
  if (commander.phase() == CommandPhase::kHolding) out.lunge_target = out.final_commanded;
  return out;
}

}  // namespace manyeyes
