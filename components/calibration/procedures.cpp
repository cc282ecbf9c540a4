#include "procedures.hpp"

#include <chrono>
#include <filesystem>
#include <fstream>
#include <functional>
#include <iomanip>
#include <iostream>
#include <memory>
#include <sstream>
#include <thread>

#include "manyeyes/json_out.hpp"
#include "manyeyes/assembly/cell.hpp"
#include "cell_session.hpp"
#include "manyeyes/runtime/dds_executor.hpp"
#include "manyeyes/calibration.hpp"
#include "manyeyes/calibration_file.hpp"
#include "manyeyes/collage.hpp"
#include "manyeyes/scene_renderer.hpp"

namespace fs = std::filesystem;

namespace manyeyes {
namespace {

constexpr double kReadyTimeoutS = 10;
constexpr TimeNs kLampGuard = 5'000'000;  // frames this close to a lamp switch are not classified

std::string utc_now() {
  const std::time_t t = std::time(nullptr);
  char buf[32];
  std::strftime(buf, sizeof buf, "%Y-%m-%dT%H:%M:%SZ", std::gmtime(&t));
  return buf;
}

std::string xyz(const Vec3& p) {
  std::ostringstream s;
  s << std::fixed << std::setprecision(2) << "(" << p.x() << ", " << p.y() << ", " << p.z() << ") m";
  return s.str();
}

std::string fixed(double v, int digits) {
  std::ostringstream s;
  s << std::fixed << std::setprecision(digits) << v;
  return s.str();
}

// The simulated cell the procedures drive by default: an empty world (a cell is calibrated
// and its background assembled with nothing moving on the belt), the robot, the cameras.
class SimulatedCell {
 public:
  SimulatedCell(const SetupOptions& o, Clock& clock) {
    dds::RunContext run;
    run.cell = o.cell;
    run.cell.objects.clear();
    run.run_dir = o.calibration_dir;
    run.run_start = clock.now();
    run.calibration_dir = o.calibration_dir;
    run.collage_dir = o.collage_dir;
    run.robot_follows_track = false;  // the procedure plans its moves from the joint state
    for (const std::string name : {"world", "robot", "cameras"}) group_.add(name, *o.contracts, o.domain, clock, run);
    group_.start();
  }

