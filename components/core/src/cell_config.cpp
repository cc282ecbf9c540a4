#include "manyeyes/cell_config.hpp"

#include <yaml-cpp/yaml.h>

#include <algorithm>
#include <cmath>
#include <set>
#include <sstream>

#include "manyeyes/errors.hpp"

namespace manyeyes {
namespace {

constexpr double kDeg = 3.14159265358979323846 / 180.0;

class Reader {
 public:
  explicit Reader(std::string file) : file_(std::move(file)) {}

  void keys(const YAML::Node& n, const std::string& where, std::set<std::string> allowed) const {
    if (!n.IsMap()) fail(where, "(not a map)", "must be a mapping");
    std::set<std::string> seen;
    for (const auto& kv : n) {
      const auto k = kv.first.as<std::string>();
      if (!seen.insert(k).second)
        fail(where.empty() ? k : where + "." + k, "(given twice)", "each key may appear once");
      if (!allowed.count(k)) {
        std::string list;
        for (const auto& a : allowed) list += (list.empty() ? "" : ", ") + a;
        fail(where.empty() ? k : where + "." + k, "(unknown key)", "allowed keys: " + list);
      }
    }
  }

  double num(const YAML::Node& n, const std::string& field, double lo, double hi, bool lo_open = false) const {
    double v;
    try {
      v = n.as<double>();
    } catch (const YAML::Exception&) {
      fail(field, YAML::Dump(n), "must be a number");
    }
    if (!std::isfinite(v) || v > hi || (lo_open ? v <= lo : v < lo)) {
      std::ostringstream s;
      s << "must be in " << (lo_open ? "(" : "[") << lo << ", " << hi << "]";
      fail(field, YAML::Dump(n), s.str());
    }
    return v;
  }

  int integer(const YAML::Node& n, const std::string& field, int lo, int hi) const {
    const double v = num(n, field, lo, hi);
    if (v != std::floor(v)) fail(field, YAML::Dump(n), "must be an integer");
    return static_cast<int>(v);
  }

  Vec3 vec3(const YAML::Node& n, const std::string& field, double lo, double hi) const {
    if (!n.IsSequence() || n.size() != 3) fail(field, YAML::Dump(n), "must be [x, y, z]");
    return Vec3(num(n[0], field + "[0]", lo, hi), num(n[1], field + "[1]", lo, hi), num(n[2], field + "[2]", lo, hi));
  }

  // A grid's voxel size, bounds and camera quorum (the occupancy grid, the protective field).
  void grid(const YAML::Node& n, const std::string& section, double voxel_lo, double voxel_hi, double max_voxels,
            std::size_t cameras, double& voxel, Vec3& lo, Vec3& hi, int& min_cameras) const {
    if (n["voxel_m"]) voxel = num(n["voxel_m"], section + ".voxel_m", voxel_lo, voxel_hi);
    if (n["bounds_min_m"]) lo = vec3(n["bounds_min_m"], section + ".bounds_min_m", -10, 10);
    if (n["bounds_max_m"]) hi = vec3(n["bounds_max_m"], section + ".bounds_max_m", -10, 10);
    for (int k = 0; k < 3; ++k)
      if (hi[k] <= lo[k] + voxel)
        fail(section + ".bounds_max_m[" + std::to_string(k) + "]", std::to_string(hi[k]),
             "must exceed bounds_min_m by at least one voxel");
    const double voxels = ((hi - lo) / voxel).prod();
    if (voxels > max_voxels)
      fail(section + ".voxel_m", std::to_string(voxel),
           "the grid would hold " + std::to_string(static_cast<long>(voxels)) + " voxels; at most " +
               std::to_string(static_cast<long>(max_voxels)));
    if (n["min_cameras"]) min_cameras = integer(n["min_cameras"], section + ".min_cameras", 1, 64);
    if (min_cameras > static_cast<int>(cameras))
      fail(section + ".min_cameras", std::to_string(min_cameras),
           "must be at most the number of cameras (" + std::to_string(cameras) + ")");
  }

  [[noreturn]] void fail(const std::string& field, const std::string& value, const std::string& allowed) const {
    throw InputError(file_, field, value, allowed);
  }

