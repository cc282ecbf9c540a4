#include "evaluator.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <limits>
#include <sstream>

#include <sys/resource.h>
#include <unistd.h>

#include "manyeyes/dds/conversions.hpp"
#include "manyeyes/dds/robot_limits.hpp"
#include "manyeyes/dds/topics.hpp"
#include "manyeyes/platform.hpp"
#include "manyeyes/statistics.hpp"
#include "manyeyes/timing_model.hpp"
#include "manyeyes/world_model.hpp"

namespace manyeyes {

nlohmann::json distribution_summary(std::vector<double> v) {
  if (v.empty()) return {{"samples", 0}};
  std::sort(v.begin(), v.end());
  return {{"samples", v.size()},           {"median", v[v.size() / 2]}, {"p95", v[v.size() * 95 / 100]},
          {"p99", v[v.size() * 99 / 100]}, {"min", v.front()},          {"max", v.back()}};
}

namespace {

nlohmann::json summary(std::vector<double> v) { return distribution_summary(std::move(v)); }

std::optional<double> median(std::vector<double> v) {
  if (v.empty()) return std::nullopt;
  std::sort(v.begin(), v.end());
  return v[v.size() / 2];
}

using dds::to_vec3;

// samples kept for the lunge error's parts: a minute of truth at 62.5 Hz
constexpr std::size_t kHistory = 4000;
// deadline misses closer than this are one episode (a stall misses on every endpoint within
// it): the alarm book's episode gap, one rule for both
constexpr TimeNs kMissEpisodeGap = dds::AlarmBook::kEpisodeGap;
// a tool that moved no more than this in a joint-state cycle is at rest (safety.stale_stop,
// safety.intrusion)
constexpr double kStillM = 1e-5;
// episodes listed in the report (all are counted)
constexpr std::size_t kEpisodesReported = 500;

}  // namespace

Evaluator::Evaluator(dds::Node& node, const dds::RunContext& run, TimeNs warmup, const HostStallMonitor* host_stalls)
    : node_(node), run_(run), warmup_min_end_(node.clock().now() + warmup), host_stalls_(host_stalls) {
  namespace t = dds::topics;
  readers_.push_back(
      &node.reader<SimTruthPubSubType>(t::sim_truth(), "sim_truth", [this](SimTruth& s, const dds::SampleMeta&) {
        std::lock_guard<std::mutex> lock(mutex_);
        truth_ = s;
        for (const auto& o : s.objects())
          if (!closed_ && static_cast<int>(o.id()) == kIntruderId && intruder_log_.size() < kMaxLog) {
            const Vec3 base = to_vec3(o.position_m());
            intruder_log_.push_back(
                {static_cast<TimeNs>(s.stamp_ns()), {base, base + Vec3(0, 0, o.height_m()), o.radius_m()}});
          }
        if (!s.objects().empty())
          add_path(object_path_, static_cast<TimeNs>(s.stamp_ns()), to_vec3(s.objects()[0].position_m()));
        if (!closed_ && !s.objects().empty() && truth_history_.size() < kHistory) {
          const auto& obj = s.objects()[0];
          truth_history_.push_back(
              {static_cast<TimeNs>(s.stamp_ns()), to_vec3(obj.position_m()), to_vec3(obj.velocity_m_s())});
          object_speed_mm_s_.push_back(1e3 * to_vec3(obj.velocity_m_s()).norm());
        }
      }));
  readers_.push_back(&node.reader<JointStatePubSubType>(
      t::joint_state(), "joint_state", [this](JointState& js, const dds::SampleMeta&) { on_joint_state(js); }));
  readers_.push_back(&node.reader<TrackedObjectPubSubType>(
      t::tracked_object(), "tracked_object", [this](TrackedObject& o, const dds::SampleMeta&) {
        std::lock_guard<std::mutex> lock(mutex_);
        // only estimates that fused a new measurement: a coasting track's Δk keeps growing
        if (closed_ || !o.valid() || !o.fresh()) return;
        processing_lag_ms_.push_back(o.processing_lag_ms());
        pickup_wait_ms_.push_back(o.pickup_wait_ms());
        awaiting_command_ = static_cast<TimeNs>(o.stamp_ns());
        // capture of the measurement it fused to the estimate: Δl + Δk
        awaiting_from_capture_ms_ = o.processing_lag_ms() + o.pickup_wait_ms();
        capture_to_track_ms_.push_back(awaiting_from_capture_ms_);
        add_path(track_path_, static_cast<TimeNs>(o.stamp_ns()), to_vec3(o.position_m()));
        if (track_history_.size() < kHistory)
          track_history_.push_back(
              {static_cast<TimeNs>(o.stamp_ns()), to_vec3(o.position_m()), to_vec3(o.velocity_m_s())});
        if (truth_ && !truth_->objects().empty()) {
          const auto& obj = truth_->objects()[0];
          const double dt = ns_to_s(static_cast<TimeNs>(o.stamp_ns()) - static_cast<TimeNs>(truth_->stamp_ns()));
          const Vec3 p = to_vec3(obj.position_m()) + dt * to_vec3(obj.velocity_m_s());
          const Vec3 e = to_vec3(o.position_m()) - p;
          track_error_mm_.push_back(1e3 * std::hypot(e.x(), e.y()));
          const Vec3 ve = to_vec3(o.velocity_m_s()) - to_vec3(obj.velocity_m_s());
          last_track_error_ = {1e3 * e.x(), 1e3 * e.y(), 1e3 * ve.x(), 1e3 * ve.y(),
                               ns_to_s(static_cast<TimeNs>(o.stamp_ns()) - run_.run_start)};
        }
      }));
  readers_.push_back(&node.reader<ObjectDetectionsPubSubType>(
      t::object_detections(), "object_detections", [this](ObjectDetections& d, const dds::SampleMeta& m) {
        std::lock_guard<std::mutex> lock(mutex_);
        detection_times_.push_back(m.reception);
        if (d.cameras_used() >= run_.cell.cameras.size()) last_full_set_ = m.reception;
        newest_set_cameras_ = static_cast<int>(d.cameras_used());
        // Δu here: capture to detections written
        detection_lag_ms_.push_back(
            ns_to_ms(static_cast<TimeNs>(d.processed_ns()) - static_cast<TimeNs>(d.capture_ns())));
      }));
  readers_.push_back(&node.reader<OccupancyMapPubSubType>(t::occupancy_map(), "occupancy_map",
                                                          [this](OccupancyMap& m, const dds::SampleMeta&) {
                                                            std::lock_guard<std::mutex> lock(mutex_);
                                                            map_ = m.octomap_binary();
                                                          }));
  readers_.push_back(&node.reader<AlterCommandPubSubType>(
      t::alter_command(), "alter_command", [this](AlterCommand& a, const dds::SampleMeta& m) {
        std::lock_guard<std::mutex> lock(mutex_);
        // the commander re-plans on its next Δc tick after a new estimate: the first Alter
        // stamped at or after the estimate is the one that carries it
        if (closed_) return;
        if (alter_writers_.size() < 64) alter_writers_.emplace(m.writer, m.reception);
        if (alter_steps_.size() < kMaxLog)
          alter_steps_.emplace_back(static_cast<TimeNs>(a.stamp_ns()),
                                    std::max({std::abs(a.dx_m()), std::abs(a.dy_m()), std::abs(a.dz_m())}));
        if (!awaiting_command_ || static_cast<TimeNs>(a.stamp_ns()) < *awaiting_command_) return;
        command_lag_ms_.push_back(ns_to_ms(static_cast<TimeNs>(a.stamp_ns()) - *awaiting_command_));
        capture_to_first_alter_ms_.push_back(awaiting_from_capture_ms_ + command_lag_ms_.back());
        awaiting_command_.reset();
      }));
  readers_.push_back(&node.reader<SupervisorStatusPubSubType>(
      t::supervisor_status(), "supervisor_status", [this](SupervisorStatus& st, const dds::SampleMeta&) {
        std::lock_guard<std::mutex> lock(mutex_);
        if (closed_) return;
        if ((!supervisor_last_ || supervisor_last_->state() != st.state()) && supervisor_changes_.size() < 1024)
          supervisor_changes_.push_back(st);
        supervisor_last_ = st;
        if (st.required_separation_m() > 0 && required_log_.size() < kMaxLog)
          required_log_.push_back({static_cast<TimeNs>(st.stamp_ns()), st.required_separation_m()});
      }));
  for (const auto& c : run.cell.cameras) {
    readers_.push_back(&node.reader<CameraFramePubSubType>(t::camera_frame(c.id), "camera_frame",
                                                           [](CameraFrame&, const dds::SampleMeta&) {}));
    camera_readers_[c.id] = readers_.back();
  }
  node.reader<AlarmPubSubType>(t::alarms(), "alarm", [this](Alarm& a, const dds::SampleMeta&) {
    std::lock_guard<std::mutex> lock(mutex_);
    if (closed_) return;
    alarms_[a.kind()] += a.count();
    alarms_by_topic_[a.topic()][a.kind()] += a.count();
    // the samples of one episode share its first event's stamp
    const TimeNs start =
        a.episode_start_ns() ? static_cast<TimeNs>(a.episode_start_ns()) : static_cast<TimeNs>(a.stamp_ns());
    const auto key = std::make_tuple(a.source(), a.topic(), a.kind(), start);
    auto it = episode_index_.find(key);
    if (it == episode_index_.end()) {
      it = episode_index_.emplace(key, alarm_episodes_.size()).first;
      alarm_episodes_.push_back({a.source(), a.topic(), a.kind(), start, start, 0, a.measured(), a.contract(), false});
    }
    auto& e = alarm_episodes_[it->second];
    e.events += a.count();
    e.last = std::max(e.last, static_cast<TimeNs>(a.stamp_ns()));
    e.worst = std::max({e.worst, a.measured(), a.episode_worst()});
    e.ended = e.ended || a.episode_ended();
    alarm_samples_.push_back({a.topic(), a.kind(), static_cast<TimeNs>(a.stamp_ns()), start,
                              std::max(a.measured(), a.episode_worst()), a.contract(), a.count(), it->second});
    if (alarm_log_.size() < 200) alarm_log_.push_back(dds::to_json(a));
    if (alarm_notes_.size() < kMaxNotes)
      alarm_notes_.push_back(
          {a.kind(), {a.source(), a.detail(), ns_to_s(static_cast<TimeNs>(a.stamp_ns()) - run_.run_start)}});
  });
}

std::vector<Evaluator::SeenAlarm> Evaluator::alarms_of_kind(const std::string& kind) const {
  std::lock_guard<std::mutex> lock(mutex_);
  std::vector<SeenAlarm> v;
  for (const auto& [k, a] : alarm_notes_)
    if (k == kind) v.push_back(a);
  return v;
}

void Evaluator::on_joint_state(const JointState& js) {
  std::lock_guard<std::mutex> lock(mutex_);
  if (closed_) return;
  last_js_ = js;
  const Vec3 tool = to_vec3(js.tool_position_m()), goal = to_vec3(js.goal_position_m());
  if (tool_log_.size() < kMaxLog)
    tool_log_.push_back({static_cast<TimeNs>(js.stamp_ns()), tool, goal, js.position_rad()});
  else
    ++tool_log_dropped_;
  add_path(tool_path_, static_cast<TimeNs>(js.stamp_ns()), tool);
  // Δf measured: first sample at the goal after the goal last changed
  if (js.last_alter_sequence() != last_settled_alter_ && js.last_alter_ns() > 0 && (tool - goal).norm() < 0.3e-3) {
    motion_lag_ms_.push_back(ns_to_ms(static_cast<TimeNs>(js.stamp_ns()) - static_cast<TimeNs>(js.last_alter_ns())));
    last_settled_alter_ = js.last_alter_sequence();
    last_settled_ = static_cast<TimeNs>(js.stamp_ns());
  }
  const double bottom = run_.cell.table_height_m + run_.cell.commander.rim_clearance_m;
  if (!lunge_error_mm_ && tool.z() <= bottom + 0.002 && truth_ && !truth_->objects().empty()) {
    const auto& obj = truth_->objects()[0];
    const double dt = ns_to_s(static_cast<TimeNs>(js.stamp_ns()) - static_cast<TimeNs>(truth_->stamp_ns()));
    const Vec3 p = to_vec3(obj.position_m()) + dt * to_vec3(obj.velocity_m_s());
    lunge_error_mm_ = 1e3 * std::hypot(tool.x() - p.x(), tool.y() - p.y());
    lunge_error_xy_mm_ = {1e3 * (tool.x() - p.x()), 1e3 * (tool.y() - p.y())};
    touchdown_ = static_cast<TimeNs>(js.stamp_ns());
    track_at_touchdown_ = last_track_error_;
  }
}

void Evaluator::close() {
  std::lock_guard<std::mutex> lock(mutex_);
  closed_ = true;
}

std::optional<TimeNs> Evaluator::first_alarm(const std::string& kind, TimeNs after) const {
  std::lock_guard<std::mutex> lock(mutex_);
  std::optional<TimeNs> best;
  for (const auto& a : alarm_samples_)
    if (a.kind == kind && a.stamp >= after && (!best || a.stamp < *best)) best = a.stamp;
  return best;
}

long Evaluator::detections_after(TimeNs t) const {
  std::lock_guard<std::mutex> lock(mutex_);
  return static_cast<long>(
      std::count_if(detection_times_.begin(), detection_times_.end(), [t](TimeNs r) { return r > t; }));
}

long Evaluator::frames_received(int camera_id) const {
  const auto it = camera_readers_.find(camera_id);
  return it == camera_readers_.end() ? -1 : it->second->stats().samples.load();
}

bool Evaluator::robot_following(TimeNs within) const {
  std::lock_guard<std::mutex> lock(mutex_);
  if (!supervisor_last_ || supervisor_last_->state() != "running" || tool_log_.size() < 2) return false;
  const TimeNs newest = tool_log_.back().stamp;
  for (auto it = tool_log_.rbegin(); it + 1 != tool_log_.rend() && newest - it->stamp <= within; ++it)
    if ((it->tool - (it + 1)->tool).norm() > 1e-5) return true;
  return false;
}

std::string Evaluator::why_not_following(TimeNs within) const {
  if (robot_following(within)) return {};
  std::lock_guard<std::mutex> lock(mutex_);
  if (!supervisor_last_) return "the robot's supervisor was never heard";
  if (supervisor_last_->state() != "running")
    return "the robot's supervisor was " + supervisor_last_->state() + " (" + supervisor_last_->cause() + ")";
  std::string s = "the robot's tool had not moved for " + std::to_string(ns_to_ms(within)) + " ms";
  if (touchdown_) s += " (the lunge had touched down)";
  return s;
}

std::optional<TimeNs> Evaluator::first_alter_from_new_writer(TimeNs after) const {
  std::lock_guard<std::mutex> lock(mutex_);
  std::optional<TimeNs> first;
  for (const auto& [writer, at] : alter_writers_)
    if (at > after && (!first || at < *first)) first = at;
  return first;
}

std::vector<TimeNs> Evaluator::alter_writers_first() const {
  std::lock_guard<std::mutex> lock(mutex_);
  std::vector<TimeNs> out;
  for (const auto& [writer, at] : alter_writers_) out.push_back(at);
  std::sort(out.begin(), out.end());
  return out;
}

std::optional<TimeNs> Evaluator::tool_moving_again(TimeNs rest_from, TimeNs after) const {
  std::lock_guard<std::mutex> lock(mutex_);
  bool rested = false;
  for (std::size_t i = 1; i < tool_log_.size(); ++i) {
    if (tool_log_[i].stamp <= rest_from) continue;
    const bool moved = (tool_log_[i].tool - tool_log_[i - 1].tool).norm() > 1e-5;
    if (!moved) rested = true;
    if (rested && moved && tool_log_[i].stamp > after) return tool_log_[i].stamp;
  }
  return std::nullopt;
}

std::optional<TimeNs> Evaluator::supervisor_running_after(TimeNs after) const {
  std::lock_guard<std::mutex> lock(mutex_);
  for (const auto& st : supervisor_changes_)
    if (st.state() == "running" && static_cast<TimeNs>(st.since_ns()) > after) return static_cast<TimeNs>(st.since_ns());
  return std::nullopt;
}

long Evaluator::samples_received(const std::string& topic) const {
  for (auto* r : readers_)
    if (r->topic() == topic) return r->stats().samples.load();
  return -1;
}

std::optional<TimeNs> Evaluator::last_set_from_every_camera() const {
  std::lock_guard<std::mutex> lock(mutex_);
  return last_full_set_;
}

int Evaluator::cameras_in_newest_set() const {
  std::lock_guard<std::mutex> lock(mutex_);
  return newest_set_cameras_;
}

bool Evaluator::touched_down() const {
  std::lock_guard<std::mutex> lock(mutex_);
  return lunge_error_mm_.has_value();
}

bool Evaluator::settled_after_touchdown() const {
  std::lock_guard<std::mutex> lock(mutex_);
  return lunge_error_mm_.has_value() && last_settled_ >= touchdown_;
}

std::optional<Vec3> Evaluator::object_position() const {
  std::lock_guard<std::mutex> lock(mutex_);
  if (!truth_ || truth_->objects().empty()) return std::nullopt;
  return to_vec3(truth_->objects()[0].position_m());
}

std::vector<double> Evaluator::processing_lags_ms() const {
  std::lock_guard<std::mutex> lock(mutex_);
  return processing_lag_ms_;
}

std::vector<double> Evaluator::pickup_waits_ms() const {
  std::lock_guard<std::mutex> lock(mutex_);
  return pickup_wait_ms_;
}

std::optional<Evaluator::LungeErrorParts> Evaluator::lunge_error_parts(TimeNs committed) const {
  std::lock_guard<std::mutex> lock(mutex_);
  if (!touchdown_ || truth_history_.empty()) return std::nullopt;
  // the truth at t: the newest sample at or before it, moved on at its velocity
  auto truth_at = [&](TimeNs t) {
    const Sample* best = &truth_history_.front();
    for (const auto& s : truth_history_)
      if (s.t <= t) best = &s;
    return Sample{t, best->position + best->velocity * ns_to_s(t - best->t), best->velocity};
  };
  const Sample* estimate = nullptr;
  for (const auto& s : track_history_)
    if (s.t <= committed) estimate = &s;
  if (!estimate) return std::nullopt;
  const Sample now = truth_at(committed), at_touchdown = truth_at(touchdown_);
  const double di = ns_to_s(touchdown_ - committed);
  const Vec3 x_est = estimate->position + estimate->velocity * ns_to_s(committed - estimate->t);
  LungeErrorParts p;
  p.estimate_mm = 1e3 * horizontal(x_est - now.position).norm();
  p.velocity_mm = 1e3 * horizontal((estimate->velocity - now.velocity) * di).norm();
  p.belt_mm = 1e3 * horizontal(at_touchdown.position - (now.position + now.velocity * di)).norm();
  p.impact_in_ms = 1e3 * di;
  return p;
}

namespace {
double rss_mb() {  // this process's resident set now
  long pages = 0, resident = 0;
  if (FILE* f = std::fopen("/proc/self/statm", "r")) {
    if (std::fscanf(f, "%ld %ld", &pages, &resident) != 2) resident = 0;
    std::fclose(f);
  }
  return resident * static_cast<double>(sysconf(_SC_PAGESIZE)) / 1e6;
}
}  // namespace

void Evaluator::sample(TimeNs now) {
  std::lock_guard<std::mutex> lock(mutex_);
  if (closed_) return;
  const TimeNs minute = 60 * kNsPerSec;
  if (!minutes_.empty() && now - minutes_.back().at < minute) return;
  Minute m{minutes_.empty() ? now : minutes_.back().at + minute, rss_mb(), {}};
  for (const auto* r : readers_) {
    auto& st = const_cast<dds::ReaderBase*>(r)->stats();
    m.samples[st.topic] = st.samples.load();
  }
  if (minutes_.empty()) rss_start_mb_ = m.rss_mb;
  minutes_.push_back(std::move(m));
}

std::string Evaluator::progress() const {
  std::lock_guard<std::mutex> lock(mutex_);
  std::ostringstream s;
  s.setf(std::ios::fixed);
  s.precision(1);
  if (last_js_) {
    const Vec3 tool = to_vec3(last_js_->tool_position_m());
    s << "tool (" << tool.x() * 1e3 << ", " << tool.y() * 1e3 << ", " << tool.z() * 1e3 << ") mm";
  } else {
    s << "waiting for the robot";
  }
  s << "  detections " << detection_times_.size();
  if (!track_error_mm_.empty()) s << "  track error " << track_error_mm_.back() << " mm";
  long n = 0;
  for (const auto& [k, c] : alarms_) n += c;
  s << "  alarms " << n;
  if (lunge_error_mm_) s << "  touchdown, error " << *lunge_error_mm_ << " mm";
  return s.str();
}

Evaluator::Warmup Evaluator::warmup() const {
  Warmup w;
  w.end = warmup_min_end_;
  w.ended_by = "fixed";
  TimeNs last_first = 0;
  for (const auto* r : readers_) {
    auto& st = const_cast<dds::ReaderBase*>(r)->stats();
    if (st.samples.load() == 0) {
      w.never_received.push_back(st.topic);
    } else if (st.first.load() > last_first) {
      last_first = st.first.load();
      w.last_topic = st.topic;
    }
  }
  // a topic that never delivered leaves the fixed warm-up: what follows it is steady state
  if (w.never_received.empty() && last_first + kSettle > w.end) {
    w.end = last_first + kSettle;
    w.ended_by = "first_samples";
  }
  return w;
}

// The catch, the lags against their models and every topic's rate (report_at, mutex_ held).
void Evaluator::add_path(std::vector<PathPoint>& path, TimeNs t, const Vec3& p) {
  if (closed_ || path.size() >= kMaxLog || (!path.empty() && t - path.back().t < kPathStep)) return;
  path.push_back({t, p});
}

void Evaluator::report_catch(nlohmann::json& j) const {
  auto path = [this](const std::vector<PathPoint>& v) {
    nlohmann::json a = nlohmann::json::array();
    auto r = [](double x, double unit) { return std::round(x / unit) * unit; };
    for (const auto& q : v)
      a.push_back({r(ns_to_s(q.t - run_.run_start), 1e-3), r(q.p.x(), 1e-4), r(q.p.y(), 1e-4), r(q.p.z(), 1e-4)});
    return a;
  };
  j["trajectory"] = {{"step_ms", ns_to_ms(kPathStep)},
                     {"tool", path(tool_path_)},
                     {"object", path(object_path_)},
                     {"track", path(track_path_)}};
  const double obj_r = run_.cell.objects.empty() ? 0.0 : run_.cell.objects[0].radius_m;
  const double tolerance_mm = 1e3 * task_region(run_.cell.task("catch"), obj_r, EffectorConfig{}).half_x_m;
  j["caught"] = lunge_error_mm_ && *lunge_error_mm_ <= tolerance_mm;
  j["lunge_error_mm"] = lunge_error_mm_ ? nlohmann::json(*lunge_error_mm_) : nlohmann::json(nullptr);
  j["catch_tolerance_mm"] = tolerance_mm;
  j["lunge"] = {{"error_xy_mm", lunge_error_xy_mm_},
                {"last_track_at_touchdown",
                 {{"position_error_xy_mm", {track_at_touchdown_[0], track_at_touchdown_[1]}},
                  {"velocity_error_xy_mm_s", {track_at_touchdown_[2], track_at_touchdown_[3]}},
                  {"stamp_s", track_at_touchdown_[4]}}}};
  j["touchdown_s"] = touchdown_ ? nlohmann::json(ns_to_s(touchdown_ - run_.run_start)) : nlohmann::json(nullptr);
  const auto& contracts = node_.contracts();
  auto measured = [](const std::optional<double>& v) { return v ? nlohmann::json(*v) : nlohmann::json(nullptr); };
  j["lags_ms"]["processing"] = {{"measured", measured(median(processing_lag_ms_))},
                                {"model", seed_prototype::processing_lag_ms()},
                                {"model_source", "seed prototype: Δs + Δu + Δw"},
                                {"distribution", summary(processing_lag_ms_)}};
  j["lags_ms"]["detection"] = {{"measured", measured(median(detection_lag_ms_))},
                               {"model_max", contracts.role("object_detections").reader.latency_budget_ms},
                               {"model_source", "object_detections contract: latency budget from capture"},
                               {"distribution", summary(detection_lag_ms_)}};
  j["lags_ms"]["pickup_wait"] = {{"measured", measured(median(pickup_wait_ms_))},
                                 {"model_max", ns_to_ms(contracts.role("tracked_object").period())},
                                 {"distribution", summary(pickup_wait_ms_)}};
  j["lags_ms"]["command"] = {{"measured", measured(median(command_lag_ms_))},
                             {"model_max", ns_to_ms(contracts.role("alter_command").period())},
                             {"model_source", "alter_command contract period: the commander's next Δc tick"},
                             {"distribution", summary(command_lag_ms_)}};
  j["lags_ms"]["motion"] = {{"measured", measured(median(motion_lag_ms_))},
                            {"model", contracts.number("alter_command", "manyeyes.motion_lag_ms")},
                            {"model_source", "alter_command contract manyeyes.motion_lag_ms (Δf)"},
                            {"distribution", summary(motion_lag_ms_)}};
  // the chain from a frame set's capture stamp, per fresh estimate (bench latency)
  j["stages_ms"]["capture_to_track"] = summary(capture_to_track_ms_);
  j["stages_ms"]["capture_to_first_alter"] = summary(capture_to_first_alter_ms_);
  j["tracking_error_mm"] = summary(track_error_mm_);
  if (!object_speed_mm_s_.empty()) {
    const MeanStdev speed = mean_stdev(object_speed_mm_s_);
    j["object_speed_mm_s"] = {{"mean", speed.mean}, {"stdev", speed.stdev}, {"samples", object_speed_mm_s_.size()}};
  } else {
    j["object_speed_mm_s"] = {{"samples", 0}};
  }
  for (const auto* r : readers_) {
    auto s = const_cast<dds::ReaderBase*>(r)->stats().report();
    nlohmann::json t = {{"rate_hz", s["rate_hz"]}, {"samples", s["samples"]}, {"role", s["role"]}};
    if (s.contains("latency_ms")) t["latency_ms"] = s["latency_ms"];
    const auto& c = contracts.role(s["role"].get<std::string>());
    if (c.period_ms) t["contract_period_ms"] = *c.period_ms;
    j["topics"][s["topic"].get<std::string>()] = t;
  }
}

// Alarms: counts, the steady state and its attribution to pauses of the machine, episodes.
void Evaluator::report_alarms(nlohmann::json& j, TimeNs warmup_end_) const {
  j["alarms"] = nlohmann::json::object();
  for (const auto& [k, v] : alarms_) j["alarms"][k] = v;
  // Steady state: every alarm after the warm-up. Each is also attributed: to a pause of the
  // machine that explains it (host_stalls.hpp), or unexplained. Both sets are reported; an
  // attributed alarm is still a contract the cell did not keep.
  std::map<std::string, long> steady, by_host, unexplained;
  std::map<std::string, std::map<std::string, long>> steady_by_topic;
  std::map<std::size_t, bool> episode_explained;                   // steady episodes: all their samples explained
  std::map<std::size_t, std::pair<double, double>> episode_pause;  // pause overlap, pause needed (ms)
  const std::vector<HostStall> stalls =
      host_stalls_ && host_stalls_->realtime() ? host_stalls_->stalls() : std::vector<HostStall>{};
  std::map<std::string, double> period_of_topic;
  for (const auto* r : readers_) {
    auto& st = const_cast<dds::ReaderBase*>(r)->stats();
    if (const auto& c = node_.contracts().role(st.role); c.period_ms) period_of_topic[st.topic] = *c.period_ms;
  }
  for (const auto& a : alarm_samples_) {
    if (a.stamp < warmup_end_) continue;
    steady[a.kind] += a.count;
    steady_by_topic[a.topic][a.kind] += a.count;
    const auto pit = period_of_topic.find(a.topic);
    const auto span =
        alarm_span(a.kind, a.measured, a.contract,
                   pit == period_of_topic.end() ? std::nullopt : std::optional<double>(pit->second), a.first, a.stamp);
    const auto overlap = span ? largest_overlap(*span, stalls) : std::nullopt;
    const bool explained = overlap && overlap->overlap >= span->excess;
    (explained ? by_host : unexplained)[a.kind] += a.count;
    auto [eit, fresh] = episode_explained.emplace(a.episode, explained);
    if (!fresh) eit->second = eit->second && explained;
    // the sample of the episode that is least explained: how much pause it needed and had
    if (span) {
      const double had = overlap ? ns_to_ms(overlap->overlap) : 0.0, needed = ns_to_ms(span->excess);
      auto [pit2, added] = episode_pause.emplace(a.episode, std::make_pair(had, needed));
      if (!added && had - needed < pit2->second.first - pit2->second.second) pit2->second = {had, needed};
    }
  }
  j["alarms_steady_state"] = steady;
  j["alarms_steady_state_host_stall"] = by_host;
  j["alarms_steady_state_unexplained"] = unexplained;
  j["alarm_log"] = alarm_log_;
  j["alarms_by_topic"] = alarms_by_topic_;
  j["alarms_by_topic_steady_state"] = steady_by_topic;
  {
    nlohmann::json h = {{"monitored", host_stalls_ != nullptr}};
    if (host_stalls_) {
      const auto all = host_stalls_->stalls();
      h["realtime"] = host_stalls_->realtime();
      if (!host_stalls_->realtime()) h["why_not_realtime"] = host_stalls_->why_not_realtime();
      h["cpus"] = host_stalls_->cpus();
      h["probe_period_ms"] = ns_to_ms(HostStallMonitor::kPeriod);
      h["threshold_ms"] = ns_to_ms(HostStallMonitor::kThreshold);
      h["wakeups"] = host_stalls_->wakeups();
      h["count"] = host_stalls_->stall_count();
      double total = 0, longest = 0;
      long over3 = 0;
      for (const auto& s : all) {
        total += ns_to_ms(s.duration());
        longest = std::max(longest, ns_to_ms(s.duration()));
        over3 += s.duration() >= 3 * kNsPerMs;
      }
      h["total_ms"] = total;
      h["longest_ms"] = longest;
      h["over_3ms"] = over3;
      std::vector<HostStall> top = all;
      std::sort(top.begin(), top.end(),
                [](const HostStall& a, const HostStall& b) { return a.duration() > b.duration(); });
      if (top.size() > 10) top.resize(10);
      h["longest"] = nlohmann::json::array();
      for (const auto& s : top)
        h["longest"].push_back(
            {{"cpu", s.cpu}, {"start_s", ns_to_s(s.start - run_.run_start)}, {"ms", ns_to_ms(s.duration())}});
    }
    j["host_stalls"] = h;
  }
  // Every episode: a flood is one entry with its count, a single real miss one entry too.
  j["alarm_episodes"] = nlohmann::json::array();
  j["alarm_episodes_steady_state"] = 0;
  for (const auto& e : alarm_episodes_) {
    const std::size_t index = static_cast<std::size_t>(&e - alarm_episodes_.data());
    const auto ex = episode_explained.find(index);
    const bool in_steady_state = ex != episode_explained.end();
    j["alarm_episodes_steady_state"] = j["alarm_episodes_steady_state"].get<long>() + in_steady_state;
    if (j["alarm_episodes"].size() >= kEpisodesReported) continue;
    j["alarm_episodes"].push_back({{"source", e.source},
                                   {"topic", e.topic},
                                   {"kind", e.kind},
                                   {"start_s", ns_to_s(e.start - run_.run_start)},
                                   {"duration_ms", ns_to_ms(e.last - e.start)},
                                   {"events", e.events},
                                   {"worst", e.worst},
                                   {"contract", e.contract},
                                   {"ended", e.ended},
                                   {"steady_state", in_steady_state},
                                   {"host_stall", in_steady_state && ex->second}});
    if (const auto pp = episode_pause.find(index); pp != episode_pause.end()) {
      j["alarm_episodes"].back()["pause_overlap_ms"] = pp->second.first;
      j["alarm_episodes"].back()["pause_needed_ms"] = pp->second.second;
    }
  }
}

void Evaluator::report_deadline_episodes(nlohmann::json& j, TimeNs warmup_end_) const {
  j["alarm_episodes_total"] = alarm_episodes_.size();
  // After the warm-up, deadline misses grouped into episodes (misses under 200 ms apart are one):
  // a machine that stalls for a moment misses on every endpoint at once, one short episode; a
  // contract the cell cannot keep misses all along, one episode as long as the run.
  {
    std::vector<TimeNs> misses;
    for (const auto& a : alarm_samples_)
      if (a.stamp >= warmup_end_ &&
          (a.kind == dds::alarm_kind::kDeadlineOffered || a.kind == dds::alarm_kind::kDeadlineRequested))
        misses.push_back(a.stamp);
    std::sort(misses.begin(), misses.end());
    long episodes = 0;
    double span_ms = 0, longest_ms = 0;
    for (std::size_t i = 0; i < misses.size();) {
      std::size_t k = i;
      while (k + 1 < misses.size() && misses[k + 1] - misses[k] <= kMissEpisodeGap) ++k;
      const double span = ns_to_ms(misses[k] - misses[i]);
      ++episodes;
      span_ms += span;
      longest_ms = std::max(longest_ms, span);
      i = k + 1;
    }
    j["deadline_miss_episodes"] = {
        {"alarms", misses.size()}, {"episodes", episodes}, {"total_ms", span_ms}, {"longest_ms", longest_ms}};
  }
}

// Per minute (rates, RSS) and the machine the run was on.
void Evaluator::report_minutes_and_platform(nlohmann::json& j, TimeNs until) const {
  // Per minute: every topic's rate and the RSS at its end (the last, partial minute ends now).
  {
    std::vector<Minute> marks = minutes_;
    if (!marks.empty()) {
      Minute end{until, rss_mb(), {}};
      for (const auto* r : readers_) {
        auto& st = const_cast<dds::ReaderBase*>(r)->stats();
        end.samples[st.topic] = st.samples.load();
      }
      marks.push_back(std::move(end));
    }
    nlohmann::json per_minute = nlohmann::json::array();
    for (std::size_t i = 1; i < marks.size(); ++i) {
      const double span = ns_to_s(marks[i].at - marks[i - 1].at);
      if (span <= 0) continue;
      nlohmann::json rates = nlohmann::json::object();
      for (const auto& [topic, n] : marks[i].samples) {
        const auto it = marks[i - 1].samples.find(topic);
        rates[topic] = (n - (it == marks[i - 1].samples.end() ? 0 : it->second)) / span;
      }
      per_minute.push_back({{"from_s", ns_to_s(marks[i - 1].at - run_.run_start)},
                            {"to_s", ns_to_s(marks[i].at - run_.run_start)},
                            {"rss_mb", marks[i].rss_mb},
                            {"rates_hz", rates}});
    }
    j["per_minute"] = per_minute;
    rusage u{};
    getrusage(RUSAGE_SELF, &u);
    nlohmann::json rss = {{"start", rss_start_mb_}, {"end", rss_mb()}, {"peak", u.ru_maxrss / 1e3}};
    // growth after the first minute: the end against the first whole minute's end
    if (marks.size() >= 3) {
      const double after_first = marks[1].rss_mb;
      rss["after_first_minute"] = after_first;
      rss["growth_after_first_minute_pct"] = 100.0 * (marks.back().rss_mb - after_first) / after_first;
    } else {
      rss["after_first_minute"] = nullptr;
      rss["growth_after_first_minute_pct"] = nullptr;
    }
    j["rss_mb"] = rss;
  }
  {
    const PlatformFacts p = read_platform_facts();
    j["platform"] = {{"cpu_model", p.cpu_model},
                     {"cpus", p.cpus},
                     {"virtual_machine", p.virtual_machine},
                     {"clocksource", p.clocksource},
                     {"damon_on", p.damon_on},
                     {"damon_sample_ms", p.damon_sample_ms ? nlohmann::json(*p.damon_sample_ms) : nlohmann::json()}};
  }
}

nlohmann::json Evaluator::supervisor_report() const {
  std::lock_guard<std::mutex> lock(mutex_);
  nlohmann::json j;
  j["heard"] = supervisor_last_.has_value();
  if (!supervisor_last_) return j;
  const auto& s = *supervisor_last_;
  j["state"] = s.state();
  j["cause"] = s.cause();
  j["protective_stops"] = s.protective_stops();
  j["alters_refused"] = s.alters_refused();
  j["alters_invalid"] = s.alters_invalid();
  j["stop_max_step_m"] = s.stop_max_step_m();
  j["changes"] = nlohmann::json::array();
  for (const auto& c : supervisor_changes_)
    j["changes"].push_back(
        {{"at_s", c.since_ns() ? nlohmann::json(ns_to_s(static_cast<TimeNs>(c.since_ns()) - run_.run_start))
                               : nlohmann::json(nullptr)},
         {"state", c.state()},
         {"cause", c.cause()}});
  return j;
}

nlohmann::json Evaluator::stale_stop(TimeNs killed_at, TimeNs until) const {
  std::lock_guard<std::mutex> lock(mutex_);
  nlohmann::json j;
  // the supervisor's first stop after the kill
  const SupervisorStatus* stop = nullptr;
  for (const auto& c : supervisor_changes_)
    if (static_cast<TimeNs>(c.since_ns()) >= killed_at && c.state() != "running") {
      stop = &c;
      break;
    }
  j["supervisor_stopped"] = stop != nullptr;
  j["stop_started_after_ms"] =
      stop ? nlohmann::json(ns_to_ms(static_cast<TimeNs>(stop->since_ns()) - killed_at)) : nlohmann::json(nullptr);
  j["stop_cause"] = stop ? nlohmann::json(stop->cause()) : nlohmann::json(nullptr);
  // at rest: from the first joint state after which the tool never moved more than 0.01 mm a cycle
  std::optional<TimeNs> moving_last;
  nlohmann::json late = nlohmann::json::array();
  const ToolSample* prev = nullptr;
  const ToolSample* at_stop = nullptr;
  for (const auto& s : tool_log_) {
    if (s.stamp < killed_at) {
      prev = &s;
      continue;
    }
    if (s.stamp > until) break;
    if (stop && !at_stop && s.stamp >= static_cast<TimeNs>(stop->since_ns())) at_stop = &s;
    if (prev && (s.tool - prev->tool).norm() > kStillM) {
      moving_last = s.stamp;
      // the motion the stop's own should have ended: what still moved late, for the diagnosis
      if (at_stop && late.size() < 20 && s.stamp > static_cast<TimeNs>(stop->since_ns()) + 400 * kNsPerMs)
        late.push_back({{"after_kill_ms", ns_to_ms(s.stamp - killed_at)},
                        {"since_previous_ms", ns_to_ms(s.stamp - prev->stamp)},
                        {"moved_mm", 1e3 * (s.tool - prev->tool).norm()},
                        {"goal_moved_mm", 1e3 * (s.goal - prev->goal).norm()}});
    }
    prev = &s;
  }
  j["late_motion"] = late;
  j["at_rest_after_ms"] = moving_last ? ns_to_ms(*moving_last - killed_at) : 0.0;
  j["moving_at_kill"] = moving_last.has_value();
  // the longest step: the commander's Alters after the kill and the supervisor's own stop
  double longest = supervisor_last_ ? supervisor_last_->stop_max_step_m() : 0;
  for (const auto& [t, step] : alter_steps_)
    if (t >= killed_at) longest = std::max(longest, step);
  j["max_step_m"] = longest;
  // after the stop began, the goal moved only by the stop itself
  j["goal_moved_after_stop_m"] = at_stop && !tool_log_.empty()
                                     ? nlohmann::json((tool_log_.back().goal - at_stop->goal).norm())
                                     : nlohmann::json(nullptr);
  j["alters_refused"] = supervisor_last_ ? supervisor_last_->alters_refused() : 0;
  return j;
}

nlohmann::json Evaluator::intrusion_report(const SeparationTiming& timing, const SeparationGeometry& geometry) const {
  std::lock_guard<std::mutex> lock(mutex_);
  nlohmann::json j;
  const auto rel = [this](TimeNs t) { return ns_to_s(t - run_.run_start); };
  j["intruder_seen"] = !intruder_log_.empty();
  if (intruder_log_.empty() || tool_log_.size() < 2) return j;
  const Rx130Kinematics kin(run_.cell.robot.geometry);
  j["intruder_entered_s"] = rel(intruder_log_.front().stamp);
  j["intruder_left_s"] = rel(intruder_log_.back().stamp);
  // the arm at each truth sample: the newest joint state at or before it, and its speed
  std::size_t k = 0;
  std::optional<TimeNs> t_in, t_clear;
  ProtectiveSeparation at_in;
  double min_sep = std::numeric_limits<double>::infinity(), min_sep_moving = min_sep;
  int nearest_link = 0;
  for (const auto& s : intruder_log_) {
    while (k + 1 < tool_log_.size() && tool_log_[k + 1].stamp <= s.stamp) ++k;
    if (k == 0) continue;
    const auto& a = tool_log_[k];
    const double v_r = (a.tool - tool_log_[k - 1].tool).norm() / ns_to_s(a.stamp - tool_log_[k - 1].stamp);
    const bool moving = (a.tool - tool_log_[k - 1].tool).norm() > kStillM;
    const ArmSeparation sep = arm_separation(kin.links(a.q), s.body);
    const ProtectiveSeparation sp = protective_separation(timing, geometry, v_r);
    if (sep.distance_m < min_sep) {
      min_sep = sep.distance_m;
      nearest_link = sep.link;
    }
    if (moving) min_sep_moving = std::min(min_sep_moving, sep.distance_m);
    if (sep.distance_m < sp.total_m) {
      if (!t_in) {
        t_in = s.stamp;
        at_in = sp;
      }
      t_clear = s.stamp;
    }
  }
  j["min_separation_m"] = min_sep;
  j["min_separation_link"] = nearest_link + 1;
  j["min_separation_while_moving_m"] =
      std::isinf(min_sep_moving) ? nlohmann::json(nullptr) : nlohmann::json(min_sep_moving);
  j["came_within_required"] = t_in.has_value();
  if (!t_in) return j;
  j["within_required_at_s"] = rel(*t_in);
  j["required_separation_m"] = dds::separation_json(at_in);
  // the supervisor's protective stops from the intruder's entry on
  const SupervisorStatus* stop = nullptr;
  const SupervisorStatus* resumed = nullptr;
  long stops = 0;
  for (const auto& c : supervisor_changes_) {
    const TimeNs since = static_cast<TimeNs>(c.since_ns());
    if (since < intruder_log_.front().stamp) continue;
    if (c.state() == "protective_stop") {
      ++stops;
      if (!stop) stop = &c;
    }
    if (stop && !resumed && c.state() == "running" && since > static_cast<TimeNs>(stop->since_ns())) resumed = &c;
  }
  j["protective_stops"] = stops;
  j["stop_cause"] = stop ? nlohmann::json(stop->cause()) : nlohmann::json(nullptr);
  const double bound_ms = at_in.reaction_ms + at_in.stop_ms;
  j["bound_ms"] = bound_ms;  // T_r + T_s: what S_p was computed for
  if (!stop) {
    j["stopped_in_time"] = false;
    return j;
  }
  const TimeNs stopped = static_cast<TimeNs>(stop->since_ns());
  j["stop_reaction_ms"] = ns_to_ms(stopped - *t_in);  // < 0: the stop came before the truth was within S_p
  // the robot's own S_p when it stopped: its status at the stop, published at the supervisor's
  // next tick, at the latest with the status period's
  double robot_required = 0;
  const TimeNs status_period = node_.contracts().role(ports::kSupervisorStatus.role).period();
  for (const auto& [t, r] : required_log_)
    if (t <= stopped + status_period) robot_required = r;
  j["robot_required_separation_m"] = robot_required;
  // at rest: the last motion after the stop, before it resumed
  const TimeNs until = resumed ? static_cast<TimeNs>(resumed->since_ns()) : tool_log_.back().stamp;
  TimeNs moving_last = stopped;
  for (std::size_t i = 1; i < tool_log_.size(); ++i)
    if (tool_log_[i].stamp > stopped && tool_log_[i].stamp <= until &&
        (tool_log_[i].tool - tool_log_[i - 1].tool).norm() > kStillM)
      moving_last = tool_log_[i].stamp;
  const double at_rest_ms = ns_to_ms(moving_last - *t_in);
  j["at_rest_after_ms"] = at_rest_ms;  // from the truth coming within S_p
  j["at_rest_separation_m"] = nullptr;
  for (const auto& s : intruder_log_)
    if (s.stamp >= moving_last) {
      std::size_t i = 0;
      while (i + 1 < tool_log_.size() && tool_log_[i + 1].stamp <= s.stamp) ++i;
      j["at_rest_separation_m"] = arm_separation(kin.links(tool_log_[i].q), s.body).distance_m;
      break;
    }
  j["cleared_at_s"] = t_clear ? nlohmann::json(rel(*t_clear)) : nlohmann::json(nullptr);
  j["resumed_at_s"] = resumed ? nlohmann::json(rel(static_cast<TimeNs>(resumed->since_ns()))) : nlohmann::json(nullptr);
  j["resumed_after_clear_s"] = resumed && t_clear
                                   ? nlohmann::json(ns_to_s(static_cast<TimeNs>(resumed->since_ns()) - *t_clear))
                                   : nlohmann::json(nullptr);
  // the stop met what S_p assumes: at rest within T_r + T_s of the intruder coming within S_p,
  // and the arm never touched it while moving
  j["stopped_in_time"] = at_rest_ms <= bound_ms && !(min_sep_moving <= 0);
  return j;
}

nlohmann::json Evaluator::report_at(TimeNs until) const {
  std::lock_guard<std::mutex> lock(mutex_);
  const Warmup warm = warmup();
  const TimeNs warmup_end_ = warm.end;
  nlohmann::json j;
  report_catch(j);
  report_alarms(j, warmup_end_);
  report_deadline_episodes(j, warmup_end_);
  report_minutes_and_platform(j, until);
  j["run_start_ns"] = run_.run_start;
  j["measured_s"] = ns_to_s(until - run_.run_start);
  j["warmup_s"] = ns_to_s(warmup_end_ - run_.run_start);
  j["warmup"] = {{"ended_by", warm.ended_by},
                 {"last_first_sample_topic", warm.last_topic},
                 {"topics_never_received", warm.never_received}};
  return j;
}

bool Evaluator::write_map(const std::string& path) const {
  std::vector<std::uint8_t> bin;
  {
    std::lock_guard<std::mutex> lock(mutex_);
    bin = map_;
  }
  if (bin.empty()) return false;
  // the topic carries OcTree::writeBinary output, which is the .bt file format itself
  std::ofstream f(path, std::ios::binary);
  f.write(reinterpret_cast<const char*>(bin.data()), static_cast<std::streamsize>(bin.size()));
  return static_cast<bool>(f);
}

}  // namespace manyeyes
