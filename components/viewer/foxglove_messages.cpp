#include "foxglove_messages.hpp"

#include <octomap/OcTree.h>

#include "AlarmPubSubTypes.h"
#include "CameraFramePubSubTypes.h"
#include "CameraInfoPubSubTypes.h"
#include "JointStatePubSubTypes.h"
#include "ObjectDetectionsPubSubTypes.h"
#include "ProtectiveFieldPubSubTypes.h"
#include "OccupancyMapPubSubTypes.h"
#include "SimTruthPubSubTypes.h"
#include "TrackedObjectPubSubTypes.h"
#include "manyeyes/dds/raw_type.hpp"
#include "manyeyes/dds/topics.hpp"

#include <Eigen/Eigenvalues>
#include <Eigen/Geometry>
#include <algorithm>
#include <map>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <sstream>
#include <stdexcept>

namespace manyeyes::viewer {

using nlohmann::json;

std::string camera_frame_id(std::uint32_t camera_id) { return "camera_" + std::to_string(camera_id); }
std::string channel::image(std::uint32_t camera_id) { return "/" + camera_frame_id(camera_id) + "/image"; }
std::string channel::calibration(std::uint32_t camera_id) { return "/" + camera_frame_id(camera_id) + "/calibration"; }

void check(const ImageOptions& o) {
  if (o.downscale != 1 && o.downscale != 2 && o.downscale != 4 && o.downscale != 8)
    throw std::invalid_argument("image downscale " + std::to_string(o.downscale) + ": allowed are 1, 2, 4, 8");
  if (o.jpeg_quality < 1 || o.jpeg_quality > 100)
    throw std::invalid_argument("JPEG quality " + std::to_string(o.jpeg_quality) + ": allowed is 1-100");
}

const char* image_schema_name(const ImageOptions& o) {
  return o.jpeg ? "foxglove.CompressedImage" : "foxglove.RawImage";
}

std::string base64(const std::uint8_t* data, std::size_t size) {
  static constexpr char kTable[] = "ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/";
  std::string out;
  out.reserve((size + 2) / 3 * 4);
  std::size_t i = 0;
  for (; i + 2 < size; i += 3) {
    const std::uint32_t v = (data[i] << 16) | (data[i + 1] << 8) | data[i + 2];
    out += kTable[(v >> 18) & 63];
    out += kTable[(v >> 12) & 63];
    out += kTable[(v >> 6) & 63];
    out += kTable[v & 63];
  }
  if (i < size) {
    const std::uint32_t v = (data[i] << 16) | (i + 1 < size ? data[i + 1] << 8 : 0);
    out += kTable[(v >> 18) & 63];
    out += kTable[(v >> 12) & 63];
    out += i + 1 < size ? kTable[(v >> 6) & 63] : '=';
    out += '=';
  }
  return out;
}

json timestamp(TimeNs t) {
  if (t < 0) t = 0;
  return {{"sec", t / kNsPerSec}, {"nsec", t % kNsPerSec}};
}

namespace {

json vec3(const Vec3& v) { return {{"x", v.x()}, {"y", v.y()}, {"z", v.z()}}; }
json quat(const Mat3& r) {
  const Eigen::Quaterniond q(r);
  return {{"x", q.x()}, {"y", q.y()}, {"z", q.z()}, {"w", q.w()}};
}
json pose(const Vec3& p, const Mat3& r = Mat3::Identity()) { return {{"position", vec3(p)}, {"orientation", quat(r)}}; }
json color(double r, double g, double b, double a) { return {{"r", r}, {"g", g}, {"b", b}, {"a", a}}; }

// A rotation that takes z onto `dir` (the cylinder and arrow axes are along z and x).
Mat3 z_onto(const Vec3& dir) {
  const Vec3 d = dir.norm() > 0 ? dir.normalized() : Vec3(0, 0, 1);
  return Eigen::Quaterniond::FromTwoVectors(Vec3(0, 0, 1), d).toRotationMatrix();
}
Mat3 x_onto(const Vec3& dir) {
  const Vec3 d = dir.norm() > 0 ? dir.normalized() : Vec3(1, 0, 0);
  return Eigen::Quaterniond::FromTwoVectors(Vec3(1, 0, 0), d).toRotationMatrix();
}

// A SceneEntity with every primitive list present (the schema requires them all).
json entity(TimeNs stamp, const std::string& id, const std::string& frame = kWorldFrame) {
  return {{"timestamp", timestamp(stamp)},
          {"frame_id", frame},
          {"id", id},
          {"lifetime", {{"sec", 0}, {"nsec", 0}}},  // until replaced
          {"frame_locked", false},
          {"metadata", json::array()},
          {"arrows", json::array()},
          {"cubes", json::array()},
          {"spheres", json::array()},
          {"cylinders", json::array()},
          {"lines", json::array()},
          {"triangles", json::array()},
          {"texts", json::array()},
          {"models", json::array()}};
}
json scene(std::vector<json> entities) { return {{"deletions", json::array()}, {"entities", std::move(entities)}}; }
json cylinder(const Cylinder& c, const json& col) {
  const Vec3 axis = c.b - c.a;
  return {{"pose", pose(0.5 * (c.a + c.b), z_onto(axis))},
          {"size", {{"x", 2 * c.radius}, {"y", 2 * c.radius}, {"z", axis.norm()}}},
          {"bottom_scale", 1.0},
          {"top_scale", 1.0},
          {"color", col}};
}
json kv(const std::string& k, const std::string& v) { return {{"key", k}, {"value", v}}; }

// JSON schemas, written from the fields this file sends
json t_num() { return {{"type", "number"}}; }
json t_int() { return {{"type", "integer"}}; }
json t_str() { return {{"type", "string"}}; }
json t_bool() { return {{"type", "boolean"}}; }
json t_obj(const std::map<std::string, json>& props) {
  json p = json::object(), req = json::array();
  for (const auto& [k, v] : props) {
    p[k] = v;
    req.push_back(k);
  }
  return {{"type", "object"}, {"properties", p}, {"required", req}};
}
json t_arr(const json& items) { return {{"type", "array"}, {"items", items}}; }
json t_time() { return t_obj({{"sec", t_int()}, {"nsec", t_int()}}); }
json t_vec3() { return t_obj({{"x", t_num()}, {"y", t_num()}, {"z", t_num()}}); }
json t_quat() { return t_obj({{"x", t_num()}, {"y", t_num()}, {"z", t_num()}, {"w", t_num()}}); }
json t_pose() { return t_obj({{"position", t_vec3()}, {"orientation", t_quat()}}); }
json t_color() { return t_obj({{"r", t_num()}, {"g", t_num()}, {"b", t_num()}, {"a", t_num()}}); }
json t_bytes() { return {{"type", "string"}, {"contentEncoding", "base64"}}; }
json titled(json schema, const std::string& title) {
  schema["title"] = title;
  return schema;
}

std::map<std::string, std::string> make_schemas() {
  std::map<std::string, json> s;
  s["foxglove.RawImage"] = t_obj({{"timestamp", t_time()},
                                  {"frame_id", t_str()},
                                  {"width", t_int()},
                                  {"height", t_int()},
                                  {"encoding", t_str()},
                                  {"step", t_int()},
                                  {"data", t_bytes()}});
  s["foxglove.CompressedImage"] =
      t_obj({{"timestamp", t_time()}, {"frame_id", t_str()}, {"data", t_bytes()}, {"format", t_str()}});
  s["foxglove.CameraCalibration"] = t_obj({{"timestamp", t_time()},
                                           {"frame_id", t_str()},
                                           {"width", t_int()},
                                           {"height", t_int()},
                                           {"distortion_model", t_str()},
                                           {"D", t_arr(t_num())},
                                           {"K", t_arr(t_num())},
                                           {"R", t_arr(t_num())},
                                           {"P", t_arr(t_num())}});
  const json transform = t_obj({{"timestamp", t_time()},
                                {"parent_frame_id", t_str()},
                                {"child_frame_id", t_str()},
                                {"translation", t_vec3()},
                                {"rotation", t_quat()}});
  s["foxglove.FrameTransforms"] = t_obj({{"transforms", t_arr(transform)}});
  const json cube = t_obj({{"pose", t_pose()}, {"size", t_vec3()}, {"color", t_color()}});
  const json cyl = t_obj({{"pose", t_pose()},
                          {"size", t_vec3()},
                          {"bottom_scale", t_num()},
                          {"top_scale", t_num()},
                          {"color", t_color()}});
  const json arrow = t_obj({{"pose", t_pose()},
                            {"shaft_length", t_num()},
                            {"shaft_diameter", t_num()},
                            {"head_length", t_num()},
                            {"head_diameter", t_num()},
                            {"color", t_color()}});
  const json text = t_obj({{"pose", t_pose()},
                           {"billboard", t_bool()},
                           {"font_size", t_num()},
                           {"scale_invariant", t_bool()},
                           {"color", t_color()},
                           {"text", t_str()}});
  const json any_list = t_arr(json::object());  // lists this bridge always sends empty
  const json ent = t_obj({{"timestamp", t_time()},
                          {"frame_id", t_str()},
                          {"id", t_str()},
                          {"lifetime", t_time()},
                          {"frame_locked", t_bool()},
                          {"metadata", t_arr(t_obj({{"key", t_str()}, {"value", t_str()}}))},
                          {"arrows", t_arr(arrow)},
                          {"cubes", t_arr(cube)},
                          {"spheres", t_arr(cube)},
                          {"cylinders", t_arr(cyl)},
                          {"lines", any_list},
                          {"triangles", any_list},
                          {"texts", t_arr(text)},
                          {"models", any_list}});
  s["foxglove.SceneUpdate"] =
      t_obj({{"deletions", t_arr(t_obj({{"timestamp", t_time()}, {"type", t_int()}, {"id", t_str()}}))},
             {"entities", t_arr(ent)}});
  s["foxglove.Log"] = t_obj({{"timestamp", t_time()},
                             {"level", t_int()},
                             {"message", t_str()},
                             {"name", t_str()},
                             {"file", t_str()},
                             {"line", t_int()}});
  std::map<std::string, std::string> out;
  for (auto& [name, schema] : s) out[name] = titled(schema, name).dump();
  return out;
}

}  // namespace

const std::string& json_schema(const std::string& schema_name) {
  static const std::map<std::string, std::string> schemas = make_schemas();
  const auto it = schemas.find(schema_name);
  if (it == schemas.end()) {
    std::string known;
    for (const auto& [k, v] : schemas) known += (known.empty() ? "" : ", ") + k;
    throw std::invalid_argument("no JSON schema for " + schema_name + " (known: " + known + ")");
  }
  return it->second;
}

std::optional<json> image(const CameraFrame& f, const ImageOptions& o) {
  const std::size_t w = f.width(), h = f.height(), step = f.step();
  if (w == 0 || h == 0 || step < w || f.pixels().size() < step * h) return std::nullopt;
  const cv::Mat full(static_cast<int>(h), static_cast<int>(w), CV_8UC1, const_cast<std::uint8_t*>(f.pixels().data()),
                     step);
  cv::Mat img = full;
  if (o.downscale > 1)
    cv::resize(full, img, cv::Size(static_cast<int>(w) / o.downscale, static_cast<int>(h) / o.downscale), 0, 0,
               cv::INTER_AREA);
  const std::string frame = camera_frame_id(f.camera_id());
  if (o.jpeg) {
    std::vector<std::uint8_t> jpeg;
    if (!cv::imencode(".jpg", img, jpeg, {cv::IMWRITE_JPEG_QUALITY, o.jpeg_quality})) return std::nullopt;
    return json{{"timestamp", timestamp(static_cast<TimeNs>(f.capture_ns()))},
                {"frame_id", frame},
                {"data", base64(jpeg.data(), jpeg.size())},
                {"format", "jpeg"}};
  }
  if (!img.isContinuous()) img = img.clone();
  return json{{"timestamp", timestamp(static_cast<TimeNs>(f.capture_ns()))},
              {"frame_id", frame},
              {"width", img.cols},
              {"height", img.rows},
              {"encoding", "mono8"},
              {"step", img.cols},
              {"data", base64(img.data, static_cast<std::size_t>(img.cols) * img.rows)}};
}

std::optional<json> camera_calibration(const CameraInfo& c, const ImageOptions& o) {
  if (c.width() == 0 || c.height() == 0 || !(c.fx() > 0) || !(c.fy() > 0)) return std::nullopt;
  const double s = 1.0 / o.downscale;  // the image the viewer gets is downscaled by this
  // pixel centres: x' = (x + 0.5) s - 0.5
  const double fx = c.fx() * s, fy = c.fy() * s, cx = (c.cx() + 0.5) * s - 0.5, cy = (c.cy() + 0.5) * s - 0.5;
  const auto& d = c.distortion();
  return json{{"timestamp", timestamp(static_cast<TimeNs>(c.stamp_ns()))},
              {"frame_id", camera_frame_id(c.camera_id())},
              {"width", c.width() / o.downscale},
              {"height", c.height() / o.downscale},
              {"distortion_model", "plumb_bob"},
              {"D", {d[0], d[1], d[2], d[3], d[4]}},
              {"K", {fx, 0, cx, 0, fy, cy, 0, 0, 1}},
              {"R", {1, 0, 0, 0, 1, 0, 0, 0, 1}},
              {"P", {fx, 0, cx, 0, 0, fy, cy, 0, 0, 0, 1, 0}}};
}

namespace {
json transform(TimeNs stamp, const std::string& parent, const std::string& child, const Vec3& t, const Mat3& r) {
  return {{"timestamp", timestamp(stamp)},
          {"parent_frame_id", parent},
          {"child_frame_id", child},
          {"translation", vec3(t)},
          {"rotation", quat(r)}};
}
}  // namespace

json camera_transform(const CameraInfo& c) {
  Mat3 r_cw;  // world to camera, row major
  for (int i = 0; i < 9; ++i) r_cw(i / 3, i % 3) = c.rotation_world_to_camera()[i];
  const Vec3 t_cw(c.translation_world_to_camera()[0], c.translation_world_to_camera()[1],
                  c.translation_world_to_camera()[2]);
  // the camera's pose in the world: R = R_cw^T, position = -R_cw^T t_cw
  return transform(static_cast<TimeNs>(c.stamp_ns()), kWorldFrame, camera_frame_id(c.camera_id()),
                   -r_cw.transpose() * t_cw, r_cw.transpose());
}

json tool_transform(TimeNs stamp, const Pose& tool) {
  return transform(stamp, kWorldFrame, kToolFrame, tool.position, tool.rotation);
}

json frame_transforms(const std::vector<json>& transforms) { return {{"transforms", transforms}}; }

std::optional<OccupancyScene> occupancy_scene(const OccupancyMap& m, std::size_t max_cubes) {
  if (!(m.resolution_m() > 0)) return std::nullopt;
  const auto& bytes = m.octomap_binary();
  std::istringstream in(std::string(bytes.begin(), bytes.end()));
  octomap::OcTree tree(m.resolution_m());
  if (!tree.readBinary(in)) return std::nullopt;
  OccupancyScene out;
  json e = entity(static_cast<TimeNs>(m.capture_ns()), "occupancy");
  const json col = color(0.95, 0.55, 0.1, 0.85);
  for (auto it = tree.begin_leafs(); it != tree.end_leafs(); ++it) {
    if (!tree.isNodeOccupied(*it)) continue;
    ++out.occupied;
    if (out.cubes >= max_cubes) continue;
    const double s = it.getSize();
    e["cubes"].push_back({{"pose", pose(Vec3(it.getX(), it.getY(), it.getZ()))},
                          {"size", {{"x", s}, {"y", s}, {"z", s}}},
                          {"color", col}});
    ++out.cubes;
  }
  out.truncated = out.occupied > out.cubes;
  e["metadata"] = {kv("occupied_voxels", std::to_string(out.occupied)), kv("drawn", std::to_string(out.cubes)),
                   kv("resolution_m", std::to_string(m.resolution_m()))};
  out.update = scene({e});
  return out;
}

json field_scene(const ProtectiveField& f) {
  json e = entity(static_cast<TimeNs>(f.capture_ns()), "protective_field");
  for (const auto& r : f.regions()) {
    const Vec3 lo(r.bbox_min_m()[0], r.bbox_min_m()[1], r.bbox_min_m()[2]);
    const Vec3 hi(r.bbox_max_m()[0], r.bbox_max_m()[1], r.bbox_max_m()[2]);
    e["cubes"].push_back(
        {{"pose", pose(0.5 * (lo + hi))}, {"size", vec3(hi - lo)}, {"color", color(1.0, 0.25, 0.2, 0.3)}});
    e["texts"].push_back({{"pose", pose(Vec3(hi.x(), hi.y(), hi.z() + 0.02))},
                          {"billboard", true},
                          {"font_size", 12.0},
                          {"scale_invariant", true},
                          {"color", color(1, 1, 1, 1)},
                          {"text", std::to_string(r.voxels()) + " voxels"}});
  }
  auto ids = [](const std::vector<uint32_t>& v) {
    std::string s;
    for (const auto id : v) s += (s.empty() ? "" : " ") + std::to_string(id);
    return s;
  };
  e["metadata"] = {kv("cameras_carved", ids(f.cameras_carved())), kv("cameras_unseen", ids(f.cameras_unseen())),
                   kv("regions_found", std::to_string(f.regions_found())),
                   kv("frame_index", std::to_string(f.frame_index()))};
  return scene({e});
}

json detections_scene(const ObjectDetections& d) {
  json e = entity(static_cast<TimeNs>(d.capture_ns()), "detections");
  for (std::size_t i = 0; i < d.detections().size(); ++i) {
    const auto& det = d.detections()[i];
    const Vec3 lo(det.bbox_min_m()[0], det.bbox_min_m()[1], det.bbox_min_m()[2]);
    const Vec3 hi(det.bbox_max_m()[0], det.bbox_max_m()[1], det.bbox_max_m()[2]);
    e["cubes"].push_back(
        {{"pose", pose(0.5 * (lo + hi))}, {"size", vec3(hi - lo)}, {"color", color(0.2, 0.6, 1.0, 0.35)}});
    e["texts"].push_back({{"pose", pose(Vec3(hi.x(), hi.y(), hi.z() + 0.02))},
                          {"billboard", true},
                          {"font_size", 12.0},
                          {"scale_invariant", true},
                          {"color", color(1, 1, 1, 1)},
                          {"text", std::to_string(det.voxels()) + " voxels"}});
  }
  e["metadata"] = {kv("cameras_used", std::to_string(d.cameras_used())),
                   kv("frame_index", std::to_string(d.frame_index()))};
  return scene({e});
}

json robot_scene(const JointState& js, const Rx130Kinematics& kinematics) {
  Joints q;
  for (int i = 0; i < 6; ++i) q[i] = js.position_rad()[i];
  const LinkCylinders links = kinematics.links(q);
  json e = entity(static_cast<TimeNs>(js.stamp_ns()), "robot");
  for (std::size_t i = 0; i < links.links.size(); ++i) {
    const bool bowl = i + 1 == links.links.size();
    e["cylinders"].push_back(cylinder(links.links[i], bowl ? color(0.1, 0.8, 0.3, 0.9) : color(0.8, 0.8, 0.75, 1)));
  }
  const Vec3 goal(js.goal_position_m()[0], js.goal_position_m()[1], js.goal_position_m()[2]);
  e["spheres"].push_back(
      {{"pose", pose(goal)}, {"size", vec3(Vec3(0.02, 0.02, 0.02))}, {"color", color(1, 0.2, 0.8, 0.8)}});
  e["metadata"] = {kv("last_alter_sequence", std::to_string(js.last_alter_sequence())),
                   kv("alters_rejected", std::to_string(js.alters_rejected()))};
  return scene({e});
}

json track_scene(const TrackedObject& t) {
  json e = entity(static_cast<TimeNs>(t.stamp_ns()), "track");
  const Vec3 p(t.position_m()[0], t.position_m()[1], t.position_m()[2]);
  const Vec3 v(t.velocity_m_s()[0], t.velocity_m_s()[1], t.velocity_m_s()[2]);
  Eigen::Matrix3d cov;
  for (int r = 0; r < 3; ++r)
    for (int c = 0; c < 3; ++c) cov(r, c) = t.covariance()[r * 6 + c];
  const Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> es(0.5 * (cov + cov.transpose()));
  Mat3 axes = es.eigenvectors();
  if (axes.determinant() < 0) axes.col(2) = -axes.col(2);  // a rotation
  const Eigen::Vector3d sd = es.eigenvalues().cwiseMax(0).cwiseSqrt();
  const json state = t.valid() ? color(0.2, 0.9, 0.9, 0.35) : color(0.6, 0.6, 0.6, 0.25);
  e["spheres"].push_back({{"pose", pose(p, axes)}, {"size", vec3(6 * sd)}, {"color", state}});  // 3 sigma
  e["spheres"].push_back({{"pose", pose(p)}, {"size", vec3(Vec3(0.012, 0.012, 0.012))}, {"color", color(0, 1, 1, 1)}});
  const double len = 0.5 * v.norm();
  if (len > 1e-4)
    e["arrows"].push_back({{"pose", pose(p, x_onto(v))},
                           {"shaft_length", 0.8 * len},
                           {"shaft_diameter", 0.006},
                           {"head_length", 0.2 * len},
                           {"head_diameter", 0.015},
                           {"color", color(0, 1, 1, 1)}});
  e["metadata"] = {kv("track_id", std::to_string(t.track_id())), kv("valid", t.valid() ? "true" : "false"),
                   kv("updates", std::to_string(t.updates()))};
  return scene({e});
}

json truth_scene(const SimTruth& truth) {
  json e = entity(static_cast<TimeNs>(truth.stamp_ns()), "truth");
  for (const auto& o : truth.objects()) {
    const Vec3 base(o.position_m()[0], o.position_m()[1], o.position_m()[2]);
    e["cylinders"].push_back(
        cylinder({base, base + Vec3(0, 0, o.height_m()), o.radius_m()}, color(0.9, 0.9, 0.2, 0.5)));
  }
  return scene({e});
}

json alarm_log(const Alarm& a) {
  std::ostringstream m;
  m << a.kind() << (a.topic().empty() ? "" : " on " + a.topic()) << ": measured " << a.measured() << ", contract "
    << a.contract();
  if (a.count() > 1) m << " (" << a.count() << " events)";
  if (!a.detail().empty()) m << ": " << a.detail();
  return {{"timestamp", timestamp(static_cast<TimeNs>(a.stamp_ns()))},
          {"level", 3},  // WARNING: a contract not kept; the cell reacts by its own rules
          {"message", m.str()},
          {"name", a.source()},
          {"file", ""},
          {"line", 0}};
}

}  // namespace manyeyes::viewer

