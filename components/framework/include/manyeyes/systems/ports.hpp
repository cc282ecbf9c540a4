#pragma once
// The workcell's ports: every topic of the bus with its role and IDL type (docs/qos-contracts.md).
#include "Alarm.h"
#include "AlterCommand.h"
#include "CameraInfo.h"
#include "JointState.h"
#include "LampCommand.h"
#include "ObjectDetections.h"
#include "OccupancyMap.h"
#include "ProtectiveField.h"
#include "SimTruth.h"
#include "SupervisorStatus.h"
#include "TrackedObject.h"
#include "manyeyes/dds/plain_camera_frame.hpp"
#include "manyeyes/systems/port.hpp"

namespace manyeyes::ports {

// CameraFrame as its plain layout: a camera renders into a loan and a reader on this host reads it in place
inline constexpr systems::Port<PlainCameraFrame> kCameraFrame{"camera_frame", "CameraFrame",
                                                              "manyeyes/camera/{}/frame"};
inline constexpr systems::Port<::CameraInfo> kCameraInfo{"camera_info", "CameraInfo", "manyeyes/camera/{}/info"};
inline constexpr systems::Port<::JointState> kJointState{"joint_state", "JointState", "manyeyes/robot/joint_state"};
inline constexpr systems::Port<::AlterCommand> kAlterCommand{"alter_command", "AlterCommand", "manyeyes/robot/alter"};
inline constexpr systems::Port<::ObjectDetections> kObjectDetections{"object_detections", "ObjectDetections",
                                                                     "manyeyes/occupancy/detections"};
inline constexpr systems::Port<::ProtectiveField> kProtectiveField{"protective_field", "ProtectiveField",
                                                                   "manyeyes/occupancy/field"};
inline constexpr systems::Port<::OccupancyMap> kOccupancyMap{"occupancy_map", "OccupancyMap", "manyeyes/occupancy/map"};
inline constexpr systems::Port<::TrackedObject> kTrackedObject{"tracked_object", "TrackedObject",
                                                               "manyeyes/tracker/object"};
inline constexpr systems::Port<::Alarm> kAlarm{"alarm", "Alarm", "manyeyes/alarms"};
inline constexpr systems::Port<::SimTruth> kSimTruth{"sim_truth", "SimTruth", "manyeyes/sim/truth"};
inline constexpr systems::Port<::LampCommand> kLamp{"lamp", "LampCommand", "manyeyes/robot/lamp"};
inline constexpr systems::Port<::SupervisorStatus> kSupervisorStatus{"supervisor_status", "SupervisorStatus",
                                                                     "manyeyes/robot/supervisor"};

}  // namespace manyeyes::ports