 private:
  ComponentGroup group_;
};

struct Session {
  SteadyClock clock;
  std::unique_ptr<SimulatedCell> sim;
  std::unique_ptr<CellSession> cell;
  std::unique_ptr<runtime::SystemNode> node;
  Session(const SetupOptions& o, const std::string& name) {
    if (!o.contracts) throw std::logic_error("SetupOptions without contracts");
    if (o.simulate) sim = std::make_unique<SimulatedCell>(o, clock);
    cell = std::make_unique<CellSession>(o.cell, *o.contracts, name);
    node = std::make_unique<runtime::SystemNode>(*cell, *o.contracts, o.domain, clock);
    node->start();
    cell->wait_ready(kReadyTimeoutS);
  }
  ~Session() {
    node->stop();
    node.reset();
    cell.reset();
    sim.reset();
  }
};

// Hands every frame captured since `since` to take(camera, frame) until enough(camera) holds
// for every camera or timeout_s has passed (a camera that stops delivering is left short).
void gather(CellSession& cell, const std::vector<int>& cameras, TimeNs since, double timeout_s,
            const std::function<void(int, StampedFrame&)>& take, const std::function<bool(int)>& enough) {
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::duration<double>(timeout_s);
  for (;;) {
    bool done = true;
    for (int id : cameras) {
      for (auto& f : cell.take_frames(id, since)) take(id, f);
      done = done && enough(id);
    }
    if (done || std::chrono::steady_clock::now() > deadline) return;
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
  }
}

}  // namespace

bool calibration_exists(const std::string& dir) { return fs::exists(dir + "/calibration_report.json"); }
bool collage_exists(const std::string& dir) { return fs::exists(dir + "/collage_report.json"); }

// ---- calibrate ------------------------------------------------------------------------------

// One camera's solution from its sightings, written to its calibration file; its report entry.
nlohmann::json solve_camera(const SetupOptions& o, const CameraPlacement& cam, bool delivered,
                            const std::vector<Correspondence>& points, cv::Size seen,
                            const std::map<std::string, int>& misses, const CalibrationSettings& settings,
                            const std::vector<Vec3>& probes) {
  const int id = cam.id;
  nlohmann::json j{{"camera", id}};
  if (!delivered) {
    j["ok"] = false;
    j["reason"] = "delivered no frames";
    j["points_used"] = 0;
    return j;
  }
  const cv::Size size = seen.area() > 0 ? seen : cv::Size(cam.intrinsics.width, cam.intrinsics.height);
  const auto sol = calibrate_camera(points, size.width, size.height, settings);
  j["ok"] = sol.ok;
  j["points_offered"] = sol.points_offered;
  j["points_used"] = sol.points_used;
  j["points_hidden"] = sol.hidden_poses.size();
  j["outliers"] = sol.outlier_poses.size();
  j["k2_fixed"] = sol.k2_fixed;
  j["missed"] = misses;
  if (!sol.ok) {
    j["reason"] = sol.reason;
    return j;
  }
  const auto& k = sol.model.intrinsics();
  j["reprojection_rms_px"] = sol.reprojection_rms_px;
  j["worst_residual_px"] = sol.worst_residual_px;
  j["worst_position"] = sol.worst_pose + 1;
  j["focal_px"] = {k.fx, k.fy};
  j["principal_point_px"] = {k.cx, k.cy};
  j["distortion"] = {k.distortion[0], k.distortion[1]};
  const Vec3 c = sol.model.centre();
  j["centre_m"] = {c.x(), c.y(), c.z()};
  CameraCalibration file{id, sol.model, sol.points_used, sol.reprojection_rms_px, utc_now(), "tsai+lm"};
  const std::string path = calibration_path(o.calibration_dir, id);
  write_calibration_file(path, file);
  j["file"] = path;
  if (cam.placed) {  // simulation: how close is the measurement to what the simulator renders
    const auto a = compare_to_truth(sol.model, o.cell.true_model(id), probes);
    j["focal_error_pct"] = a.focal_error_pct;
    j["principal_point_error_px"] = a.principal_point_error_px;
    j["centre_error_mm"] = a.centre_error_mm;
    j["ray_error_mm"] = a.ray_error_mm;
  }
  return j;
}

nlohmann::json run_calibrate(const SetupOptions& o, std::ostream& log) {
  const auto t_start = std::chrono::steady_clock::now();
  const CalibrationConfig& cfg = o.cell.calibration;
  fs::create_directories(o.calibration_dir);
  Session s(o, "calibrate");
  const Rx130Kinematics kin(o.cell.robot.geometry);
  const std::vector<int> cameras = s.cell->cameras_delivering();
  if (cameras.empty()) throw std::runtime_error("calibrate: no camera delivers frames");
  const Vec3 start = s.cell->goal();
  const TimeNs frame_period = s.node->node().contract("camera_frame").period();

  LampSchedule lamp;
  lamp.mode = LampSchedule::Mode::kBlink;
  lamp.half_period = ms_to_ns(cfg.blink_half_period_ms);
  lamp.origin = s.cell->now();
  s.cell->set_lamp(lamp);

  const auto positions = calibration_positions(cfg);
  std::map<int, std::vector<Correspondence>> points;
  std::map<int, cv::Size> sizes;
  std::map<int, std::map<std::string, int>> misses;  // reasons a camera did not see the lamp
  int reached = 0, unreachable = 0;
  log << "calibrating " << cameras.size() << " camera(s) from " << positions.size()
      << " lamp positions (blinking every " << cfg.blink_half_period_ms << " ms, " << cfg.frames_per_state
      << " lit and dark frames each)\n";
  Joints seed = s.cell->mean_joints(0);
  const Mat3 orientation = kin.forward(seed).rotation;
  for (std::size_t i = 0; i < positions.size(); ++i) {
    const Vec3& p = positions[i];
    log << "  [" << std::setw(2) << i + 1 << "/" << positions.size() << "] lamp over " << xyz(p) << ": " << std::flush;
    const IkResult ik = kin.inverse({p, orientation}, seed);
    if (ik.status != IkStatus::kOk) {
      ++unreachable;
      log << "skipped, " << to_string(ik.status) << " (" << ik.detail << ")\n";
      continue;
    }
    s.cell->move_to(p, cfg.speed_m_s);
    ++reached;
    // frames rendered (or exposed) after the arm stood still
    const TimeNs since = s.cell->settled_at() + frame_period;
    std::map<int, BlinkAccumulator> acc;
    gather(
        *s.cell, cameras, since, 2.0 + 4.0 * cfg.frames_per_state * cfg.blink_half_period_ms / 1e3,
        [&](int id, StampedFrame& f) {
          if (!lamp.steady(f.capture, kLampGuard)) return;
          auto& a = acc[id];
          const bool lit = lamp.lit(f.capture);
          if ((lit ? a.lit_frames() : a.dark_frames()) < cfg.frames_per_state) a.add(f.image, lit);
          sizes[id] = f.image.size();
        },
        [&](int id) {
          return acc[id].lit_frames() >= cfg.frames_per_state && acc[id].dark_frames() >= cfg.frames_per_state;
        });
    const Joints q = s.cell->mean_joints(since);
    seed = q;
    const LinkCylinders robot = kin.links(q, true);
    const std::vector<Cylinder> arm(robot.links.begin(), robot.links.end());
    int seen = 0;
    std::string notes;
    for (int id : cameras) {
      const cv::Mat diff = acc[id].difference();
      const LampSighting sight =
          diff.empty() ? LampSighting{false, {}, 0, 0, "no lit and dark frames arrived"} : locate_lamp(diff);
      if (sight.found) {
        points[id].push_back({robot.lamp_centre, sight.pixel, static_cast<int>(i), arm, robot.lamp_radius});
        ++seen;
      } else {
        const std::string why = sight.reason.substr(0, sight.reason.find(" ("));
        ++misses[id][why];
        notes += " cam " + std::to_string(id) + ": " + why + ";";
      }
    }
    log << "seen by " << seen << "/" << cameras.size()
        << (notes.empty() ? "" : " (" + notes.substr(1, notes.size() - 2) + ")") << "\n";
  }
  s.cell->set_lamp(LampSchedule{});  // off and the stalk retracted
  s.cell->move_to(start, cfg.speed_m_s);
  const double gather_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t_start).count();