// ---- the converter ------------------------------------------------------------------------

namespace manyeyes::viewer {

void FoxgloveConverter::check(const Options& o) {
  viewer::check(o.image);
  auto rate = [](const char* name, double hz) {
    if (!(hz > 0 && hz <= 1000))
      throw std::invalid_argument(std::string(name) + " " + std::to_string(hz) + " Hz: allowed is (0, 1000] Hz");
  };
  rate("image rate", o.image_hz);
  rate("scene rate", o.scene_hz);
  rate("motion rate", o.motion_hz);
  if (o.max_cubes < 1 || o.max_cubes > 1'000'000)
    throw std::invalid_argument("max cubes " + std::to_string(o.max_cubes) + ": allowed is 1-1000000");
}

std::size_t FoxgloveConverter::add(const std::string& topic, const char* schema, double hz) {
  channels_.push_back({topic, schema});
  state_.emplace_back().period_ns = hz > 0 ? 1e9 / hz : 0;
  return channels_.size() - 1;
}

FoxgloveConverter::FoxgloveConverter(Options options, const Rx130Geometry& robot,
                                     const std::vector<std::uint32_t>& cameras)
    : opt_(std::move(options)), kinematics_(robot) {
  check(opt_);
  for (const std::uint32_t id : cameras)
    camera_[id] = {add(channel::image(id), image_schema_name(opt_.image), opt_.image_hz),
                   add(channel::calibration(id), "foxglove.CameraCalibration", 0)};
  tf_ = add(channel::kTransforms, "foxglove.FrameTransforms", opt_.motion_hz);
  occupancy_ = add(channel::kOccupancy, "foxglove.SceneUpdate", opt_.scene_hz);
  detections_ = add(channel::kDetections, "foxglove.SceneUpdate", 0);
  field_ = add(channel::kField, "foxglove.SceneUpdate", opt_.scene_hz);
  robot_ = add(channel::kRobot, "foxglove.SceneUpdate", opt_.motion_hz);
  track_ = add(channel::kTrack, "foxglove.SceneUpdate", opt_.motion_hz);
  truth_ = add(channel::kTruth, "foxglove.SceneUpdate", opt_.motion_hz);
  alarms_ = add(channel::kAlarms, "foxglove.Log", 0);
}

std::string FoxgloveConverter::sample_kind(const std::string& topic, const std::string& type) {
  return topic == dds::topics::protective_field() ? "ProtectiveField" : type;
}

bool FoxgloveConverter::due(std::size_t c, TimeNs stamp, const std::function<bool(const ChannelInfo&)>& wanted) {
  if (!wanted(channels_[c])) return false;
  State& s = state_[c];
  TimeNs last = s.last.load();
  do {
    // 5 % slack: a 30 Hz input at 10 Hz keeps every third sample, not every fourth
    if (s.period_ns > 0 && last != 0 && stamp >= last && static_cast<double>(stamp - last) < 0.95 * s.period_ns) {
      ++s.throttled;
      return false;
    }
  } while (!s.last.compare_exchange_weak(last, stamp));
  return true;
}

void FoxgloveConverter::bad(std::size_t c, const std::string& why) {
  {
    std::lock_guard<std::mutex> lock(mutex_);
    ++state_[c].counts.malformed;
    state_[c].counts.last_malformed = why;
  }
  if (on_malformed) on_malformed(channels_[c], why);
}

void FoxgloveConverter::emit_to(std::size_t c, TimeNs stamp, json message, const std::function<void(Output&&)>& emit,
                                bool latched) {
  {
    std::lock_guard<std::mutex> lock(mutex_);
    ++state_[c].counts.published;
  }
  emit(Output{&channels_[c], stamp, std::move(message), latched});
}

FoxgloveConverter::Admission FoxgloveConverter::admit(const std::string& type, TimeNs stamp,
                                                      const std::function<bool(const ChannelInfo&)>& wanted,
                                                      std::optional<std::uint32_t> camera) {
  Admission a;
  auto one = [&](std::size_t c) {
    if (due(c, stamp, wanted)) a.channels.push_back(c);
  };
  if (type == "CameraFrame") {
    const auto cam = camera ? camera_.find(*camera) : camera_.end();
    if (cam != camera_.end()) one(cam->second.first);
  } else if (type == "CameraInfo") {
    a.update_state = true;  // the camera's transform, whoever watches its calibration
    if (camera) {
      const auto cam = camera_.find(*camera);
      if (cam != camera_.end()) one(cam->second.second);
    }
  } else if (type == "JointState") {
    one(robot_);
    one(tf_);
  } else if (type == "OccupancyMap") {
    one(occupancy_);
  } else if (type == "ObjectDetections") {
    one(detections_);
  } else if (type == "ProtectiveField") {
    one(field_);
  } else if (type == "TrackedObject") {
    one(track_);
  } else if (type == "SimTruth") {
    one(truth_);
  } else if (type == "Alarm") {
    one(alarms_);
  }
  return a;
}

void FoxgloveConverter::convert(const std::string& type, const std::vector<std::uint8_t>& bytes, TimeNs stamp,
                                const std::function<bool(const ChannelInfo&)>& wanted,
                                const std::function<void(Output&&)>& emit, std::optional<std::uint32_t> camera) {
  const Admission a = admit(type, stamp, wanted, camera);
  if (a.any()) convert(type, bytes, stamp, a, emit);
}

void FoxgloveConverter::convert(const std::string& type, const std::vector<std::uint8_t>& bytes, TimeNs stamp,
                                const Admission& a, const std::function<void(Output&&)>& emit) {
  if (!a.any()) return;
  const std::size_t first = a.channels.empty() ? tf_ : a.channels.front();
  auto admitted = [&](std::size_t c) { return std::find(a.channels.begin(), a.channels.end(), c) != a.channels.end(); };
  if (type == "CameraFrame") {
    CameraFrame f;
    if (!dds::decode_payload<CameraFramePubSubType>(bytes, f)) return bad(first, "a camera frame that does not decode");
    if (channels_[first].topic != channel::image(f.camera_id()))
      return bad(first, "a frame of camera " + std::to_string(f.camera_id()) + " on another camera's topic");
    if (auto img = image(f, opt_.image))
      emit_to(first, stamp, std::move(*img), emit);
    else
      bad(first, "its size and pixels disagree");
  } else if (type == "CameraInfo") {
    CameraInfo info;
    if (!dds::decode_payload<CameraInfoPubSubType>(bytes, info))
      return bad(first, "a camera info that does not decode");
    const auto cam = camera_.find(info.camera_id());
    if (cam == camera_.end()) return;  // a camera this config does not list
    auto cal = camera_calibration(info, opt_.image);
    if (!cal) return bad(cam->second.second, "no image size or focal length");
    {
      std::lock_guard<std::mutex> lock(mutex_);
      camera_transforms_[info.camera_id()] = camera_transform(info);
    }
    if (admitted(cam->second.second)) emit_to(cam->second.second, stamp, std::move(*cal), emit, true);
  } else if (type == "JointState") {
    JointState js;
    if (!dds::decode_payload<JointStatePubSubType>(bytes, js)) return bad(first, "a joint state that does not decode");
    Joints q;
    for (int i = 0; i < 6; ++i) q[i] = js.position_rad()[i];
    std::vector<json> tfs;
    {
      std::lock_guard<std::mutex> lock(mutex_);
      tool_transform_ = tool_transform(stamp, kinematics_.forward(q));
      for (const auto& [id, t] : camera_transforms_) tfs.push_back(t);
      tfs.push_back(*tool_transform_);
    }
    if (admitted(robot_)) emit_to(robot_, stamp, robot_scene(js, kinematics_), emit);
    if (admitted(tf_)) emit_to(tf_, stamp, frame_transforms(tfs), emit);
  } else if (type == "OccupancyMap") {
    OccupancyMap m;
    if (!dds::decode_payload<OccupancyMapPubSubType>(bytes, m)) return bad(occupancy_, "a map that does not decode");
    auto sc = occupancy_scene(m, opt_.max_cubes);
    if (!sc) return bad(occupancy_, "its OctoMap does not parse");
    if (sc->truncated) {
      std::lock_guard<std::mutex> lock(mutex_);
      ++occupancy_truncated_;
    }
    emit_to(occupancy_, stamp, std::move(sc->update), emit);
  } else if (type == "ObjectDetections") {
    ObjectDetections d;
    if (!dds::decode_payload<ObjectDetectionsPubSubType>(bytes, d))
      return bad(detections_, "detections that do not decode");
    emit_to(detections_, stamp, detections_scene(d), emit);
  } else if (type == "ProtectiveField") {
    ProtectiveField f;
    if (!dds::decode_payload<ProtectiveFieldPubSubType>(bytes, f)) return bad(field_, "a field that does not decode");
    emit_to(field_, stamp, field_scene(f), emit);
  } else if (type == "TrackedObject") {
    TrackedObject t;
    if (!dds::decode_payload<TrackedObjectPubSubType>(bytes, t)) return bad(track_, "a track that does not decode");
    emit_to(track_, stamp, track_scene(t), emit);
  } else if (type == "SimTruth") {
    SimTruth t;
    if (!dds::decode_payload<SimTruthPubSubType>(bytes, t)) return bad(truth_, "a truth sample that does not decode");
    emit_to(truth_, stamp, truth_scene(t), emit);
  } else if (type == "Alarm") {
    Alarm al;
    if (!dds::decode_payload<AlarmPubSubType>(bytes, al)) return bad(alarms_, "an alarm that does not decode");
    emit_to(alarms_, stamp, alarm_log(al), emit);
  }
}

std::map<std::string, FoxgloveConverter::Counts> FoxgloveConverter::counts() const {
  std::lock_guard<std::mutex> lock(mutex_);
  std::map<std::string, Counts> out;
  for (std::size_t i = 0; i < channels_.size(); ++i) {
    out[channels_[i].topic] = state_[i].counts;
    out[channels_[i].topic].throttled = state_[i].throttled.load();
  }
  return out;
}

long FoxgloveConverter::occupancy_truncated() const {
  std::lock_guard<std::mutex> lock(mutex_);
  return occupancy_truncated_;
}

}  // namespace manyeyes::viewer
