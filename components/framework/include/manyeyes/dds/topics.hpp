#pragma once
// Topic names of the workcell. One unkeyed topic per camera (a keyed topic for all cameras
// lost frames in Fast DDS 2.9).
#include <string>
#include <vector>

#include "manyeyes/cell_config.hpp"
#include "manyeyes/dds/raw_type.hpp"

namespace manyeyes::dds::topics {

inline std::string camera_frame(int camera) { return "manyeyes/camera/" + std::to_string(camera) + "/frame"; }
inline std::string camera_info(int camera) { return "manyeyes/camera/" + std::to_string(camera) + "/info"; }
inline std::string joint_state() { return "manyeyes/robot/joint_state"; }
inline std::string alter_command() { return "manyeyes/robot/alter"; }
inline std::string object_detections() { return "manyeyes/occupancy/detections"; }
inline std::string occupancy_map() { return "manyeyes/occupancy/map"; }
inline std::string tracked_object() { return "manyeyes/tracker/object"; }
inline std::string alarms() { return "manyeyes/alarms"; }
inline std::string sim_truth() { return "manyeyes/sim/truth"; }
inline std::string lamp() { return "manyeyes/robot/lamp"; }

// Every topic of a cell with this config: what `manyeyes record` records by default.
inline std::vector<TopicSpec> workcell(const CellConfig& cell) {
  std::vector<TopicSpec> t;
  for (const auto& c : cell.cameras) {
    t.push_back({camera_frame(c.id), "camera_frame", "CameraFrame"});
    t.push_back({camera_info(c.id), "camera_info", "CameraInfo"});
  }
  t.push_back({joint_state(), "joint_state", "JointState"});
  t.push_back({alter_command(), "alter_command", "AlterCommand"});
  t.push_back({object_detections(), "object_detections", "ObjectDetections"});
  t.push_back({occupancy_map(), "occupancy_map", "OccupancyMap"});
  t.push_back({tracked_object(), "tracked_object", "TrackedObject"});
  t.push_back({alarms(), "alarm", "Alarm"});
  t.push_back({sim_truth(), "sim_truth", "SimTruth"});
  t.push_back({lamp(), "lamp", "LampCommand"});
  return t;
}

}  // namespace manyeyes::dds::topics