  // ---- solve every camera
  CalibrationSettings settings;
  settings.min_points = cfg.min_points;
  settings.max_residual_px = cfg.max_residual_px;
  const auto probes = probe_grid(o.cell.occupancy.bounds_min, o.cell.occupancy.bounds_max);
  nlohmann::json report_cams = nlohmann::json::array();
  int solved = 0;
  for (const auto& cam : o.cell.cameras) {
    const bool delivered = std::find(cameras.begin(), cameras.end(), cam.id) != cameras.end();
    report_cams.push_back(solve_camera(o, cam, delivered, points[cam.id], sizes.count(cam.id) ? sizes[cam.id] : cv::Size(),
                                       misses[cam.id], settings, probes));
    solved += report_cams.back()["ok"].get<bool>();
  }
  const double total_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t_start).count();
  nlohmann::json report{{"calibration_dir", o.calibration_dir},
                        {"positions", positions.size()},
                        {"positions_reached", reached},
                        {"positions_unreachable", unreachable},
                        {"cameras_calibrated", solved},
                        {"cameras", report_cams},
                        {"gather_s", gather_s},
                        {"duration_s", total_s},
                        {"truth", o.simulate ? "simulation" : "none"},
                        {"finished_at", utc_now()}};
  // stale files of cameras that failed this time would be used otherwise
  for (const auto& j : report_cams)
    if (!j["ok"].get<bool>()) fs::remove(calibration_path(o.calibration_dir, j["camera"].get<int>()));
  write_json(o.calibration_dir + "/calibration_report.json", report);
  return report;
}

// ---- collage --------------------------------------------------------------------------------

