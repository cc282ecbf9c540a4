#pragma once
// Topic names of the workcell. One unkeyed topic per camera (a keyed topic for all cameras
// lost frames in Fast DDS 2.9).
#include <string>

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

}  // namespace manyeyes::dds::topics
