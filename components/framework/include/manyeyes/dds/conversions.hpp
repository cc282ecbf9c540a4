#pragma once
// Conversions between the IDL types and the core's types, in one place.
#include <array>
#include <string>

#include <nlohmann/json.hpp>

#include "Alarm.h"
#include "CameraInfo.h"
#include "manyeyes/camera_model.hpp"
#include "manyeyes/time.hpp"

namespace manyeyes::dds {

inline Vec3 to_vec3(const std::array<double, 3>& a) { return Vec3(a[0], a[1], a[2]); }
inline std::array<double, 3> to_array(const Vec3& v) { return {v.x(), v.y(), v.z()}; }

CameraInfo to_camera_info(int id, const CameraModel& model, const std::string& source, TimeNs stamp);
CameraModel to_camera_model(const CameraInfo& info);

// An alarm sample as JSON (docs/run-report.md, alarm_log).
nlohmann::json to_json(const Alarm& alarm);

}  // namespace manyeyes::dds