nlohmann::json run_collage(const SetupOptions& o, std::ostream& log) {
  const auto t_start = std::chrono::steady_clock::now();
  const CollageConfig& cfg = o.cell.collage;
  // the robot model needs each camera's measured calibration
  struct Cam {
    int id;
    CameraModel model;
    std::unique_ptr<PixelRays> rays;
    std::unique_ptr<BackgroundCollage> collage;
    std::unique_ptr<SceneRenderer> truth;  // simulation only: for the report's truth check
    long robot_pixels_left = 0;
  };
  std::vector<Cam> cams;
  nlohmann::json skipped = nlohmann::json::array();
  for (const auto& c : o.cell.cameras) {
    const std::string path = calibration_path(o.calibration_dir, c.id);
    if (!fs::exists(path)) {
      log << "camera " << c.id << ": no calibration (" << path << "): no collage\n";
      skipped.push_back({{"camera", c.id}, {"reason", "not calibrated"}});
      continue;
    }
    const CameraCalibration cal = read_calibration_file(path);
    Cam cam{c.id,
            cal.model,
            std::make_unique<PixelRays>(cal.model),
            std::make_unique<BackgroundCollage>(cal.model.intrinsics().width, cal.model.intrinsics().height),
            nullptr,
            0};
    if (c.placed)
      cam.truth = std::make_unique<SceneRenderer>(o.cell.true_model(c.id), 0.0, 0.0, 1, o.cell.table_height_m);
    cams.push_back(std::move(cam));
  }
  if (cams.empty())
    throw std::runtime_error("collage: no camera has a calibration in " + o.calibration_dir +
                             ": run `manyeyes calibrate` first");
  Session s(o, "collage");
  s.cell->set_lamp(LampSchedule{});  // the lamp's stalk retracted
  const Rx130Kinematics kin(o.cell.robot.geometry);
  const Vec3 start = s.cell->goal();
  const TimeNs frame_period = s.node->node().contract("camera_frame").period();
  log << "collage of " << cams.size() << " camera(s) from " << cfg.positions.size() << " robot poses, "
      << cfg.frames_per_pose << " frames each\n";
  Joints seed = s.cell->mean_joints(0);
  const Mat3 orientation = kin.forward(seed).rotation;
  int poses = 0;
  for (std::size_t i = 0; i < cfg.positions.size(); ++i) {
    const Vec3& p = cfg.positions[i];
    log << "  [" << i + 1 << "/" << cfg.positions.size() << "] tool at " << xyz(p) << ": " << std::flush;
    const IkResult ik = kin.inverse({p, orientation}, seed);
    if (ik.status != IkStatus::kOk) {
      log << "skipped, " << to_string(ik.status) << " (" << ik.detail << ")\n";
      continue;
    }
    s.cell->move_to(p, cfg.speed_m_s);
    const TimeNs since = s.cell->settled_at() + frame_period;
    std::map<int, std::vector<StampedFrame>> frames;
    std::vector<int> ids;
    for (const auto& c : cams) ids.push_back(c.id);
    gather(
        *s.cell, ids, since, 3.0 + 2.0 * cfg.frames_per_pose * ns_to_s(frame_period),
        [&](int id, StampedFrame& f) {
          if (static_cast<int>(frames[id].size()) < cfg.frames_per_pose) frames[id].push_back(std::move(f));
        },
        [&](int id) { return static_cast<int>(frames[id].size()) >= cfg.frames_per_pose; });
    const Joints q = s.cell->mean_joints(since);
    seed = q;
    const LinkCylinders robot = kin.links(q);
    std::string shares;
    for (auto& c : cams) {
      cv::Mat hidden;
      hidden_by_robot(*c.rays, robot, cfg.margin_m, hidden);  // the measured calibration and joints
      for (const auto& f : frames[c.id])
        if (f.image.size() == hidden.size()) c.collage->add(f.image, hidden);
      if (c.truth) {
        cv::Mat truth_robot;
        c.truth->silhouettes(workcell_scene(&robot, false, {}), truth_robot);
        c.robot_pixels_left += cv::countNonZero(truth_robot & (hidden == 0));
      }
      shares += " " + std::to_string(c.id) + ":" + fixed(100 * c.collage->revealed_share(), 1) + "%";
    }
    ++poses;
    log << "revealed so far" << shares << "\n";
  }
  s.cell->move_to(start, cfg.speed_m_s);

  nlohmann::json report_cams = nlohmann::json::array();
  for (auto& c : cams) {
    nlohmann::json j{{"camera", c.id}, {"frames", c.collage->frames()}};
    if (c.collage->frames() == 0) {
      j["ok"] = false;
      j["reason"] = "no frames arrived";
      report_cams.push_back(j);
      continue;
    }
    const cv::Mat bg = c.collage->background(), revealed = c.collage->revealed();
    write_collage(o.collage_dir, c.id, bg, revealed);
    j["ok"] = true;
    j["revealed_pct"] = 100 * c.collage->revealed_share();
    j["background_file"] = collage_background_path(o.collage_dir, c.id);
    j["revealed_file"] = collage_revealed_path(o.collage_dir, c.id);
    if (c.truth) {
      cv::Mat diff;
      cv::absdiff(bg, c.truth->background(), diff);
      const double tolerance = 3 * std::max(1.0, o.cell.render.noise_sigma);
      const double good = cv::countNonZero((diff <= tolerance) & revealed);
      j["revealed_correct_pct"] = 100 * good / std::max(1, cv::countNonZero(revealed));
      j["tolerance_grey"] = tolerance;
      j["robot_pixels_left"] = c.robot_pixels_left;
    }
    report_cams.push_back(j);
  }
  nlohmann::json report{
      {"collage_dir", o.collage_dir},
      {"calibration_dir", o.calibration_dir},
      {"poses", poses},
      {"cameras", report_cams},
      {"skipped", skipped},
      {"duration_s", std::chrono::duration<double>(std::chrono::steady_clock::now() - t_start).count()},
      {"truth", o.simulate ? "simulation" : "none"},
      {"finished_at", utc_now()}};
  write_json(o.collage_dir + "/collage_report.json", report);
  return report;
}

}  // namespace manyeyes
