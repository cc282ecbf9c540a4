#pragma once
// Topic names of the workcell, from the ports (manyeyes/systems/ports.hpp), where each is
// written once. One unkeyed topic per camera (a keyed topic for all cameras lost frames in
// Fast DDS 2.9).
#include <string>
#include <vector>

#include "manyeyes/cell_config.hpp"
#include "manyeyes/dds/raw_type.hpp"
#include "manyeyes/systems/ports.hpp"

namespace manyeyes::dds::topics {

inline std::string camera_frame(int camera) { return ports::kCameraFrame.topic(camera); }
inline std::string camera_info(int camera) { return ports::kCameraInfo.topic(camera); }
inline std::string joint_state() { return ports::kJointState.topic(); }
inline std::string alter_command() { return ports::kAlterCommand.topic(); }
inline std::string object_detections() { return ports::kObjectDetections.topic(); }
inline std::string occupancy_map() { return ports::kOccupancyMap.topic(); }
inline std::string tracked_object() { return ports::kTrackedObject.topic(); }
inline std::string alarms() { return ports::kAlarm.topic(); }
inline std::string sim_truth() { return ports::kSimTruth.topic(); }
inline std::string lamp() { return ports::kLamp.topic(); }
inline std::string supervisor_status() { return ports::kSupervisorStatus.topic(); }
inline std::string protective_field() { return ports::kProtectiveField.topic(); }

// Every topic of a cell with this config: what `manyeyes record` records by default.
inline std::vector<TopicSpec> workcell(const CellConfig& cell) {
  auto spec = [](const auto& port, int instance = 0) { return TopicSpec{port.topic(instance), port.role, port.type}; };
  std::vector<TopicSpec> t;
  for (const auto& c : cell.cameras) {
    t.push_back(spec(ports::kCameraFrame, c.id));
    t.push_back(spec(ports::kCameraInfo, c.id));
  }
  for (const TopicSpec& s :
       {spec(ports::kJointState), spec(ports::kAlterCommand), spec(ports::kObjectDetections),
        spec(ports::kOccupancyMap), spec(ports::kTrackedObject), spec(ports::kAlarm), spec(ports::kSimTruth),
        spec(ports::kLamp), spec(ports::kSupervisorStatus), spec(ports::kProtectiveField)})
    t.push_back(s);
  return t;
}

}  // namespace manyeyes::dds::topics