 private:
  std::string file_;
};

}  // namespace

OccupancyConfig CellConfig::field_grid() const {
  OccupancyConfig g = occupancy;
  g.voxel_m = field.voxel_m;
  g.bounds_min = field.bounds_min;
  g.bounds_max = field.bounds_max;
  g.min_cameras = field.min_cameras;
  g.robot_margin_m = field.robot_margin_m;
  g.min_detection_voxels = field.min_region_voxels;
  return g;
}

const TaskConfig& CellConfig::task(const std::string& name) const {
  std::string names;
  for (const auto& t : tasks) {
    if (t.name == name) return t;
    names += (names.empty() ? "" : ", ") + t.name;
  }
  throw InputError(source_file, "tasks", name, "one of the cell's tasks: " + names);
}

const CameraPlacement* CellConfig::camera(int camera_id) const {
  for (const auto& c : cameras)
    if (c.id == camera_id) return &c;
  return nullptr;
}

CameraModel CellConfig::true_model(int camera_id) const {
  const CameraPlacement* c = camera(camera_id);
  if (!c) throw InputError(source_file, "cameras", "id " + std::to_string(camera_id), "a camera listed in the config");
  if (!c->placed)
    throw InputError(source_file, "cameras[id " + std::to_string(camera_id) + "].position_m", "(missing)",
                     "a simulated camera needs position_m, look_at_m and focal_px");
  return CameraModel::look_at(c->intrinsics, c->position, c->look_at);
}

std::vector<CameraModel> CellConfig::camera_models() const {
  std::vector<CameraModel> out;
  for (const auto& c : cameras) out.push_back(true_model(c.id));
  return out;
}

namespace {

void read_cameras(const Reader& r, const YAML::Node& root, CellConfig& c) {
  if (!root["cameras"] || !root["cameras"].IsSequence() || root["cameras"].size() == 0)
    r.fail("cameras", "(missing)", "a list of at least one camera");
  std::set<int> ids;
  for (std::size_t i = 0; i < root["cameras"].size(); ++i) {
    const auto n = root["cameras"][i];
    const std::string f = "cameras[" + std::to_string(i) + "]";
    r.keys(n, f, {"id", "position_m", "look_at_m", "focal_px", "principal_point_px", "width", "height", "distortion"});
    CameraPlacement p;
    p.id = r.integer(n["id"], f + ".id", 0, 63);
    if (!ids.insert(p.id).second) r.fail(f + ".id", std::to_string(p.id), "camera ids must be unique");
    // placement and lens: only a simulated camera has them (a real one is calibrated)
    p.placed = static_cast<bool>(n["position_m"]);
    if (static_cast<bool>(n["look_at_m"]) != p.placed)
      r.fail(f + (p.placed ? ".look_at_m" : ".position_m"), "(missing)",
             "position_m and look_at_m go together (both for a simulated camera, neither for a real one)");
    if (p.placed) {
      p.position = r.vec3(n["position_m"], f + ".position_m", -20, 20);
      p.look_at = r.vec3(n["look_at_m"], f + ".look_at_m", -20, 20);
      if ((p.position - p.look_at).norm() < 0.1)
        r.fail(f + ".look_at_m", "(within 0.1 m of position_m)", "must be away from the camera");
    }
    if (n["width"]) p.intrinsics.width = r.integer(n["width"], f + ".width", 16, 1280);
    if (n["height"]) p.intrinsics.height = r.integer(n["height"], f + ".height", 16, 1024);
    const double focal = n["focal_px"] ? r.num(n["focal_px"], f + ".focal_px", 50, 5000) : 560.0;
    p.intrinsics.fx = p.intrinsics.fy = focal;
    p.intrinsics.cx = (p.intrinsics.width - 1) / 2.0;
    p.intrinsics.cy = (p.intrinsics.height - 1) / 2.0;
    if (const auto pp = n["principal_point_px"]) {
      if (!pp.IsSequence() || pp.size() != 2) r.fail(f + ".principal_point_px", YAML::Dump(pp), "must be [cx, cy]");
      p.intrinsics.cx = r.num(pp[0], f + ".principal_point_px[0]", 0, p.intrinsics.width - 1);
      p.intrinsics.cy = r.num(pp[1], f + ".principal_point_px[1]", 0, p.intrinsics.height - 1);
    }
    if (n["distortion"]) {
      const auto d = n["distortion"];
      if (!d.IsSequence() || d.size() != 5) r.fail(f + ".distortion", YAML::Dump(d), "must be [k1, k2, p1, p2, k3]");
      for (int k = 0; k < 5; ++k)
        p.intrinsics.distortion[k] = r.num(d[k], f + ".distortion[" + std::to_string(k) + "]", -1, 1);
    }
    c.cameras.push_back(p);
  }
}

void read_objects(const Reader& r, const YAML::Node& root, CellConfig& c) {
  if (root["objects"]) {
    if (!root["objects"].IsSequence()) r.fail("objects", "(not a list)", "a list of objects");
    for (std::size_t i = 0; i < root["objects"].size(); ++i) {
      const auto n = root["objects"][i];
      const std::string f = "objects[" + std::to_string(i) + "]";
      r.keys(n, f,
             {"radius_m", "height_m", "start_m", "velocity_m_s", "brightness", "speed_stdev_m_s", "speed_seed",
              "motion", "acceleration_m_s2", "fan_sigma_m_s", "fan_tau_s"});
      ObjectSpec o;
      if (n["radius_m"]) o.radius_m = r.num(n["radius_m"], f + ".radius_m", 0.005, 0.5);
      if (n["height_m"]) o.height_m = r.num(n["height_m"], f + ".height_m", 0.005, 1.0);
      o.start = r.vec3(n["start_m"], f + ".start_m", -5, 5);
      if (n["velocity_m_s"]) o.velocity = r.vec3(n["velocity_m_s"], f + ".velocity_m_s", -2, 2);
      if (n["brightness"]) o.brightness = r.num(n["brightness"], f + ".brightness", 0, 255);
      if (n["speed_stdev_m_s"]) o.speed_stdev_m_s = r.num(n["speed_stdev_m_s"], f + ".speed_stdev_m_s", 0, 0.1);
      if (n["speed_seed"])
        o.speed_seed = static_cast<unsigned>(r.integer(n["speed_seed"], f + ".speed_seed", 0, 1 << 30));
      if (n["motion"]) {
        o.motion = n["motion"].as<std::string>();
        if (o.motion != "belt" && o.motion != "accelerating" && o.motion != "fan")
          r.fail(f + ".motion", o.motion, "must be 'belt', 'accelerating' or 'fan'");
      }
      if (n["acceleration_m_s2"]) o.acceleration_m_s2 = r.num(n["acceleration_m_s2"], f + ".acceleration_m_s2", -5, 5);
      if (n["fan_sigma_m_s"]) o.fan_sigma_m_s = r.num(n["fan_sigma_m_s"], f + ".fan_sigma_m_s", 0, 1);
      if (n["fan_tau_s"]) o.fan_tau_s = r.num(n["fan_tau_s"], f + ".fan_tau_s", 0.01, 60);
      c.objects.push_back(o);
    }
  }
  if (c.objects.size() > 16) r.fail("objects", std::to_string(c.objects.size()), "at most 16 objects");
}

void read_render_and_robot(const Reader& r, const YAML::Node& root, CellConfig& c) {
  if (const auto n = root["render"]) {
    r.keys(n, "render", {"noise_sigma", "gain_flicker", "seed", "threads"});
    if (n["noise_sigma"]) c.render.noise_sigma = r.num(n["noise_sigma"], "render.noise_sigma", 0, 50);
    if (n["gain_flicker"]) c.render.gain_flicker = r.num(n["gain_flicker"], "render.gain_flicker", 0, 0.2);
    if (n["seed"]) c.render.seed = static_cast<unsigned>(r.integer(n["seed"], "render.seed", 0, 1 << 30));
    if (n["threads"]) c.render.threads = r.integer(n["threads"], "render.threads", 1, 64);
  }
  if (const auto n = root["robot"]) {
    r.keys(n, "robot",
           {"home_joints_deg", "alter_max_step_mm", "motion_lag_ms", "motion_lag_spread_ms", "tool_length_m",
            "lamp_offset_m", "lamp_radius_m", "max_tool_speed_m_s", "stop_t_acc_ms", "protective_clear_s", "envelope",
            "max_blind_s"});
    if (n["max_blind_s"]) c.robot.max_blind_s = r.num(n["max_blind_s"], "robot.max_blind_s", 0, 5);
    if (n["max_tool_speed_m_s"])
      c.robot.max_tool_speed_m_s = r.num(n["max_tool_speed_m_s"], "robot.max_tool_speed_m_s", 0.01, 10);
    if (n["stop_t_acc_ms"]) c.robot.stop_t_acc_ms = r.num(n["stop_t_acc_ms"], "robot.stop_t_acc_ms", 1, 1000);
    if (n["protective_clear_s"])
      c.robot.protective_clear_s = r.num(n["protective_clear_s"], "robot.protective_clear_s", 0, 60);
    if (const auto e = n["envelope"]) {
      r.keys(e, "robot.envelope", {"fence_min_m", "fence_max_m", "joint_speed_deg_s"});
      if (e["fence_min_m"]) c.robot.fence_min = r.vec3(e["fence_min_m"], "robot.envelope.fence_min_m", -10, 10);
      if (e["fence_max_m"]) c.robot.fence_max = r.vec3(e["fence_max_m"], "robot.envelope.fence_max_m", -10, 10);
      for (int k = 0; k < 3; ++k)
        if (c.robot.fence_max[k] <= c.robot.fence_min[k])
          r.fail("robot.envelope.fence_max_m[" + std::to_string(k) + "]", std::to_string(c.robot.fence_max[k]),
                 "must exceed fence_min_m[" + std::to_string(k) + "] (" + std::to_string(c.robot.fence_min[k]) + ")");
      if (const auto j = e["joint_speed_deg_s"]) {
        if (!j.IsSequence() || j.size() != 6)
          r.fail("robot.envelope.joint_speed_deg_s", YAML::Dump(j), "six joint speeds in degrees per second");
        for (int k = 0; k < 6; ++k)
          c.robot.joint_speed_rad_s[k] =
              kDeg * r.num(j[k], "robot.envelope.joint_speed_deg_s[" + std::to_string(k) + "]", 1, 2000);
      }
    }
    if (n["lamp_offset_m"])
      c.robot.geometry.lamp_offset_m = r.vec3(n["lamp_offset_m"], "robot.lamp_offset_m", -0.5, 0.5);
    if (n["lamp_radius_m"])
      c.robot.geometry.lamp_radius_m = r.num(n["lamp_radius_m"], "robot.lamp_radius_m", 0.003, 0.1);
    if (n["home_joints_deg"]) {
      const auto h = n["home_joints_deg"];
      if (!h.IsSequence() || h.size() != 6)
        r.fail("robot.home_joints_deg", YAML::Dump(h), "six joint angles in degrees");
      for (int k = 0; k < 6; ++k)
        c.robot.home[k] = kDeg * r.num(h[k], "robot.home_joints_deg[" + std::to_string(k) + "]",
                                       c.robot.geometry.lower[k] / kDeg, c.robot.geometry.upper[k] / kDeg);
    }
    if (n["alter_max_step_mm"])
      c.robot.alter_max_step_m = 1e-3 * r.num(n["alter_max_step_mm"], "robot.alter_max_step_mm", 0, 50, true);
    if (n["motion_lag_ms"]) c.robot.motion_lag_ms = r.num(n["motion_lag_ms"], "robot.motion_lag_ms", 0, 2000);
    if (n["motion_lag_spread_ms"])
      c.robot.motion_lag_spread_ms = r.num(n["motion_lag_spread_ms"], "robot.motion_lag_spread_ms", 0, 1000);
    if (n["tool_length_m"]) c.robot.geometry.tool_length_m = r.num(n["tool_length_m"], "robot.tool_length_m", 0.0, 0.5);
  }
}

void read_safety(const Reader& r, const YAML::Node& root, CellConfig& c) {
  c.field.min_cameras = c.occupancy.min_cameras;  // unless given
  if (const auto n = root["protective_field"]) {
    r.keys(n, "protective_field",
           {"enabled", "voxel_m", "bounds_min_m", "bounds_max_m", "min_cameras", "min_region_voxels", "robot_margin_m",
            "human_speed_m_s"});
    auto& f = c.field;
    if (n["enabled"]) {
      try {
        f.enabled = n["enabled"].as<bool>();
      } catch (const YAML::Exception&) {
        r.fail("protective_field.enabled", YAML::Dump(n["enabled"]), "true or false");
      }
    }
    r.grid(n, "protective_field", 0.01, 0.25, 1.0e6, c.cameras.size(), f.voxel_m, f.bounds_min, f.bounds_max,
           f.min_cameras);
    if (n["min_region_voxels"])
      f.min_region_voxels = r.integer(n["min_region_voxels"], "protective_field.min_region_voxels", 1, 1000);
    if (n["robot_margin_m"]) f.robot_margin_m = r.num(n["robot_margin_m"], "protective_field.robot_margin_m", 0, 0.5);
    if (f.robot_margin_m < 0.5 * std::sqrt(3.0) * f.voxel_m)
      r.fail("protective_field.robot_margin_m", std::to_string(f.robot_margin_m),
             "must be at least half a voxel's diagonal (" + std::to_string(0.5 * std::sqrt(3.0) * f.voxel_m) +
                 " m): a voxel whose centre is further from the arm may still hold part of it");
    if (n["human_speed_m_s"])
      f.human_speed_m_s = r.num(n["human_speed_m_s"], "protective_field.human_speed_m_s", 0.1, 5);
  }
  if (const auto n = root["intruder"]) {
    r.keys(n, "intruder", {"enter_s", "speed_m_s", "from_m", "to_m", "dwell_s", "radius_m", "length_m", "bottom_z_m"});
    auto& i = c.intruder;
    i.set = true;
    if (n["enter_s"]) i.enter_s = r.num(n["enter_s"], "intruder.enter_s", 0, 3600);
    if (n["speed_m_s"]) i.speed_m_s = r.num(n["speed_m_s"], "intruder.speed_m_s", 0.01, 5, true);
    if (n["from_m"]) i.from = r.vec3(n["from_m"], "intruder.from_m", -10, 10);
    if (n["to_m"]) i.to = r.vec3(n["to_m"], "intruder.to_m", -10, 10);
    if (n["dwell_s"]) i.dwell_s = r.num(n["dwell_s"], "intruder.dwell_s", 0, 3600);
    if (n["radius_m"]) i.radius_m = r.num(n["radius_m"], "intruder.radius_m", 0.01, 0.5);
    if (n["length_m"]) i.length_m = r.num(n["length_m"], "intruder.length_m", 0.05, 2.5);
    if (n["bottom_z_m"]) i.bottom_z_m = r.num(n["bottom_z_m"], "intruder.bottom_z_m", 0, 2.5);
    if ((i.to - i.from).head<2>().norm() < 1e-3)
      r.fail("intruder.to_m", YAML::Dump(n["to_m"]), "must differ from from_m in x or y (it walks in horizontally)");
  }
}

void read_pipeline(const Reader& r, const YAML::Node& root, CellConfig& c) {
  if (const auto n = root["occupancy"]) {
    r.keys(n, "occupancy",
           {"voxel_m", "bounds_min_m", "bounds_max_m", "min_cameras", "max_cameras", "diff_threshold", "robot_margin_m",
            "robot_mask_margin_m", "min_detection_voxels", "threads"});
    auto& o = c.occupancy;
    r.grid(n, "occupancy", 0.002, 0.5, 2.0e7, c.cameras.size(), o.voxel_m, o.bounds_min, o.bounds_max, o.min_cameras);
    if (n["max_cameras"])
      o.max_cameras =
          r.integer(n["max_cameras"], "occupancy.max_cameras", std::max(1, static_cast<int>(c.cameras.size())), 32);
    if (n["diff_threshold"]) o.diff_threshold = r.integer(n["diff_threshold"], "occupancy.diff_threshold", 1, 254);
    if (n["robot_margin_m"]) o.robot_margin_m = r.num(n["robot_margin_m"], "occupancy.robot_margin_m", 0, 0.5);
    if (n["robot_mask_margin_m"])
      o.robot_mask_margin_m = r.num(n["robot_mask_margin_m"], "occupancy.robot_mask_margin_m", 0, 0.5);
    if (n["threads"]) o.threads = r.integer(n["threads"], "occupancy.threads", 1, 64);
    if (n["min_detection_voxels"])
      o.min_detection_voxels = r.integer(n["min_detection_voxels"], "occupancy.min_detection_voxels", 1, 100000);
  }
  // unless given, room for every camera the config lists
  if (!root["occupancy"] || !root["occupancy"]["max_cameras"])
    c.occupancy.max_cameras = std::max(c.occupancy.max_cameras, static_cast<int>(c.cameras.size()));
  if (const auto n = root["tracker"]) {
    r.keys(n, "tracker",
           {"model", "measurement_sigma_m", "accel_sigma_m_s2", "jerk_sigma_m_s3", "min_updates", "gate_m",
            "reacquire_after", "target_max_width_m", "target_max_height_m"});
    auto& t = c.tracker;
    if (n["target_max_width_m"])
      t.target_max_width_m = r.num(n["target_max_width_m"], "tracker.target_max_width_m", 0.005, 2);
    if (n["target_max_height_m"])
      t.target_max_height_m = r.num(n["target_max_height_m"], "tracker.target_max_height_m", 0.005, 2);
    if (n["model"]) {
      t.model = n["model"].as<std::string>();
      if (t.model != "constant_velocity" && t.model != "constant_acceleration")
        r.fail("tracker.model", t.model, "must be 'constant_velocity' or 'constant_acceleration'");
    }
    if (n["jerk_sigma_m_s3"]) t.jerk_sigma_m_s3 = r.num(n["jerk_sigma_m_s3"], "tracker.jerk_sigma_m_s3", 0, 1000, true);
    if (n["reacquire_after"]) t.reacquire_after = r.integer(n["reacquire_after"], "tracker.reacquire_after", 1, 100000);
    if (n["measurement_sigma_m"])
      t.measurement_sigma_m = r.num(n["measurement_sigma_m"], "tracker.measurement_sigma_m", 0, 1, true);
    if (n["accel_sigma_m_s2"])
      t.accel_sigma_m_s2 = r.num(n["accel_sigma_m_s2"], "tracker.accel_sigma_m_s2", 0, 100, true);
    if (n["min_updates"]) t.min_updates = r.integer(n["min_updates"], "tracker.min_updates", 1, 1000);
    if (n["gate_m"]) t.gate_m = r.num(n["gate_m"], "tracker.gate_m", 0, 10, true);
  }
  c.tracker.size_tolerance_m = c.occupancy.voxel_m / 2;  // region sizes are whole voxels
  if (const auto n = root["commander"]) {
    r.keys(n, "commander",
           {"hover_height_m", "follow_s", "rim_clearance_m", "strategy", "lunge_steps", "max_impact_sigma_m",
            "blend_t_acc_ms"});
    if (n["blend_t_acc_ms"])
      c.commander.blend_t_acc_s = r.num(n["blend_t_acc_ms"], "commander.blend_t_acc_ms", 0, 200) / 1e3;
    if (n["max_impact_sigma_m"])
      c.commander.max_impact_sigma_m = r.num(n["max_impact_sigma_m"], "commander.max_impact_sigma_m", 0, 1, true);
    auto& m = c.commander;
    if (n["hover_height_m"]) m.hover_height_m = r.num(n["hover_height_m"], "commander.hover_height_m", 0.05, 1.0);
    if (n["follow_s"]) m.follow_s = r.num(n["follow_s"], "commander.follow_s", 0, 60);
    if (n["rim_clearance_m"]) m.rim_clearance_m = r.num(n["rim_clearance_m"], "commander.rim_clearance_m", 0, 0.1);
    if (n["strategy"]) {
      m.strategy = n["strategy"].as<std::string>();
      if (m.strategy != "predicted" && m.strategy != "measured")
        r.fail("commander.strategy", m.strategy, "must be 'predicted' or 'measured'");
    }
    if (n["lunge_steps"]) {
      m.lunge_steps = n["lunge_steps"].as<std::string>();
      if (m.lunge_steps != "eq_3_5" && m.lunge_steps != "smallest")
        r.fail("commander.lunge_steps", m.lunge_steps, "must be 'eq_3_5' or 'smallest'");
    }
  }
}

// The tasks: the defaults (the catch from the robot's bowl), then what `tasks:` changes.
void read_tasks(const Reader& r, const YAML::Node& root, CellConfig& c) {
  TaskConfig catch_task;
  catch_task.name = "catch";
  catch_task.radius_m = c.robot.geometry.tool_radius_m;
  catch_task.hover_height_m = c.commander.hover_height_m;
  TaskConfig scoop;
  scoop.name = "scoop";
  scoop.shape = "box";
  scoop.width_m = 0.11;
  scoop.length_m = 0.10;
  scoop.hover_height_m = 0.08;
  scoop.approach_offset = Vec3(-0.10, 0, 0);  // from the robot's side of the belt
  TaskConfig trap;
  trap.name = "trap";
  trap.radius_m = 0.055;
  trap.hover_height_m = 0.12;
  trap.exit_y_m = 0.30;
  c.tasks = {catch_task, scoop, trap};
  if (const auto n = root["tasks"]) {
    r.keys(n, "tasks", {"catch", "scoop", "trap"});
    for (auto& t : c.tasks) {
      const auto m = n[t.name];
      if (!m) continue;
      const std::string f = "tasks." + t.name;
      r.keys(m, f,
             t.shape == "box" ? std::set<std::string>{"width_m", "length_m", "hover_height_m", "approach_offset_m"}
                              : std::set<std::string>{"radius_m", "hover_height_m", "approach_offset_m", "exit_y_m"});
      if (m["radius_m"]) t.radius_m = r.num(m["radius_m"], f + ".radius_m", 0.005, 0.5);
      if (m["width_m"]) t.width_m = r.num(m["width_m"], f + ".width_m", 0.01, 1.0);
      if (m["length_m"]) t.length_m = r.num(m["length_m"], f + ".length_m", 0.01, 1.0);
      if (m["hover_height_m"]) t.hover_height_m = r.num(m["hover_height_m"], f + ".hover_height_m", 0.02, 1.0);
      if (m["approach_offset_m"]) {
        t.approach_offset = r.vec3(m["approach_offset_m"], f + ".approach_offset_m", -0.5, 0.5);
        if (t.approach_offset.z() != 0)
          r.fail(f + ".approach_offset_m[2]", std::to_string(t.approach_offset.z()),
                 "must be 0 (the offset is horizontal; the height is hover_height_m)");
      }
      if (m["exit_y_m"]) t.exit_y_m = r.num(m["exit_y_m"], f + ".exit_y_m", -5, 5);
    }
  }
  const double object_r = c.objects.empty() ? 0 : c.objects.front().radius_m;
  for (const auto& t : c.tasks) {
    const double inner = t.shape == "box" ? 0.5 * std::min(t.width_m, t.length_m) : t.radius_m;
    if (inner <= object_r)
      r.fail("tasks." + t.name + (t.shape == "box" ? ".width_m" : ".radius_m"),
             std::to_string(t.shape == "box" ? std::min(t.width_m, t.length_m) : t.radius_m),
             "must leave room for the object (radius " + std::to_string(object_r) + " m)");
  }
  if (const auto n = root["flexible_effector"]) {
    r.keys(n, "flexible_effector", {"natural_hz", "damping_ratio", "max_deflection_m"});
    auto& e = c.flexible_effector;
    if (n["natural_hz"]) e.natural_hz = r.num(n["natural_hz"], "flexible_effector.natural_hz", 0.5, 100);
    if (n["damping_ratio"]) e.damping_ratio = r.num(n["damping_ratio"], "flexible_effector.damping_ratio", 0.01, 0.99);
    if (n["max_deflection_m"])
      e.max_deflection_m = r.num(n["max_deflection_m"], "flexible_effector.max_deflection_m", 0, 0.1);
  }
  c.flexible_effector.kind = "flexible";
}

void read_setup(const Reader& r, const YAML::Node& root, CellConfig& c) {
  if (const auto n = root["calibration"]) {
    r.keys(n, "calibration",
           {"grid", "box_min_m", "box_max_m", "blink_half_period_ms", "frames_per_state", "min_points",
            "max_residual_px", "speed_m_s"});
    auto& k = c.calibration;
    if (const auto g = n["grid"]) {
      if (!g.IsSequence() || g.size() != 3) r.fail("calibration.grid", YAML::Dump(g), "must be [nx, ny, nz]");
      for (int i = 0; i < 3; ++i) k.grid[i] = r.integer(g[i], "calibration.grid[" + std::to_string(i) + "]", 1, 20);
    }
    if (n["box_min_m"]) k.box_min = r.vec3(n["box_min_m"], "calibration.box_min_m", -3, 3);
    if (n["box_max_m"]) k.box_max = r.vec3(n["box_max_m"], "calibration.box_max_m", -3, 3);
    for (int i = 0; i < 3; ++i)
      if (k.box_max[i] < k.box_min[i] || (k.grid[i] > 1 && k.box_max[i] == k.box_min[i]))
        r.fail("calibration.box_max_m[" + std::to_string(i) + "]", std::to_string(k.box_max[i]),
               "must exceed box_min_m[" + std::to_string(i) + "] (" + std::to_string(k.box_min[i]) + ")");
    if (n["blink_half_period_ms"])
      k.blink_half_period_ms = r.num(n["blink_half_period_ms"], "calibration.blink_half_period_ms", 40, 2000);
    if (n["frames_per_state"])
      k.frames_per_state = r.integer(n["frames_per_state"], "calibration.frames_per_state", 1, 100);
    if (n["min_points"]) k.min_points = r.integer(n["min_points"], "calibration.min_points", 8, 10000);
    if (n["max_residual_px"]) k.max_residual_px = r.num(n["max_residual_px"], "calibration.max_residual_px", 0.05, 50);
    if (n["speed_m_s"]) k.speed_m_s = r.num(n["speed_m_s"], "calibration.speed_m_s", 0.01, 2.0);
  }
  c.collage.positions = {Vec3(0.95, 0.0, 0.45), Vec3(0.55, 0.85, 0.55), Vec3(0.55, -0.85, 0.55), Vec3(0.35, 0.6, 1.1),
                         Vec3(0.35, -0.6, 1.1)};
  if (const auto n = root["collage"]) {
    r.keys(n, "collage", {"positions_m", "frames_per_pose", "margin_m", "speed_m_s"});
    auto& k = c.collage;
    if (const auto p = n["positions_m"]) {
      if (!p.IsSequence() || p.size() < 2)
        r.fail("collage.positions_m", YAML::Dump(p), "a list of at least two [x, y, z]");
      k.positions.clear();
      for (std::size_t i = 0; i < p.size(); ++i)
        k.positions.push_back(r.vec3(p[i], "collage.positions_m[" + std::to_string(i) + "]", -3, 3));
    }
    if (n["frames_per_pose"]) k.frames_per_pose = r.integer(n["frames_per_pose"], "collage.frames_per_pose", 1, 100);
    if (n["margin_m"]) k.margin_m = r.num(n["margin_m"], "collage.margin_m", 0, 0.3);
    if (n["speed_m_s"]) k.speed_m_s = r.num(n["speed_m_s"], "collage.speed_m_s", 0.01, 2.0);
  }
}

}  // namespace

CellConfig load_cell_config(const std::string& path) {
  Reader r(path);
  YAML::Node root;
  try {
    root = YAML::LoadFile(path);
  } catch (const YAML::BadFile&) {
    throw InputError(path, "(file)", "(unreadable)", "the cell config must exist and be readable");
  } catch (const YAML::ParserException& e) {
    throw InputError(path, "(syntax)", "line " + std::to_string(e.mark.line + 1),
                     std::string("not valid YAML: ") + e.msg);
  }
  CellConfig c;
  c.source_file = path;
  r.keys(root, "",
         {"cameras", "objects", "render", "robot", "occupancy", "tracker", "commander", "calibration", "collage",
          "demo_duration_s", "table_height_m", "protective_field", "intruder", "tasks", "flexible_effector"});
  read_cameras(r, root, c);
  read_objects(r, root, c);
  read_render_and_robot(r, root, c);
  read_pipeline(r, root, c);
  read_setup(r, root, c);
  read_safety(r, root, c);
  read_tasks(r, root, c);
  // the target's size gate from the objects the cell is for (cell_config.hpp)
  double width = 0, height = 0;
  for (const auto& o : c.objects) {
    width = std::max(width, 2 * o.radius_m);
    height = std::max(height, o.height_m);
  }
  const auto tracker = root["tracker"];
  if (!c.objects.empty() && !(tracker && tracker["target_max_width_m"]))
    c.tracker.target_max_width_m = width + 3 * c.occupancy.voxel_m;
  if (!c.objects.empty() && !(tracker && tracker["target_max_height_m"]))
    c.tracker.target_max_height_m = height + 3 * c.occupancy.voxel_m;
  if (root["demo_duration_s"]) c.demo_duration_s = r.num(root["demo_duration_s"], "demo_duration_s", 0.5, 3600);
  if (root["table_height_m"]) c.table_height_m = r.num(root["table_height_m"], "table_height_m", -1, 2);
  return c;
}

TaskRegion task_region(const TaskConfig& task, double object_radius_m, const EffectorConfig& effector) {
  const double widen = effector.kind == "flexible" ? effector.max_deflection_m : 0.0;
  TaskRegion r;
  r.box = task.shape == "box";
  if (r.box) {
    r.half_x_m = 0.5 * task.width_m - object_radius_m + widen;
    r.half_y_m = 0.5 * task.length_m - object_radius_m + widen;
  } else {
    r.half_x_m = r.half_y_m = task.radius_m - object_radius_m + widen;
  }
  return r;
}

bool TaskRegion::contains(double ex, double ey) const {
  return box ? std::abs(ex) <= half_x_m && std::abs(ey) <= half_y_m : std::hypot(ex, ey) <= half_x_m;
}

}  // namespace manyeyes
